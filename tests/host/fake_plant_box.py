#!/usr/bin/env python3
"""A black box on the host's clock, for the SIL plant tests; it speaks the
TICK/ACT contract of docs/physical-loop.md and imports nothing of moonloop.

    fake_plant_box.py --sensors fd:N --readback fd:M [--log PATH] [--mode MODE]

Each `TICK,<t_us>,gx,gy,gz,ax,ay,az,temp_c` line on N is answered on M with
`ACT,<t_us>,s0,s1,s2,s3,cx,cz`, where (so that a test can check the parsing
against its own arithmetic)
    s0..s2 = 1000 + round(100 * gx|gy|gz),  s3 = 1000 + round(100 * ax),
    cx = ay / 10, cz = az / 10  (clamped to -1..1, six decimals).
Every protocol block on stdin (ended by NUL or newline) that starts with
DATA is answered `CTRL,<its T>,ok` on stdout during the next TICK, before
the ACT line, as a box whose reply comes out while its clock runs.
--log PATH appends every TICK line as received.
Modes: normal (default); die:N (at the N-th TICK: a message on stderr, exit
3); garbage:N (the N-th TICK gets a line that is not ACT); silent:N (the
N-th TICK gets no answer; the box keeps running); stale:N (the N-th ACT
carries the previous TICK's time).
"""
from __future__ import annotations

import argparse
import os
import re
import select
import sys
from typing import Any

TERMINATORS = re.compile(rb"[\x00\n]")


def descriptor(text: str) -> int:
    if not text.startswith("fd:") or not text[3:].isdigit():
        raise argparse.ArgumentTypeError(f"expected fd:N, got {text!r}")
    return int(text[3:])


def act_line(t_us: int, values: list[float]) -> bytes:
    gx, gy, gz, ax, ay, az, _temp = values
    servos = [1000 + round(100 * v) for v in (gx, gy, gz, ax)]
    cx, cz = (max(-1.0, min(1.0, v / 10)) for v in (ay, az))
    return b"ACT,%d,%d,%d,%d,%d,%.6f,%.6f\n" % (t_us, *servos, cx, cz)


class Box:
    def __init__(self, readback: int, mode: str, log: str | None) -> None:
        self.readback = readback
        self.kind, _, n = mode.partition(":")
        self.at = int(n) if n else 0
        self.log = open(log, "ab") if log else None
        self.ticks = 0
        self.last_t_us = 0
        self.replies: list[bytes] = []
        self.stdin_buffer = b""

    def on_stdin(self, data: bytes) -> None:
        *blocks, self.stdin_buffer = TERMINATORS.split(self.stdin_buffer + data)
        for block in blocks:
            if block.startswith(b"DATA,"):
                t_text = block.split(b",")[1].strip()
                self.replies.append(b"CTRL," + t_text + b",ok\n")

    def on_tick(self, line: bytes) -> None:
        if self.log:
            self.log.write(line + b"\n")
            self.log.flush()
        self.ticks += 1
        fields = line.split(b",")
        t_us, values = int(fields[1]), [float(v) for v in fields[2:]]
        for reply in self.replies:
            os.write(1, reply)
        self.replies.clear()
        due = self.ticks == self.at
        if due and self.kind == "die":
            sys.stderr.write("fake plant box: valve driver fault, stopping\n")
            sys.stderr.flush()
            sys.exit(3)
        if due and self.kind == "silent":
            return
        if due and self.kind == "garbage":
            os.write(self.readback, b"ACT,what?\n")
        elif due and self.kind == "stale":
            os.write(self.readback, act_line(self.last_t_us, values))
        else:
            os.write(self.readback, act_line(t_us, values))
        self.last_t_us = t_us


def serve(box: Any, sensors: int) -> int:
    """The TICK/ACT loop of a fake box: DATA bytes on stdin go to
    box.on_stdin, each TICK line on the sensor descriptor to box.on_tick;
    0 when the host closes the clock, 4 when nobody drives the box."""
    sensor_buffer = b""
    inputs = [0, sensors]
    while inputs:
        ready, _, _ = select.select(inputs, [], [], 30.0)
        if not ready:
            return 4                      # nobody is driving us: give up
        for fd in ready:
            data = os.read(fd, 65536)
            if not data:
                if fd == sensors:
                    return 0              # the host closed the clock
                inputs.remove(fd)
                continue
            if fd == 0:
                box.on_stdin(data)
                continue
            sensor_buffer += data
            while b"\n" in sensor_buffer:
                line, sensor_buffer = sensor_buffer.split(b"\n", 1)
                if line.startswith(b"TICK,"):
                    box.on_tick(line)
    return 0


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--sensors", type=descriptor, required=True)
    parser.add_argument("--readback", type=descriptor, required=True)
    parser.add_argument("--log")
    parser.add_argument("--mode", default="normal")
    args = parser.parse_args()
    box = Box(args.readback, args.mode, args.log)
    return serve(box, args.sensors)


if __name__ == "__main__":
    sys.exit(main())

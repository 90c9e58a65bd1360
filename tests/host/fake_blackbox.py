#!/usr/bin/env python3
"""A small black box for the host tests, independent of moonloop's code.

It answers each DATA with the recorded Moon2.0 pad reply (the local vertical,
the unit vector opposite to eX, eY, eZ), echoing T verbatim, unless a mode
makes it misbehave:
  vertical    answer every DATA (default)
  silent      read everything, never answer
  garbage     before each answer: noise bytes, a malformed CTRL, a foreign
              CTRL and an over-long block
  die:N       exit with code 3 after N DATA blocks
  late        answer each DATA twice, the second time after the next DATA
              arrives (so a late answer for the previous step comes first)
  drop:N      ignore the first N DATA blocks (the runner must resend)
  zero        answer with the vector (0, 0, 0)
  slow:MS     answer the first DATA only after MS milliseconds
  tilt        answer with the vertical turned slightly (a different firmware)
  flood:N     before each answer, N CTRLs with a time stamp never sent
  stamp       answer with a wrong time stamp (T + 1000), never the right one
  diag        also answer DIAG, with the INITs seen so far in its inits field
  eatinit     as diag, but the first INIT is lost (a bootloader ate it)
  noinit      as diag, but no INIT is ever accepted
  defer:N     answer each DATA only when the Nth DATA after it arrives (N
              steps late on the simulator's clock: N x TimeStep)
  every:N     answer only the 1st, (N+1)th, (2N+1)th... DATA, never the others
Where: stdin/stdout (default), --tcp PORT (serve 127.0.0.1), --connect PORT
(connect to 127.0.0.1), --tty PATH (open a terminal device).
"""
from __future__ import annotations

import argparse
import math
import os
import re
import socket
import sys
import time

TERMINATORS = re.compile(rb"[\x00;\r\n]")


def reply_for(block: bytes, vector: str = "vertical") -> bytes:
    fields = block.decode("ascii").split(",")
    t_text = fields[1].strip()
    x, y, z = (float(f) for f in fields[9:12])
    if vector == "zero":
        u = (0.0, 0.0, 0.0)
    elif vector == "tilt":
        n = math.sqrt(x * x + y * y + z * z)
        a, b = -x / n + 0.01, -y / n
        m = math.sqrt(a * a + b * b + (z / n) ** 2)
        u = (a / m, b / m, -z / n / m)
    else:
        n = math.sqrt(x * x + y * y + z * z)
        u = (-x / n, -y / n, -z / n)
    return ("CTRL,%s, 2, 1, 1, %.15g, %.15g, %.15g" % (t_text, *u)).encode()


def serve(read, write, mode: str, terminator: bytes) -> int:
    buf = b""
    seen = 0
    inits_seen = 0
    pending_late: bytes | None = None
    deferred: list[bytes] = []
    count = int(mode.split(":")[1]) if ":" in mode else 0
    while True:
        chunk = read()
        if not chunk:
            return 0
        buf += chunk
        *blocks, buf = TERMINATORS.split(buf)
        for block in blocks:
            if block.startswith(b"INIT,"):
                inits_seen += 1
                continue
            if block.strip() == b"DIAG" and mode in ("diag", "eatinit", "noinit"):
                held = {"diag": inits_seen, "eatinit": max(0, inits_seen - 1), "noinit": 0}[mode]
                fields = ["2"] + ["0"] * 13 + [str(held)] + ["0"] * 7
                write(("DIAG," + ",".join(fields)).encode() + terminator)
                continue
            if not block.startswith(b"DATA,"):
                continue
            seen += 1
            if mode == "silent":
                continue
            if mode.startswith("die:") and seen > count:
                return 3
            if mode.startswith("drop:") and seen <= count:
                continue
            if mode.startswith("every:") and (seen - 1) % count:
                continue
            if mode.startswith("slow:") and seen == 1:
                time.sleep(count / 1000.0)
            answer = reply_for(block, mode if mode in ("zero", "tilt") else "vertical")
            out = b""
            if mode == "stamp":
                t_text = block.split(b",")[1].strip()
                answer = answer.replace(b"CTRL," + t_text + b",",
                                        b"CTRL,%.6f," % (float(t_text) + 1000.0), 1)
            if mode.startswith("flood:"):
                out += (b"CTRL,987654.5,2,1,1,0,0,1" + terminator) * count
            if mode == "garbage":
                out += b"\x07\xffnoise!!" + b"CTRL,1,2,abc,1,0,0,1" + terminator
                out += b"CTRL,987654.5,2,1,1,0,0,1" + terminator
                out += b"DATA," + b"9" * 600 + terminator
            if mode.startswith("defer:"):
                deferred.append(answer)
                if len(deferred) > count:
                    write(deferred.pop(0) + terminator)
                continue
            if mode == "late":
                if pending_late is not None:
                    out += pending_late + terminator
                pending_late = answer
            out += answer + terminator
            write(out)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mode", default="vertical")
    ap.add_argument("--terminator", default="lf", choices=["lf", "nul", "semicolon", "cr"])
    ap.add_argument("--tcp", type=int)
    ap.add_argument("--connect", type=int)
    ap.add_argument("--tty")
    ap.add_argument("--port-file", help="write the served port here")
    ap.add_argument("--lifetime", type=float, default=30.0, help="seconds, then exit")
    a = ap.parse_args()
    term = {"lf": b"\n", "nul": b"\x00", "semicolon": b";", "cr": b"\r"}[a.terminator]
    deadline = time.monotonic() + a.lifetime

    def bounded(sock_or_fd):
        def read() -> bytes:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return b""
            if isinstance(sock_or_fd, socket.socket):
                sock_or_fd.settimeout(remaining)
                try:
                    return sock_or_fd.recv(65536)
                except (TimeoutError, OSError):
                    return b""
            import select
            ready, _, _ = select.select([sock_or_fd], [], [], remaining)
            if not ready:
                return b""
            try:
                return os.read(sock_or_fd, 65536)
            except OSError:
                return b""
        return read

    if a.tcp is not None:
        server = socket.socket()
        server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        server.bind(("127.0.0.1", a.tcp))
        server.listen(1)
        if a.port_file:
            with open(a.port_file + ".tmp", "w") as f:
                f.write(str(server.getsockname()[1]))
            os.replace(a.port_file + ".tmp", a.port_file)
        server.settimeout(a.lifetime)
        conn, _ = server.accept()
        return serve(bounded(conn), conn.sendall, a.mode, term)
    if a.connect is not None:
        conn = socket.create_connection(("127.0.0.1", a.connect), timeout=10)
        return serve(bounded(conn), conn.sendall, a.mode, term)
    if a.tty:
        fd = os.open(a.tty, os.O_RDWR | os.O_NOCTTY)
        import tty
        tty.setraw(fd)
        return serve(bounded(fd), lambda b: os.write(fd, b), a.mode, term)
    out = sys.stdout.buffer

    def write(b: bytes) -> None:
        out.write(b)
        out.flush()
    return serve(bounded(sys.stdin.fileno()), write, a.mode, term)


if __name__ == "__main__":
    try:
        sys.exit(main())
    except BrokenPipeError:
        sys.exit(0)

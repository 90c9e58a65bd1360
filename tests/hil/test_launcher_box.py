"""The launcher application as the 6-DOF loop meets it: the native build on
its virtual clock (TICK lines in, ACT lines out) and the AVR image under the
simavr board (Timer0's inner loop, valve pulses measured on the pins).

Expected timings are worked out by hand from the law's parameters
(firmware/src/control/law_launcher.h, docs/control.md): a 4 ms tick,
lift-off on the fifth tick away from 1 g, then a pitch rate w about +y_b
gives the error e = -w dt m after m flying ticks and
u = KP e - KD w (+ a negligible integral); nozzle 0 (-y torque) opens when
u < -0.25."""
from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BUILD = REPO / os.environ.get("MOONLOOP_BUILD", "build")
NATIVE = BUILD / "native" / "blackbox-launcher"
ELF = BUILD / "avr-launcher" / "blackbox.elf"
MOONBOX = BUILD / "hil" / "moonbox"
G0 = 9.80665
# The ITG-3200 reads 0.05 rad/s as round(2.8648 deg/s * 14.375) = 41 LSB.
W_READ = 41 / 14.375 * 3.141592653589793 / 180


def need(path: Path, how: str) -> Path:
    if not path.is_file():
        pytest.fail(f"{path} missing: run `{how}`")
    return path


class VirtualClockBox:
    """build/native/blackbox-launcher with --sensors fd:N --readback fd:M."""

    def __init__(self) -> None:
        sens_r, self.sens_w = os.pipe()
        act_r, act_w = os.pipe()
        self.proc = subprocess.Popen(
            [str(need(NATIVE, "make native APP=launcher")), "--sensors", f"fd:{sens_r}",
             "--readback", f"fd:{act_w}"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, pass_fds=(sens_r, act_w))
        os.close(sens_r)
        os.close(act_w)
        self.acts = os.fdopen(act_r, "r")

    def tick(self, t_us: int, gyro: tuple[float, float, float], accel_z: float) -> list[str]:
        line = f"TICK,{t_us},{gyro[0]},{gyro[1]},{gyro[2]},0,0,{accel_z},25\n"
        os.write(self.sens_w, line.encode())
        return self.acts.readline().strip().split(",")

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        os.close(self.sens_w)
        assert self.proc.wait(timeout=10) == 0
        self.acts.close()


def test_virtual_clock_answers_each_tick_and_opens_the_valve_on_time() -> None:
    box = VirtualClockBox()
    try:
        t = 0
        opened_at = None
        for i in range(200):
            t += 5000
            flying = t > 505_000  # host steps of 5 ms; from 510 ms the engine burns
            act = box.tick(t, (0.001, 0.05 if flying else 0.0, 0.0), 16.3 if flying else G0)
            assert act[0] == "ACT" and int(act[1]) == t, "one ACT per TICK, at its time"
            assert len(act) == 8
            if opened_at is None and act[2] == "2000":
                opened_at = t
                assert act[3:6] == ["1000", "1000", "1000"]
        # Box ticks at 4 ms multiples: the first away from 1 g is 508 ms, the
        # fifth (lift-off, and the first flying tick) 524 ms. KD w = 0.1991;
        # KP w dt = 0.001593 a tick; u < -0.25 from the 32nd flying tick,
        # 524 + 31 * 4 = 648 ms. Channel 0's pulse starts each frame, at
        # 0.05 + 20 k ms (the AVR's sequencer, docs/hardware.md): the width
        # written at 648 ms shows from 660.05 ms, first seen by the TICK at
        # 665 ms.
        assert 4 * W_READ < 0.25 and 8 * W_READ * 0.004 * 31 + 4 * W_READ < 0.25
        assert opened_at == 665_000
    finally:
        box.close()


def test_virtual_clock_stands_still_without_ticks() -> None:
    """Protocol bytes alone do not move the clock: no ACT, the valves stay."""
    box = VirtualClockBox()
    try:
        assert box.proc.stdin is not None and box.proc.stdout is not None
        box.proc.stdin.write(b"INIT, .05,2007-06-26,12:09:00, 28.2,-16.6, 0, 409.895238938115, "
                             b"87.2, 15, 88, 15000, 91000, 4, 34.7, 2, 31.212, 3.1212, "
                             b"567.151258333333, 121, 3.468, .3468, 57.0093253333333, 3, .02\n")
        box.proc.stdin.flush()
        act = box.tick(1000, (0.0, 0.0, 0.0), G0)
        # the law's closed valves on channel 0, whose first pulse starts at
        # 50 us; channels 1..3 start theirs at 1050, 2050 and 3050 us (after
        # the widths before them), so at 1000 us they still show the
        # start-up's 1500 us
        assert act == ["ACT", "1000", "1000", "1500", "1500", "1500", "0.000000", "0.000000"]
    finally:
        box.close()


class Board:
    """The simavr board in lockstep (docs/hil.md), one JSON answer a command."""

    def __init__(self, elf: Path) -> None:
        self.proc = subprocess.Popen([str(need(MOONBOX, "make hil")), "--elf", str(elf)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)

    def cmd(self, line: str) -> dict:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        answer = json.loads(self.proc.stdout.readline())
        assert answer.get("ok", True), answer
        return answer

    def close(self) -> None:
        self.cmd("quit")
        self.proc.wait(timeout=10)


def pins_within_a_cycle(answer: dict, want: list[float]) -> bool:
    """Pulses measured between pin edges, within one 62.5 ns cycle."""
    return all(abs(got - w) <= 1e6 / 16e6 for got, w in zip(answer["acts"]["servo_pin_us"], want))


def test_avr_inner_loop_runs_at_250_hz_and_drives_the_valve_pins() -> None:
    board = Board(need(ELF, "make firmware APP=launcher"))
    try:
        board.cmd("sensors 0 0 0 0 0 9.80665 25")
        first = board.cmd("run 1600000")  # 0.1 s at 16 MHz
        second = board.cmd("run 1600000")
        # Each tick reads the gyro once: 25 ticks in 0.1 s at 250 Hz.
        reads = second["counters"]["gyro_transactions"] - first["counters"]["gyro_transactions"]
        accel = second["counters"]["accel_transactions"] - first["counters"]["accel_transactions"]
        assert reads == accel
        assert reads in (50, 52), "two transactions (address write, read) per tick"
        assert second["acts"]["servo_us"] == [1000.0] * 4, "closed on the pad"
        assert pins_within_a_cycle(second, [1000.0] * 4)
        board.cmd("sensors 0 0.1 0 0 0 16.3 25")
        flying = board.cmd("run 1600000")
        # 0.1 rad/s about +y_b: u = -KD w = -0.4 < -0.25 at once: nozzle 0.
        assert flying["acts"]["servo_us"] == [2000.0, 1000.0, 1000.0, 1000.0]
        assert pins_within_a_cycle(flying, [2000.0, 1000.0, 1000.0, 1000.0])
        assert flying["acts"]["servo_period_us"][0] == 20000.0
    finally:
        board.close()

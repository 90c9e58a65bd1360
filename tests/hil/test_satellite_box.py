"""The satellite application (APP=satellite) as the orbit loop meets it:
the native build on its virtual clock (TICK lines with the optional
magnetometer field, ACT lines back) and the AVR image under the simavr board
(`step` commands with BX BY BZ feeding the virtual HMC5883L, the coils'
PWM read back).

Expected values are worked out by hand from the law's parameters
(firmware/src/control/law_satellite.h, docs/control.md):
- B-dot, m = -k dB/dt / |B|^2 with k = I / 20 s = 1.773e-5 / 20 =
  8.865e-7: two samples one second apart, (0, 20, 0) uT then (0, 20, -2) uT.
  Both builds read the field through an HMC5883L at 1370 LSb/Gauss (the
  native build's virtual bus, the board's virtual part): 20 uT = 274 counts
  exactly, 2 uT = 27.4 -> 27 counts = 1.970803 uT, so |B|^2 =
  (274^2 + 27^2) / 1370^2 * 1e-8 = 4.03883e-10 T^2 and
  m_z = 8.865e-7 * 1.970803e-6 / 4.03883e-10 = 4.32586e-3 A m^2, a duty of
  0.216293 of the 0.02 A m^2 coil: q15 round(7087.3) = 7087, 7087 / 32767 =
  0.216285 on the native build's ACT line; on the AVR's 8-bit PWM
  OCR2B = (7087 * 255 + 16383) // 32767 = 55, 55 / 255 = 0.215686.
- The magnetometer is read once per second, in the tick after the coils
  went off; without a field on the links there is no magnetometer and no
  read."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

from moonloop.signals import SensorSample
from moonloop.transports.simavr import BoardConfig, LockstepBoard

REPO = Path(__file__).resolve().parents[2]
BUILD = REPO / os.environ.get("MOONLOOP_BUILD", "build")
NATIVE = BUILD / "native" / "blackbox-satellite"
ELF = BUILD / "avr-satellite" / "blackbox.elf"
MOONBOX = BUILD / "hil" / "moonbox"
FREQ = 16_000_000

INIT = ("INIT, 1,2025-01-01,00:00:00, 0, 0, 400000, 7668, 90, 0, 0, 0, 0, 1, .02, 1, .02, "
        ".02, 0, 0, .02")
DATA = ("DATA, 0, .02, .02, .02, 0, 0, 8.68, 6778137, -6778137, 0, 0, 400000, 400000, 7668, "
        "0, 7668, 0, 7668, 0, 7668, 0")
W = 0.1          # rad/s about x: detumbling (above 1 deg/s)
B0 = (0.0, 2e-5, 0.0)
B1 = (0.0, 2e-5, -2e-6)


@pytest.fixture(scope="module", autouse=True)
def built() -> None:
    for target in (["native", "APP=satellite"], ["firmware", "APP=satellite"], ["hil"]):
        subprocess.run(["make", "-s", "--no-print-directory",
                        f"BUILD={BUILD.relative_to(REPO)}", *target],
                       cwd=REPO, check=True, timeout=600, stdout=subprocess.DEVNULL)


class VirtualClockBox:
    """build/native/blackbox-satellite with --sensors fd:N --readback fd:M."""

    def __init__(self) -> None:
        sens_r, self.sens_w = os.pipe()
        act_r, act_w = os.pipe()
        self.proc = subprocess.Popen(
            [str(NATIVE), "--sensors", f"fd:{sens_r}", "--readback", f"fd:{act_w}"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, pass_fds=(sens_r, act_w))
        os.close(sens_r)
        os.close(act_w)
        self.acts = os.fdopen(act_r, "r")

    def send(self, text: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(text.encode() + b"\n")
        self.proc.stdin.flush()

    def tick(self, t_us: int, field: tuple[float, float, float] | None) -> list[str]:
        line = f"TICK,{t_us},{W},0,0,0,0,0,20"
        if field is not None:
            line += ",%r,%r,%r" % field
        os.write(self.sens_w, (line + "\n").encode())
        return self.acts.readline().strip().split(",")

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        os.close(self.sens_w)
        assert self.proc.wait(timeout=10) == 0
        self.acts.close()


def test_native_bdot_from_the_tick_lines_field() -> None:
    box = VirtualClockBox()
    try:
        box.send(INIT)
        box.send(DATA)
        duties = []
        for k in range(1, 41):                       # 100 ms steps: one box tick each
            field = B0 if k <= 12 else B1            # the field moves once, at 1.25 s
            act = box.tick(k * 100_000, field)
            assert act[0] == "ACT" and int(act[1]) == k * 100_000
            duties.append(float(act[7]))
        # ticks 1 (window), 2 (first read), 12 (second read, B0 again: no
        # change), 22 (third read: B1): from tick 22 (cycle tick 9) the Z coil
        # holds B-dot's command through cycle ticks 0..7 (ticks 23..30), is
        # off in the window at tick 31, and the read at 32 sees no change
        assert duties[0] == 0.0
        assert all(d == 0.0 for d in duties[1:21])
        assert duties[21:30] == [pytest.approx(7087 / 32767, abs=1e-6)] * 9
        assert duties[30] == 0.0                     # the window
        assert duties[31] == 0.0                     # no change since: no command
    finally:
        box.close()


def test_native_without_a_field_runs_on_the_model() -> None:
    box = VirtualClockBox()
    try:
        box.send(INIT)
        box.send(DATA)
        acts = [box.tick(k * 100_000, None) for k in range(1, 31)]
        # no window after the first: the coils driven on every tick
        assert all(float(a[6]) != 0.0 or float(a[7]) != 0.0 for a in acts[2:])
    finally:
        box.close()


@pytest.fixture
def board():
    b = LockstepBoard(BoardConfig(elf=ELF, moonbox=MOONBOX))
    b.start()
    yield b
    b.close()


def sample(field):
    return SensorSample((W, 0.0, 0.0), (0.0, 0.0, 0.0), 20.0, field)


def test_board_reads_the_part_once_a_second_and_drives_bdot(board) -> None:
    board.step(FREQ // 100, sample(B0), (INIT + "\0" + DATA + "\0").encode())
    reads = []
    duties = []
    for k in range(50):                              # 100 ms steps, 5 s
        field = B0 if k < 22 else B1
        reply = board.step(FREQ // 10, sample(field))
        reads.append(reply["counters"]["mag_transactions"])
        duties.append(reply["acts"]["coil_duty"][1])
    # start-up: the ID read (SLA+W with the pointer, then SLA+R: two
    # addressings) and three register writes, 5 in all; then one burst a
    # second, two addressings each
    assert reads[0] == 5
    per_second = [reads[k + 10] - reads[k] for k in range(10, 40)]
    assert all(n == 2 for n in per_second)
    assert reply["counters"]["mag_nacks"] == 0
    assert max(duties) == pytest.approx(55 / 255, abs=1e-6)
    assert min(duties) == 0.0                        # the windows


def test_board_without_a_field_has_no_magnetometer(board) -> None:
    board.step(FREQ // 100, sample(None), (INIT + "\0" + DATA + "\0").encode())
    for _ in range(30):
        reply = board.step(FREQ // 10, sample(None))
    assert reply["counters"]["mag_transactions"] == 0
    assert reply["counters"]["mag_nacks"] >= 2       # probed at start-up and at INIT, then never
    assert reply["acts"]["coil_duty"] != [0.0, 0.0]  # the model's field drives the coils


def test_sil_plant_steps_run_past_the_32_bit_microsecond_clock() -> None:
    """Nine orbits are 48,300 s, 2^32 us is 4294.97 s: TICK carries t_us
    modulo 2^32, the box's clock wraps with it, and the readback keeps the
    host's time. (Each step must stay under 2^31 us, 35.8 min: the box
    tells forward from back by the wrapped difference.)"""
    from moonloop.transports.sil import SATELLITE_BLACKBOX, SilLink
    link = SilLink([str(SATELLITE_BLACKBOX)], plant=True)
    link.open()
    try:
        s = sample(None)
        assert link.plant_step(2000.0, s).t_s == pytest.approx(2000.0)
        assert link.plant_step(2000.0, s).t_s == pytest.approx(4000.0)
        after = link.plant_step(1000.0, s)                  # 5000 s: past the wrap
        assert after.t_s == pytest.approx(5000.0)
        assert link.plant_step(0.1, s).t_s == pytest.approx(5000.1)
    finally:
        link.close()

"""Cycles of the launcher's inner-loop tick and its parts on the AVR, and
what they cost the simavr board (issues 8 and 13). Printed, not asserted.

1. The law alone: bench/cycles/tick_cycles.c (the 328P launcher image's
   flags) brackets one piece of work between two UART writes with
   interrupts off; the board stamps both, so the work's cycles are the gap
   less the gap around no work. law_tick flying, over samples of varied
   rates; its parts as the law calls them (quat_propagate, the pointing
   error's quat_mul, three PIDs, modulators, the mixer); the drivers'
   conversions; and law_compute and law_accept (whole, and in the two parts
   of LAUNCHER_WITH_PREPARE: law_prepare, then law_accept) on DATA blocks of the
   recorded transcript (pad to 236 km: every segment of the pitch program).
2. The two TWI reads: their bytes on the bus at BOARD_TWI_HZ are wall time
   the CPU sleeps through (hal/avr/twi.c idles between interrupts; simavr
   fast-forwards idle sleep), so they cost the board only their interrupts.
3. The whole launcher firmware under the board: bench_plant.py's flight
   (physics_dt 5 ms, a DATA every 50 ms) with nothing to wait for on the
   host: wall time per physics step and x real time, best of --repeat.

Run: .venv/bin/python bench/bench_tick.py [--blocks 60] [--ticks 40] [--seconds 10] [--repeat 3]
     [--no-board] [--compare OLD.elf]
"""
from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "host"))
sys.path.insert(0, str(REPO / "bench"))
from moonloop.transports.simavr import (DEFAULT_FREQ_HZ, LAUNCHER_ELF, BoardConfig,  # noqa: E402
                                        LockstepBoard)

TRANSCRIPT = REPO / "tests" / "hil" / "fixtures" / "transcript.txt"
ELF = REPO / "build" / "bench-tick" / "tick_cycles.elf"

PARTS = (
    ("g", "gyro conversion, 3 axes (itg3200_rate_rad_s)"),
    ("a", "accel conversion, 3 axes (lis331hh_accel_m_s2)"),
    ("b", "gyro bias removed (imu_cal_apply)"),
    ("q", "attitude step (quat_propagate)"),
    ("Q", "pointing error's step (quat_propagate_relative)"),
    ("n", "quat_normalize (exact: sqrt, divide)"),
    ("m", "one quat_mul"),
    ("p", "two pid_step (pitch, yaw)"),
    ("r", "pid_rate_step (roll)"),
    ("o", "three modulator_step"),
    ("x", "mixer_step"),
    ("l", "per DATA: guidance_local_axes"),
    ("i", "per DATA: guidance_pitch_angle"),
    ("s", "per DATA: cosf and sinf"),
    ("v", "per DATA: vec3_normalize (sqrt, divide)"),
    ("z", "per DATA: quat_axis_z"),
)


def build() -> None:
    subprocess.run(["make", "-s", "hil", "bench-tick"], cwd=REPO, check=True)
    subprocess.run(["make", "-s", "firmware", "APP=launcher"], cwd=REPO, check=True)


def timed(board: LockstepBoard, mode: str, text: bytes = b"") -> int:
    """Cycles between the program's two bracketing UART writes."""
    reply = board.xfer(mode.encode() + text + b"\0", board.cycles(1.0))
    out = bytes.fromhex(reply["out"])
    if out != b"S\0":
        raise SystemExit(f"bench program answered {out!r} to mode {mode}")
    return int(reply["tx_last"]) - int(reply["tx_first"])


def picks(n: int) -> list[bytes]:
    """n sample selectors, 1..255 (0 would end the block)."""
    return [bytes([1 + (37 * i) % 255]) for i in range(n)]


def line(name: str, values: list[int]) -> str:
    med = statistics.median(values)
    return (f"  {name:48s} median {med:6.0f} max {max(values):6d} cycles "
            f"({med / DEFAULT_FREQ_HZ * 1e6:6.1f} us)")


def law_figures(blocks: int, ticks: int) -> None:
    lines = TRANSCRIPT.read_text().splitlines()
    init = lines[0].encode()
    data = lines[1:]
    step = max(1, len(data) // blocks)
    chosen = [d.encode() for d in data[::step][:blocks]]
    with LockstepBoard(BoardConfig(elf=ELF)) as board:
        bracket = min(timed(board, "0") for _ in range(5))
        timed(board, "I", init)
        pad_compute, pad_accept = [], []
        for block in chosen[:5]:      # on the pad: the pad attitude and a reference
            timed(board, "D", block)
            pad_compute.append(timed(board, "C") - bracket)
            pad_accept.append(timed(board, "A") - bracket)
        timed(board, "P")             # calibrated, lifted off: flying
        tick = [timed(board, "T", p) - bracket for p in picks(ticks)]
        compute, accept = [], []
        for block in chosen:
            timed(board, "D", block)
            compute.append(timed(board, "C") - bracket)
            accept.append(timed(board, "A") - bracket)
        prepare, rest = [], []        # law_accept in two parts (LAUNCHER_WITH_PREPARE)
        for block in chosen:
            timed(board, "D", block)
            timed(board, "C")
            prepare.append(timed(board, "R") - bracket)
            rest.append(timed(board, "A") - bracket)
        parts = {mode: [timed(board, mode, p) - bracket for p in picks(ticks)]
                 for mode, _ in PARTS}
    print(f"launcher law on the ATmega328P at 16 MHz, 328P launcher flags "
          f"(bracket itself: {bracket} cycles)")
    print(line(f"law_tick, flying ({ticks} samples)", tick))
    for mode, name in PARTS:
        print(line("  " + name, parts[mode]))
    print(line(f"law_compute ({len(chosen)} DATA, pad to 236 km)", compute))
    print(line("law_accept (reference, aiding) after each DATA", accept))
    print(line("  in two parts: law_prepare (position part)", prepare))
    print(line("  in two parts: law_accept after it", rest))
    print(line("law_compute on the pad (5 DATA)", pad_compute))
    print(line("law_accept on the pad (5 DATA)", pad_accept))


def twi_figures() -> None:
    # hal/avr/board.h: the bus clock; each read is START, SLA+W, register,
    # repeated START, SLA+R, the burst, STOP: 9 bits a byte on the wire
    board_h = (REPO / "firmware" / "board.h").read_text()
    hz = next(int(l.split()[2].rstrip("uUL")) for l in board_h.splitlines()
              if l.startswith("#define BOARD_TWI_HZ"))
    for name, burst in (("ITG-3200 (temperature + 3 axes)", 8), ("LIS331HH (3 axes)", 6)):
        wire = (3 + burst) * 9 + 2  # SLA+W, reg, SLA+R, data; START and restart
        print(f"  TWI read {name:32s} {3 + burst} bytes, about {wire / hz * 1e6:4.0f} us of bus "
              f"at {hz // 1000} kHz, slept through ({5 + burst} interrupts)")


def board_figures(seconds: float, repeat: int, elves: list[Path]) -> None:
    import bench_plant  # the same flight as bench_physical_loop.py's board-alone line
    # interleaved, so that a shared machine's load falls on each alike
    # the board's own CPU time (its process, reaped when the link closes)
    # beside the wall time: on a loaded machine the wall time is mostly
    # other work's, the CPU time much less so
    best: dict[Path, tuple[float, float, int, int]] = {}
    for _ in range(max(1, repeat)):
        for elf in elves:
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            wall, steps, answers = bench_plant.fly(elf, seconds, 0.005)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
            run = (cpu, wall, steps, answers)
            best[elf] = min(best.get(elf, run), run)
    for elf in elves:
        cpu, wall, steps, answers = best[elf]
        name = "launcher firmware" if elf == LAUNCHER_ELF else str(elf)
        print(f"  board alone (bench_plant.py's flight, {name}): board CPU {cpu / steps * 1e6:4.0f} "
              f"us a 5 ms step ({seconds / cpu:5.1f}x real time); wall {wall / steps * 1e6:4.0f} us "
              f"({seconds / wall:5.1f}x), {answers} CTRL")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--blocks", type=int, default=60, help="DATA blocks of the transcript")
    ap.add_argument("--ticks", type=int, default=40, help="flying samples timed")
    ap.add_argument("--seconds", type=float, default=10.0, help="emulated seconds of the board flight")
    ap.add_argument("--repeat", type=int, default=3, help="board flights, best taken")
    ap.add_argument("--no-board", action="store_true", help="only the law's cycles")
    ap.add_argument("--compare", type=Path, action="append", default=[],
                    help="another launcher ELF flown alongside (e.g. an older build)")
    args = ap.parse_args()
    build()
    law_figures(args.blocks, args.ticks)
    twi_figures()
    if not args.no_board:
        board_figures(args.seconds, args.repeat, [LAUNCHER_ELF, *args.compare])


if __name__ == "__main__":
    main()

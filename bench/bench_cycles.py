"""Cycles per byte of the firmware's parser, and the cost of the reply's
parts, on an ATmega328P under the simavr board. Printed, not asserted.

The program bench/cycles/parse_cycles.c (built with the firmware's own
flags) brackets one piece of work between two UART writes; the board stamps
both, so the work's cycles are the gap between them, less the same gap
around an empty loop over the same bytes.

Run: .venv/bin/python bench/bench_cycles.py [--blocks 50]
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "host"))
from moonloop.transports.simavr import BoardConfig, LockstepBoard  # noqa: E402

TRANSCRIPT = REPO / "tests" / "hil" / "fixtures" / "transcript.txt"
ELF = REPO / "build" / "bench" / "parse_cycles.elf"


def build() -> None:
    subprocess.run(["make", "-s", "hil", "bench-cycles"], cwd=REPO, check=True)


def timed(board: LockstepBoard, mode: str, text: bytes) -> int:
    """Cycles between the program's two bracketing UART writes."""
    reply = board.xfer(mode.encode() + text + b"\0", board.cycles(1.0))
    out = bytes.fromhex(reply["out"])
    if out != b"S\0":
        raise SystemExit(f"bench program answered {out!r} to mode {mode}")
    return int(reply["tx_last"]) - int(reply["tx_first"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--blocks", type=int, default=50, help="DATA blocks of the transcript used")
    args = ap.parse_args()
    build()
    lines = TRANSCRIPT.read_text().splitlines()
    init, data = lines[0].encode(), [l.encode() for l in lines[1:1 + args.blocks]]
    per_byte: dict[str, list[float]] = {"A": [], "G": [], "R": [], "V": [], "K": []}
    direction, writer, formatter = [], [], []
    prepare, prepared, law, law_rest, writer_1 = [], [], [], [], []
    with LockstepBoard(BoardConfig(elf=ELF)) as board:
        bracket0 = timed(board, "I", init)  # parsing an INIT is outside the bracket
        bracket0 = timed(board, "I", init)
        for block in data:
            n = len(block) + 1  # the terminator is fed too
            empty = timed(board, "E", block)
            for mode in per_byte:
                # R, V and K have no loop of their own over single bytes to
                # take away: their figures are all in (less the bracket)
                base = bracket0 if mode in "RVK" else empty
                per_byte[mode].append((timed(board, mode, block) - base) / n)
            direction.append(timed(board, "D", block))
            prepare.append(timed(board, "P", block))
            prepared.append(timed(board, "Q", block))
            law.append(timed(board, "L", block))
            law_rest.append(timed(board, "M", block))
            writer_1.append(timed(board, "X", block))
            writer.append(timed(board, "W", block))
            formatter.append(timed(board, "F", block))
        bracket = timed(board, "I", init)  # the bracket around no work
    print(f"{len(data)} DATA blocks of the transcript, {statistics.mean(len(b) + 1 for b in data):.0f} B "
          f"each, ATmega328P at 16 MHz (bracket itself: {bracket} cycles)")
    for mode, name in (("A", "proto_feed, every field converted"),
                       ("G", "proto_feed, guidance field mask "),
                       ("R", "proto_feed_run, guidance mask, all in"),
                       ("V", "  of which every field quiet      "),
                       ("K", "  of which nothing converted      ")):
        vals = per_byte[mode]
        print(f"  {name}: median {statistics.median(vals):6.1f} cycles/byte, "
              f"max {max(vals):6.1f}")
    print(f"  guidance_direction: median {statistics.median(direction) - bracket:.0f} cycles")
    print(f"    guidance_prepare (the position's part): median "
          f"{statistics.median(prepare) - bracket:.0f} cycles")
    print(f"    guidance_direction_prepared after it:   median "
          f"{statistics.median(prepared) - bracket:.0f} cycles")
    print(f"  law_compute (guidance law, masses and direction): median "
          f"{statistics.median(law) - bracket:.0f} cycles")
    print(f"    after law_prepare: median {statistics.median(law_rest) - bracket:.0f} cycles")
    print(f"  proto_write_ctrl:   median {statistics.median(writer) - bracket:.0f} cycles")
    print(f"    with the throttle at 1 (the guidance's CTRL): median "
          f"{statistics.median(writer_1) - bracket:.0f} cycles")
    print(f"  of which proto_format_float x4: median {statistics.median(formatter) - bracket:.0f} cycles")


if __name__ == "__main__":
    main()

"""Figures of the simavr board (issue 3), printed, not asserted.

1. Latency at 115200 baud over the recorded transcript: from the DATA
   terminator becoming readable in the UART (its stop bit) to the first and
   to the last CTRL byte written to UDR0; the reply's own line time is
   reported separately (the link's cost).
2. Loop rate in steps/s at 115200, 250000, 500000 and 1000000 baud, host
   answering at once, against the link-limited maximum for the bytes sent.
3. Degradation: DATA blocks streamed back to back, without waiting for
   their CTRL, faster than the board can answer them all; the fraction
   answered (each CTRL matched to its DATA by the echoed time stamp), and
   lockstep at 2000000 baud, the fastest UART rate of a 16 MHz part.
4. Emulation speed: emulated time over wall time, lockstep, for a mission
   of --mission-s emulated seconds (default 600: ten minutes).

Run: .venv/bin/python bench/bench_hil.py [--mission-s 600] [--quick]
         [--app guidance|launcher|both] [--bauds 500000,1000000] [--no-latency]
         [--no-emulation]
The launcher application has no DIAG block: its overrun counts are not
printed. Each board runs BOOT_S (0.1 s) emulated before its INIT and
SETTLE_S (10 ms) after it.
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "host"))
from moonloop.transports.simavr import BoardConfig, LockstepBoard  # noqa: E402

FREQ = 16_000_000
TRANSCRIPT = REPO / "tests" / "hil" / "fixtures" / "transcript.txt"
BAUDS = (115200, 250000, 500000, 1000000)
# Between the asked rates, to show where the firmware stops keeping up.
CROSSOVER_BAUDS = (333333, 400000)
# Beyond what the firmware can take: the only faster exact rate (U2X, UBRR 0).
BEYOND_BAUDS = (2000000,)
STREAM_BAUDS = (500000, 1000000)
STREAM_MAX_BLOCKS = 20


def firmware_for(baud: int, app: str = "guidance") -> Path:
    """build/avr for the guidance at 115200; a private build for other bauds
    and the launcher, so the shared images are never rebuilt with another
    baud."""
    if baud == 115200 and app == "guidance":
        subprocess.run(["make", "-s", "firmware", "hil"], cwd=REPO, check=True)
        return REPO / "build" / "avr" / "blackbox.elf"
    subprocess.run(["make", "-s", "hil"], cwd=REPO, check=True, stdout=subprocess.DEVNULL)
    build = f"build/bench-hil/{app}-b{baud}"
    subprocess.run(["make", "-s", f"BUILD={build}", f"BAUD={baud}", f"APP={app}", "firmware"],
                   cwd=REPO, check=True, stdout=subprocess.DEVNULL)
    tag = "" if app == "guidance" else f"-{app}"
    if baud == 115200:  # the default board keeps the contract path
        return REPO / build / f"avr{tag}" / "blackbox.elf"
    return REPO / build / f"avr{tag}-atmega328p-{FREQ}-{baud}" / "blackbox.elf"


def diag_counts(board: LockstepBoard, app: str) -> str:
    """dropped and rx_overruns from the firmware's DIAG (the guidance's only)."""
    if app != "guidance":
        return "(no DIAG in this application)"
    diag, _ = board.exchange(b"DIAG\0")
    fields = diag.decode(errors="replace").rstrip("\0").split(",")
    if fields[0] != "DIAG" or len(fields) < 16:
        return "(DIAG not answered either)"
    return f"DIAG dropped={fields[3]} rx_overruns={fields[9]} inits={fields[15]}"


BOOT_S = 0.1


SETTLE_S = 0.01


def chip_overruns(board: LockstepBoard) -> str:
    """Bytes the ATmega328P's two-level receive buffer lost (the board
    models it: hil/mb_uart.h): firmware that leaves UDR0 unread for more
    than two byte times."""
    n = board.state()["counters"]["uart_rx_chip_overruns"]
    return f"chip buffer overruns {n}"


def settle(board: LockstepBoard) -> None:
    """Lets the firmware act on the INIT (the law's parameters, the sensors
    probed again: a few ms) before the first DATA, as a simulator one time
    step later would; at 1000000 baud a DATA sent at once overruns the ring
    meanwhile and is lost (the simulator would resend it)."""
    board.run(board.cycles(SETTLE_S))


def boot(board: LockstepBoard) -> None:
    """Lets the firmware finish its start-up (the sensors' probing over TWI)
    before the INIT: at 1000000 baud an INIT sent at reset overruns the RX
    ring while the board is still probing, and is lost (a real board's
    bootloader waits longer than this after a reset anyway)."""
    board.run(board.cycles(BOOT_S))


def blocks_of_transcript() -> tuple[bytes, list[bytes]]:
    lines = TRANSCRIPT.read_text().splitlines()
    return lines[0].encode() + b"\0", [l.encode() + b"\0" for l in lines[1:]]


def run_steps(board: LockstepBoard, init: bytes, data: list[bytes], steps: int) -> list[dict]:
    """One DATA per step, the next sent as soon as its CTRL is out; a step
    the firmware does not answer (within 1 s) is marked unanswered."""
    if init:
        boot(board)
        board.exchange(init, replies=0)
    replies = []
    for i in range(steps):
        out, reply = board.exchange(data[i % len(data)])
        reply["answered"] = out.startswith(b"CTRL")
        reply["n_out"] = len(out)
        reply["n_in"] = len(data[i % len(data)])
        replies.append(reply)
    return replies


def us(cycles: float) -> float:
    return cycles * 1e6 / FREQ


def latency(replies: list[dict]) -> None:
    replies = [r for r in replies if r["answered"]]
    first = [r["tx_first"] - r["rx_last"] for r in replies]
    last = [r["tx_last"] - r["rx_last"] for r in replies]
    line = [(r["n_out"] - 1) * r["frame_cycles"] for r in replies]
    beyond = [l - t for l, t in zip(last, line)]
    print("latency at 115200 baud, %d DATA blocks (cycles | us at 16 MHz):" % len(replies))
    for name, vals in (("terminator -> first CTRL byte to UDR0", first),
                       ("terminator -> last CTRL byte to UDR0 ", last),
                       ("  of which the reply's line time    ", line),
                       ("  firmware time beyond the line     ", beyond)):
        print(f"  {name}: median {statistics.median(vals):9.0f} | {us(statistics.median(vals)):8.1f}"
              f"   max {max(vals):9.0f} | {us(max(vals)):8.1f}")
    print("  target: <= 2000 cycles from terminator to the first CTRL byte")


def loop_rate(baud: int, steps: int, app: str = "guidance") -> None:
    init, data = blocks_of_transcript()
    with LockstepBoard(BoardConfig(elf=firmware_for(baud, app))) as board:
        boot(board)
        board.exchange(init, replies=0)
        settle(board)
        start = board.state()["cycle"]
        replies = run_steps(board, b"", data, steps)
        diag = diag_counts(board, app)
        chip = chip_overruns(board)
    answered = [r for r in replies if r["answered"]]
    if len(answered) < steps:
        print(f"  {baud:8d} baud: only {len(answered)}/{steps} DATA answered; firmware {diag} "
              f"(it cannot parse at this line rate); {chip}")
        return
    # Work still queued when the terminator arrives shows as latency.
    backlog = statistics.median(r["tx_first"] - r["rx_last"] for r in answered)
    end = replies[-1]["tx_last"] + replies[-1]["frame_cycles"]  # last CTRL byte received
    rate = steps * FREQ / (end - start)
    bits = replies[-1]["frame_cycles"] / (FREQ / replies[-1]["baud"])
    bytes_per_step = statistics.mean(r["n_in"] + r["n_out"] for r in replies)
    limit = replies[-1]["baud"] / bits / bytes_per_step
    print(f"  {baud:8d} baud (actual {replies[-1]['baud']:9.1f}): {rate:7.2f} steps/s, "
          f"link limit {limit:7.2f} ({bytes_per_step:.0f} B/step) -> {100 * rate / limit:5.1f} %; "
          f"terminator -> CTRL median {backlog:.0f} cycles; {chip}")


def stamp_of(block: bytes) -> bytes:
    return block.split(b",")[1].strip()


def streamed(baud: int, blocks: int, app: str = "guidance") -> None:
    """blocks DATA in one go at the line rate; which of them got a CTRL.
    The board queues at most 8192 bytes per transfer: about 24 DATA."""
    init, data = blocks_of_transcript()
    blocks = min(blocks, STREAM_MAX_BLOCKS)
    sent = [data[i % len(data)] for i in range(blocks)]
    with LockstepBoard(BoardConfig(elf=firmware_for(baud, app))) as board:
        boot(board)
        board.exchange(init, replies=0)
        settle(board)
        reply = board.xfer(b"".join(sent), board.cycles(2.0), replies=blocks)
        diag = diag_counts(board, app)
        chip = chip_overruns(board)
    out = bytes.fromhex(reply["out"]).split(b"\0")
    stamps = [stamp_of(c) for c in out if c.startswith(b"CTRL,")]
    wanted = [stamp_of(b) for b in sent]
    matched = sum(1 for s in stamps if s in wanted)
    print(f"  {baud:8d} baud, {blocks} DATA back to back: {matched} answered "
          f"({100 * matched / blocks:.0f} %), {len(stamps) - matched} CTRL not matching any DATA; "
          f"{diag}; {chip}")


def emulation_speed(mission_s: float) -> None:
    init, data = blocks_of_transcript()
    with LockstepBoard(BoardConfig(elf=firmware_for(115200))) as board:
        boot(board)
        board.exchange(init, replies=0)
        c0, t0, steps = board.state()["cycle"], time.monotonic(), 0
        while board.state()["cycle"] - c0 < mission_s * FREQ:
            board.exchange(data[steps % len(data)])
            steps += 1
        emulated = (board.state()["cycle"] - c0) / FREQ
        wall = time.monotonic() - t0
    print(f"emulation speed: {emulated:.1f} s emulated ({steps} steps) in {wall:.1f} s wall "
          f"= {emulated / wall:.1f}x real time (target >= 10x)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission-s", type=float, default=600.0)
    ap.add_argument("--quick", action="store_true", help="60 s mission, 50 steps per baud")
    ap.add_argument("--app", choices=("guidance", "launcher", "both"), default="both",
                    help="the application(s) whose loop rate and degradation are measured")
    ap.add_argument("--bauds", type=str, default="",
                    help="comma-separated bauds for the loop rate (default: all of the table)")
    ap.add_argument("--no-latency", action="store_true", help="skip the 115200 latency part")
    ap.add_argument("--no-emulation", action="store_true", help="skip the emulation speed part")
    args = ap.parse_args()
    steps = 50 if args.quick else 200
    apps = ("guidance", "launcher") if args.app == "both" else (args.app,)
    init, data = blocks_of_transcript()
    if not args.no_latency:
        with LockstepBoard(BoardConfig(elf=firmware_for(115200))) as board:
            latency(run_steps(board, init, data, len(data)))
    chosen = [int(b) for b in args.bauds.split(",") if b.strip()]
    sections = ([("loop rate, host answering at once", chosen)] if chosen else
                [("loop rate, host answering at once", BAUDS),
                 ("between them, where the firmware stops keeping up", CROSSOVER_BAUDS),
                 ("beyond what it can take", BEYOND_BAUDS)])
    for app in apps:
        for title, bauds in sections:
            print(f"{app}: {title}:")
            for baud in bauds:
                loop_rate(baud, steps, app)
        print(f"{app}: degradation, DATA streamed back to back:")
        for baud in STREAM_BAUDS:
            streamed(baud, steps, app)
    if not args.no_emulation:
        emulation_speed(60.0 if args.quick else args.mission_s)


if __name__ == "__main__":
    main()

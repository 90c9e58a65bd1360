"""Every image keeps a gap between its data and its deepest stack.

tools/check-size.sh checks data + bss against the RAM budget; what the
stack needs on top is only known by running. The simavr board paints SRAM
before the firmware starts (hil/mb_board.c) and `stack ADDR` counts the
paint left from ADDR up. Here ADDR is the image's own end of .bss (`_end`
from avr-nm), and each image goes through INIT, DATA on the pad, lift-off,
DATA in flight at varied phases of the inner loop's tick, and (where the
application answers them) DIAG and ACTS; the satellite with its
magnetometer on the bus. The ATmega168's 1 KiB is the tight case
(docs/hardware.md, "RAM and stack")."""
from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from conftest import BUILD, MOONBOX, REPO
from moonloop.transports.simavr import BoardConfig, LockstepBoard

INIT = (b"INIT, .05,2007-06-26,12:09:00, 28.2,-16.6, 0, 409.895238938115, 87.2, 15, 88, 15000, "
        b"91000, 4, 34.7, 2, 31.212, 3.1212, 567.151258333333, 121, 3.468, .3468, "
        b"57.0093253333333, 3, .02\0")
DATA = (b"DATA, 0, 34.7, 34.7, 6.6092, 0, .222435897435897, 9.80060472243182, 6378137, "
        b"-968534.704408334, -6278974.38685793, -563074.387898972, 9.31322574615479E-10, "
        b"9.31322574615479E-10, 409.895238938115, -403.764758270368, 64.7999721286988, "
        b"-28.0907546200786, 1.43754951773129E-12, -5.04984942750752E-13, "
        b"-1.22130777713281E-12, 5.65637814364806E-13\0")
MIN_GAP = 32  # bytes: room for one more interrupt frame and a call or two

IMAGES = [("guidance", "atmega328p"), ("guidance", "atmega168"),
          ("launcher", "atmega328p"), ("launcher", "atmega168"),
          ("satellite", "atmega328p")]


def image(app: str, mcu: str) -> Path:
    """Built as `make firmware` builds it (which also checks that it fits)."""
    subprocess.run(["make", "-s", "--no-print-directory", f"BUILD={BUILD.relative_to(REPO)}",
                    "firmware", f"APP={app}", f"MCU={mcu}"], cwd=REPO, check=True, timeout=600,
                   stdout=subprocess.DEVNULL)
    tag = "" if app == "guidance" else f"-{app}"
    sub = f"avr{tag}" if mcu == "atmega328p" else f"avr{tag}-{mcu}-16000000-115200"
    return BUILD / sub / "blackbox.elf"


def end_of_bss(elf: Path) -> int:
    for line in subprocess.run(["avr-nm", str(elf)], capture_output=True, text=True,
                               check=True).stdout.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[2] == "_end":
            return int(parts[0], 16) & 0xFFFF
    raise AssertionError(f"{elf}: no _end symbol")


@pytest.mark.parametrize(("app", "mcu"), IMAGES)
def test_the_stack_never_reaches_the_data(app: str, mcu: str) -> None:
    elf = image(app, mcu)
    with LockstepBoard(BoardConfig(elf=elf, moonbox=MOONBOX, mcu=mcu)) as board:
        board.run(board.cycles(0.01))
        board.xfer(INIT, board.cycles(0.2), replies=0)
        # the satellite with its magnetometer: B-dot and the reads in its window
        field = " 2e-05 -1e-05 3e-05" if app == "satellite" else ""
        board.command("sensors 0 0 0 0 0 9.80665 25" + field, 0.1)
        board.run(board.cycles(0.1))
        answered = 0
        for i in range(30):
            if i == 10:
                board.command("sensors 0 0.05 0.02 0 0 16.3 25" + field, 0.1)  # lift-off
            reply = board.xfer(DATA, board.cycles(0.2))
            answered += bytes.fromhex(reply["out"]).startswith(b"CTRL,")
            board.run(1000 + 7919 * i % 64000)  # the next DATA at another phase of the tick
        if app == "guidance":
            for block in (b"DIAG\0", b"ACTS,1500,2000,1000,1250,0.5,-0.25\0"):
                reply = board.xfer(block, board.cycles(0.2))
                assert bytes.fromhex(reply["out"])[:4] == block[:4]
        assert answered == 30
        if app == "satellite":
            board.run(board.cycles(3.0))  # three magnetometer cycles of its 10 Hz loop
            assert board.state()["counters"]["mag_transactions"] >= 6
        end = end_of_bss(elf)
        gap = board.command(f"stack {end}", 0.1)["untouched"]
        assert gap >= MIN_GAP, f"{app} on {mcu}: {gap} B between .bss (ends 0x{end:04x}) and the stack"

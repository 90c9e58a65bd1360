"""The guidance firmware built for 1000000 baud, on the simavr board at that
line rate (docs/protocol.md, "Line rate").

In lockstep every DATA is answered, and each answer is the same text the
115200-baud image gives for the same DATA (the same law on the same bytes:
the line rate may delay a reply, never change it). Streamed back to back,
faster than the board can answer, it answers some of the blocks, every
answer echoes a DATA it was sent, and it answers the next DATA in lockstep
afterwards (whole blocks dropped, resynchronised at the next header)."""
from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from conftest import BUILD, FREQ, REPO

FAST_BAUD = 1_000_000
FAST_BUILD = BUILD / "line-rate"
FAST_ELF = FAST_BUILD / f"avr-atmega328p-{FREQ}-{FAST_BAUD}" / "blackbox.elf"
TRANSCRIPT = REPO / "tests" / "hil" / "fixtures" / "transcript.txt"
STEPS = 20


@pytest.fixture(scope="module")
def fast_elf() -> Path:
    subprocess.run(["make", "-s", "--no-print-directory", f"BUILD={FAST_BUILD.relative_to(REPO)}",
                    f"BAUD={FAST_BAUD}", "firmware"], cwd=REPO, check=True, timeout=600,
                   stdout=subprocess.DEVNULL)
    return FAST_ELF


@pytest.fixture(scope="module")
def blocks() -> tuple[bytes, list[bytes]]:
    lines = TRANSCRIPT.read_text().splitlines()
    return lines[0].encode() + b"\0", [line.encode() + b"\0" for line in lines[1:1 + STEPS]]


def started(board_factory, elf: Path, init: bytes):
    """A board past its start-up and its INIT (0.1 s and 10 ms emulated:
    docs/protocol.md, "Line rate")."""
    board = board_factory(elf)
    board.run(board.cycles(0.1))
    board.exchange(init, replies=0)
    board.run(board.cycles(0.01))
    return board


def stamp(block: bytes) -> bytes:
    return block.split(b",")[1].strip()


def test_every_block_answered_as_at_115200(board_factory, firmware_elf, fast_elf, blocks):
    init, data = blocks
    slow = started(board_factory, firmware_elf, init)
    fast = started(board_factory, fast_elf, init)
    for block in data:
        want, _ = slow.exchange(block)
        got, reply = fast.exchange(block)
        assert want.startswith(b"CTRL,"), want
        assert got == want, (block[:30], got, want)
        assert reply["baud"] == pytest.approx(FAST_BAUD)


def test_faster_than_the_board_some_answered_none_wrong(board_factory, fast_elf, blocks):
    init, data = blocks
    board = started(board_factory, fast_elf, init)
    reply = board.xfer(b"".join(data), board.cycles(2.0), replies=len(data))
    answers = [b for b in bytes.fromhex(reply["out"]).split(b"\0") if b]
    sent = {stamp(b) for b in data}
    assert answers, "no block answered at all"
    for answer in answers:
        assert answer.startswith(b"CTRL,"), answer
        assert stamp(answer) in sent, answer
        assert len(answer.split(b",")) == 8, answer
    assert len(answers) < len(data)  # the line is faster than the board
    out, _ = board.exchange(data[0])  # and it reads the next block as usual
    assert out.startswith(b"CTRL,") and stamp(out) == stamp(data[0]), out

"""Fixtures for the simavr board tests: the board binary, its own test
programs, the firmware images, and a lockstep board per test."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import Callable, Iterator

import pytest

from moonloop.transports.simavr import BoardConfig, LockstepBoard

REPO = Path(__file__).resolve().parents[2]
BUILD = REPO / os.environ.get("MOONLOOP_BUILD", "build")
MOONBOX = BUILD / "hil" / "moonbox"
FIXTURES = BUILD / "hil" / "fixtures"
FIRMWARE_ELF = BUILD / "avr" / "blackbox.elf"
FIRMWARE_HEX = BUILD / "avr" / "blackbox.hex"
NATIVE = BUILD / "native" / "blackbox"
BOOTLOADERS = Path("/usr/share/arduino/hardware/arduino/avr/bootloaders")
FREQ = 16_000_000


@pytest.fixture(scope="session", autouse=True)
def built() -> None:
    """The board and its fixtures, built as `make test-hil` would, and the
    simulator's compiled dynamics where the package finds them (build/)."""
    subprocess.run(["make", "-s", "--no-print-directory", f"BUILD={BUILD.relative_to(REPO)}", "hil", "hil-fixtures"],
                   cwd=REPO, check=True, timeout=600)
    subprocess.run(["make", "-s", "--no-print-directory", "sim-lib"], cwd=REPO, check=True,
                   timeout=600)


def _need(path: Path, how: str) -> Path:
    if not path.is_file():
        pytest.fail(f"{path} missing: {how}")
    return path


@pytest.fixture(scope="session")
def firmware_elf() -> Path:
    return _need(FIRMWARE_ELF, "run `make firmware`")


@pytest.fixture
def board_factory() -> Iterator[Callable[..., LockstepBoard]]:
    """Starts boards on demand; all are closed at the end of the test."""
    boards: list[LockstepBoard] = []

    def start(elf: Path, *extra: str) -> LockstepBoard:
        board = LockstepBoard(BoardConfig(elf=_need(elf, "run `make firmware hil-fixtures`"),
                                          moonbox=MOONBOX, extra_args=extra))
        board.start()
        boards.append(board)
        return board

    yield start
    for board in boards:
        board.close()


@pytest.fixture
def firmware_board(board_factory: Callable[..., LockstepBoard],
                   firmware_elf: Path) -> LockstepBoard:
    return board_factory(firmware_elf)

"""Fixtures shared by the host tests."""
from __future__ import annotations

import pathlib
import subprocess

import pytest

from moonloop.mission import load_mission


@pytest.fixture(scope="session", autouse=True)
def compiled_dynamics() -> None:
    """The simulator integrates with compiled C (sim/pointmass.c): build it
    as `make test` does (nothing to do when it is up to date)."""
    root = pathlib.Path(__file__).resolve().parents[2]
    subprocess.run(["make", "-s", "--no-print-directory", "sim-lib"], cwd=root, check=True,
                   timeout=300)


@pytest.fixture(scope="session")
def wikilauncher(tmp_path_factory):
    """The 6-DOF vehicle on the documented sea-level INIT (the mission file
    releases it from a balloon): the recorded Moon2.0 figures are at sea level."""
    root = pathlib.Path(__file__).resolve().parents[2]
    text = (root / "missions" / "wikilauncher-6dof.toml").read_text(encoding="utf-8")
    sea_level = (root / "missions" / "wikilauncher.toml").read_text(encoding="utf-8")
    init = next(line for line in sea_level.splitlines() if line.startswith("init = "))
    text = "\n".join(init if line.startswith("init = ") else line for line in text.splitlines())
    path = tmp_path_factory.mktemp("mission") / "wikilauncher-6dof-sea-level.toml"
    path.write_text(text + "\n", encoding="utf-8")
    return load_mission(path)

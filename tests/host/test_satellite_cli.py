"""`moonloop run` with a satellite mission: --model auto picks the plant,
--from starts from a launch run's final state, bad input is one clear line."""
from __future__ import annotations

import datetime as dt
import json
import math
import pathlib
import sys

import numpy as np
import pytest

from moonloop import cli, orbit
from moonloop.mission import load_mission
from moonloop.reports import STATES
from moonloop.sim.satellite import SatellitePlant, StartError, start_from_run

HERE = pathlib.Path(__file__).parent
ROOT = HERE.parents[1]
ORBIT = ROOT / "missions" / "wikisat-orbit.toml"


@pytest.fixture(scope="module")
def launch_run(tmp_path_factory):
    """A launch run folder as `moonloop run` leaves it (summary.json with
    INIT and frame, states.csv whose last row is the final state), from
    the default mission flown in-process to its orbit."""
    from moonloop import protocol
    from moonloop.simulator import fly
    mission = load_mission(ROOT / "missions" / "wikilauncher.toml")
    sim = fly(mission)
    run = tmp_path_factory.mktemp("out") / "launch"
    run.mkdir()
    s = sim.summary()
    (run / "summary.json").write_text(json.dumps({
        "init": protocol.format_init(mission.init), "frame": mission.frame,
        "outcome": s["outcome"], "t_end_s": s["t_end_s"]}))
    row = sim.state_row()
    keys = ["t", "x", "y", "z", "vx", "vy", "vz"]
    (run / STATES).write_text(",".join(keys) + "\n" + ",".join(repr(float(row[k])) for k in keys)
                              + "\n")
    return run, s, row


def test_from_a_launch_run_starts_on_its_final_orbit_at_its_final_time(launch_run):
    run, s, row = launch_run
    mission, start = start_from_run(run, load_mission(ORBIT))
    sim = SatellitePlant(mission, end_time=1.0, start=start)
    el = sim.elements()
    assert el.perigee_altitude_m == pytest.approx(s["orbit"]["perigee_altitude_m"], abs=1.0)
    assert el.apogee_altitude_m == pytest.approx(s["orbit"]["apogee_altitude_m"], abs=1.0)
    launch = load_mission(ROOT / "missions" / "wikilauncher.toml").init.launch
    assert mission.init.launch == (launch + dt.timedelta(seconds=row["t"])).replace(microsecond=0)
    assert sim.summary()["start"] == "launch run launch"


def test_from_a_folder_that_is_not_a_run_is_an_error(tmp_path):
    with pytest.raises(StartError, match="not a run folder"):
        start_from_run(tmp_path, load_mission(ORBIT))


def test_from_a_run_that_did_not_reach_orbit_is_an_error(launch_run, tmp_path):
    run, _, _ = launch_run
    bad = tmp_path / "fell"
    bad.mkdir()
    (bad / "summary.json").write_text((run / "summary.json").read_text())
    # 1 km above the pad, at rest: no closed orbit
    (bad / STATES).write_text("t,x,y,z,vx,vy,vz\n10,6379137,0,0,0,0,0\n")
    with pytest.raises(StartError, match="closed orbit"):
        start_from_run(bad, load_mission(ORBIT))


def test_run_from_a_launch_run_over_sil_prints_the_satellite_report(launch_run, tmp_path, capsys):
    run, _, _ = launch_run
    mission, start = start_from_run(run, load_mission(ORBIT))
    q0 = ",".join(f"{v:.12f}" for v in SatellitePlant(mission, end_time=1.0, start=start).y[6:10])
    from moonloop.sim import geomag
    g = ",".join(f"{v:.6e}" for v in geomag.dipole_coefficients(mission.init.launch))
    box = f"{sys.executable} {HERE / 'fake_satellite_box.py'} --q0={q0} --dipole={g}"
    status = cli.main(["run", str(ORBIT), "--link", "sil", "--blackbox", box, "--from", str(run),
                       "--duration", "20", "--out", str(tmp_path), "--run-id", "sat",
                       "--no-plots", "--timeout", "60", "--no-init-check", "--no-diag"])
    out = capsys.readouterr().out
    assert status == 0, out
    assert "wikisat-orbit over sil: duration at T = 20.00 s" in out
    assert "N-Prize (flown orbits): no (only 0." in out
    summary = json.loads((tmp_path / "sat" / "summary.json").read_text())
    assert summary["model"] == "satellite" and summary["start"] == "launch run launch"
    assert summary["blocks"]["ctrl_accepted"] >= 19


@pytest.mark.parametrize("argv, words", [
    (["--model", "satellite", str(ROOT / "missions" / "wikilauncher.toml")], "no [satellite] table"),
    (["--from", "out/none", str(ROOT / "missions" / "wikilauncher.toml")], "only a satellite mission"),
    (["--from", "/nonexistent-run", str(ORBIT)], "not a run folder"),
])
def test_satellite_user_errors_are_one_line(argv, words, capsys):
    status = cli.main(["run", "--link", "sil", *argv])
    err = capsys.readouterr().err
    assert status == 2 and words in err and "Traceback" not in err

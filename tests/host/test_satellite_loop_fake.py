"""The satellite's plant loop over SIL, against a fake satellite box that
flies the Python reference law (tests/host/fake_satellite_box.py) until the
firmware's satellite application lands: the runner's plant loop drives the
satellite plant as it drives the rigid launcher, the coils read back move
the body, CTRL's estimate is logged against the truth."""
from __future__ import annotations

import json
import math
import pathlib
import sys

import numpy as np
import pytest

from moonloop.mission import load_mission
from moonloop.runner import RunOptions
from moonloop.session import SessionConfig, run_session, short_report
from moonloop.sim.satellite import SatellitePlant
from moonloop.transports.sil import SilLink

HERE = pathlib.Path(__file__).parent
ROOT = HERE.parents[1]


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    mission = load_mission(ROOT / "missions" / "wikisat-orbit.toml")
    sim = SatellitePlant(mission, end_time=150.0)
    q0 = ",".join(f"{v:.12f}" for v in sim.y[6:10])
    from moonloop.sim import geomag
    g = ",".join(f"{v:.6e}" for v in geomag.dipole_coefficients(mission.init.launch))
    link = SilLink([sys.executable, str(HERE / "fake_satellite_box.py"), f"--q0={q0}", f"--dipole={g}"],
                   name="sil-fake-satellite", plant=True, plant_timeout_s=60.0)   # its start imports pandas (ppigrf)
    out = tmp_path_factory.mktemp("out")
    result = run_session(mission, sim, link, SessionConfig(
        out_dir=out, run_id="sat", plots=True, options=RunOptions(timeout_s=60.0, check_init=False)))
    return result, sim


def test_the_plant_loop_flies_the_satellite_on_the_box_coils(flown):
    result, sim = flown
    s = result.summary
    assert result.aborted is None, result.aborted
    assert s["model"] == "satellite" and s["outcome"] == "duration"
    assert s["blocks"]["plant_steps"] == pytest.approx(150.0 / 1.0, abs=2)
    assert s["blocks"]["ctrl_accepted"] >= 145
    assert s["coil_duty"][0] > 0.0 and s["coil_duty"][1] > 0.0


def _states(result) -> list[dict[str, float]]:
    lines = (result.run_dir / "states.csv").read_text().splitlines()
    header = lines[0].split(",")
    return [{k: _number(v) for k, v in zip(header, l.split(","))} for l in lines[1:]]


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:           # the UTC column, or an empty cell
        return math.nan


def test_the_law_damps_the_rate_across_the_field(flown):
    """The cross-product law's torque is -k w_perp: the rate across the true
    field falls from its start (about 8.7 of the 10 deg/s) to 1 to 2 deg/s,
    what the box's estimate errors leave (its dipole model and its
    gyro-propagated attitude) at the firmware's gain (a 20 s time constant
    about Y); the rate along the field it cannot touch."""
    result, _ = flown
    perp = []
    for r in _states(result):
        w = np.degrees([r["wx"], r["wy"], r["wz"]])
        b = np.array([r["bx_body"], r["by_body"], r["bz_body"]])
        if not np.all(np.isfinite(b)):
            continue
        bh = b / np.linalg.norm(b)
        perp.append(float(np.linalg.norm(w - (w @ bh) * bh)))
    assert perp[0] > 5.0
    assert float(np.mean(perp[-60:])) < 0.25 * perp[0]


def test_the_box_estimate_is_logged_against_the_truth(flown):
    result, _ = flown
    err = [r["estimate_error_deg"] for r in _states(result) if math.isfinite(r["estimate_error_deg"])]
    assert len(err) > 140
    # the gyro-propagated estimate drifts with the calibrated residual bias
    # (0.1 deg/s per axis): within some degrees over the run
    assert float(np.median(err)) < 15.0


def test_the_report_has_the_satellite_lines_and_plots(flown):
    result, _ = flown
    text = "\n".join(short_report(result.summary, result.run_dir))
    for words in ("detumbled (body rate below 1 deg/s)", "pointing error", "orbits flown", "N-Prize (flown orbits): no",
                  "predicted lifetime"):
        assert words in text
    assert (result.run_dir / "satellite.png").is_file()
    assert (result.run_dir / "ground_track.png").is_file()
    s = json.loads((result.run_dir / "summary.json").read_text())
    for key in ("detumble_time_s", "pointing_error_deg", "orbits_flown", "min_perigee_km",
                "lifetime_days"):
        assert key in s
    # the statistics count from the detumbling on (none before it)
    if s["detumble_time_s"] is None:
        assert s["pointing_error_deg"] is None
    else:
        assert set(s["pointing_error_deg"]) >= {"max", "rms", "p99", "longest_under_s"}

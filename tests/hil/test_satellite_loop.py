"""The satellite in orbit end to end: the satellite firmware
(`make firmware APP=satellite`, `make native APP=satellite`) detumbles the
satellite plant on its own coils, fed by the gyro (and, in the second
configuration, the magnetometer) from the truth, one exchange per physics
step, in SIL (`sil:satellite`) and under simavr (`simavr:satellite`).

These tests need the firmware half of issue 9 (law_satellite.c, the
satellite application and its link spellings); nothing is skipped.
Without a magnetometer the law stops using its model field once its
gyro-only attitude may be 60 deg off (docs/control.md, "How long the
model's field is trusted"): with the estimate past 90 deg the
cross-product law would pump, which is what these tests caught first.

The truths: the cross-product law and B-dot remove the rate across the
field (their torque is -k w_perp; docs/satellite.md), so the true rate
across the true field falls from its start; the coils the board drives are
what moves the body (the coil duty is not zero); CTRL carries the box's
attitude estimate, logged against the truth; SIL and simavr reach the same
verdict."""
from __future__ import annotations

import math
import pathlib
import subprocess

import numpy as np
import pytest

from moonloop.mission import load_mission
from moonloop.reports import read_states
from moonloop.runner import RunOptions
from moonloop.session import SessionConfig, run_session
from moonloop.sim.satellite import SatellitePlant
from moonloop.transports import LinkOptions, make_link

REPO = pathlib.Path(__file__).resolve().parents[2]
ORBIT = REPO / "missions" / "wikisat-orbit.toml"
ORBIT_MAG = REPO / "missions" / "wikisat-orbit-mag.toml"
DURATION_S = 900.0


@pytest.fixture(scope="module", autouse=True)
def satellite_builds() -> None:
    subprocess.run(["make", "-s", "--no-print-directory", "firmware", "APP=satellite"],
                   cwd=REPO, check=True, timeout=900)
    subprocess.run(["make", "-s", "--no-print-directory", "native", "APP=satellite"],
                   cwd=REPO, check=True, timeout=900)


def _fly(mission_path: pathlib.Path, spec: str, out: pathlib.Path) -> tuple[dict, dict]:
    mission = load_mission(mission_path)
    link = make_link(spec, LinkOptions(plant=True))
    result = run_session(mission, SatellitePlant(mission, end_time=DURATION_S), link,
                         SessionConfig(out_dir=out, run_id=spec.replace(":", "-"), plots=False,
                                       duration_s=DURATION_S,
                                       options=RunOptions(timeout_s=mission.timeout_s,
                                                          retries=mission.retries)))
    assert result.ok, result.aborted
    return result.summary, read_states(result.run_dir / "states.csv")


def _rate_across_field_deg_s(states: dict) -> np.ndarray:
    w = np.degrees(np.column_stack([states["wx"], states["wy"], states["wz"]]))
    b = np.column_stack([states["bx_body"], states["by_body"], states["bz_body"]])
    bh = b / np.linalg.norm(b, axis=1)[:, None]
    along = np.einsum("ij,ij->i", w, bh)
    return np.linalg.norm(w - along[:, None] * bh, axis=1)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("satellite")
    return {(m.stem, spec): _fly(m, spec, out)
            for m in (ORBIT, ORBIT_MAG) for spec in ("sil:satellite", "simavr:satellite")}


@pytest.mark.parametrize("mission", ["wikisat-orbit", "wikisat-orbit-mag"])
@pytest.mark.parametrize("spec", ["sil:satellite", "simavr:satellite"])
def test_the_firmware_damps_the_rate_across_the_field(runs, mission, spec):
    summary, states = runs[(mission, spec)]
    assert summary["model"] == "satellite" and summary["outcome"] == "duration"
    assert summary["blocks"]["ctrl_accepted"] >= 0.95 * DURATION_S / summary["time_step_s"]
    assert sum(summary["coil_duty"]) > 0.0
    perp = _rate_across_field_deg_s(states)
    assert perp[0] > 3.0                           # the 10 deg/s start has a part across
    assert float(np.max(perp[-60:])) < 0.5 * perp[0]


@pytest.mark.parametrize("mission", ["wikisat-orbit", "wikisat-orbit-mag"])
@pytest.mark.parametrize("spec", ["sil:satellite", "simavr:satellite"])
def test_ctrl_carries_an_attitude_estimate(runs, mission, spec):
    _, states = runs[(mission, spec)]
    est = states["estimate_error_deg"]
    assert np.count_nonzero(np.isfinite(est)) > 0.9 * len(est)


@pytest.mark.parametrize("mission", ["wikisat-orbit", "wikisat-orbit-mag"])
def test_sil_and_simavr_reach_the_same_rates(runs, mission):
    (_, a), (_, b) = runs[(mission, "sil:satellite")], runs[(mission, "simavr:satellite")]
    n = min(len(a["t"]), len(b["t"]))
    ra = np.degrees(np.linalg.norm(np.column_stack([a["wx"], a["wy"], a["wz"]])[:n], axis=1))
    rb = np.degrees(np.linalg.norm(np.column_stack([b["wx"], b["wy"], b["wz"]])[:n], axis=1))
    # float32 in both; the reply timing differs: the same decay within 1 deg/s at the end
    assert abs(float(np.mean(ra[-60:])) - float(np.mean(rb[-60:]))) < 1.0
    assert math.isfinite(float(ra[-1])) and math.isfinite(float(rb[-1]))


def test_the_magnetometer_reaches_the_board_only_when_the_mission_has_one():
    plain, mag = load_mission(ORBIT), load_mission(ORBIT_MAG)
    assert SatellitePlant(plain, end_time=1.0).sense().magnetic_field_T is None
    field = SatellitePlant(mag, end_time=1.0).sense().magnetic_field_T
    assert field is not None and 1e-5 < float(np.linalg.norm(field)) < 7e-5

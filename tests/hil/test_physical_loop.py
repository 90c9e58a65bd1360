"""The physical loop end to end: the launcher firmware flies the rigid body
with its own valves, fed by sensors from the truth, one exchange per physics
step, in SIL (build/native/blackbox-launcher on a virtual clock) and under
simavr (build/avr-launcher/blackbox.elf in the lockstep board).

The truths: the commanded step is reached (the plant answers the valves the
board drives, with the signs of docs/physical-loop.md: a wrong sign diverges),
SIL and simavr fly the same response within a stated tolerance, and the
simavr loop measures its latency in emulated time."""
from __future__ import annotations

import pathlib

import numpy as np
import pytest

from moonloop.mission import load_mission
from moonloop.reports import read_states
from moonloop.runner import RunOptions
from moonloop.session import SessionConfig, run_session
from moonloop.sim.launcher import RigidLauncher
from moonloop.transports import LinkOptions, make_link

REPO = pathlib.Path(__file__).resolve().parents[2]
BENCH = REPO / "missions" / "vector-bench.toml"
ASCENT = REPO / "missions" / "wikilauncher-6dof.toml"
# The on-off law limit-cycles; two builds of it (float32 both, other tick
# and reply timing) drift apart by up to a cycle's amplitude.
HISTORY_TOLERANCE_DEG = 3.0


def _fly(mission_path: pathlib.Path, link_spec: str, out: pathlib.Path,
         duration: float | None = None, overlap: bool = True) -> tuple[dict, dict]:
    mission = load_mission(mission_path)
    link = make_link(link_spec, LinkOptions(plant=True, app="launcher"))
    result = run_session(mission, RigidLauncher(mission, end_time=duration), link, SessionConfig(
        out_dir=out, run_id=f"{link_spec}-{'overlap' if overlap else 'serial'}", plots=False,
        duration_s=duration,
        options=RunOptions(timeout_s=mission.timeout_s, retries=mission.retries,
                           overlap=overlap)))
    assert result.ok, result.aborted
    return result.summary, read_states(result.run_dir / "states.csv")


@pytest.fixture(scope="module")
def bench_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    return {spec: _fly(BENCH, spec, out) for spec in ("sil", "simavr")}


@pytest.mark.parametrize("spec", ["sil", "simavr"])
def test_the_bench_reaches_its_step_and_stays_near_it(bench_runs, spec):
    summary, states = bench_runs[spec]
    b = summary["bench"]
    assert b["target_deg"] == 10.0
    assert b["rise_time_s"] is not None and b["rise_time_s"] < 3.0
    assert b["peak_deg"] < 15.0                    # stable: no runaway past the step
    assert b["steady_state_error_deg"] < 2.0
    assert sum(summary["valve_duty"]) > 0.0        # the valves the board drove did it
    # the pivot: the body turned about y_b only, and stayed where it was
    # (no apogee: it never flew; each step's push is undone by the pivot)
    assert np.max(np.abs(states["wx"])) < 1e-9 and np.max(np.abs(states["wz"])) < 1e-9
    assert np.ptp(states["altitude"]) < 1e-6
    assert "apogee" not in [e["name"] for e in summary["events"]]


def test_sil_and_simavr_fly_the_same_bench_response(bench_runs):
    (_, a), (_, b) = bench_runs["sil"], bench_runs["simavr"]
    n = min(len(a["t"]), len(b["t"]))
    np.testing.assert_allclose(a["t"][:n], b["t"][:n])
    late = a["t"][:n] >= 2.0
    diff = np.abs(a["pitch_deg"][:n] - b["pitch_deg"][:n])[late]
    assert np.max(diff) < HISTORY_TOLERANCE_DEG


def test_the_simavr_latency_is_the_lines_time(bench_runs):
    # DATA (~330 bytes) and CTRL (~70 bytes) at 115200 baud, 86.8 us a byte,
    # in physics steps of 5 ms: 25 to 40 ms.
    lat = bench_runs["simavr"][0]["latency"]
    assert 20.0 <= lat["median_ms"] <= 45.0


def test_the_ascent_in_sil_and_simavr_agrees(tmp_path):
    # The balloon release, 60 s: through the maximum q (0.46 kPa at 45 s)
    # and past 55 s, where the two loops once parted (the AVR's servo
    # sequencer then showed a new width ~27 ms late, SIL at once; both now
    # show it at the channel's next pulse, docs/physical-loop.md). The same
    # attitude history within the tolerance throughout, the same altitude
    # within 20 m over the first 15 s (later the tolerance's degrees of
    # thrust direction move the two apart by tens of metres: 22 m at 60 s).
    (sa, a), (sb, b) = (_fly(ASCENT, spec, tmp_path, duration=60.0) for spec in ("sil", "simavr"))
    n = min(len(a["t"]), len(b["t"]))
    assert a["t"][n - 1] >= 59.9
    assert np.max(np.abs(a["pitch_deg"][:n] - b["pitch_deg"][:n])) < HISTORY_TOLERANCE_DEG
    early = int(np.searchsorted(a["t"][:n], 15.0))
    assert abs(a["altitude"][early] - b["altitude"][early]) < 20.0
    assert sa["attitude_error_deg"]["max"] < 5.0 and sb["attitude_error_deg"]["max"] < 5.0


@pytest.mark.parametrize("spec", ["sil", "simavr"])
@pytest.mark.parametrize("mission, duration", [(BENCH, 5.0), (ASCENT, 3.0)], ids=["bench", "ascent"])
def test_integrating_while_the_box_runs_changes_no_number(tmp_path, spec, mission, duration):
    # The runner integrates each physics step while the box runs it (the
    # servos' 20 ms dead time is longer than the 5 ms step), then commands
    # the servos from the step's start: the same flight, number for number,
    # as the loop that waits for the box first. The bench's first 5 s (the
    # valves at work) and the ascent's first 3 s (the CTRL that ignites,
    # the pad, lift-off).
    (sa, a), (sb, b) = (_fly(mission, spec, tmp_path / str(o), duration=duration, overlap=o)
                        for o in (True, False))
    assert a.keys() == b.keys() and len(a["t"]) == len(b["t"]) > 0
    for column in a:
        np.testing.assert_array_equal(a[column], b[column], err_msg=column)
    assert sa["valve_duty"] == sb["valve_duty"]
    assert sa["events"] == sb["events"]
    if mission is BENCH:
        assert sum(sa["valve_duty"]) > 0.0
    else:
        assert "liftoff" in [e["name"] for e in sa["events"]]

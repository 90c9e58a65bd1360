"""The deadline clock with the real firmware (native build) behind netem in
simulated time: reproducible with the seed, changed by a delay; and the link
study's table is what the single runs (`moonloop run --clock deadline ...`)
give."""
from __future__ import annotations

import json
import pathlib

import pytest

from moonloop.cli import main
from moonloop.clock import ClockSettings
from moonloop.mission import load_mission
from moonloop.study import LinkStudy, case_id, run_link_study

from conftest import NATIVE, REPO

GUIDANCE = REPO / "missions" / "wikilauncher.toml"
BENCH = REPO / "missions" / "vector-bench.toml"


@pytest.fixture(scope="module", autouse=True)
def native_built():
    if not NATIVE.is_file():
        pytest.fail(f"{NATIVE} missing: run `make native`")


def run(tmp_path, run_id, *extra) -> tuple[dict, str]:
    argv = ["run", str(GUIDANCE), "--link", "sil", "--clock", "deadline", "--duration", "20",
            "--out", str(tmp_path), "--run-id", run_id, "--no-plots", "--quiet", *extra]
    assert main(argv) == 0
    folder = tmp_path / run_id
    return (json.loads((folder / "summary.json").read_text()),
            (folder / "states.csv").read_text())


def test_same_seed_same_trajectory_and_a_delay_changes_it(tmp_path):
    net = ["--net-jitter", "15", "--net-loss", "0.05", "--net-seed", "7"]
    a, states_a = run(tmp_path, "a", "--net-delay", "30", *net)
    b, states_b = run(tmp_path, "b", "--net-delay", "30", *net)
    c, states_c = run(tmp_path, "c", "--net-delay", "80", *net)
    strip = lambda text: [line.rsplit(",", 1)[0] for line in text.splitlines()]  # noqa: E731
    assert strip(states_a) == strip(states_b)
    assert a["clock"] == b["clock"] and a["clock"]["lost"] > 0
    assert strip(states_a) != strip(states_c)
    assert a["final"]["altitude_m"] != c["final"]["altitude_m"]


def test_no_network_deadline_is_lockstep(tmp_path):
    """sil computes in no simulated time: with no network the deadline
    clock applies each CTRL at its own step, as lockstep does."""
    d, states_d = run(tmp_path, "d")
    argv = ["run", str(GUIDANCE), "--link", "sil", "--duration", "20", "--out", str(tmp_path),
            "--run-id", "l", "--no-plots", "--quiet"]
    assert main(argv) == 0
    lock = json.loads((tmp_path / "l" / "summary.json").read_text())
    assert d["final"] == lock["final"]
    assert d["clock"]["held_steps"] == 0 and d["clock"]["late"] == 0


def test_the_study_table_is_the_single_runs(tmp_path):
    mission = load_mission(GUIDANCE)
    study = LinkStudy(mission=mission, delays_s=[0.0, 0.1], losses=[0.0, 0.05], seed=3,
                      clock=ClockSettings("deadline"), duration_s=20.0,
                      out_dir=tmp_path / "study", study_id="s")
    result = run_link_study(study)
    assert len(result.rows) == 4
    assert (result.study_dir / "study.csv").is_file() and (result.study_dir / "study.md").is_file()
    for row in result.rows:
        single, _ = run(tmp_path, "single-" + row["case"],
                        "--net-delay", f"{row['delay_ms']:g}", "--net-loss", f"{row['loss']:g}",
                        "--net-seed", "3")
        assert row["max_altitude_km"] == pytest.approx(single["max_altitude_m"] / 1e3, rel=0,
                                                       abs=1e-12)
        assert row["outcome"] == single["outcome"]
        for key in ("on_time", "late", "lost", "held_steps", "steps"):
            assert row[key] == single["clock"][key], key
    cases = {r["case"] for r in result.rows}
    assert case_id(0.1, 0.05, 0.0) in cases
    # a delay makes the commands late, a loss holds some
    by = {(r["delay_ms"], r["loss"]): r for r in result.rows}
    assert by[(0.0, 0.0)]["late"] == 0 and by[(100.0, 0.0)]["late"] > 0
    assert by[(0.0, 0.05)]["held_steps"] > 0


def test_plant_loop_deadline_is_reproducible_and_delayed(tmp_path):
    """The 6-DOF bench: netem on the box's clock, the answer reaches the
    plant 2 x delay + the box's step later."""
    def bench(run_id, delay):
        argv = ["run", str(BENCH), "--link", "sil", "--clock", "deadline", "--duration", "2",
                "--net-delay", str(delay), "--net-seed", "2", "--out", str(tmp_path),
                "--run-id", run_id, "--no-plots", "--quiet"]
        assert main(argv) == 0
        return json.loads((tmp_path / run_id / "summary.json").read_text())
    a, b, z = bench("a", 40), bench("b", 40), bench("z", 0)
    assert a["bench"] == b["bench"] and a["clock"] == b["clock"]
    lat_a, lat_z = a["clock"]["latency"], z["clock"]["latency"]
    assert lat_a["median_ms"] == pytest.approx(lat_z["median_ms"] + 80.0, abs=1e-6)

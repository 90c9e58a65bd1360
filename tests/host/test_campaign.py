"""Monte Carlo campaigns (docs/campaigns.md): the [dispersions] table and
its errors, the draws of a run, the statistics against published values
and a second implementation, the stages' falls against Kepler, the table's
independence from the engine and its resumption."""
from __future__ import annotations

import math
import pathlib
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from moonloop.campaign import dispersions as D
from moonloop.campaign import stats
from moonloop.campaign.engine import CampaignError, Engine, read_table, run_campaign
from moonloop.campaign.runs import WALL_COLUMNS, CampaignSpec, fly_run
from moonloop.campaign.safearea import SafeArea, point_in_polygon
from moonloop.mission import MissionError, load_mission, with_changes

ROOT = pathlib.Path(__file__).resolve().parents[2]
MISSION = ROOT / "missions" / "wikilauncher.toml"
BASE = MISSION.read_text(encoding="utf-8").split("# Monte Carlo dispersions")[0]


def mission_with(tmp_path: pathlib.Path, extra: str, name: str = "m.toml"):
    path = tmp_path / name
    path.write_text(BASE + "\n" + extra, encoding="utf-8")
    return load_mission(path)


def error_of(tmp_path: pathlib.Path, extra: str) -> str:
    with pytest.raises(MissionError) as info:
        mission_with(tmp_path, extra)
    return str(info.value)


# ---- the [dispersions] table ----------------------------------------------------------
def test_the_default_mission_declares_dispersions_and_a_safe_area():
    m = load_mission(MISSION)
    assert "stage1_thrust" in m.dispersions.names and "launch_time_s" in m.dispersions.names
    assert m.safe_area is not None and m.safe_area.radius_m == 1000e3


def test_a_typo_in_a_parameter_is_named_with_its_line(tmp_path):
    said = error_of(tmp_path, '[dispersions.stage1_thurst]\ndist = "normal"\nsigma = 0.01\n')
    header = (BASE + "\n").count("\n") + 1          # the line of [dispersions.stage1_thurst]
    assert f"m.toml:{header}: unknown parameter dispersions.stage1_thurst" in said
    assert "stageN_thrust" in said               # the known names are listed


def test_a_stage_the_mission_does_not_have(tmp_path):
    said = error_of(tmp_path, '[dispersions.stage3_isp]\ndist = "normal"\nsigma = 0.01\n')
    assert "stage3_isp" in said and "2 stages" in said


@pytest.mark.parametrize("body, words", [
    ('dist = "gauss"\nsigma = 0.01', ["dist", "normal, uniform, truncnormal"]),
    ('dist = "normal"', ["needs 'sigma'"]),
    ('dist = "normal"\nsigma = -0.01', ["sigma", "positive"]),
    ('dist = "normal"\nsigma = 0.01\nlow = 0.9', ["unknown key 'low'"]),
    ('dist = "uniform"\nlow = 1.1\nhigh = 0.9', ["low must be below high"]),
    ('dist = "truncnormal"\nsigma = 0.1\nlow = 1.1\nhigh = 1.2', ["mean 1 must lie within"]),
    ('dist = "normal"\nsigma = 0.3', ["above 0", "truncnormal"]),     # reaches a factor <= 0
    ('dist = "uniform"\nlow = -0.5\nhigh = 1.5', ["above 0"]),
])
def test_a_bad_distribution_is_named(tmp_path, body, words):
    said = error_of(tmp_path, f"[dispersions.stage1_thrust]\n{body}\n")
    assert "stage1_thrust" in said
    for w in words:
        assert w in said, said


def test_link_loss_must_stay_a_probability(tmp_path):
    said = error_of(tmp_path, '[dispersions.link_loss]\ndist = "uniform"\nlow = 0.5\nhigh = 1.5\n')
    assert "link_loss" in said and "0..1" in said


@pytest.mark.parametrize("body, words", [
    ("", ["either radius_m", "neither"]),
    ("radius_m = 1e5\npolygon = [[0, 0], [1, 0], [1, 1]]", ["not both"]),
    ("polygon = [[0, 0], [1, 0]]", ["at least 3"]),
    ("radius = 1e5", ["unknown key 'radius'"]),
])
def test_a_bad_safe_area_is_named(tmp_path, body, words):
    said = error_of(tmp_path, f"[safe_area]\n{body}\n")
    for w in words:
        assert w in said, said


# ---- the draws -------------------------------------------------------------------------
def test_run_i_draws_from_the_spawned_child_of_the_seed():
    """Run i's stream is SeedSequence(S).spawn(n)[i], for any n > i: what a
    worker draws depends on (S, i) alone."""
    children = np.random.SeedSequence(7).spawn(12)
    for i in (0, 5, 11):
        expected = np.random.default_rng(children[i]).standard_normal(4)
        assert np.array_equal(D.run_generator(7, i).standard_normal(4), expected)


def test_draws_do_not_depend_on_declaration_order(tmp_path):
    a = mission_with(tmp_path, '[dispersions.stage1_cd]\ndist = "uniform"\nlow = 0.8\nhigh = 1.2\n'
                     '[dispersions.stage1_thrust]\ndist = "normal"\nsigma = 0.01\n', "a.toml")
    b = mission_with(tmp_path, '[dispersions.stage1_thrust]\ndist = "normal"\nsigma = 0.01\n'
                     '[dispersions.stage1_cd]\ndist = "uniform"\nlow = 0.8\nhigh = 1.2\n', "b.toml")
    for i in range(5):
        assert D.draw(a.dispersions, 3, i) == D.draw(b.dispersions, 3, i)


def test_truncated_normal_draws_match_scipy():
    """Mean and variance of the inverse-CDF draws against scipy.stats.truncnorm."""
    from scipy.stats import truncnorm
    dist = D.Distribution("truncnormal", 1.0, 0.02, 0.99, 1.05)
    rng = np.random.default_rng(1)
    x = np.array([dist.draw(rng) for _ in range(20000)])
    ref = truncnorm((0.99 - 1.0) / 0.02, (1.05 - 1.0) / 0.02, loc=1.0, scale=0.02)
    assert x.min() >= 0.99 and x.max() <= 1.05
    assert abs(x.mean() - ref.mean()) < 4 * ref.std() / math.sqrt(x.size)
    assert abs(x.var() / ref.var() - 1.0) < 0.05


def test_applied_values_reach_the_vehicle_and_the_launch_time():
    m = load_mission(MISSION)
    applied = D.apply(m, {"stage1_thrust": 1.1, "stage2_isp": 0.9, "stage1_dry_mass": 1.2,
                          "stage1_propellant_mass": 0.5, "launch_time_s": 90.0,
                          "gyro_noise": 2.0, "link_delay_ms": 3.0}, six_dof=False)
    s1, s1n = applied.mission.vehicle.stages[0], m.vehicle.stages[0]
    assert s1.thrust_n == pytest.approx(1.1 * s1n.thrust_n)
    assert applied.mission.vehicle.stages[1].isp_s == pytest.approx(0.9 * m.vehicle.stages[1].isp_s)
    assert s1.dry_kg == pytest.approx(1.2 * s1n.dry_kg)
    assert s1.wet_kg - s1.dry_kg == pytest.approx(0.5 * (s1n.wet_kg - s1n.dry_kg))
    assert (applied.mission.init.launch - m.init.launch).total_seconds() == pytest.approx(90.0)
    assert applied.mission.init.stages == m.init.stages      # the box is told the nominal
    assert applied.not_applied == ("gyro_noise",)             # 6-DOF only
    assert applied.link_delay_s == pytest.approx(3e-3)
    with pytest.raises(ValueError, match="stage1_thurst"):
        D.apply(m, {"stage1_thurst": 1.0}, six_dof=False)


# ---- statistics -------------------------------------------------------------------------
@pytest.mark.parametrize("x, n, low, high", [
    # Newcombe (1998), Statistics in Medicine 17:857, table I, method 3 (Wilson score)
    (81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0, 0.1611),
    (1, 29, 0.0061, 0.1718),
])
def test_wilson_interval_against_published_values(x, n, low, high):
    p = stats.wilson(x, n)
    assert p.low == pytest.approx(low, abs=6e-5) and p.high == pytest.approx(high, abs=6e-5)


@pytest.mark.parametrize("x, n, conf", [(0, 200, 0.95), (3, 200, 0.95), (190, 200, 0.99),
                                        (7, 10, 0.9)])
def test_wilson_interval_against_scipy(x, n, conf):
    from scipy.stats import binomtest
    ref = binomtest(x, n).proportion_ci(confidence_level=conf, method="wilson")
    p = stats.wilson(x, n, conf)
    assert p.low == pytest.approx(ref.low, abs=1e-12)
    assert p.high == pytest.approx(ref.high, abs=1e-12)


def test_runs_needed_for_99_percent_at_95_percent_is_299():
    assert stats.runs_needed(0.99, 0.95) == 299
    assert 0.99 ** 299 <= 0.05 < 0.99 ** 298        # the success-run theorem itself


def test_ellipse_of_a_known_covariance():
    """A spread of 3 km by 1 km with its major axis 30 deg from east."""
    t = math.radians(30.0)
    r = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    cov = r @ np.diag([3000.0 ** 2, 1000.0 ** 2]) @ r.T
    for k in (1.0, 2.0, 3.0):
        e = stats.ellipse(cov, k)
        assert e.semi_major_m == pytest.approx(3000.0 * k)
        assert e.semi_minor_m == pytest.approx(1000.0 * k)
        assert e.angle_deg == pytest.approx(30.0)
        assert e.contains == pytest.approx(1.0 - math.exp(-k * k / 2.0))


def test_ellipses_hold_their_share_of_normal_impacts():
    """Impact points drawn from a known normal spread: the fitted k-sigma
    ellipse holds 1 - exp(-k^2/2) of them (39.3, 86.5, 98.9 %)."""
    rng = np.random.default_rng(2)
    cov = np.array([[4.0e6, 1.5e6], [1.5e6, 1.0e6]])
    pts = rng.multivariate_normal([0.0, 0.0], cov, size=20000)
    lat0, lon0 = 28.0, -10.0
    lat = lat0 + np.degrees(pts[:, 1] / stats.C.EARTH_RADIUS)
    lon = lon0 + np.degrees(pts[:, 0] / (stats.C.EARTH_RADIUS * math.cos(math.radians(lat0))))
    d = stats.dispersion(1, lat, lon)
    assert d.cov_m2 == pytest.approx(cov, rel=0.05)
    from moonloop.campaign.report import _inside
    for e in d.ellipses:
        share = _inside(d.points_m, d.cov_m2, e.k)
        assert abs(share - e.contains) < 4 * math.sqrt(e.contains * (1 - e.contains) / 20000)


def test_safe_area_shapes():
    square = ((0.0, 0.0), (0.0, 2.0), (2.0, 2.0), (2.0, 0.0))
    assert point_in_polygon(1.0, 1.0, square) and not point_in_polygon(3.0, 1.0, square)
    one_degree = stats.C.EARTH_RADIUS * math.pi / 180.0
    circle = SafeArea(radius_m=1.01 * one_degree)
    assert circle.contains(29.0, -16.6, (28.0, -16.6))
    assert not SafeArea(radius_m=0.99 * one_degree).contains(29.0, -16.6, (28.0, -16.6))


# ---- the stages' falls ------------------------------------------------------------------
def test_a_stage_in_vacuum_falls_in_keplers_time():
    """No air: a stage released at 100 km going 2 km/s horizontally and up
    comes down (r = R) after the two-body time of flight."""
    from moonloop import debris
    from moonloop.simulator import Jettison
    m = with_changes(load_mission(MISSION), atmosphere="none")
    gm, radius = m.gm, stats.C.EARTH_RADIUS
    r0 = np.array([radius + 100e3, 0.0, 0.0])
    v0 = np.array([500.0, 2000.0, 300.0])          # 500 m/s up
    impact = debris.fall(m, Jettison(1, 200.0, tuple(r0), tuple(v0)))
    # Kepler: eccentric anomalies at release and at r = R, on the way down
    h = np.cross(r0, v0)
    a = 1.0 / (2.0 / np.linalg.norm(r0) - v0 @ v0 / gm)
    e = math.sqrt(1.0 - (h @ h) / (gm * a))
    n = math.sqrt(gm / a ** 3)

    def mean_anomaly(r: float, rising: bool) -> float:
        big_e = math.acos(min(1.0, max(-1.0, (1.0 - r / a) / e)))
        big_e = big_e if rising else 2.0 * math.pi - big_e
        return big_e - e * math.sin(big_e)
    rising = float(r0 @ v0) > 0
    tof = (mean_anomaly(radius, False) - mean_anomaly(np.linalg.norm(r0), rising)) / n
    assert impact.outcome == "impact"
    assert impact.t_s - 200.0 == pytest.approx(tof, abs=0.05)


def test_a_stage_left_in_orbit_has_no_impact_point():
    from moonloop import debris
    from moonloop.simulator import Jettison
    m = load_mission(MISSION)
    r = stats.C.EARTH_RADIUS + 300e3
    impact = debris.fall(m, Jettison(2, 400.0, (r, 0.0, 0.0), (0.0, math.sqrt(m.gm / r), 0.0)))
    assert impact.outcome == "orbit" and impact.lat_deg is None


# ---- campaigns --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """The default mission's dispersions, flown with the Python guidance law."""
    return CampaignSpec(load_mission(MISSION), runs=4, seed=11, link="python")


def _same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(a.drop(columns=list(WALL_COLUMNS)),
                                  b.drop(columns=list(WALL_COLUMNS)))


def test_the_table_is_the_same_for_any_worker_count(small, tmp_path):
    one = run_campaign(small, tmp_path / "one", Engine(workers=1))
    two = run_campaign(small, tmp_path / "two", Engine(workers=2))
    _same(one, two)
    assert list(one["run"]) == [0, 1, 2, 3]
    assert one["orbit"].all()
    # each row's draws are run i's, wherever it ran
    for i, row in one.iterrows():
        drawn = D.draw(small.dispersions, small.seed, int(row["run"])).as_dict()
        assert all(row[f"in_{k}"] == v for k, v in drawn.items())


def test_a_restart_skips_the_runs_in_the_table(small, tmp_path):
    flown: list[int] = []
    first = CampaignSpec(small.mission, 2, small.seed, small.link)
    run_campaign(first, tmp_path, Engine(workers=1), on_row=lambda r: flown.append(r["run"]))
    whole = run_campaign(small, tmp_path, Engine(workers=1),
                         on_row=lambda r: flown.append(r["run"]))
    assert flown == [0, 1, 2, 3]                     # 0 and 1 were not flown again
    fresh = run_campaign(small, tmp_path / "fresh", Engine(workers=1))
    _same(whole, fresh)
    table, meta = read_table(tmp_path)
    assert len(table) == 4 and meta["seed"] == small.seed
    other = CampaignSpec(small.mission, 4, small.seed + 1, small.link)
    with pytest.raises(CampaignError, match="seed"):
        run_campaign(other, tmp_path, Engine(workers=1))


def test_a_run_that_breaks_is_a_row_not_a_crash(small):
    bad = CampaignSpec(small.mission, 1, 0, link="nonsense")
    row = fly_run(0, bad)
    assert row["outcome"] == "error" and "nonsense" in row["error"]


def test_sil_campaign_on_a_local_cluster_equals_the_pool(tmp_path):
    """The real C guidance over --link sil: a dask LocalCluster and the
    local pool give the same table."""
    from distributed import Client, LocalCluster
    spec = CampaignSpec(load_mission(MISSION), runs=2, seed=5, link="sil")
    pool = run_campaign(spec, tmp_path / "pool", Engine(workers=2))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        dask = run_campaign(spec, tmp_path / "dask", Engine(client=client))
    _same(pool, dask)
    assert (pool["link"] == "sil").all() and (pool["error"] == "").all()
    assert pool["stage1_fate"].eq("impact").all()


def test_the_report_and_its_plots(small, tmp_path):
    from moonloop.campaign.report import write_report
    run_campaign(small, tmp_path, Engine(workers=1))
    report = write_report(tmp_path)
    assert report["p_orbit"]["count"] == 4 and report["p_orbit"]["wilson_high"] == 1.0
    assert report["safe_area"]["runs"] == 4
    assert report["impacts"][0]["impacts"] == 4 and len(report["impacts"][0]["ellipses"]) == 3
    assert report["impacts"][1]["fates"] == {"orbit": 4}
    for name in ("report.json", "report.txt", "orbits.png", "impacts.png"):
        assert (tmp_path / name).stat().st_size > 0


# ---- the API and the CLI ----------------------------------------------------------------
def test_import_moonloop_stays_light():
    code = ("import sys, moonloop; assert callable(moonloop.fly.__call__) if False else True; "
            "print(sorted(m for m in ('numpy', 'pandas', 'dask', 'pyarrow') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_fly_returns_the_summary_and_the_states():
    import moonloop
    nominal = moonloop.fly(MISSION, link="python")
    hotter = moonloop.fly(MISSION, link="python", stage1_thrust=1.05)
    assert nominal.outcome == "orbit" and isinstance(nominal.states, pd.DataFrame)
    assert {"t", "altitude", "speed"} <= set(nominal.states.columns)
    assert len(nominal.states) == nominal.summary["steps"] + 1
    # more thrust from the same propellant burns out sooner
    def burnout(f) -> float:
        return next(e["t"] for e in f.summary["events"] if e["name"] == "burnout")
    assert burnout(hotter) < burnout(nominal)
    with pytest.raises(TypeError, match="stage1_thurst"):
        moonloop.fly(MISSION, link="python", stage1_thurst=1.0)


def test_cli_errors_are_one_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(BASE + '\n[dispersions.stage1_thurst]\ndist = "normal"\nsigma = 0.01\n')
    run = [sys.executable, "-m", "moonloop", "montecarlo"]
    out = subprocess.run(run + [str(bad), "--runs", "2", "--out", str(tmp_path / "o")],
                         capture_output=True, text=True)
    assert out.returncode == 2 and "stage1_thurst" in out.stderr and "Traceback" not in out.stderr
    out = subprocess.run(run + ["report", str(tmp_path)], capture_output=True, text=True)
    assert out.returncode == 2 and "no campaign table" in out.stderr


def test_faulttree_takes_the_campaigns_safe_area_leaf(small, tmp_path):
    """P(top) = P(no burn) x P(control lost) x P(left the safe area), the
    last the campaign's Wilson upper bound (0 of 4 runs: 0.4899)."""
    import json
    run_campaign(small, tmp_path, Engine(workers=1))
    tree = ROOT / "missions" / "wikilauncher-faults.toml"
    out = subprocess.run([sys.executable, "-m", "moonloop", "analyze", "faulttree", str(tree),
                          "--from-campaign", str(tmp_path), "--json"],
                         capture_output=True, text=True, check=True)
    d = json.loads(out.stdout)
    upper = stats.wilson(0, 4).high
    control_lost = 1.0 - (1.0 - 1e-3) ** 2
    assert d["top_probability"] == pytest.approx(1e-9 * control_lost * upper, rel=1e-9)
    assert d["campaign"]["wilson_high"] == pytest.approx(upper)


def test_six_dof_parameters_reach_the_rigid_settings():
    m = load_mission(ROOT / "missions" / "wikilauncher-6dof.toml")
    r = m.rigid
    values = {"cp_offset_m": 0.01, "gyro_noise": 2.0, "gyro_bias": 0.5, "accel_noise": 3.0,
              "accel_bias": 0.25, "valve_dead_time_s": 0.005, "nozzle_thrust": 0.9}
    applied = D.apply(m, values, six_dof=True, sensor_seed=1234)
    a = applied.mission.rigid
    assert applied.not_applied == ()
    assert a.aero.cp_from_nose_m == pytest.approx(r.aero.cp_from_nose_m + 0.01)
    assert a.gyro.noise_density_deg_s_rt_hz == pytest.approx(2.0 * r.gyro.noise_density_deg_s_rt_hz)
    assert a.gyro.bias_sigma_deg_s == pytest.approx(0.5 * r.gyro.bias_sigma_deg_s)
    assert a.accel.noise_density_ug_rt_hz == pytest.approx(3.0 * r.accel.noise_density_ug_rt_hz)
    assert a.accel.offset_sigma_mg == pytest.approx(0.25 * r.accel.offset_sigma_mg)
    assert a.servo.dead_time_s == pytest.approx(r.servo.dead_time_s + 0.005)
    if r.nozzles is not None:
        assert a.nozzles.gas.thrust_coefficient == pytest.approx(
            0.9 * r.nozzles.gas.thrust_coefficient)
    assert a.seed == 1234
    # on the point mass they are drawn, not applied
    assert set(D.apply(m, values, six_dof=False).not_applied) == set(values)


def test_a_stopped_campaign_resumes_from_its_table(tmp_path):
    """SIGTERM mid-campaign: exit 130, the finished runs are in the table
    (none marked failed by the stop); the same command then flies the rest.
    Enough runs that the table's periodic save (SAVE_EVERY_S) comes before
    the end, so the signal lands mid-campaign; one that lands after the
    last run, while the interpreter exits, kills it with SIGTERM's default
    action and leaves the whole table."""
    import signal
    import time
    out = tmp_path / "mc"
    runs = 30
    command = [sys.executable, "-m", "moonloop", "montecarlo", str(MISSION), "--runs", str(runs),
               "--seed", "4", "--workers", "2", "--link", "python", "--out", str(out),
               "--no-plots", "--quiet"]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline and proc.poll() is None:
            table, _ = read_table(out) if (out / "campaign.parquet").exists() else (None, {})
            if table is not None and len(table) >= 1:
                break
            time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    table, _ = read_table(out)
    done = len(table)
    finished = done == runs                      # the signal came after the last run
    assert proc.returncode == 130 or (finished and proc.returncode in (0, -signal.SIGTERM))
    assert (table["error"] == "").all() and (table["outcome"] != "error").all()
    again = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    whole, _ = read_table(out)
    assert sorted(whole["run"]) == list(range(runs)) and done <= runs
    fresh = run_campaign(CampaignSpec(load_mission(MISSION), runs, 4, "python"),
                         tmp_path / "fresh", Engine(workers=1))
    _same(whole, fresh)


@pytest.mark.parametrize("runs, workers", [(1, 4), (7, 2), (16, 2), (200, 2), (1000, 3)])
def test_dask_tasks_carry_every_run_once_in_order(runs, workers):
    from moonloop.campaign.engine import CHUNK_MAX, _chunks
    todo = list(range(100, 100 + runs))
    chunks = _chunks(todo, workers)
    assert [i for c in chunks for i in c] == todo
    assert all(1 <= len(c) <= CHUNK_MAX for c in chunks)
    # enough tasks for the load to balance: 8 a worker where the runs allow
    assert len(chunks) >= min(runs, 8 * workers)


def test_runs_among_others_tell_a_sil_box_not_to_poll():
    from moonloop.campaign.runs import _link_options
    from moonloop.transports import LinkOptions, make_link
    assert _link_options(False) is None
    box = make_link("sil", _link_options(True))
    assert box.command[-2:] == ["--spin-us", "0"]
    assert "--spin-us" not in make_link("sil", LinkOptions()).command
    # an explicit black box command is the user's, as it is
    own = make_link("sil", LinkOptions(blackbox=["/bin/true"], sil_spin_us=0))
    assert own.command == ["/bin/true"]

"""The satellite in orbit (docs/satellite.md), against independent truths:
IGRF-14 called directly through ppigrf, the analytic gravity-gradient torque,
m x B worked by hand, the closed-form decay of the cross-product law, and
the drag lifetime of a 250 km circular orbit against a separate Cartesian
integration (scipy) through the same density model."""
from __future__ import annotations

import datetime as dt
import math
import pathlib

import numpy as np
import pytest

from moonloop import constants as C
from moonloop import frames, orbit
from moonloop.mission import MissionError, load_mission
from moonloop.sim import dynamics, geomag, integrate, lifetime, quaternion, state
from moonloop.sim.satconfig import OrbitElements
from moonloop.sim.satellite import (SatellitePlant, coil_dipole, elements_to_state,
                                    gravity_gradient_torque, longest_run_below)
from moonloop.sim.satlaw import (CrossProductLaw, GyroFieldModelBox, cross_product_dipole,
                                 exponential_rate)
from moonloop.sim.sensors.hmc5883l import GAUSS_T, Hmc5883l, MagSpec, OVERFLOW_COUNTS

ROOT = pathlib.Path(__file__).resolve().parents[2]
MISSION = ROOT / "missions" / "wikisat-orbit.toml"


@pytest.fixture(scope="module")
def mission():
    return load_mission(MISSION)


def _ppigrf_direct(p_fixed: np.ndarray, when: dt.datetime) -> np.ndarray:
    """One direct ppigrf call at one planet-fixed point, its (Br, Btheta, Bphi)
    returned as they come (nT)."""
    import ppigrf
    x, y, z = p_fixed
    r = math.sqrt(x * x + y * y + z * z)
    colat = math.degrees(math.acos(z / r))
    lon = math.degrees(math.atan2(y, x))
    br, bt, bp = ppigrf.igrf_gc(r / 1e3, colat, lon, when.replace(tzinfo=None))
    return np.array([float(br[0]), float(bt[0]), float(bp[0])])


def _local_components(b_fixed: np.ndarray, p_fixed: np.ndarray) -> np.ndarray:
    """A planet-fixed vector along (up, south, east) at p, nT."""
    up = p_fixed / np.linalg.norm(p_fixed)
    east = np.cross([0.0, 0.0, 1.0], up)
    east /= np.linalg.norm(east)
    north = np.cross(up, east)
    return np.array([b_fixed @ up, -(b_fixed @ north), b_fixed @ east]) / 1e-9


# ---- the field -------------------------------------------------------------------------
def test_batched_field_matches_direct_ppigrf_at_random_points_and_dates():
    rng = np.random.default_rng(7)
    for _ in range(4):
        when = dt.datetime(1990, 1, 1) + dt.timedelta(days=float(rng.uniform(0, 365 * 35)))
        orient = frames.planet_orientation("moon2", when)
        t = np.sort(rng.uniform(0.0, 600.0, 6))
        r = rng.normal(size=(6, 3))
        r = r / np.linalg.norm(r, axis=1)[:, None] * rng.uniform(6.5e6, 7.4e6, (6, 1))
        b_sim = geomag.field_sim(orient, when, t, r, date_t_s=0.0)
        for ti, ri, bi in zip(t, r, b_sim):
            m = orient.fixed_to_frame_at(float(ti))
            p = m.T @ ri
            direct = _ppigrf_direct(p, when)
            mine = _local_components(m.T @ bi, p)
            assert np.max(np.abs(mine - direct)) < 1e-6, (when, mine, direct)


def test_flown_field_within_1_nT_of_ppigrf_along_the_track(mission):
    """The plant's interpolated field at its true position, at random times
    of a short run, against ppigrf called there at that instant's date."""
    sim = SatellitePlant(mission, end_time=700.0)
    rng = np.random.default_rng(3)
    checks = set(rng.choice(np.arange(10, 3500), 12, replace=False).tolist())
    orient = frames.planet_orientation(mission.frame, mission.init.launch)
    worst, step = 0.0, 0
    while not sim.finished:
        sim.advance()
        step += 1
        if step in checks:
            t, y = sim.t, sim.y
            mine_sim = quaternion.to_matrix(y[state.Q]) @ sim.field_body()
            m = orient.fixed_to_frame_at(t)
            p = m.T @ y[state.R]
            direct = _ppigrf_direct(p, mission.init.launch + dt.timedelta(seconds=t))
            worst = max(worst, float(np.max(np.abs(_local_components(m.T @ mine_sim, p) - direct))))
    assert worst < 1.0, f"{worst:.3f} nT"


def test_a_date_outside_igrf_is_an_error():
    with pytest.raises(ValueError, match="outside IGRF-14"):
        geomag.check_date(dt.datetime(2031, 5, 1))


# ---- torques ---------------------------------------------------------------------------
def test_gravity_gradient_matches_the_analytic_pitch_torque():
    """The local vertical seen in the body turned by theta from +Z about X:
    the textbook pitch torque 3 GM / (2 r^3) (Iy - Iz) sin(2 theta) about X,
    positive for Iy > Iz: it turns the minor axis Z back onto the vertical
    (a turn about +X takes Z towards (0, -sin, cos))."""
    gm, r = C.EARTH_GM, 6.8e6
    inertia = np.diag([1.7e-5, 1.8e-5, 0.9e-6])
    for theta in (0.1, 0.5, 1.0, -0.7):
        # the local vertical in body axes: along +Z turned by theta about X
        r_body = r * np.array([0.0, -math.sin(theta), math.cos(theta)])
        tau = gravity_gradient_torque(r_body, inertia, gm)
        expected_x = 3 * gm / (2 * r ** 3) * (inertia[1, 1] - inertia[2, 2]) * math.sin(2 * theta)
        assert tau[0] == pytest.approx(expected_x, rel=1e-12)
        assert abs(tau[1]) < 1e-25 and abs(tau[2]) < 1e-25


def test_gravity_gradient_is_3_gm_over_r3_rhat_cross_i_rhat():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(3, 3)) * 1e-6
    inertia = a @ a.T + np.eye(3) * 1e-6
    for _ in range(5):
        r_body = rng.normal(size=3)
        r_body *= 6.9e6 / np.linalg.norm(r_body)
        rhat = r_body / np.linalg.norm(r_body)
        expected = 3 * C.EARTH_GM / 6.9e6 ** 3 * np.cross(rhat, inertia @ rhat)
        np.testing.assert_allclose(gravity_gradient_torque(r_body, inertia, C.EARTH_GM),
                                   expected, rtol=1e-8, atol=1e-30)


def test_coil_torque_is_m_cross_b_for_known_vectors():
    b = np.array([0.0, 3e-5, 0.0])
    m = coil_dipole((1.0, 0.0), 0.02)          # X coil at full duty
    np.testing.assert_allclose(m, [0.02, 0.0, 0.0])
    # (0.02, 0, 0) x (0, 3e-5, 0) = (0, 0, 6e-7)
    np.testing.assert_allclose(np.cross(m, b), [0.0, 0.0, 6e-7], atol=1e-20)
    m = coil_dipole((-0.5, 0.25), 0.02)
    np.testing.assert_allclose(m, [-0.01, 0.0, 0.005])
    b = np.array([1e-5, 2e-5, -3e-5])
    # by hand: (my bz - mz by, mz bx - mx bz, mx by - my bx)
    expected = [0.0 * -3e-5 - 0.005 * 2e-5, 0.005 * 1e-5 - (-0.01) * (-3e-5), -0.01 * 2e-5 - 0.0]
    np.testing.assert_allclose(np.cross(m, b), expected, atol=1e-22)
    # duties beyond the coil's range are clipped, NaN is no current
    np.testing.assert_allclose(coil_dipole((3.0, float("nan")), 0.02), [0.02, 0.0, 0.0])


def test_the_plant_turns_the_read_back_duty_into_m_cross_b(mission):
    """dw/dt at zero rate equals I^-1 (m x B + the gravity gradient), m from
    the duty read back, B the field the plant uses, with the drag off."""
    from moonloop.mission import with_changes
    sim = SatellitePlant(with_changes(mission, atmosphere="none"), end_time=10.0)
    from moonloop.signals import ActuatorReadback
    sim.actuate(ActuatorReadback(0.0, coil_duty=(0.5, -1.0)))
    y = sim.y
    y[state.W] = 0.0
    sim.env.prepare(0.0, 1.0, y[state.R], y[state.V])
    dy = sim._derivative(0.0, y)
    rot = quaternion.to_matrix(y[state.Q])
    b = rot.T @ sim.env.field(0.0)
    m = np.array([0.01, 0.0, -0.02])
    tau = np.cross(m, b) + 3 * C.EARTH_GM / np.linalg.norm(y[state.R]) ** 5 * np.cross(
        rot.T @ y[state.R], sim.inertia @ (rot.T @ y[state.R]))
    np.testing.assert_allclose(dy[state.W], np.linalg.solve(sim.inertia, tau), rtol=1e-9)


# ---- detumbling: the closed form --------------------------------------------------------
def test_cross_product_law_decays_as_the_closed_form_exponential(mission):
    """Spin about Y across a constant field (B along inertial X, the body
    turning about Y keeps it across): the law's torque is -k w, so
    w(t) = w0 exp(-k t / Iyy), on the WikiSat's own inertia, coils X and Z only."""
    inertia = mission.satellite.inertia
    law = CrossProductLaw(gain=4e-7)           # small enough never to saturate (tau 44 s)
    b_inertial = np.array([3e-5, 0.0, 0.0])
    w0 = math.radians(10.0)
    y = state.make(np.zeros(3), np.zeros(3), [1.0, 0.0, 0.0, 0.0], [0.0, w0, 0.0], [])
    h, t = 0.05, 0.0
    peak_duty = 0.0

    for _ in range(int(150.0 / h)):
        rot = quaternion.to_matrix(y[state.Q])
        b_body = rot.T @ b_inertial
        duty = law.duty(y[state.W], b_body)
        peak_duty = max(peak_duty, abs(duty[0]), abs(duty[1]))
        m = coil_dipole(duty, 0.02)

        def f(_t, yy, m=m):
            bb = quaternion.to_matrix(yy[state.Q]).T @ b_inertial
            return dynamics.derivative(yy, np.zeros(3), np.zeros(3), np.cross(m, bb), 0.02,
                                       inertia, np.zeros(0))
        y = integrate.rk4_step(f, t, y, h)
        t += h
    expected = exponential_rate(w0, law.gain, inertia[1, 1], t)
    assert peak_duty < 1.0
    # the law sampled every 50 ms (zero-order hold): k h / I ~ 1e-3 of the rate
    assert y[state.W][1] == pytest.approx(expected, rel=2e-3)
    assert abs(y[state.W][0]) < 1e-9 and abs(y[state.W][2]) < 1e-9
    assert expected < 0.1 * w0                 # three time constants and more


def test_cross_product_dipole_is_k_w_cross_b_over_b2():
    w, b = np.array([0.1, -0.2, 0.05]), np.array([2e-5, 1e-5, -3e-5])
    np.testing.assert_allclose(cross_product_dipole(w, b, 1e-6),
                               1e-6 * np.cross(w, b) / (b @ b))


# ---- the orbit and the N-Prize ---------------------------------------------------------
def test_the_gyro_only_box_trusts_its_field_for_the_firmwares_bounded_time():
    # law_satellite.h's figures: 0.1 deg/s of bias and 2 % of scale per axis,
    # as norms (x sqrt 3), 60 deg: at 0.1 rad/s, 0.0030230 + 0.0034641 =
    # 0.0064871 rad/s, 60 deg after 161.43 s (the firmware's own cmocka test
    # has the same tick)
    w = np.array([0.1, 0.0, 0.0])
    box = GyroFieldModelBox(np.array([1.0, 0.0, 0.0, 0.0]),
                            field_sim_T=np.array([0.0, 3e-5, 1e-5]))
    on_at = []
    for n in range(1, 2001):
        box.propagate(w, 0.1)
        on_at.append(any(d != 0.0 for d in box.duty(w)))
    assert all(on_at[:1610]) and not any(on_at[1617:])
    forever = GyroFieldModelBox(np.array([1.0, 0.0, 0.0, 0.0]),
                                field_sim_T=np.array([0.0, 3e-5, 1e-5]), drift_max_rad=math.inf)
    for _ in range(2000):
        forever.propagate(w, 0.1)
    assert forever.trusted


def test_elements_round_trip_through_the_osculating_elements():
    axis = frames.planet_orientation("moon2", dt.datetime(2007, 6, 26)).axis
    el = OrbitElements(249.2, 655.2, 28.4, 40.0, 92.1, 310.0)
    r, v = elements_to_state(el, axis, C.EARTH_GM, C.EARTH_RADIUS)
    back = orbit.elements(tuple(r), tuple(v), tuple(axis), C.EARTH_GM, C.EARTH_RADIUS)
    assert back.perigee_altitude_m == pytest.approx(249.2e3, abs=1e-3)
    assert back.apogee_altitude_m == pytest.approx(655.2e3, abs=1e-3)
    for got, want in ((back.inclination_deg, 28.4), (back.raan_deg, 40.0),
                      (back.arg_perigee_deg, 92.1), (back.true_anomaly_deg, 310.0)):
        assert got == pytest.approx(want, abs=1e-9)


def test_orbits_are_counted_from_the_angle_swept(mission):
    """A short vacuum run: the orbits flown are the elapsed time over the
    period (two-body, no drag, no J2), to the step's resolution."""
    from moonloop.mission import with_changes
    sim = SatellitePlant(with_changes(mission, atmosphere="none", j2=False), end_time=600.0)
    while not sim.finished:
        sim.advance()
    # the mean motion is not uniform on an ellipse: check against Kepler
    el0 = mission.satellite.elements
    rp, ra = C.EARTH_RADIUS + el0.perigee_km * 1e3, C.EARTH_RADIUS + el0.apogee_km * 1e3
    a, e = (rp + ra) / 2, (ra - rp) / (ra + rp)
    n = math.sqrt(C.EARTH_GM / a ** 3)
    nu0 = math.radians(el0.true_anomaly_deg)
    E0 = 2 * math.atan(math.sqrt((1 - e) / (1 + e)) * math.tan(nu0 / 2))
    M = E0 - e * math.sin(E0) + n * 600.0
    E = frames.kepler_eccentric_anomaly(M, e)
    nu = 2 * math.atan2(math.sqrt(1 + e) * math.sin(E / 2), math.sqrt(1 - e) * math.cos(E / 2))
    swept = (nu - nu0) % (2 * math.pi)
    assert sim.orbits_flown == pytest.approx(swept / (2 * math.pi), rel=1e-6)


def _cartesian_decay_days(alt_km: float, inc_deg: float, ballistic: float, rho) -> float:
    """An independent integration: the point mass with two-body gravity and
    drag against the air turning with the planet (scipy, DOP853), from a
    circular orbit to a perigee... here the altitude, below 99.99 km."""
    from scipy.integrate import solve_ivp
    gm, R, w = C.EARTH_GM, C.EARTH_RADIUS, C.EARTH_ROTATION_RATE
    r0 = R + alt_km * 1e3
    i = math.radians(inc_deg)
    y0 = [r0, 0.0, 0.0, 0.0, math.sqrt(gm / r0) * math.cos(i), math.sqrt(gm / r0) * math.sin(i)]
    axis = np.array([0.0, 0.0, 1.0])

    def f(_t, y):
        r, v = np.array(y[:3]), np.array(y[3:])
        rn = math.sqrt(r @ r)
        air = v - w * np.cross(axis, r)
        a = -gm / rn ** 3 * r - 0.5 * float(rho(rn - R)) * ballistic * math.sqrt(air @ air) * air
        return [*v, *a]

    def low(_t, y):
        return math.sqrt(y[0] ** 2 + y[1] ** 2 + y[2] ** 2) - R - 99_990.0
    low.terminal = True
    sol = solve_ivp(f, (0.0, 60 * 86400.0), y0, method="DOP853", rtol=1e-9, atol=1e-3,
                    events=low)
    assert sol.t_events[0].size, "did not decay"
    return float(sol.t_events[0][0]) / 86400.0


def test_lifetime_of_a_250_km_circular_orbit_matches_a_cartesian_integration(mission):
    epoch = mission.init.launch
    rho = lifetime.density_function(epoch, mission.weather, 28.4)
    ballistic = 2.2 * 0.0035 / 0.02
    predicted = lifetime.lifetime_days(C.EARTH_RADIUS + 250e3, 0.0, 28.4, ballistic, rho)
    independent = _cartesian_decay_days(250.0, 28.4, ballistic, rho)
    assert predicted == pytest.approx(independent, rel=0.05)
    assert 0.0 < predicted < 5.0


def test_longest_run_below():
    assert longest_run_below(np.array([1, 0.01, 0.02, 1, 0.0, 0.0, 0.0]), 0.043, 0.5) == 1.5
    assert longest_run_below(np.array([1.0, 2.0]), 0.043, 1.0) == 0.0


# ---- the magnetometer ------------------------------------------------------------------
def test_hmc5883l_counts_are_whole_lsb_with_the_datasheet_noise_and_overflow():
    spec = MagSpec()
    part = Hmc5883l(spec, np.random.default_rng(5))
    lsb = GAUSS_T / 1090.0
    b = np.array([2.5e-5, -1.0e-5, 4.0e-5])
    samples = np.array([part.counts(b) for _ in range(4000)])
    assert np.all(samples == np.rint(samples))
    np.testing.assert_allclose(samples.mean(axis=0) * lsb, b, atol=2e-8)
    # the noise floor: 2 mG standard deviation (with the quantisation, 0.92 mG LSB)
    expected = math.sqrt((2e-3 * 1090) ** 2 + 1.0 / 12.0)
    np.testing.assert_allclose(samples.std(axis=0), expected, rtol=0.08)
    # beyond +-2048 counts (1.88 G at this gain) the register reads -4096
    assert np.all(part.counts(np.array([2.0e-4, 0.0, 0.0]))[0] == OVERFLOW_COUNTS)


def test_magnetometer_holds_its_sample_between_conversions():
    part = Hmc5883l(MagSpec(output_rate_hz=15.0), np.random.default_rng(1))
    a = part.read(0.0, np.array([3e-5, 0, 0]))
    assert np.array_equal(part.read(0.05, np.array([0, 3e-5, 0])), a)
    assert not np.array_equal(part.read(0.07, np.array([0, 3e-5, 0])), a)


# ---- the mission table -----------------------------------------------------------------
def test_fewer_than_nine_orbits_is_refused(tmp_path):
    text = MISSION.read_text(encoding="utf-8").replace("orbits = 9 ", "orbits = 3 ")
    p = tmp_path / "short.toml"
    p.write_text(text, encoding="utf-8")
    (tmp_path / "wikisat-v3.toml").write_text(
        (ROOT / "missions" / "wikisat-v3.toml").read_text(encoding="utf-8"), encoding="utf-8")
    with pytest.raises(MissionError, match="at least 9"):
        load_mission(p)


def test_unknown_satellite_key_is_named(tmp_path):
    text = MISSION.read_text(encoding="utf-8").replace("seed = 1\n", "seed = 1\nspin = 3\n", 1)
    p = tmp_path / "bad.toml"
    p.write_text(text, encoding="utf-8")
    (tmp_path / "wikisat-v3.toml").write_text(
        (ROOT / "missions" / "wikisat-v3.toml").read_text(encoding="utf-8"), encoding="utf-8")
    with pytest.raises(MissionError, match="spin"):
        load_mission(p)


def test_inertia_is_the_geometry_of_analyze_inertia(mission):
    from moonloop.analysis.inertia import Body
    body = Body.from_toml(ROOT / "missions" / "wikisat-v3.toml")
    np.testing.assert_array_equal(mission.satellite.inertia, body.inertia_tensor())
    # by hand: plate 10 g 26 x 141 mm in X-Z, disk 7.4 g r 12.7 mm normal to Y
    ixx = 10e-3 * 0.141 ** 2 / 12 + 7.4e-3 * 0.0127 ** 2 / 4
    izz = 10e-3 * 0.026 ** 2 / 12 + 7.4e-3 * 0.0127 ** 2 / 4
    assert mission.satellite.inertia[0, 0] == pytest.approx(ixx, rel=1e-12)
    assert mission.satellite.inertia[2, 2] == pytest.approx(izz, rel=1e-12)


def test_summary_carries_the_satellite_results(mission):
    sim = SatellitePlant(mission, end_time=20.0)
    law = CrossProductLaw()
    while not sim.finished:
        s = sim.sense()
        sim.set_duty(law.duty(np.array(s.rates_rad_s), sim.field_body()))
        sim.advance()
    s = sim.summary()
    for key in ("detumble_time_s", "pointing_error_deg", "orbits_flown", "min_perigee_km",
                "lifetime_days", "n_prize"):
        assert key in s
    assert s["outcome"] == "duration"
    assert s["n_prize"]["ok"] is False and "orbits flown" in s["n_prize"]["reason"]
    assert s["min_perigee_km"] == pytest.approx(249.18, abs=1.5)
    assert s["lifetime_days"] > 1.0


def test_the_on_board_dipole_model_is_igrf_degree_1():
    """The tilted dipole an on-board model computes, against ppigrf cut to
    degree 1 (its own evaluation of the same coefficients)."""
    import ppigrf
    when = dt.datetime(2007, 6, 26, 12, 15)
    g = geomag.dipole_coefficients(when)
    rng = np.random.default_rng(11)
    for _ in range(5):
        p = rng.normal(size=3)
        p *= rng.uniform(6.6e6, 7.2e6) / np.linalg.norm(p)
        mine = _local_components(geomag.dipole_field_fixed(p, g), p)
        r = np.linalg.norm(p)
        br, bt, bp = ppigrf.igrf_gc(r / 1e3, math.degrees(math.acos(p[2] / r)),
                                    math.degrees(math.atan2(p[1], p[0])), when, max_degree=1)
        np.testing.assert_allclose(mine, [float(br[0]), float(bt[0]), float(bp[0])], atol=1e-6)


def test_the_float_derivative_is_the_model_layers_sum(mission):
    """_derivative (plain floats, for speed) against derivative_reference
    (dynamics.derivative and the torque functions), drag, J2, coils,
    residual dipole and centre-of-pressure offset all on, random states."""
    import dataclasses
    settings = dataclasses.replace(mission.satellite, residual_dipole_A_m2=(1e-3, -2e-3, 5e-4),
                                   cp_offset_m=(0.002, -0.001, 0.004))
    sim = SatellitePlant(mission, end_time=10.0, settings=settings)
    sim.set_duty((0.4, -0.9))
    rng = np.random.default_rng(2)
    y0 = sim.y
    sim.env.prepare(0.0, 1.0, y0[state.R], y0[state.V])
    for _ in range(5):
        y = y0.copy()
        q = rng.normal(size=4)
        y[state.Q] = q / np.linalg.norm(q)
        y[state.W] = rng.normal(size=3) * 0.2
        t = float(rng.uniform(0.0, 1.0))
        a, b = sim._derivative(t, y), sim.derivative_reference(t, y)
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-14 * np.max(np.abs(b)))


def test_a_fast_spin_is_sub_stepped_as_a_fine_integration_flies_it(mission):
    """A body spun to 200 deg/s (what a pumping law leaves): at a 1 s step
    the plant sub-steps the rotation; the attitude and rates after 20 s
    match the same plant flown at a 0.01 s step (0.035 rad a step)."""
    import dataclasses
    from moonloop.mission import with_changes
    m = with_changes(mission, atmosphere="none")
    out = []
    for dt_s in (1.0, 0.01):
        settings = dataclasses.replace(m.satellite, initial_rate_deg_s=200.0,
                                       rate_axis=(1.0, 0.3, 0.2), physics_dt_s=dt_s)
        sim = SatellitePlant(m, end_time=20.0, settings=settings)
        while not sim.finished:
            sim.advance()
        out.append((sim.y, sim.summary()))
    (coarse, s_coarse), (fine, s_fine) = out
    assert s_coarse["outcome"] == "duration" and s_coarse["attitude_substeps"] > 0
    assert s_fine["attitude_substeps"] == 0
    np.testing.assert_allclose(coarse[state.W], fine[state.W], atol=1e-5)
    dq = quaternion.multiply(coarse[state.Q] * np.array([1, -1, -1, -1]), fine[state.Q])
    assert 2 * math.acos(min(1.0, abs(dq[0]))) < 1e-4

"""The rigid launcher as a whole: against the 3-DOF simulator, Moon2.0's
recorded engine start, and closed-form results through its public API."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from moonloop import constants as C
from moonloop import protocol
from moonloop.mission import MissionError, load_mission, with_changes
from moonloop.models.vehicle import MOON2_RAMP_S
from moonloop.signals import ActuatorReadback, SensorSample
from moonloop.sim.config import NozzleSettings
from moonloop.sim.launcher import RigidLauncher, fly as fly_rigid, linear_mass_properties
from moonloop.sim.sensors.itg3200 import GyroSpec
from moonloop.sim.sensors.lis331hh import AccelSpec
from moonloop.simulator import fly as fly_point

QUIET = dict(gyro=GyroSpec(noise_density_deg_s_rt_hz=0.0, bias_sigma_deg_s=0.0,
                           bias_walk_deg_s_rt_s=0.0, scale_sigma=0.0),
             accel=AccelSpec(noise_density_ug_rt_hz=0.0, offset_sigma_mg=0.0, scale_sigma=0.0))


def _vertical(mission):
    init = dataclasses.replace(mission.init, start_angle_deg=0.0, end_angle_deg=0.0)
    return with_changes(mission, init=init, vehicle=mission.vehicle, atmosphere="none")


def test_vertical_flight_matches_the_point_mass(wikilauncher):
    # No air, no misalignment, no noise, the valves closed: the rigid body
    # keeps the attitude it had on the pad (turning with the planet), the
    # point mass is pointed up every step. Both integrate RK4 at 0.05 s with
    # the same engine and masses; what differs is the thrust direction, by
    # < 0.01 deg, i.e. a cosine loss below 1e-8: the altitudes agree within
    # 1 m at 150 s (187 km, through the first stage's burn and coast).
    mission = with_changes(_vertical(wikilauncher), engine="exit-area")
    settings = dataclasses.replace(mission.rigid, physics_dt_s=0.05, **QUIET)
    stop = lambda s: s.t >= 150.0 - 1e-9                                  # noqa: E731
    point, rigid = fly_point(mission, stop=stop), fly_rigid(mission, stop=stop, settings=settings)
    a, b = point.state_row(), rigid.state_row()
    assert b["altitude"] > 150_000.0
    assert abs(a["altitude"] - b["altitude"]) < 1.0
    assert abs(a["speed"] - b["speed"]) < 0.1
    assert a["mass"] == pytest.approx(b["mass"], rel=1e-12)
    assert b["pitch_deg"] < 0.01
    burnout = [e.t for e in point.events if e.name == "burnout"]
    assert [e.t for e in rigid.events if e.name == "burnout"] == pytest.approx(burnout, abs=1e-9)


def test_engine_start_and_pad_match_moon2_trace(wikilauncher):
    # Moon2.0's recording (T = 0.05 .. 1 s, Rt = 1): F = 239.2915 N/s x
    # (T - 0.025 s); F / Te = 2293.92 m/s; M 34.699870 at 0.05 s and
    # 34.647842 at 1 s; the vehicle held on the pad (altitude < 1.1 mm).
    sim = RigidLauncher(wikilauncher)
    assert sim.data().Te == pytest.approx(0.222436, abs=1e-6)            # before ignition
    box = lambda d: protocol.Ctrl(protocol.format_number(d.T).strip(), 2.0, 1.0, 1.0,  # noqa: E731
                                  -d.eX / d.eH, -d.eY / d.eH, -d.eZ / d.eH)
    for k in range(1, 21):
        sim.apply(box(sim.data()))
        sim.step()
        d = sim.data()
        t = k * 0.05
        assert d.T == pytest.approx(t, abs=1e-12)
        # within the 0.036 % by which the trace's F / Te is below 0.9 Isp g0
        assert d.F == pytest.approx(239.2915 * (t - 0.025), rel=4e-4)
        assert d.F / d.Te == pytest.approx(2293.92, rel=4e-4)             # see test_sim_effectors
        assert abs(d.eA - wikilauncher.init.alt_m) < 1.1e-3
    assert abs(sim.data().M - 34.647842) < 3e-6                            # the trace's digits


def test_liftoff_when_thrust_exceeds_weight(wikilauncher):
    # Closed form of the ramp: F(t) = 0.9 Isp g0 q t / t_r, M(t) = M0 -
    # q t^2 / (2 t_r), q = F_vac / (Isp g0); lift-off where F = M g.
    sim = fly_rigid(wikilauncher, stop=lambda s: s.t >= 2.0)
    lift = [e.t for e in sim.events if e.name == "liftoff"]
    stage = wikilauncher.vehicle.stages[0]
    ramp = MOON2_RAMP_S
    q = stage.mass_flow
    r = np.linalg.norm(RigidLauncher(wikilauncher)._y[:3])
    g = wikilauncher.gm / r ** 2
    f = lambda t: 0.9 * stage.isp_s * C.G0 * q * t / ramp - (34.7 - q * t * t / (2 * ramp)) * g  # noqa: E731
    assert lift == pytest.approx([brentq(f, 0.5, 2.0)], abs=1e-4)


def test_sensors_on_the_pad_read_the_reaction(wikilauncher):
    settings = dataclasses.replace(wikilauncher.rigid, **QUIET)
    sim = RigidLauncher(wikilauncher, settings=settings)
    sample = sim.sense()
    assert isinstance(sample, SensorSample)
    r = np.linalg.norm(sim._y[:3])
    # +z_b is up: the pad pushes up with g less the centripetal part
    # (w^2 r cos^2(lat) at most 0.034 m/s^2); 3 mg digits.
    g = wikilauncher.gm / r ** 2
    assert g - 0.04 < sample.specific_force_m_s2[2] < g + 0.03
    assert max(abs(sample.specific_force_m_s2[0]), abs(sample.specific_force_m_s2[1])) < 0.03
    # The planet's rate (0.004 deg/s) is below half a gyro count.
    assert sample.rates_rad_s == (0.0, 0.0, 0.0)


def test_pad_attitude_is_up_and_the_heading(wikilauncher):
    # z_b the local vertical; x_b horizontal, Heading clockwise from north
    # (north: the horizontal direction towards the spin axis' pole).
    from moonloop.sim import quaternion
    sim = fly_rigid(wikilauncher, stop=lambda s: s.t >= 1.0)       # still held at 1 s
    r = sim._y[:3]
    up = r / np.linalg.norm(r)
    axis = np.asarray(sim._axis)
    north = axis - (axis @ up) * up
    north /= np.linalg.norm(north)
    east = np.cross(north, up)
    h = math.radians(wikilauncher.init.heading_deg)
    rot = quaternion.to_matrix(sim._y[6:10])
    np.testing.assert_allclose(rot[:, 2], up, atol=1e-12)
    np.testing.assert_allclose(rot[:, 0], math.cos(h) * north + math.sin(h) * east, atol=1e-12)
    assert [e.name for e in sim.events].count("liftoff") == 0


def _coasting_upper_stage(mission, seconds: float, valve_us):
    """Stage 2 alone in free space (no gravity, air or engine), a valve
    pulse pattern held from T = 0 for `seconds`. The nozzles are not canted,
    so that valve 0 makes no roll: the rate stays along y_b, a principal
    axis, and w x I w stays zero."""
    m = with_changes(mission, gravity=False, atmosphere="none", held_on_pad=False)
    n = m.rigid.nozzles
    straight = dataclasses.replace(n, geometry=dataclasses.replace(n.geometry, cant_deg=0.0))
    sim = RigidLauncher(m, settings=dataclasses.replace(m.rigid, nozzles=straight, **QUIET))
    ctrl = protocol.Ctrl("0", 2.0, 2.0, 0.0, 0.0, 0.0, 1.0)     # jettison stage 1, no thrust
    sim.apply(ctrl)
    sim._y[10:13] = 0.0          # not turning with the planet: a body at rest
    sim._y[0:3] *= 1.0 + 100e3 / C.EARTH_RADIUS     # 100 km up: nowhere near the ground
    w0 = sim._y[10:13].copy()
    while sim.t < seconds - 1e-9 and not sim.finished:
        sim.actuate(ActuatorReadback(sim.t, valve_us))
        sim.advance()
    assert not sim.finished, sim.outcome
    return sim, w0


def test_one_valve_spins_the_upper_stage_by_its_torque(wikilauncher):
    # Valve 0 opened at T = 0: 20 ms dead time, then 8 /s to fully open
    # (0.145 s). Its opening integrates to 0.0625 + (0.5 - 0.145) = 0.4175 s
    # by 0.5 s; the rate about y is tau_y x 0.4175 / I_yy.
    sim, w0 = _coasting_upper_stage(wikilauncher, 0.5, (2000.0, 1000.0, 1000.0, 1000.0))
    n: NozzleSettings = wikilauncher.rigid.nozzles
    props = linear_mass_properties(wikilauncher.rigid, wikilauncher.vehicle, 1).at(
        wikilauncher.vehicle.stages[1].propellant_kg)
    force = n.gas.thrust(wikilauncher.rigid.feed_after_separation_pa, 0.0)
    lever = n.geometry.station_m - props.station            # L > 0: nozzles ahead
    tau_y = -force * lever                                   # docs/physical-loop.md, nozzle 0
    dw = sim._y[10:13] - w0
    assert dw[1] == pytest.approx(tau_y * 0.4175 / props.inertia[1, 1], rel=1e-9)
    assert abs(dw[0]) < 1e-9 and abs(dw[2]) < 1e-9
    summary = sim.summary()
    assert summary["valve_duty"][0] == pytest.approx(0.4175 / 0.5, rel=1e-9)
    assert summary["valve_duty"][1:] == [0.0, 0.0, 0.0]
    flow = n.gas.flow(wikilauncher.rigid.feed_after_separation_pa)
    assert summary["gas_used_kg"] == pytest.approx(0.4175 * flow, rel=1e-9)


def test_estimate_error_is_logged_against_the_truth(wikilauncher):
    sim = RigidLauncher(with_changes(wikilauncher, held_on_pad=False, atmosphere="none"))
    z_b = sim._y[6:10]
    from moonloop.sim import quaternion
    up = quaternion.to_matrix(z_b)[:, 2]
    tilt = quaternion.to_matrix(quaternion.about_axis(np.cross(up, [1.0, 0, 0]), math.radians(10)))
    off = tilt @ up
    sim.apply(protocol.Ctrl("0", 2.0, 1.0, 0.0, *off))
    sim.step()
    sim.apply(protocol.Ctrl("0.05", 2.0, 1.0, 0.0, *up))
    s = sim.summary()["estimate_error_deg"]
    assert s["max"] == pytest.approx(10.0, abs=1e-3)
    assert sim.summary()["counts"]["bad_attitude"] == 0


def test_rigid_table_errors_name_the_key_and_line(tmp_path, wikilauncher):
    text = open("missions/wikilauncher-6dof.toml", encoding="utf-8").read()
    bad = text.replace("[rigid.nozzles]", "[rigid.nozzles]\nbogus_key = 1", 1)
    path = tmp_path / "bad.toml"
    path.write_text(bad, encoding="utf-8")
    with pytest.raises(MissionError) as err:
        load_mission(path)
    line = next(n for n, text in enumerate(bad.splitlines(), 1) if text.startswith("bogus_key"))
    assert "bogus_key" in str(err.value) and f":{line}" in str(err.value)
    wrong = text.replace('engine = "moon2"', 'engine = "warp"')
    path.write_text(wrong, encoding="utf-8")
    with pytest.raises(MissionError, match="models.engine must be moon2 or exit-area, got 'warp'"):
        load_mission(path)


def test_mission_without_rigid_table_gets_a_sized_geometry():
    m = load_mission("INIT, .05,2007-06-26,12:09:00, 28.2,-16.6, 0, 409.895238938115, 87.2, 15, 88, "
                     "15000, 91000, 4, 34.7, 2, 31.212, 3.1212, 567.151258333333, 121, 3.468, .3468, "
                     "57.0093253333333, 3, .02")
    assert m.rigid is None
    sim = RigidLauncher(m)
    assert len(sim.settings.stages) == 2 and sim.settings.nozzles.stage == 2
    assert sim.physics_dt == 0.005


def test_readback_from_link_columns():
    from moonloop.sim.readback import from_columns
    r = from_columns(1.5, {"servo0_us": 2000, "servo1_us": 1000, "servo2_us": 1500, "servo3_us": 1000,
                           "servo0_pin_us": 2000, "coil_x_duty": 0.25, "coil_z_duty": -1})
    assert r.t_s == 1.5 and r.valve_us == (2000.0, 1000.0, 1500.0, 1000.0)
    assert r.coil_duty == (0.25, -1.0)
    assert from_columns(0.0, {}).valve_us is None and from_columns(0.0, {}).coil_duty is None


def test_accelerometer_reads_thrust_over_mass_in_a_vacuum_burn(wikilauncher):
    # Exit-area engine in vacuum: F = 567.151 N from ignition, M = 34.7 kg -
    # F / (Isp g0) t. The accelerometer reads F / M along z_b (in 3 mg
    # digits), nothing across; the gyro reads the planet's rate (below a count).
    mission = with_changes(_vertical(wikilauncher), engine="exit-area")
    settings = dataclasses.replace(mission.rigid, **QUIET)
    sim = fly_rigid(mission, stop=lambda s: s.t >= 5.0 - 1e-9, settings=settings)
    sample = sim.sense()
    stage = mission.vehicle.stages[0]
    expected = stage.thrust_n / (34.7 - stage.mass_flow * 5.0)
    lsb = 3e-3 * C.G0
    assert sample.specific_force_m_s2[2] == pytest.approx(round(expected / lsb) * lsb, abs=1e-9)
    assert sample.specific_force_m_s2[:2] == (0.0, 0.0)
    assert sample.rates_rad_s == (0.0, 0.0, 0.0)

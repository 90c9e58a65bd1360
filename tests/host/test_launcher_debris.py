"""The rigid launcher's jettisoned stages: recorded as the 3-DOF simulator
records them (simulator.Jettison) and flown down by the same debris flight
(debris.py), checked against the point mass as a second implementation of
the same ascent and against the conservation of energy in a vacuum."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from moonloop import debris
from moonloop.mission import with_changes
from moonloop.sim.launcher import fly as fly_rigid
from moonloop.sim.sensors.itg3200 import GyroSpec
from moonloop.sim.sensors.lis331hh import AccelSpec
from moonloop.simulator import Jettison, fly as fly_point

QUIET = dict(gyro=GyroSpec(noise_density_deg_s_rt_hz=0.0, bias_sigma_deg_s=0.0,
                           bias_walk_deg_s_rt_s=0.0, scale_sigma=0.0),
             accel=AccelSpec(noise_density_ug_rt_hz=0.0, offset_sigma_mg=0.0, scale_sigma=0.0))


def _cross_dv(mission) -> float:
    """Stage 1's vacuum delta-v (Isp g0 ln(m0 / m1)) times sin(0.01 deg)."""
    s, m0 = mission.vehicle.stages[0], mission.init.total_mass
    dv = s.isp_s * debris.C.G0 * math.log(m0 / (m0 - s.propellant_kg))
    return dv * math.sin(math.radians(0.01))


def _separated(sim) -> bool:
    return any(e.name == "separation" for e in sim.events)


@pytest.fixture(scope="module")
def vertical_pair(wikilauncher):
    """The vertical ascent in a vacuum, flown by both models to stage 1's
    separation (burnout at 126 s, 121 s of coast: 247 s). The rigid body,
    its valves closed and no misalignment, keeps the pad's attitude; the
    point mass is pointed up: the same flight, by two implementations."""
    init = dataclasses.replace(wikilauncher.init, start_angle_deg=0.0, end_angle_deg=0.0)
    mission = with_changes(wikilauncher, init=init, vehicle=wikilauncher.vehicle,
                           atmosphere="none", engine="exit-area")
    settings = dataclasses.replace(mission.rigid, physics_dt_s=0.05, **QUIET)
    point = fly_point(mission, stop=_separated)
    rigid = fly_rigid(mission, stop=_separated, settings=settings)
    return mission, point, rigid


def test_the_rigid_launcher_records_its_separation_as_the_point_mass_does(vertical_pair):
    mission, point, rigid = vertical_pair
    assert len(point.jettisoned) == len(rigid.jettisoned) == 1
    a, b = point.jettisoned[0], rigid.jettisoned[0]
    assert isinstance(b, Jettison) and b.stage == 1
    sep = next(e for e in rigid.events if e.name == "separation")
    assert b.t == pytest.approx(sep.t, abs=1e-12)
    # burnout (the propellant over the flow) plus the INIT's 121 s delay
    burnout = next(e.t for e in point.events if e.name == "burnout")
    assert b.t == pytest.approx(burnout + mission.vehicle.stages[0].delay_s, abs=1e-9)
    assert a.t == pytest.approx(b.t, abs=1e-9)
    # The same state, to what the thrust direction makes of it: the rigid
    # body's axis stays within 0.01 deg of the point mass's during the burn
    # (test_sim_launcher), so the velocities differ across the track by at
    # most the burn's delta-v (Tsiolkovsky, vacuum Isp) times sin(0.01 deg),
    # the positions by that times the time flown, the radii by the cosine
    # loss (1.5e-8 of the delta-v: far below a metre).
    assert np.linalg.norm(np.subtract(a.velocity_m_s, b.velocity_m_s)) < _cross_dv(mission)
    assert np.linalg.norm(np.subtract(a.position_m, b.position_m)) < _cross_dv(mission) * b.t
    assert np.linalg.norm(a.position_m) == pytest.approx(np.linalg.norm(b.position_m), abs=1.0)
    # and what its separation event says of the stack then
    assert np.linalg.norm(b.position_m) - debris.C.EARTH_RADIUS == pytest.approx(
        sep.detail["altitude_m"], abs=1e-6)
    assert np.linalg.norm(b.velocity_m_s) == pytest.approx(sep.detail["speed_m_s"], abs=1e-9)


def test_the_rigid_launchers_stage_falls_where_the_point_masss_falls(vertical_pair):
    mission, point, rigid = vertical_pair
    a, = debris.impacts(mission, point.jettisoned)
    b, = debris.impacts(mission, rigid.jettisoned)
    assert a.outcome == b.outcome == "impact"
    # released within _cross_dv of each other: that times the time of
    # flight to the ground bounds the distance between the impact points;
    # the radii within a metre: the times of fall within a few ms
    assert debris.ground_distance_m(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg) < (
        _cross_dv(mission) * b.t_s)
    assert b.t_s == pytest.approx(a.t_s, abs=0.1)
    # Kepler: in a vacuum the stage released at the rigid launcher's state
    # comes down (r = R) after the two-body time of flight from that state
    j = rigid.jettisoned[0]
    r0, v0, gm = np.asarray(j.position_m), np.asarray(j.velocity_m_s), mission.gm
    radius = debris.C.EARTH_RADIUS
    h = np.cross(r0, v0)
    sma = 1.0 / (2.0 / np.linalg.norm(r0) - v0 @ v0 / gm)
    e = math.sqrt(1.0 - (h @ h) / (gm * sma))

    def mean_anomaly(r: float, rising: bool) -> float:
        big_e = math.acos(min(1.0, max(-1.0, (1.0 - r / sma) / e)))
        big_e = big_e if rising else 2.0 * math.pi - big_e
        return big_e - e * math.sin(big_e)
    tof = (mean_anomaly(radius, False) - mean_anomaly(np.linalg.norm(r0), float(r0 @ v0) > 0)
           ) / math.sqrt(gm / sma ** 3)
    assert b.t_s - j.t == pytest.approx(tof, abs=0.05)

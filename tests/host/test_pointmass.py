"""The compiled equations of motion (sim/pointmass.c, models/pointmass.py).

Truths: the model layer's own Python functions for each term (gravity.j2,
AtmosphereTable.lookup, ThrustCurve, StageSpec.net_thrust: a second
implementation, and the C must agree to the last bit, since it computes the
same operations in the same order in doubles), Kepler's problem solved
analytically for the integrator (RK4's fourth order), and copies of a
simulator that do not share their integrator."""
from __future__ import annotations

import copy
import math
import os
import pathlib
import subprocess
import sys

import pytest
from hypothesis import given, settings, strategies as st

from moonloop import constants as C
from moonloop.mission import load_mission
from moonloop.models import atmosphere, gravity
from moonloop.models.pointmass import Atmosphere, Curve, Segment
from moonloop.models.vehicle import StageSpec, ThrustCurve
from moonloop.simulator import fly

REPO = pathlib.Path(__file__).resolve().parents[2]
TABLE = atmosphere.standard_only_table()
CURVE = ThrustCurve((0.0, 0.5, 2.0, 7.0), (0.2, 1.3, 1.0, 0.6))
AXIS = (0.0, math.sin(0.41), math.cos(0.41))
GM, R, W = C.EARTH_GM, C.EARTH_RADIUS, 7.292115840742e-5


@given(st.floats(-1.0, 12.0))
def test_the_curve_is_the_vehicles(tau):
    c = Curve(CURVE)
    assert c.factor(tau) == CURVE.factor(tau)
    assert c.integral(tau) == CURVE.integral(tau)


@given(st.floats(-500.0, 120_000.0))
def test_the_air_is_the_tables(alt):
    assert Atmosphere(TABLE).density_pressure(alt) == TABLE.lookup(alt)


def _reference_acc(t, s, stage: StageSpec, rt, u, m0, t0, t_ign, j2):
    """The point mass's acceleration from the model layer's functions."""
    x, y, z, vx, vy, vz = s
    r2 = x * x + y * y + z * z
    r = math.sqrt(r2)
    g = -GM / (r2 * r)
    a = [g * x, g * y, g * z]
    if j2:
        jx, jy, jz = gravity.j2(x, y, z, AXIS, GM, R)
        a = [a[0] + jx, a[1] + jy, a[2] + jz]
    flow = rt * stage.mass_flow
    m = m0 - flow * (stage.curve.integral(t - t_ign) - stage.curve.integral(t0 - t_ign))
    rho, p = TABLE.lookup(r - R)
    cda = stage.cd * stage.reference_area_m2
    kx, ky, kz = AXIS
    wv = (vx - W * (ky * z - kz * y), vy - W * (kz * x - kx * z), vz - W * (kx * y - ky * x))
    k = -0.5 * rho * cda * math.sqrt(sum(c * c for c in wv)) / m
    a = [a[i] + k * wv[i] for i in range(3)]
    f = stage.net_thrust(stage.curve.factor(t - t_ign), rt, p) / m
    return tuple(a[i] + f * u[i] for i in range(3))


@settings(max_examples=200)
@given(alt=st.floats(0.0, 90_000.0), speed=st.floats(0.0, 3000.0),
       t=st.floats(0.0, 9.0), rt=st.floats(0.1, 1.0), engine=st.sampled_from(["moon2", "exit-area"]),
       j2=st.booleans())
def test_the_acceleration_is_the_models(alt, speed, t, rt, engine, j2):
    stage = StageSpec(wet_kg=20.0, dry_kg=5.0, thrust_n=2000.0, delay_s=1.0, isp_s=250.0,
                      exit_area_m2=6.5e-4, cd=0.3, reference_area_m2=0.0177, curve=CURVE,
                      engine=engine)
    r = R + alt
    s = (r * 0.6, r * 0.8, 0.0, -speed * 0.8, speed * 0.6, 0.1 * speed)
    u = (0.6, 0.8, 0.0)
    seg = Segment(TABLE, GM, R, W, AXIS, j2)
    kp, loss = stage.pressure_terms(rt)
    seg.set(stage.cd * stage.reference_area_m2, 0.0, 18.0, True, flow=rt * stage.mass_flow,
            thrust=rt * stage.thrust_n, kp=kp, loss=loss, u=u, curve=CURVE, t_ign=0.0)
    got = seg.acc(t, s)
    want = _reference_acc(t, s, stage, rt, u, 18.0, 0.0, 0.0, j2)
    for g, w in zip(got, want):
        assert g == pytest.approx(w, rel=1e-13, abs=1e-12)


def _kepler(t, a_m, gm):
    """A circular orbit of radius a in the XY plane (the analytic solution)."""
    n = math.sqrt(gm / a_m ** 3)
    return (a_m * math.cos(n * t), a_m * math.sin(n * t), 0.0,
            -a_m * n * math.sin(n * t), a_m * n * math.cos(n * t), 0.0)


def test_rk4_is_fourth_order_on_keplers_problem():
    vacuum = atmosphere.vacuum_table()
    seg = Segment(vacuum, GM, R, 0.0, AXIS, False)
    seg.set(0.0, 0.0, 1.0, False)
    a_m = R + 400e3
    errors = []
    for h in (20.0, 10.0):
        s, t = _kepler(0.0, a_m, GM), 0.0
        for _ in range(int(2000.0 / h)):
            s = seg.rk4(t, s, h)
            t += h
        exact = _kepler(t, a_m, GM)
        errors.append(math.dist(s[:3], exact[:3]))
    assert errors[1] < 0.1                       # metres after a third of an orbit
    assert 14.0 < errors[0] / errors[1] < 18.0   # 2^4


def test_a_simulator_copies_with_an_integrator_of_its_own():
    mission = load_mission(REPO / "missions" / "wikilauncher.toml")
    sim = fly(mission, max_steps=600)
    twin = copy.deepcopy(sim)
    assert twin._integrator is not sim._integrator
    for _ in range(50):                 # interleaved: neither disturbs the other
        sim.step()
        twin.step()
    assert twin.state_row() == sim.state_row()


def test_a_missing_library_says_how_to_build_it(tmp_path):
    code = ("from moonloop.models.pointmass import library\n"
            "try:\n    library()\nexcept Exception as e:\n    print(type(e).__name__, e)\n")
    env = {**os.environ, "MOONLOOP_SIM_LIBRARY": str(tmp_path / "nowhere.so")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=60).stdout
    assert "SimLibraryError" in out and "make inprocess" in out and "nowhere.so" in out


"""The compiled rigid body (sim/rigidbody.c) against a second implementation:
the numpy equations of dynamics.derivative, with the model layer's gravity,
air table, engine model and mass properties, summed by hand; and its
handling of bad input."""
from __future__ import annotations

import math

import numpy as np
import pytest

from moonloop.models import gravity
from moonloop.signals import ActuatorReadback
from moonloop.sim import dynamics, integrate, quaternion, rigidbody, state
from moonloop.sim.effectors import aero, engine, nozzles
from moonloop.sim.launcher import RigidLauncher
from moonloop.sim.world import Truth, World


def _reference_derivative(sim: RigidLauncher, t: float, y: np.ndarray) -> np.ndarray:
    """dy/dt from the Python model layer: every term written again."""
    r, v, w = y[state.R], y[state.V], y[state.W]
    rotation = quaternion.to_matrix(y[state.Q])
    active = sim._active
    grain = float(y[state.PROPELLANT + active]) if active < sim._n_stages else 0.0
    props = sim._linear.at(max(grain, 0.0))
    g = np.array(gravity.point_mass(*r, sim._gm_dyn))
    if sim.mission.j2 and sim.mission.gravity:
        g = g + np.array(gravity.j2(*r, tuple(sim._axis), sim._gm, sim._radius))
    rho, p = sim._air(float(np.linalg.norm(r)) - sim._radius)
    air = v - sim._w_earth * np.cross(sim._axis, r)
    truth, world = Truth(r, v, rotation, w, props), World(rho, p, air, g)
    force, torque, flow = np.zeros(3), np.zeros(3), 0.0
    if sim._burning() and grain > 0.0:
        out = engine.thrust(sim._veh.stages[active], t - sim._ignition_t, sim._rt, p)
        flow = out.flow_kg_s
        f, tau = engine.force_torque(truth, world, engine.EngineCommand(
            out.thrust_n, sim._stage_bases[active], sim._tilts[active]))
        force, torque = force + f, torque + tau
    n = sim.settings.nozzles
    if n is not None and active < n.stage and sim._any_open:
        f, tau = nozzles.force_torque(truth, world, nozzles.NozzleCommand(
            tuple(sim._step_openings), sim._feed_pa()), n.geometry, n.gas)
        force, torque = force + f, torque + tau
    if rho > 0.0:
        f, tau = aero.force_torque(truth, world, sim._aero_now)
        force, torque = force + f, torque + tau
    rate = np.zeros(sim._n_stages)
    if active < sim._n_stages:
        rate[active] = -flow
    return dynamics.derivative(y, g, force, torque, props.mass, props.inertia, rate)


def _in_flight(mission, seconds: float) -> RigidLauncher:
    """The launcher `seconds` into its flight on the guidance law, nozzles 0
    and 1 commanded open (the valves partly open by then)."""
    from moonloop import guidance
    sim = RigidLauncher(mission, end_time=seconds + 1.0)
    box = guidance.Guidance(mission.init).command
    sim.apply(box(sim.data()))
    for _ in range(int(seconds / sim.physics_dt) + 20):
        if sim.finished or sim.t >= seconds - 1e-9:
            break
        sim.sense()
        sim.actuate(ActuatorReadback(sim.t, (2000.0, 1700.0, 1000.0, 1000.0)))
        if sim.advance():
            sim.apply(box(sim.data()))
    assert not sim.finished and sim.t >= seconds - 1e-9
    return sim


@pytest.mark.parametrize("seconds", [0.5, 3.0, 6.0])
def test_compiled_derivative_is_the_model_layers_sum(wikilauncher, seconds):
    # On the pad (engine start), in the air with the engine and two valves
    # open, and later: the C sum against the Python one, term for term.
    sim = _in_flight(wikilauncher, seconds)
    sim._command_to_body()
    y = sim._y.copy()
    rng = np.random.default_rng(3)
    y[state.W] += rng.normal(0.0, 0.2, 3)           # turning: Euler's terms count
    a = sim._body.derivative(sim.t, y)
    b = _reference_derivative(sim, sim.t, y)
    scale = np.maximum(np.abs(b), 1e-9)
    assert np.max(np.abs(a - b) / scale) < 1e-11, (a, b)
    # What the sum was made of: the stack's mass properties of that instant
    # (linear in the grain), gravity and the air.
    e = sim._body.evaluate(sim.t, y)
    props = sim._linear.at(max(float(y[state.PROPELLANT]), 0.0))
    assert e.mass == pytest.approx(props.mass, rel=1e-14)
    np.testing.assert_allclose(e.centre_of_mass, props.centre_of_mass, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(e.inertia, props.inertia, rtol=1e-12, atol=1e-14)
    rho, p = sim._air(float(np.linalg.norm(y[state.R])) - sim._radius)
    assert (e.density, e.pressure) == pytest.approx((rho, p), rel=1e-13)
    np.testing.assert_allclose(e.gravity, gravity.point_mass(*y[state.R], sim._gm_dyn),
                               rtol=1e-14)
    # Every term is in play: the engine burns, a valve is open, there is air.
    assert sim._burning() and sim._any_open and b[state.PROPELLANT] < 0.0
    assert sim._air(sim._alt())[0] > 0.0


def test_compiled_derivative_with_full_tensor_and_torque_matches_numpy():
    rng = np.random.default_rng(11)
    turn = quaternion.to_matrix(quaternion.about_axis(np.array([0.2, -1.0, 0.4]), 1.1))
    inertia = turn @ np.diag([0.7, 1.9, 2.6]) @ turn.T
    torque = np.array([0.3, -0.1, 0.25])
    f = dynamics.free_body(inertia, torque, mass=4.0)
    for _ in range(20):
        q = rng.normal(size=4)
        y = state.make(rng.normal(size=3), rng.normal(size=3), q / np.linalg.norm(q),
                       rng.normal(size=3), [1.0, 2.0])
        expected = dynamics.derivative(y, np.zeros(3), np.zeros(3), torque, 4.0, inertia,
                                       np.zeros(2))
        np.testing.assert_allclose(f(0.0, y), expected, rtol=1e-13, atol=1e-15)


def test_compiled_rk4_step_is_the_classical_step_on_its_derivative():
    # integrate.rk4_step's Python loop over the compiled derivative gives the
    # compiled step's numbers.
    inertia = np.diag([1.0, 2.0, 3.0])
    f = dynamics.free_body(inertia, np.array([0.1, 0.0, -0.2]))
    y = state.make(np.zeros(3), np.zeros(3), (1.0, 0.0, 0.0, 0.0), [0.4, -0.3, 0.9], [])
    plain = lambda t, yy: f(t, yy)                                          # noqa: E731
    for _ in range(50):
        a, b = integrate.rk4_step(f, 0.0, y, 0.02), integrate.rk4_step(plain, 0.0, y, 0.02)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-15)
        y = a
    assert abs(float(np.linalg.norm(y[state.Q])) - 1.0) < 1e-15


def test_bad_input_is_refused_with_the_reason():
    with pytest.raises(ValueError, match="propellant masses"):
        rigidbody.Body(rigidbody.MAX_PROPELLANT + 1)
    body = rigidbody.Body(2)
    with pytest.raises(ValueError, match="15 values"):
        body.rk4(0.0, np.zeros(14), 0.01)
    with pytest.raises(ValueError, match="mass"):
        body.set_stack(math.nan, np.zeros(3), np.eye(3), np.zeros(3), np.zeros((3, 3)), 0)
    with pytest.raises(ValueError, match="3x3"):
        dynamics.free_body(np.eye(2))
    with pytest.raises(ValueError, match="steps"):
        body.propagate(0.0, np.zeros(15), 0.01, -1)


def test_engine_thrust_is_along_the_axis_at_the_nozzle_exit():
    # Hand-checked: 100 N along z_b at the station 0.2 m, centre of mass at
    # (0.01, 0, 0.8): torque = (r - c) x F = (-0.01, 0, -0.6) x (0, 0, 100).
    f, tau = rigidbody.engine_force_torque(100.0, (0.0, 0.0, 1.0), 0.2, (0.01, 0.0, 0.8))
    np.testing.assert_allclose(f, [0.0, 0.0, 100.0])
    np.testing.assert_allclose(tau, [0.0, 1.0, 0.0], atol=1e-15)


def test_a_launcher_copies_with_a_body_of_its_own(wikilauncher):
    import copy
    sim = _in_flight(wikilauncher, 3.0)
    twin = copy.deepcopy(sim)
    assert twin._body is not sim._body
    for _ in range(60):                 # interleaved: neither disturbs the other
        for s in (sim, twin):
            s.sense()
            s.actuate(ActuatorReadback(s.t, (1000.0, 1000.0, 2000.0, 1000.0)))
            s.advance()
    assert twin.state_row() == sim.state_row()
    assert np.array_equal(twin._y, sim._y) and sim.t > 3.2

"""Effectors against hand computations and the reference trace."""
from __future__ import annotations

import math

import numpy as np
import pytest

from moonloop import constants as C
from moonloop.models.vehicle import StageSpec, moon2_ramp
from moonloop.sim.effectors import aero, engine, nozzles
from moonloop.sim.effectors.servo import Servo, ServoSpec, opening_of_pulse
from moonloop.sim.massprops import MassProperties
from moonloop.sim.world import P0_PA, Truth, World

GEOMETRY = nozzles.NozzleGeometry(radius_m=0.04, station_m=1.40, cant_deg=10.0)
GAS = nozzles.NozzleGas(0.002, 0.0, 1.4, 1074.0)


def _truth(cm_station: float, w=(0.0, 0.0, 0.0)) -> Truth:
    props = MassProperties(10.0, np.array([0.0, 0.0, cm_station]), np.eye(3))
    return Truth(np.zeros(3), np.zeros(3), np.eye(3), np.array(w, float), props)


def _vacuum(air=(0.0, 0.0, 0.0), density=0.0) -> World:
    return World(density, 0.0, np.array(air, float), np.zeros(3))


def _hand_torque(k: int, force: float, cm_station: float) -> tuple[float, float, float]:
    """tau = r x F written out: r = (r_n cos phi, r_n sin phi, z_n - z_cm);
    the jet leaves outwards, so the force on the vehicle points inwards,
    canted: F = force (-cos c cos phi - s sin c sin phi,
    -cos c sin phi + s sin c cos phi, 0), s = +1 for even nozzles."""
    c, phi = math.radians(10.0), k * math.pi / 2
    s = 1.0 if k % 2 == 0 else -1.0
    rx, ry, rz = 0.04 * math.cos(phi), 0.04 * math.sin(phi), 1.40 - cm_station
    fx = force * (-math.cos(c) * math.cos(phi) - s * math.sin(c) * math.sin(phi))
    fy = force * (-math.cos(c) * math.sin(phi) + s * math.sin(c) * math.cos(phi))
    return (ry * 0.0 - rz * fy, rz * fx - rx * 0.0, rx * fy - ry * fx)


@pytest.mark.parametrize("cm_station", [1.21, 0.58])     # stage 2 alone, the full stack
@pytest.mark.parametrize("k", range(4))
def test_nozzle_torque_is_r_cross_f(k, cm_station):
    feed = 1.0e6
    full = GAS.thrust(feed, 0.0)
    assert math.isclose(full, 1.4 * feed * math.pi * 0.002 ** 2 / 4, rel_tol=1e-14)
    openings = [0.0] * 4
    openings[k] = 1.0
    force, torque = nozzles.force_torque(_truth(cm_station), _vacuum(),
                                         nozzles.NozzleCommand(tuple(openings), feed), GEOMETRY, GAS)
    np.testing.assert_allclose(torque, _hand_torque(k, full, cm_station), atol=1e-12)
    assert math.isclose(float(np.linalg.norm(force)), full, rel_tol=1e-12)


def test_nozzle_torque_signs_follow_the_contract():
    # docs/physical-loop.md: with the nozzles ahead of the centre of mass
    # (both before and after separation), nozzle 0 pitches -y, 2 +y, 1 +x,
    # 3 -x; even nozzles roll +z, odd -z. The same signs in both phases.
    for cm in (1.21, 0.58):
        rows = nozzles.valve_torques(GEOMETRY, np.array([0.0, 0.0, cm]), 10.0)
        main = [(1, -1), (0, +1), (1, +1), (0, -1)]
        for k, (axis, sign) in enumerate(main):
            assert np.sign(rows[k][axis]) == sign
            assert np.sign(rows[k][2]) == (1 if k % 2 == 0 else -1)
    # Alternating a pair (0 and 2) cancels the pitch and keeps the roll.
    pair = rows[0] + rows[2]
    assert abs(pair[1]) < 1e-12 and pair[2] > 0


def test_servo_pulse_mapping():
    assert opening_of_pulse(1000) == 0.0 and opening_of_pulse(2000) == 1.0
    assert opening_of_pulse(1250) == 0.25
    assert opening_of_pulse(800) == 0.0 and opening_of_pulse(2300) == 1.0
    assert opening_of_pulse(float("nan")) == 0.0


def test_servo_dead_time_and_rate_limit():
    spec = ServoSpec(dead_time_s=0.02, rate_per_s=8.0)
    servo = Servo(spec)
    servo.command(0.0, 2000.0)                    # open fully at t = 0
    dt, t, trace = 0.001, 0.0, []
    for _ in range(300):
        trace.append((t + dt, servo.advance(t, dt)))
        t += dt
    for when, opening in trace:
        expected = min(1.0, max(0.0, (when - 0.02) * 8.0))
        assert abs(opening - expected) < 1e-9, (when, opening)
    # Never faster than the rate limit, whatever the step.
    steps = np.diff([0.0] + [o for _, o in trace])
    assert np.all(steps <= 8.0 * dt + 1e-12)
    # A close command 0.1 s later acts 0.02 s after it, at the same rate.
    servo.command(0.3, 1000.0)
    assert servo.advance(0.3, 0.02) == 1.0
    assert abs(servo.advance(0.32, 0.05) - 0.6) < 1e-12


def test_servo_commands_given_after_a_step_shorter_than_the_dead_time_act_the_same():
    """The runner may integrate a physics step before it has the box's
    pulses for it (runner.Runner._plant_loop): with a 20 ms dead time a
    command given at t cannot move the valve before t + 20 ms, so commanding
    after advance(t, 5 ms) must give exactly what commanding before does."""
    spec = ServoSpec(dead_time_s=0.02, rate_per_s=8.0)
    rng = np.random.default_rng(7)
    pulses = rng.choice([1000.0, 1000.0, 1500.0, 2000.0], size=400)  # repeats included
    before, after, trace_b, trace_a = Servo(spec), Servo(spec), [], []
    dt = 0.005
    assert before.lags(dt) and not before.lags(0.02) and not before.lags(0.03)
    for k, pulse in enumerate(pulses):
        t = k * dt
        before.command(t, pulse)
        trace_b.append(before.advance(t, dt))
        trace_a.append(after.advance(t, dt))
        after.command(t, pulse)
    assert trace_a == trace_b
    # The valve did move: the comparison is not between two closed valves.
    assert max(trace_b) > 0.5 and min(trace_b[20:]) < max(trace_b) - 0.3


def test_a_repeated_servo_command_is_ignored_even_once_it_has_acted():
    servo = Servo(ServoSpec(dead_time_s=0.02, rate_per_s=8.0))
    servo.command(0.0, 2000.0)
    assert servo.advance(0.0, 0.5) == 1.0         # acted, nothing pending
    servo.command(0.5, 2000.0)                    # the same pulse again
    assert servo.advance(0.5, 0.05) == 1.0
    servo.command(0.55, 1000.0)                   # a change still acts after the dead time
    assert servo.advance(0.55, 0.02) == 1.0
    assert abs(servo.advance(0.57, 0.05) - 0.6) < 1e-12


# ---- Moon2.0's engine start: the reference trace's figures -----------------------------
STAGE1 = StageSpec(31.212, 3.1212, 567.151258333333, 121.0, isp_s=260.0, engine="moon2",
                   curve=moon2_ramp())
TIME_STEP = 0.05


def _trace_thrust(t: float) -> float:
    """The recorded F: 239.2915 N/s x (T - TimeStep/2)."""
    return 239.2915 * (t - TIME_STEP / 2)


def test_moon2_engine_against_the_reference_figures():
    # Moon2.0 reports the mean over the step just flown: for a linear ramp,
    # the value at mid-step.
    # The ramp's rate comes from the recorded flow (and mass): 0.46897 of the
    # full flow per second. The trace's F / Te is 2293.92 m/s, 0.036 % below
    # the 0.9 x 260 s x g0 = 2294.76 m/s the model has, so F agrees to that
    # 0.036 % (the bound: 0.04 %) and Te to the trace's digits.
    f = lambda tau: engine.thrust(STAGE1, tau, 1.0, P0_PA)              # noqa: E731
    for k in range(1, 21):
        t = k * TIME_STEP
        out = f(t - TIME_STEP / 2)
        assert math.isclose(out.thrust_n, _trace_thrust(t), rel_tol=4e-4), t
        assert math.isclose(out.thrust_n / out.flow_kg_s, 0.9 * 260.0 * C.G0, rel_tol=1e-12)
        assert math.isclose(out.flow_kg_s, _trace_thrust(t) / 2293.92, rel_tol=1e-4)
    assert math.isclose(f(0.025).flow_kg_s, 0.0026079, rel_tol=1e-4)
    assert math.isclose(f(0.975).flow_kg_s, 0.1017075, rel_tol=1e-4)
    # Before ignition Te is the full-thrust flow; in vacuum the full thrust.
    assert abs(STAGE1.mass_flow - 0.222436) < 1e-6
    full = engine.thrust(STAGE1, 10.0, 1.0, 0.0)
    assert math.isclose(full.thrust_n, STAGE1.thrust_n, rel_tol=1e-12)


def test_moon2_engine_mass_matches_the_trace():
    # M(T) = M(0) - integral of the flow: 34.699870 at 0.05 s, 34.647842 at
    # 1.0 s, i.e. 0.000130 and 0.052158 kg burnt.
    def burnt(t: float, n: int = 2000) -> float:
        taus = (np.arange(n) + 0.5) * t / n
        return sum(engine.thrust(STAGE1, x, 1.0, P0_PA).flow_kg_s for x in taus) * t / n
    assert math.isclose(burnt(0.05), 34.7 - 34.699870, rel_tol=4e-3)     # 2 digits given
    assert math.isclose(burnt(1.0), 34.7 - 34.647842, rel_tol=5e-5)


def test_engine_misalignment_tilts_the_thrust_and_makes_a_torque():
    truth = _truth(0.6)
    cmd = engine.EngineCommand(500.0, 0.0, (0.0, math.radians(1.0)))
    force, torque = engine.force_torque(truth, _vacuum(), cmd)
    assert math.isclose(force[0], 500.0 * math.sin(math.radians(1.0)), rel_tol=1e-12)
    # Exit 0.6 m behind the centre of mass, force along +x: tau_y = -0.6 F_x.
    assert math.isclose(torque[1], -0.6 * force[0], rel_tol=1e-12)
    aligned = engine.EngineCommand(500.0, 0.0)
    f0, t0 = engine.force_torque(truth, _vacuum(), aligned)
    np.testing.assert_allclose(f0, [0, 0, 500.0]) and np.testing.assert_allclose(t0, 0.0, atol=1e-15)


def test_aero_normal_force_ahead_of_the_centre_of_mass_destabilises():
    spec = aero.AeroSpec(0.3, 0.01767, 2.0, 1.4, 0.0, 0.15)
    alpha = math.radians(2.0)
    air = (300.0 * math.sin(alpha), 0.0, 300.0 * math.cos(alpha))   # flying nose-up-left of the flow
    world = _vacuum(air, density=1.0)
    force, torque = aero.force_torque(_truth(0.6), world, spec)
    q = 0.5 * 1.0 * 300.0 ** 2
    n = q * 0.01767 * 2.0 * math.sin(alpha)
    assert math.isclose(force[0], -n - q * 0.01767 * 0.3 * math.sin(alpha), rel_tol=1e-12)
    # tau_y = (z_cp - z_cm) x N = 0.8 (-n): turns z_b towards -x, away from the flow.
    assert math.isclose(torque[1], 0.8 * -n, rel_tol=1e-12)
    assert aero.angle_of_attack(np.array(air)) == pytest.approx(alpha, rel=1e-12)


def test_aero_pitch_damping_opposes_the_rate():
    spec = aero.AeroSpec(0.0, 0.01, 0.0, 1.0, -10.0, 0.1)
    world = _vacuum((0.0, 0.0, 200.0), density=1.0)
    _, torque = aero.force_torque(_truth(0.6, w=(0.3, -0.2, 5.0)), world, spec)
    expected = 0.5 * 200.0 ** 2 * 0.01 * 0.1 * -10.0 * 0.1 / (2 * 200.0)
    np.testing.assert_allclose(torque, [expected * 0.3, expected * -0.2, 0.0], rtol=1e-12)

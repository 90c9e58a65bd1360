"""Rigid-body dynamics: the state derivative from the forces and torques.

What flies is compiled: sim/rigidbody.c (rigidbody.py) sums the effectors
and integrates the equations below for the rigid launcher and for the
analytic free body (`free_body`). `derivative` here is the same equations in
numpy, off every per-step path: the satellite's cross-check
(satellite.derivative_reference) and the second implementation the compiled
one is tested against (tests/host/test_sim_dynamics.py).

Translation (simulator frame): dv/dt = g(r) + R F_body / m, with F_body the
sum of the effectors' forces (everything but gravity).

Rotation (body axes, about the current centre of mass): Euler's equations
with the full inertia tensor, I dw/dt = tau - w x (I w).

The inertia's rate of change: as propellant burns, I and the centre of mass
move. The variable-mass equations add -dI/dt w and the jet-damping moment
(mass flow times the squared distance from the centre of mass to the
nozzle exit). Both are omitted: I(t) and the centre of mass are taken at
each evaluation as for a rigid body of that instant (quasi-rigid). For the
WikiLauncher the two terms together are a damping of order mdot L^2 / I
~ 0.2 kg/s x (0.6 m)^2 / 3.9 kg m^2 ~ 0.02 1/s: they slow the rates, so
leaving them out is the pessimistic side for attitude control.
"""
from __future__ import annotations

import math

import numpy as np

from . import quaternion, rigidbody, state, vec


def translational(gravity: np.ndarray, force_body: np.ndarray, rotation: np.ndarray,
                  mass: float) -> np.ndarray:
    """dv/dt (simulator frame): gravity plus the body force turned into the
    simulator frame, over the mass."""
    return gravity + rotation @ force_body / mass


def rotational(w: np.ndarray, torque_body: np.ndarray, inertia: np.ndarray) -> np.ndarray:
    """dw/dt (body axes): I^-1 (tau - w x I w)."""
    return solve3(inertia, torque_body - vec.cross(w, inertia @ w))


def solve3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with a x = b for a 3x3 (Cramer's rule: a tenth of np.linalg.solve's
    overhead on this size; an inertia tensor is well conditioned)."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a.tolist()
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    c00, c01, c02 = a11 * a22 - a12 * a21, a02 * a21 - a01 * a22, a01 * a12 - a02 * a11
    c10, c11, c12 = a12 * a20 - a10 * a22, a00 * a22 - a02 * a20, a02 * a10 - a00 * a12
    c20, c21, c22 = a10 * a21 - a11 * a20, a01 * a20 - a00 * a21, a00 * a11 - a01 * a10
    det = a00 * c00 + a01 * c10 + a02 * c20
    return np.array([c00 * b0 + c01 * b1 + c02 * b2, c10 * b0 + c11 * b1 + c12 * b2,
                     c20 * b0 + c21 * b1 + c22 * b2]) / det


def derivative(y: np.ndarray, gravity: np.ndarray, force_body: np.ndarray,
               torque_body: np.ndarray, mass: float, inertia: np.ndarray,
               propellant_rate: np.ndarray, rotation: np.ndarray | None = None) -> np.ndarray:
    """The whole state's derivative, given what the environment and the
    effectors give at (t, y) (`rotation`: R of y's quaternion, if known)."""
    q, w = y[state.Q], y[state.W]
    if rotation is None:
        rotation = quaternion.to_matrix(q)
    dy = np.empty_like(y)
    dy[state.R] = y[state.V]
    dy[state.V] = translational(gravity, force_body, rotation, mass)
    # dq/dt = q (0, w) / 2 and Euler's equations, written out in floats
    # (the same as quaternion.rate and rotational, at a fraction of the cost).
    qw, qx, qy, qz = q.tolist()
    wx, wy, wz = w.tolist()
    dy[6] = 0.5 * (-qx * wx - qy * wy - qz * wz)
    dy[7] = 0.5 * (qw * wx + qy * wz - qz * wy)
    dy[8] = 0.5 * (qw * wy - qx * wz + qz * wx)
    dy[9] = 0.5 * (qw * wz + qx * wy - qy * wx)
    (i00, i01, i02), (i10, i11, i12), (i20, i21, i22) = inertia.tolist()
    hx = i00 * wx + i01 * wy + i02 * wz
    hy = i10 * wx + i11 * wy + i12 * wz
    hz = i20 * wx + i21 * wy + i22 * wz
    tx, ty, tz = torque_body.tolist()
    dy[state.W] = solve3(inertia, np.array([tx - (wy * hz - wz * hy), ty - (wz * hx - wx * hz),
                                            tz - (wx * hy - wy * hx)]))
    dy[state.PROPELLANT:] = propellant_rate
    return dy


class FreeBody:
    """A body in free space with constant inertia and an optional constant
    body torque (the analytic tests), on the compiled rigid body: call it
    for dy/dt; integrate.rk4_step and propagate use its `rk4` and
    `propagate` (sim/rigidbody.c), as the launcher does."""

    def __init__(self, inertia: np.ndarray, torque_body: np.ndarray | None = None,
                 mass: float = 1.0) -> None:
        inertia = np.asarray(inertia, float)
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
            raise ValueError(f"inertia must be a finite 3x3 tensor, got shape {inertia.shape}")
        if not (math.isfinite(mass) and mass > 0.0):
            raise ValueError(f"mass must be > 0, not {mass}")
        self.inertia = inertia
        self.torque = np.zeros(3) if torque_body is None else np.asarray(torque_body, float)
        self.mass = float(mass)
        self._bodies: dict[int, rigidbody.Body] = {}

    def _body(self, y: np.ndarray) -> rigidbody.Body:
        n_prop = len(y) - state.PROPELLANT
        body = self._bodies.get(n_prop)
        if body is None:
            # Centre of mass at the origin: the tensor about it is the inertia.
            body = rigidbody.Body(n_prop)
            body.set_planet(0.0, 1.0, 0.0, (0.0, 0.0, 1.0))
            body.set_stack(self.mass, np.zeros(3), self.inertia, np.zeros(3), np.zeros((3, 3)), -1)
            body.set_torque(self.torque)
            self._bodies[n_prop] = body
        return body

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        return self._body(y).derivative(t, np.asarray(y, float))

    def rk4(self, t: float, y: np.ndarray, h: float) -> np.ndarray:
        return self._body(y).rk4(t, np.asarray(y, float), h)

    def propagate(self, t0: float, y: np.ndarray, h: float, steps: int) -> np.ndarray:
        return self._body(y).propagate(t0, np.asarray(y, float), h, steps)


def free_body(inertia: np.ndarray, torque_body: np.ndarray | None = None,
              mass: float = 1.0) -> FreeBody:
    """The derivative of a body in free space with constant inertia and an
    optional constant body torque (the analytic tests): compiled."""
    return FreeBody(inertia, torque_body, mass)


def angular_momentum_inertial(y: np.ndarray, inertia: np.ndarray) -> np.ndarray:
    """H = R I w, in the simulator frame."""
    return quaternion.to_matrix(y[state.Q]) @ (inertia @ y[state.W])


def rotational_energy(y: np.ndarray, inertia: np.ndarray) -> float:
    w = y[state.W]
    return 0.5 * float(w @ inertia @ w)

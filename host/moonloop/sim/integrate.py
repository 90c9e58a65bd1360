"""One fixed-step RK4 over the whole state array, the quaternion
renormalised after each step (RK4 keeps |q| = 1 only to its truncation
error; renormalising stops the drift from accumulating).

A derivative with its own `rk4` (and `propagate`) step is compiled
(dynamics.FreeBody: sim/rigidbody.c, the same step written in C) and is
stepped by it; any other callable (the satellite's) by the loop here."""
from __future__ import annotations

from typing import Callable

import numpy as np

from . import state

Derivative = Callable[[float, np.ndarray], np.ndarray]


def rk4_step(f: Derivative, t: float, y: np.ndarray, h: float) -> np.ndarray:
    """y(t + h) by the classical fourth-order Runge-Kutta step."""
    compiled = getattr(f, "rk4", None)
    if compiled is not None:
        return compiled(t, y, h)
    k1 = f(t, y)
    k2 = f(t + 0.5 * h, y + 0.5 * h * k1)
    k3 = f(t + 0.5 * h, y + 0.5 * h * k2)
    k4 = f(t + h, y + h * k3)
    return state.normalised(y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4))


def propagate(f: Derivative, t0: float, y0: np.ndarray, h: float, steps: int) -> np.ndarray:
    """`steps` RK4 steps of h from (t0, y0); the final state."""
    compiled = getattr(f, "propagate", None)
    if compiled is not None:
        return compiled(t0, y0, h, steps)
    y = y0
    for i in range(steps):
        y = rk4_step(f, t0 + i * h, y, h)
    return y

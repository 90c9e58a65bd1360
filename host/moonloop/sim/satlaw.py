"""A Python reference of the satellite's detumbling laws: the "second
implementation" of the firmware's law (firmware/src/control/law_satellite.c
is the first), for the tests and the in-process runs.

Cross-product law (no magnetometer; B from a field model rotated into the
body): m = k (w x B) / |B|^2. Its torque is
    tau = m x B = k ((w x B) x B) / |B|^2 = -k (w - (w . b) b) = -k w_perp,
b = B / |B|: it removes the rate across the field at the rate k / I and
leaves the rate along it. With coils on X and Z only, the Y component of m
is dropped (it is zero when w is along Y and B across it: the closed-form
case the tests use, w_y(t) = w_y(0) exp(-k t / I_yy)).

B-dot (a magnetometer): m = -k_b dB/dt / |B|, dB/dt the body-frame
derivative of the measured field, which in a slowly changing field is
-w x B: the same damping, from two samples.

Duty = m / the full-duty dipole, clipped to -1..1 per coil.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import quaternion, vec

COIL_DIPOLE_A_M2 = 0.02            # each coil pair at full duty (the thesis)


def cross_product_dipole(w_body: np.ndarray, b_body: np.ndarray, gain: float) -> np.ndarray:
    """m = k (w x B) / |B|^2 (A m^2, body axes)."""
    b2 = float(np.dot(b_body, b_body))
    if not b2 > 0.0:
        return np.zeros(3)
    return gain * vec.cross(w_body, b_body) / b2


def duty_of(m_body: np.ndarray, dipole_a_m2: float = COIL_DIPOLE_A_M2) -> tuple[float, float]:
    """The X and Z coil duties for a dipole (its Y part cannot be made)."""
    cx = max(-1.0, min(1.0, float(m_body[0]) / dipole_a_m2))
    cz = max(-1.0, min(1.0, float(m_body[2]) / dipole_a_m2))
    return cx, cz


# The firmware's gain (law_satellite.h): k = Iyy / 20 s, a 20 s time constant
# across the field about Y, k h / Izz = 1.03 on the minor axis at a 1 s step.
DEFAULT_GAIN_N_M_S = 8.865e-7


@dataclass
class CrossProductLaw:
    """The cross-product law on a body field; gain k in N m s."""
    gain: float = DEFAULT_GAIN_N_M_S
    dipole_a_m2: float = COIL_DIPOLE_A_M2

    def duty(self, w_body: np.ndarray, b_body: np.ndarray) -> tuple[float, float]:
        return duty_of(cross_product_dipole(np.asarray(w_body, float),
                                            np.asarray(b_body, float), self.gain),
                       self.dipole_a_m2)


@dataclass
class BdotLaw:
    """B-dot on successive magnetometer samples; gain in N m s (as k above)."""
    gain: float = DEFAULT_GAIN_N_M_S
    dipole_a_m2: float = COIL_DIPOLE_A_M2
    _last: np.ndarray | None = None
    _last_t: float = 0.0

    def duty(self, t: float, b_body: np.ndarray) -> tuple[float, float]:
        b = np.asarray(b_body, float)
        if self._last is None or t <= self._last_t:
            self._last, self._last_t = b, t
            return 0.0, 0.0
        bdot = (b - self._last) / (t - self._last_t)
        self._last, self._last_t = b, t
        n = float(np.linalg.norm(b))
        if not n > 0:
            return 0.0, 0.0
        # -w x B ~ dB/dt: m = -k dB/dt / |B|^2 is the cross-product law's m
        return duty_of(-self.gain * bdot / (n * n), self.dipole_a_m2)


# How long the firmware trusts a gyro-only attitude (law_satellite.h,
# SAT_DRIFT_*): a bound on its error grows at the residual bias (0.1 deg/s
# per axis, as a norm) plus the scale error (2 % per axis, as a norm) times
# |w|; past 60 deg the model's field is no longer used (the coils off).
DRIFT_BIAS_RAD_S = math.radians(0.1) * math.sqrt(3.0)
DRIFT_SCALE = 0.02 * math.sqrt(3.0)
DRIFT_MAX_RAD = math.radians(60.0)


@dataclass
class GyroFieldModelBox:
    """The firmware's structure without a magnetometer: the attitude
    propagated from the gyro (from a known start), the field from a model
    at DATA's position and time turned into the body, the cross-product law
    on them, for as long as the bound on the attitude's error stays under
    `drift_max_rad` (math.inf: trusted for ever). `field_sim_T` is the model
    field in the simulator frame."""
    q: np.ndarray
    law: CrossProductLaw = field(default_factory=CrossProductLaw)
    field_sim_T: np.ndarray = field(default_factory=lambda: np.zeros(3))
    drift_bias_rad_s: float = DRIFT_BIAS_RAD_S
    drift_scale: float = DRIFT_SCALE
    drift_max_rad: float = DRIFT_MAX_RAD
    drift_rad: float = 0.0

    def propagate(self, w_body: np.ndarray, h: float) -> None:
        w = np.asarray(w_body, float)
        n = float(np.linalg.norm(w))
        if n * h > 0.0:
            self.q = quaternion.multiply(self.q, quaternion.about_axis(w / n, n * h))
            self.q = self.q / float(np.linalg.norm(self.q))
        if h > 0.0:
            self.drift_rad += (self.drift_bias_rad_s + self.drift_scale * n) * h

    @property
    def trusted(self) -> bool:
        return self.drift_rad < self.drift_max_rad

    def duty(self, w_body: np.ndarray) -> tuple[float, float]:
        if not self.trusted:
            return 0.0, 0.0
        b_body = quaternion.to_matrix(self.q).T @ self.field_sim_T
        return self.law.duty(w_body, b_body)


def exponential_rate(w0: float, gain: float, inertia: float, t: float) -> float:
    """The closed form of the cross-product law about a principal axis
    across a constant field: w(t) = w0 exp(-k t / I)."""
    return w0 * math.exp(-gain * t / inertia)

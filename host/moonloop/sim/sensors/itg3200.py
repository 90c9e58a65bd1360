"""The InvenSense ITG-3200 gyro, as the firmware configures it
(firmware/src/drivers/itg3200.h: FS_SEL 3, DLPF_CFG 3 = 42 Hz low-pass with
the 1 kHz internal sample rate, SMPLRT_DIV 0: a new sample every 1 ms).

Figures from the ITG-3200 Product Specification PS-ITG-3200A-00-01.4,
section 3.1 (gyroscope specifications, typical, 25 C):
- sensitivity 14.375 LSB per deg/s, full scale +-2000 deg/s (FS_SEL 3);
- initial sensitivity tolerance +-6 %;
- initial zero-rate output (ZRO) tolerance +-40 deg/s;
- rate noise spectral density 0.03 deg/s/sqrt(Hz) (total RMS 0.38 deg/s in
  a 100 Hz band: 0.03 x sqrt(100 x pi/2), so a one-sided density).
The datasheet gives no bias random walk; the default is an assumption
(0.005 deg/s/sqrt(s)), a mission setting.

The tolerances are read as 3-sigma bounds of a population: each run draws
its part's scale-factor error and turn-on bias from N(0, tol/3).

Noise: white at the one-sided density n, sampled at fs with sigma =
n sqrt(fs/2) (all of it in the Nyquist band), then the DLPF, a first-order
low-pass at 42 Hz, which keeps the density below its corner. Allan deviation
of such a rate at averaging time tau: n / sqrt(2 tau), so n / sqrt(2) at 1 s.
Between samples the registers hold the last one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.signal import lfilter

from . import quantised

LSB_PER_DEG_S = 14.375
FULL_SCALE_DEG_S = 2000.0
MAX_COUNTS = int(round(FULL_SCALE_DEG_S * LSB_PER_DEG_S))     # 28750
LSB_RAD_S = math.radians(1.0 / LSB_PER_DEG_S)


@dataclass(frozen=True)
class GyroSpec:
    noise_density_deg_s_rt_hz: float = 0.03
    sample_rate_hz: float = 1000.0
    dlpf_hz: float | None = 42.0            # None: no low-pass (white samples)
    bias_sigma_deg_s: float = 40.0 / 3.0
    bias_walk_deg_s_rt_s: float = 0.005
    scale_sigma: float = 0.06 / 3.0
    mounting: np.ndarray = field(default_factory=lambda: np.eye(3))


def white_sigma_rad_s(spec: GyroSpec) -> float:
    return math.radians(spec.noise_density_deg_s_rt_hz) * math.sqrt(spec.sample_rate_hz / 2.0)


class Itg3200:
    """One part: its drawn errors, its sample clock, its filter state."""

    def __init__(self, spec: GyroSpec, rng: np.random.Generator) -> None:
        self.spec = spec
        self._rng = rng
        self.bias = np.radians(rng.normal(0.0, spec.bias_sigma_deg_s, 3))
        self.scale = 1.0 + rng.normal(0.0, spec.scale_sigma, 3) if spec.scale_sigma > 0 else np.ones(3)
        self._period = 1.0 / spec.sample_rate_hz
        self._next_sample = 0                    # index of the next sample to take
        self._held = np.zeros(3)
        if spec.dlpf_hz:
            a = math.exp(-2.0 * math.pi * spec.dlpf_hz * self._period)
            self._b, self._a = [1.0 - a], [1.0, -a]
        else:
            self._b, self._a = [1.0], [1.0]
        self._zi: np.ndarray | None = None
        self._weights: dict[int, tuple[float, np.ndarray]] = {}   # _filter_last's, per n
        self._walk = math.radians(spec.bias_walk_deg_s_rt_s) * math.sqrt(self._period)
        self._white = white_sigma_rad_s(spec)

    def read(self, t: float, rates_body: np.ndarray) -> np.ndarray:
        """What the registers show at time t (rad/s, exactly k LSB), the
        true body rates being `rates_body` since the previous read."""
        due = int(math.floor(t / self._period + 1e-9)) + 1
        n = due - self._next_sample
        if n > 0:
            self._next_sample = due
            self._held = quantised(self._generate(rates_body, n, last_only=True), LSB_RAD_S,
                                   MAX_COUNTS)
        return self._held

    def samples(self, rates_body: np.ndarray, n: int) -> np.ndarray:
        """The next n samples at a constant true rate, as the registers show
        them one after the other (tests: Allan deviation)."""
        self._next_sample += n
        out = quantised(self._generate(rates_body, n), LSB_RAD_S, MAX_COUNTS)
        self._held = out[-1]
        return out

    def _generate(self, rates_body: np.ndarray, n: int, last_only: bool = False) -> np.ndarray:
        """n internal samples (before quantisation): mounting, scale factor,
        bias (with its random walk), white noise, the DLPF; only the last
        one when `last_only` (the registers show no other)."""
        sensed = self.spec.mounting @ np.asarray(rates_body, float)
        walk = self._walk
        if walk > 0.0:
            biases = self.bias + np.cumsum(self._rng.normal(0.0, walk, (n, 3)), axis=0)
            self.bias = biases[-1]
        else:
            biases = self.bias
        raw = (self.scale * sensed + biases) + self._rng.normal(0.0, self._white, (n, 3))
        if last_only:
            return self._filter_last(raw)
        return self._filter(raw)

    def _filter_last(self, raw: np.ndarray) -> np.ndarray:
        """The first-order filter's last output in closed form:
        y_n = a^n y_0 + (1 - a) sum_k a^(n-k) x_k (the same as _filter)."""
        if len(self._a) == 1:
            return raw[-1]
        a = -self._a[1]
        if self._zi is None:
            self._zi = raw[0] * a
        n = len(raw)
        kept = self._weights.get(n)
        if kept is None:
            kept = (a ** (n - 1), (1.0 - a) * a ** np.arange(n - 1, -1, -1))
            self._weights[n] = kept
        # zi = a y_prev, so the contribution of the past is a^(n-1) zi.
        y = kept[0] * self._zi + kept[1] @ raw
        self._zi = a * y
        return y

    def _filter(self, raw: np.ndarray) -> np.ndarray:
        if len(self._a) == 1:
            return raw
        if self._zi is None:                 # start settled on the first input
            self._zi = raw[0] * -self._a[1]
        out, zi = lfilter(self._b, self._a, raw, axis=0, zi=self._zi.reshape(1, 3))
        self._zi = zi[0]
        return out

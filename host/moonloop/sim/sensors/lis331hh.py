"""The ST LIS331HH accelerometer, as the firmware configures it
(firmware/src/drivers/lis331hh.h: normal mode, 50 Hz output data rate,
+-6 g full scale, 12-bit left-justified output).

Figures from the LIS331HH datasheet (ST, October 2009), table 3
"Mechanical characteristics" (typical, FS = 6 g):
- sensitivity 3 mg per digit, 12 bits: -2048..2047 digits (+-6.144 g);
- zero-g level offset accuracy +-40 mg (read as a 3-sigma bound);
- sensitivity tolerance (2.9..3.5 mg/digit around 3): +-10 % taken as the
  3-sigma scale-factor spread;
- acceleration noise density 650 ug/sqrt(Hz);
and section 2.6/3 (normal mode): the output filter's cut-off is 37 Hz at a
50 Hz data rate. Each output sample carries the noise of that band,
sigma = n sqrt(37 Hz x pi/2), and is held until the next one (20 ms).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ... import constants as C
from . import quantised

MG_PER_DIGIT = 3.0
LSB_M_S2 = MG_PER_DIGIT * 1e-3 * C.G0
MAX_DIGITS = 2047
MIN_DIGITS = -2048


@dataclass(frozen=True)
class AccelSpec:
    noise_density_ug_rt_hz: float = 650.0
    output_rate_hz: float = 50.0
    bandwidth_hz: float = 37.0
    offset_sigma_mg: float = 40.0 / 3.0
    scale_sigma: float = 0.10 / 3.0
    mounting: np.ndarray = field(default_factory=lambda: np.eye(3))


class Lis331hh:
    def __init__(self, spec: AccelSpec, rng: np.random.Generator) -> None:
        self.spec = spec
        self._rng = rng
        self.offset = rng.normal(0.0, spec.offset_sigma_mg, 3) * 1e-3 * C.G0
        self.scale = 1.0 + rng.normal(0.0, spec.scale_sigma, 3) if spec.scale_sigma > 0 else np.ones(3)
        self._period = 1.0 / spec.output_rate_hz
        self._next_sample = 0
        self._held = np.zeros(3)
        self._sigma = (spec.noise_density_ug_rt_hz * 1e-6 * C.G0
                       * math.sqrt(spec.bandwidth_hz * math.pi / 2.0))

    def due(self, t: float) -> bool:
        """Whether a read at time t takes a new sample (else it shows the
        held one, whatever the specific force: the caller may skip it)."""
        return int(math.floor(t / self._period + 1e-9)) + 1 > self._next_sample

    @property
    def held(self) -> np.ndarray:
        return self._held

    def read(self, t: float, specific_force_body: np.ndarray) -> np.ndarray:
        """What the registers show at time t (m/s^2, whole digits)."""
        due = int(math.floor(t / self._period + 1e-9)) + 1
        if due <= self._next_sample:
            return self._held
        self._next_sample = due
        sensed = self.spec.mounting @ np.asarray(specific_force_body, float)
        value = self.scale * sensed + self.offset + self._rng.normal(0.0, self._sigma, 3)
        self._held = quantised(value, LSB_M_S2, MAX_DIGITS, MIN_DIGITS)
        return self._held

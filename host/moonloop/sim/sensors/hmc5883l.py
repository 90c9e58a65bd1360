"""The Honeywell HMC5883L three-axis magnetometer (an HMC5883L-class I2C
part, address 0x1E), in continuous-measurement mode.

Figures from the HMC5883L datasheet (Honeywell, Form #900405 Rev E):
- gain settings (Configuration Register B, GN2..GN0): 1370, 1090 (default,
  +-1.3 Ga), 820, 660, 440, 390, 330, 230 LSb per gauss; the digital
  resolution is the inverse (0.92 mG per LSb at the default gain);
- output range -2048..2047 counts per axis (0xF800..0x07FF); on an ADC
  overflow the register reads -4096;
- noise floor (field resolution) 2 milli-gauss, standard deviation, at the
  default settings (no averaging);
- data output rate 15 Hz by default (0.75 to 75 Hz), continuous mode: the
  registers hold the last measurement between conversions.
The datasheet gives no offset figure after its self-test calibration; the
default turn-on offset (0 G, a mission setting) assumes a calibrated part.

The part reads the field at the board, in its own axes: the mounting, an
offset, white noise at the noise floor per sample, quantisation to whole
counts and the overflow value. The firmware samples it with the coils off
(the coils' own field is not modelled: it is not there when it samples).
1 gauss = 1e-4 T.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

GAUSS_T = 1e-4
GAINS_LSB_PER_GAUSS = (1370.0, 1090.0, 820.0, 660.0, 440.0, 390.0, 330.0, 230.0)
MIN_COUNTS, MAX_COUNTS = -2048, 2047
OVERFLOW_COUNTS = -4096


@dataclass(frozen=True)
class MagSpec:
    gain_lsb_per_gauss: float = 1090.0
    noise_gauss: float = 2e-3
    output_rate_hz: float = 15.0
    offset_sigma_gauss: float = 0.0
    mounting: np.ndarray = field(default_factory=lambda: np.eye(3))

    @property
    def lsb_T(self) -> float:
        return GAUSS_T / self.gain_lsb_per_gauss


class Hmc5883l:
    """One part: its offset, its sample clock, the held measurement."""

    def __init__(self, spec: MagSpec, rng: np.random.Generator) -> None:
        self.spec = spec
        self._rng = rng
        self.offset_T = rng.normal(0.0, spec.offset_sigma_gauss * GAUSS_T, 3) \
            if spec.offset_sigma_gauss > 0 else np.zeros(3)
        self._period = 1.0 / spec.output_rate_hz
        self._next_sample = 0
        self._held = np.zeros(3)

    def counts(self, field_body_T: np.ndarray) -> np.ndarray:
        """One measurement in whole counts (overflowed axes read -4096)."""
        s = self.spec
        sensed = s.mounting @ np.asarray(field_body_T, float) + self.offset_T
        noisy = sensed + self._rng.normal(0.0, s.noise_gauss * GAUSS_T, 3)
        c = np.rint(noisy / s.lsb_T)
        return np.where((c < MIN_COUNTS) | (c > MAX_COUNTS), float(OVERFLOW_COUNTS), c)

    def read(self, t: float, field_body_T: np.ndarray) -> np.ndarray:
        """What the data registers show at time t, in tesla (counts x LSB;
        an overflowed axis shows -4096 counts)."""
        due = int(math.floor(t / self._period + 1e-9)) + 1
        if due > self._next_sample:
            self._next_sample = due
            self._held = self.counts(field_body_T) * self.spec.lsb_T
        return self._held

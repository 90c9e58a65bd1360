"""What an effector or a sensor may read at one instant: the vehicle's
truth (`Truth`) and its environment (`World`)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .massprops import MassProperties

P0_PA = 101_325.0         # sea-level standard pressure (Moon2.0's thrust loss reference)


@dataclass(frozen=True)
class Truth:
    r: np.ndarray             # position, simulator frame (m)
    v: np.ndarray             # velocity, simulator frame (m/s)
    rotation: np.ndarray      # body -> simulator
    w: np.ndarray             # body rates (rad/s)
    props: MassProperties     # of the stack now (body axes, stations along z_b)


@dataclass(frozen=True)
class World:
    density: float            # kg/m^3
    pressure: float           # Pa
    air_velocity: np.ndarray  # velocity relative to the (co-rotating) air, simulator frame (m/s)
    gravity: np.ndarray       # gravitational acceleration, simulator frame (m/s^2)

    def air_velocity_body(self, truth: Truth) -> np.ndarray:
        return truth.rotation.T @ self.air_velocity

    @property
    def dynamic_pressure(self) -> float:
        return 0.5 * self.density * float(self.air_velocity @ self.air_velocity)



"""Typed signals between the simulated world and the black box.

They belong to the model layer, not to the links: a sensor model produces a
`SensorSample`, every link carries it to the box in its own way (virtual I2C
parts under simavr, a line on a pipe in SIL, nothing on a real board), and
every link reports what the box drove as an `ActuatorReadback`, which the
effector models read. Nothing here imports a link.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class SensorSample:
    """What the board's own sensors show (in the sensors' axes): gyro rates,
    accelerometer specific force, the gyro's die temperature, and the
    magnetometer's field where the configuration has one (None: no
    magnetometer on the bus)."""
    rates_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    specific_force_m_s2: tuple[float, float, float] = (0.0, 0.0, 0.0)
    temperature_c: float = 20.0
    magnetic_field_T: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class ActuatorReadback:
    """What the board drove, measured on its outputs at time t_s (the box's
    own clock, s): the four valve-servo pulse widths (microseconds) and the
    two coil pairs' signed duties (-1..1). None where the link cannot see
    them (a real board over a serial port)."""
    t_s: float
    valve_us: tuple[float, float, float, float] | None = None
    coil_duty: tuple[float, float] | None = None

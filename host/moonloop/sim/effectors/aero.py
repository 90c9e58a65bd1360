"""Aerodynamics of a finless body of revolution.

- Drag along the air-relative velocity: D = q Cd A (Cd and A of the stack,
  models/vehicle.py), applied at the centre of mass (as the 3-DOF does).
- Normal force at the centre of pressure: N = q A C_N_alpha sin(alpha),
  across the body, pushing it away from the side the air comes from; the
  centre of pressure ahead of the centre of mass makes the moment
  destabilising (the Blakelock/Vanguard lateral model).
- Pitch damping: tau = q A d (C_mq d / (2 V)) w_lateral, C_mq <= 0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..world import Truth, World
from .. import rigidbody, vec

_MIN_SPEED = 1e-3                 # m/s: below this, no flow direction


@dataclass(frozen=True)
class AeroSpec:
    cd: float
    reference_area_m2: float
    cn_alpha_per_rad: float
    cp_station_m: float
    cmq: float                    # pitch-damping derivative (per rad), <= 0
    reference_length_m: float     # d of the damping term (the diameter)


def angle_of_attack(air_velocity_body: np.ndarray) -> float:
    """Total angle between z_b and the air-relative velocity (rad)."""
    speed = float(vec.norm(air_velocity_body))
    if speed < _MIN_SPEED:
        return 0.0
    return math.acos(max(-1.0, min(1.0, float(air_velocity_body[2]) / speed)))


def force_torque(truth: Truth, world: World, spec: AeroSpec) -> tuple[np.ndarray, np.ndarray]:
    """Drag, normal force and pitch damping (body axes, about the centre of
    mass): the compiled rigid body's own (sim/rigidbody.c, rb_aero_ft;
    nothing below 1 mm/s of air, the module's _MIN_SPEED)."""
    return rigidbody.aero_force_torque(
        spec.cd, spec.reference_area_m2, spec.cn_alpha_per_rad, spec.cp_station_m, spec.cmq,
        spec.reference_length_m, world.density, world.air_velocity_body(truth), truth.w,
        truth.props.centre_of_mass)

"""The main engine: thrust along z_b (or tilted by a misalignment), applied
at the nozzle exit (the base station of the active stage).

The thrust of a flow is the stage's own engine model (models/vehicle.py:
Moon2.0's, with its start ramp in the stage's thrust curve, or the exit-area
nozzle), the one the 3-DOF simulator flies too; here it only becomes a force
and a torque about the centre of mass.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ...models.vehicle import StageSpec
from ..world import Truth, World
from .. import rigidbody, vec


@dataclass(frozen=True)
class EngineOutput:
    thrust_n: float           # along the engine's axis
    flow_kg_s: float          # propellant consumption


def thrust(stage: StageSpec, tau_s: float, throttle: float, ambient_pa: float) -> EngineOutput:
    """The stage's engine `tau_s` after ignition, at ambient pressure."""
    if tau_s < 0.0 or not throttle > 0.0:
        return EngineOutput(0.0, 0.0)
    factor = stage.curve.factor(tau_s)
    return EngineOutput(stage.net_thrust(factor, throttle, ambient_pa),
                        throttle * stage.mass_flow * factor)


@lru_cache(maxsize=64)
def thrust_direction(misalignment_rad: tuple[float, float]) -> np.ndarray:
    """The engine axis in body axes: z_b tilted by small angles about x_b
    and y_b (a rotation about +y_b tilts it towards +x_b)."""
    ax, ay = misalignment_rad
    d = np.array([math.sin(ay) * math.cos(ax), -math.sin(ax), math.cos(ax) * math.cos(ay)])
    d = d / vec.norm(d)
    d.flags.writeable = False           # shared by the cache
    return d


@dataclass(frozen=True)
class EngineCommand:
    thrust_n: float
    exit_station_m: float                       # station of the nozzle exit
    misalignment_rad: tuple[float, float] = (0.0, 0.0)


def force_torque(truth: Truth, world: World, command: EngineCommand) -> tuple[np.ndarray, np.ndarray]:
    """The engine's force and torque about the centre of mass (body axes):
    the compiled rigid body's own (sim/rigidbody.c, rb_engine_ft)."""
    return rigidbody.engine_force_torque(command.thrust_n,
                                         thrust_direction(command.misalignment_rad),
                                         command.exit_station_m, truth.props.centre_of_mass)

"""The four purge nozzles on the second stage (docs/physical-loop.md).

Nozzle k = 0..3 sits at azimuth phi_k = k x 90 deg (0: +x_b, 1: +y_b,
2: -x_b, 3: -y_b), radius r_n from the axis, station z_n, ahead of the
centre of mass both with the full stack and with stage 2 alone (a longer
lever during stage 1, a shorter one after separation, as the thesis
describes). Its jet leaves outwards, canted tangentially by c, so the force
on the vehicle points inwards:

    F_k = F (-cos(c) e_r(phi_k) + s_k sin(c) e_t(phi_k)),   s_k = +1 (k even), -1 (k odd)

and its torque is tau_k = (p_k - p_cm) x F_k: nozzle 0 pitches -y_b, 2 +y_b,
1 +x_b, 3 -x_b, even nozzles roll +z_b and odd ones -z_b, in both phases.
tests/host/test_sim_effectors.py checks each valve against F x r by hand.

Thrust of a fully open nozzle: a choked nozzle, F = C_F p_feed A_t less
p_ambient A_exit; the gas flow p_feed A_t / c* (c* of the feed gas).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..world import Truth, World
from .. import vec

N_NOZZLES = 4


@dataclass(frozen=True)
class NozzleGeometry:
    radius_m: float            # r_n, from the axis
    station_m: float           # z_n, from the base of the full stack
    cant_deg: float            # c, the tangential cant

    def directions(self) -> np.ndarray:
        """One row per nozzle (body axes): the direction of its force on the
        vehicle, inwards (the jet leaves outwards)."""
        return self._directions

    def positions(self) -> np.ndarray:
        """p_k, one row per nozzle (body axes, stations along z)."""
        return self._positions

    @cached_property
    def _directions(self) -> np.ndarray:
        c = math.radians(self.cant_deg)
        rows = []
        for k in range(N_NOZZLES):
            phi = k * math.pi / 2.0
            e_r = np.array([math.cos(phi), math.sin(phi), 0.0])
            e_t = np.array([-math.sin(phi), math.cos(phi), 0.0])
            s = 1.0 if k % 2 == 0 else -1.0
            rows.append(-math.cos(c) * e_r + s * math.sin(c) * e_t)
        return np.array(rows)

    @cached_property
    def _positions(self) -> np.ndarray:
        rows = []
        for k in range(N_NOZZLES):
            phi = k * math.pi / 2.0
            rows.append([self.radius_m * math.cos(phi), self.radius_m * math.sin(phi),
                         self.station_m])
        return np.array(rows)


@dataclass(frozen=True)
class NozzleGas:
    throat_diameter_m: float
    exit_diameter_m: float
    thrust_coefficient: float  # C_F
    c_star_m_s: float          # characteristic velocity of the feed gas

    @property
    def throat_area_m2(self) -> float:
        return math.pi * self.throat_diameter_m ** 2 / 4.0

    @property
    def exit_area_m2(self) -> float:
        return math.pi * self.exit_diameter_m ** 2 / 4.0

    def thrust(self, feed_pa: float, ambient_pa: float) -> float:
        """One fully open nozzle (N), never negative."""
        f = self.thrust_coefficient * feed_pa * self.throat_area_m2 - ambient_pa * self.exit_area_m2
        return f if f > 0.0 else 0.0

    def flow(self, feed_pa: float) -> float:
        """Gas flow of one fully open nozzle (kg/s)."""
        return feed_pa * self.throat_area_m2 / self.c_star_m_s


@dataclass(frozen=True)
class NozzleCommand:
    openings: tuple[float, float, float, float]   # 0 (closed) .. 1 (fully open)
    feed_pa: float


def force_torque(truth: Truth, world: World, command: NozzleCommand, geometry: NozzleGeometry,
                 gas: NozzleGas) -> tuple[np.ndarray, np.ndarray]:
    """The four nozzles' force and torque about the current centre of mass:
    the compiled rigid body's own (sim/rigidbody.c, rb_nozzles_ft): each
    open valve's opening x gas.thrust(feed, ambient) along its direction."""
    from .. import rigidbody       # it imports this module's geometry types
    return rigidbody.nozzles_force_torque(command.openings, command.feed_pa, world.pressure,
                                          geometry, gas, truth.props.centre_of_mass)


def valve_torques(geometry: NozzleGeometry, centre_of_mass: np.ndarray,
                  thrust_n: float) -> np.ndarray:
    """Each valve's torque alone, fully open (rows), for reports and tests."""
    lever = geometry.positions() - np.asarray(centre_of_mass, float)
    return np.array([vec.cross(arm, thrust_n * d) for d, arm in zip(geometry.directions(), lever)])

"""The predicted orbital lifetime after a run: how long the drag takes to
bring the perigee below the N-Prize's 99.99 km.

Orbit-averaged (the flown run is too short to fly months): the osculating
a and e change under a drag acceleration opposite the air-relative
velocity, by the Gauss equations for a tangential force,
    da/dt = 2 a^2 v a_T / GM,    de/dt = 2 (e + cos nu) a_T / v,
averaged over one orbit (72 points evenly spaced in mean anomaly), with
a_T = -1/2 rho v^2 (Cd A / m) F and F = (1 - r w_E cos i / v)^2 the usual
factor of the air turning with the planet. The density is the NRLMSIS 2.1
mean over longitude (all local times at the epoch) and over latitudes within
the inclination, at the run's F10.7 and Ap, tabulated in altitude once
(one pymsis call): the track-averaged density of the same model the run
flew through. J2 changes neither a nor e on average and is left out.
"""
from __future__ import annotations

import datetime as dt
import functools
import math
from typing import Callable

import numpy as np

from .. import constants as C
from ..models.atmosphere import SpaceWeather
from ..orbit import N_PRIZE_MIN_ALTITUDE_M

MAX_DAYS = 36_525.0            # a century: "longer than this" beyond
_SAMPLES = 72


@functools.lru_cache(maxsize=16)
def mean_density_table(epoch: dt.datetime, weather: SpaceWeather, inclination_deg: float
                       ) -> tuple[np.ndarray, np.ndarray]:
    """(altitudes m, log mean density) from 80 to 1000 km, every 2 km."""
    import pymsis
    alts_km = np.arange(80.0, 1000.1, 2.0)
    top = min(max(abs(inclination_deg if inclination_deg <= 90 else 180 - inclination_deg), 0.0), 85.0)
    lats = np.linspace(-top, top, 9) if top > 0 else np.array([0.0])
    lons = np.arange(0.0, 360.0, 15.0)
    when = np.datetime64(epoch.replace(tzinfo=None), "s")
    out = pymsis.calculate(when, lons, lats, alts_km, f107s=[weather.f107],
                           f107as=[weather.f107a], aps=[[weather.ap] * 7], version=2.1)
    rho = np.asarray(out)[..., pymsis.Variable.MASS_DENSITY].reshape(len(lons), len(lats),
                                                                      len(alts_km))
    mean = np.nanmean(rho, axis=(0, 1))
    return alts_km * 1e3, np.log(np.maximum(mean, 1e-300))


def density_function(epoch: dt.datetime, weather: SpaceWeather, inclination_deg: float
                     ) -> Callable[[np.ndarray], np.ndarray]:
    alts, logs = mean_density_table(epoch, weather, round(float(inclination_deg), 3))

    def rho(alt_m):
        a = np.asarray(alt_m, float)
        out = np.exp(np.interp(a, alts, logs))
        return np.where(a > alts[-1], 0.0, out)
    return rho


def decay_rates(a: float, e: float, inc_rad: float, ballistic: float, gm: float, radius: float,
                rho: Callable[[np.ndarray], np.ndarray], w_earth: float
                ) -> tuple[float, float]:
    """Orbit-averaged (da/dt, de/dt) under drag; ballistic = Cd A / m."""
    M = (np.arange(_SAMPLES) + 0.5) * (2.0 * math.pi / _SAMPLES)
    E = M.copy()
    for _ in range(30):
        E = E - (E - e * np.sin(E) - M) / (1.0 - e * np.cos(E))
    nu = 2.0 * np.arctan2(math.sqrt(1.0 + e) * np.sin(E / 2), math.sqrt(1.0 - e) * np.cos(E / 2))
    r = a * (1.0 - e * np.cos(E))
    v = np.sqrt(gm * (2.0 / r - 1.0 / a))
    factor = (1.0 - r * w_earth * math.cos(inc_rad) / v) ** 2
    a_t = -0.5 * rho(r - radius) * v * v * ballistic * factor
    dadt = float(np.mean(2.0 * a * a * v * a_t / gm))
    dedt = float(np.mean(2.0 * (e + np.cos(nu)) * a_t / v))
    return dadt, dedt


def lifetime_days(a: float, e: float, inc_deg: float, ballistic: float,
                  rho: Callable[[np.ndarray], np.ndarray], gm: float = C.EARTH_GM,
                  radius: float = C.EARTH_RADIUS, w_earth: float = C.EARTH_ROTATION_RATE,
                  floor_m: float = N_PRIZE_MIN_ALTITUDE_M, max_days: float = MAX_DAYS) -> float:
    """Days until the perigee falls below floor_m (math.inf beyond max_days)."""
    inc = math.radians(inc_deg)
    t, limit = 0.0, max_days * C.SECONDS_PER_DAY
    floor = radius + floor_m
    if a * (1.0 - e) < floor:
        return 0.0
    for _ in range(200_000):
        rp = a * (1.0 - e)
        da, de = decay_rates(a, e, inc, ballistic, gm, radius, rho, w_earth)
        drp = da * (1.0 - e) - a * de
        if drp >= 0.0:
            return math.inf
        period = 2.0 * math.pi * math.sqrt(a ** 3 / gm)
        h = min(max(0.02 * (rp - floor) / -drp, 0.05 * period), 30.0 * C.SECONDS_PER_DAY)
        # Heun: predictor, then the mean slope
        a1, e1 = a + h * da, max(0.0, e + h * de)
        da1, de1 = decay_rates(a1, e1, inc, ballistic, gm, radius, rho, w_earth)
        a2, e2 = a + 0.5 * h * (da + da1), max(0.0, e + 0.5 * h * (de + de1))
        rp2 = a2 * (1.0 - e2)
        if rp2 < floor:
            return (t + h * (rp - floor) / (rp - rp2)) / C.SECONDS_PER_DAY
        a, e, t = a2, e2, t + h
        if t > limit:
            return math.inf
    return math.inf


def predict_lifetime_days(sim, el) -> float | None:
    """The lifetime from a satellite plant's final osculating orbit."""
    if not el.closed:
        return 0.0
    m = sim.mission
    if m.atmosphere == "none":
        return math.inf
    epoch = m.init.launch + dt.timedelta(seconds=sim.t)
    rho = density_function(epoch, m.weather, el.inclination_deg)
    return lifetime_days(el.semi_major_axis_m, el.eccentricity, el.inclination_deg, sim.cd_area_m2 / sim.mass_kg, rho,
                         sim._gm, sim._radius, sim._w_earth)

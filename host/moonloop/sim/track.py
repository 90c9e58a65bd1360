"""The environment along the satellite's track: the geomagnetic field
(IGRF-14, ppigrf) and the air density (NRLMSIS 2.1, pymsis), each evaluated
in batches at points of the predicted track and interpolated in time.

Neither model can be called at every RK4 stage (ppigrf rereads its
coefficients on each call, ~20 ms; pymsis costs ~1 ms a call). So a window
of the track is predicted ahead from the current state (the same
translational dynamics: two-body, J2, drag), sampled every `step_s`, and
both models are called once for all of its points. The prediction is made
twice: first with the launch-site density profile, then with the density
just evaluated along that first track, so that the drag of the second
prediction, and with it the track the field is taken on, is the one the
satellite flies. Between samples a cubic Lagrange interpolation in time
(four samples) keeps the error far below the models' own (the field's
fourth derivative along the track gives below 0.01 nT at 10 s spacing;
test_satellite.py holds it within 1 nT of direct ppigrf calls).
Density is interpolated in its logarithm.
"""
from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..frames import PlanetOrientation
from ..models.atmosphere import STANDARD_TOP_M, SpaceWeather
from . import geomag

# (t, r, v, rho) -> acceleration (simulator frame): the translational dynamics
Accel = Callable[[float, np.ndarray, np.ndarray, float], np.ndarray]
DensityProfile = Callable[[float], float]          # altitude (m) -> kg/m^3
_TINY = 1e-300


@dataclass
class _Window:
    t0: float
    step: float
    t: np.ndarray
    r: np.ndarray
    field: np.ndarray           # (N, 3) tesla, simulator frame
    log_rho: np.ndarray


def lagrange4(x: float) -> tuple[float, float, float, float]:
    """Weights of the samples at -1, 0, 1, 2 for the point x in [0, 1)."""
    xm1, x1, x2 = x + 1.0, x - 1.0, x - 2.0
    return (-x * x1 * x2 / 6.0, xm1 * x1 * x2 / 2.0, -xm1 * x * x2 / 2.0, xm1 * x * x1 / 6.0)


class TrackEnvironment:
    """Field and density along the track, in windows of `window_s`."""

    def __init__(self, orientation: PlanetOrientation, epoch: dt.datetime,
                 weather: SpaceWeather, radius: float, accel: Accel,
                 profile: DensityProfile, msis: bool = True,
                 step_s: float = 10.0, window_s: float = 600.0) -> None:
        geomag.check_date(epoch)
        self.orientation, self.epoch, self.weather = orientation, epoch, weather
        self.radius = radius
        self._accel, self._profile, self._msis = accel, profile, msis
        self.step, self.window_s = float(step_s), float(window_s)
        self._w: _Window | None = None
        self.batches = 0                   # windows built (each: one ppigrf, two pymsis calls)

    # ---- what the plant asks --------------------------------------------------------
    def prepare(self, t: float, h: float, r: np.ndarray, v: np.ndarray) -> None:
        """Make sure [t, t + h] lies inside the window (rebuilt from (r, v) at t)."""
        w = self._w
        if w is not None and t >= w.t[1] - 1e-9 and t + h <= w.t[-3] + 1e-9:
            return
        self._w = self._build(t, r, v)

    def field(self, t: float) -> np.ndarray:
        w = self._window_for(t)
        i, wts = self._weights(w, t)
        f = w.field
        return wts[0] * f[i - 1] + wts[1] * f[i] + wts[2] * f[i + 1] + wts[3] * f[i + 2]

    def density(self, t: float) -> float:
        w = self._window_for(t)
        i, wts = self._weights(w, t)
        lr = w.log_rho
        v = wts[0] * lr[i - 1] + wts[1] * lr[i] + wts[2] * lr[i + 1] + wts[3] * lr[i + 2]
        return 0.0 if v < -600.0 else math.exp(v)

    def track(self) -> tuple[np.ndarray, np.ndarray]:
        """The current window's sample times and predicted positions (tests)."""
        assert self._w is not None
        return self._w.t.copy(), self._w.r.copy()

    # ---- building a window ----------------------------------------------------------
    def _window_for(self, t: float) -> _Window:
        w = self._w
        if w is None or not w.t[1] - 1e-6 <= t <= w.t[-3] + 1e-6:
            raise RuntimeError(f"track environment: T={t:.3f} s is outside the prepared window")
        return w

    def _weights(self, w: _Window, t: float) -> tuple[int, tuple[float, float, float, float]]:
        u = (t - w.t0) / w.step
        i = min(max(int(math.floor(u)), 1), len(w.t) - 3)
        return i, lagrange4(u - i)

    def _build(self, t: float, r: np.ndarray, v: np.ndarray) -> _Window:
        n = int(math.ceil(self.window_s / self.step)) + 4
        times = t + self.step * (np.arange(n) - 1.0)
        # first pass: the launch-site profile
        r1 = self._predict(times, r, v, lambda k, rr: self._profile(_alt(rr, self.radius)))
        rho1 = self._densities(times, r1)
        lr1 = np.log(np.maximum(rho1, _TINY))
        # second pass: the density along the first track (interpolated in time)
        r2 = self._predict(times, r, v, lambda k, rr: float(math.exp(lr1[k])) if lr1[k] > -600 else 0.0)
        rho2 = self._densities(times, r2)
        field = geomag.field_sim(self.orientation, self.epoch, times, r2)
        self.batches += 1
        return _Window(float(times[0]), self.step, times, r2, field,
                       np.log(np.maximum(rho2, _TINY)))

    def _predict(self, times: np.ndarray, r0: np.ndarray, v0: np.ndarray,
                 rho_at: Callable[[int, np.ndarray], float]) -> np.ndarray:
        """Positions at `times` (times[1] is now): RK4 at the sample step,
        one step back for times[0]; the density held over each step at its
        value at the step's start sample."""
        n = len(times)
        out = np.empty((n, 3))
        out[1] = r0
        r, v = np.asarray(r0, float), np.asarray(v0, float)
        r_back, _ = self._rk4(times[1], r, v, -self.step, rho_at(1, r))
        out[0] = r_back
        for k in range(1, n - 1):
            r, v = self._rk4(times[k], r, v, self.step, rho_at(k, r))
            out[k + 1] = r
        return out

    def _rk4(self, t: float, r: np.ndarray, v: np.ndarray, h: float, rho: float
             ) -> tuple[np.ndarray, np.ndarray]:
        a = self._accel
        k1r, k1v = v, a(t, r, v, rho)
        k2r, k2v = v + 0.5 * h * k1v, a(t + 0.5 * h, r + 0.5 * h * k1r, v + 0.5 * h * k1v, rho)
        k3r, k3v = v + 0.5 * h * k2v, a(t + 0.5 * h, r + 0.5 * h * k2r, v + 0.5 * h * k2v, rho)
        k4r, k4v = v + h * k3v, a(t + h, r + h * k3r, v + h * k3v, rho)
        return (r + h / 6.0 * (k1r + 2 * k2r + 2 * k3r + k4r),
                v + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v))

    def _densities(self, times: np.ndarray, r: np.ndarray) -> np.ndarray:
        """NRLMSIS 2.1 along the track (one call), the profile below 81 km."""
        alt = np.sqrt(np.einsum("ij,ij->i", r, r)) - self.radius
        out = np.array([self._profile(float(a)) for a in alt])
        high = alt > STANDARD_TOP_M
        if self._msis and np.any(high):
            lat, lon = self._lat_lon(times[high], r[high])
            out[high] = msis_track(self.epoch, times[high], lat, lon, alt[high], self.weather)
        return out

    def _lat_lon(self, times: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        fixed = np.array([self.orientation.fixed_to_frame_at(float(t)).T @ p
                          for t, p in zip(times, r)])
        lat = np.degrees(np.arctan2(fixed[:, 2], np.hypot(fixed[:, 0], fixed[:, 1])))
        lon = np.degrees(np.arctan2(fixed[:, 1], fixed[:, 0]))
        return lat, lon


def _alt(r: np.ndarray, radius: float) -> float:
    return math.sqrt(float(r @ r)) - radius


def msis_track(epoch: dt.datetime, t_s: np.ndarray, lat_deg: np.ndarray, lon_deg: np.ndarray,
               alt_m: np.ndarray, weather: SpaceWeather) -> np.ndarray:
    """NRLMSIS 2.1 mass density (kg/m^3) at points of a track, one call in
    pymsis' fly-through mode; the indices always given (never looked up)."""
    import pymsis
    base = np.datetime64(epoch.replace(tzinfo=None), "ms")
    dates = base + (np.asarray(t_s, float) * 1e3).astype("timedelta64[ms]")
    n = len(dates)
    out = pymsis.calculate(dates, np.asarray(lon_deg, float), np.asarray(lat_deg, float),
                           np.asarray(alt_m, float) / 1e3, f107s=[weather.f107] * n,
                           f107as=[weather.f107a] * n, aps=[[weather.ap] * 7] * n, version=2.1)
    out = np.asarray(out).reshape(n, -1)
    return np.nan_to_num(out[:, pymsis.Variable.MASS_DENSITY], nan=0.0)

"""The geomagnetic field: IGRF-14 through ppigrf, in the simulator frame.

ppigrf reads its coefficient file again on every call (about 20 ms), so the
field is never asked for one point at a time: `field_sim` takes a batch of
positions (simulator frame) at one date, turns them into planet-fixed
geocentric coordinates with the run's planet orientation, calls
`ppigrf.igrf_gc` once, and turns (Br, Btheta, Bphi) back into the simulator
frame. The planet is the project's sphere, so the geocentric radius,
colatitude and longitude are exact (no geodetic conversion is involved).

One date serves a whole batch: the secular variation is below 200 nT per
year, so over a ten-minute window of the track it changes the field by less
than 0.004 nT.
"""
from __future__ import annotations

import contextlib
import datetime as dt
import io
import math

import numpy as np

from ..frames import PlanetOrientation

NT = 1e-9


def _naive(when: dt.datetime) -> dt.datetime:
    if when.tzinfo is not None:
        when = when.astimezone(dt.timezone.utc).replace(tzinfo=None)
    return when


def field_fixed_spherical(r_km: np.ndarray, colat_deg: np.ndarray, lon_deg: np.ndarray,
                          when: dt.datetime) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ppigrf's (Br, Btheta, Bphi) in tesla at the points, one date."""
    import ppigrf
    # ppigrf prints (does not raise) a warning for dates outside the model;
    # the caller checks the date range instead.
    with contextlib.redirect_stdout(io.StringIO()):
        br, bt, bp = ppigrf.igrf_gc(np.asarray(r_km, float), np.asarray(colat_deg, float),
                                    np.asarray(lon_deg, float), _naive(when))
    return br[0] * NT, bt[0] * NT, bp[0] * NT


def fixed_to_spherical(p_fixed: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(r km, colatitude deg, east longitude deg) of planet-fixed points (m), shape (N, 3)."""
    p = np.atleast_2d(np.asarray(p_fixed, float))
    r = np.sqrt(np.einsum("ij,ij->i", p, p))
    colat = np.degrees(np.arccos(np.clip(p[:, 2] / r, -1.0, 1.0)))
    lon = np.degrees(np.arctan2(p[:, 1], p[:, 0]))
    return r / 1e3, colat, lon


def spherical_to_fixed_vectors(b_r: np.ndarray, b_theta: np.ndarray, b_phi: np.ndarray,
                               colat_deg: np.ndarray, lon_deg: np.ndarray) -> np.ndarray:
    """Vectors given along (e_r, e_theta south, e_phi east) as planet-fixed Cartesian, (N, 3)."""
    th, ph = np.radians(colat_deg), np.radians(lon_deg)
    st, ct, sp, cp = np.sin(th), np.cos(th), np.sin(ph), np.cos(ph)
    x = b_r * st * cp + b_theta * ct * cp - b_phi * sp
    y = b_r * st * sp + b_theta * ct * sp + b_phi * cp
    z = b_r * ct - b_theta * st
    return np.column_stack([x, y, z])


def field_fixed(p_fixed: np.ndarray, when: dt.datetime) -> np.ndarray:
    """IGRF-14 at planet-fixed points (m, (N, 3)), planet-fixed Cartesian tesla."""
    r_km, colat, lon = fixed_to_spherical(p_fixed)
    br, bt, bp = field_fixed_spherical(r_km, colat, lon, when)
    return spherical_to_fixed_vectors(br, bt, bp, colat, lon)


def field_sim(orientation: PlanetOrientation, epoch: dt.datetime, t_s: np.ndarray,
              r_sim: np.ndarray, date_t_s: float | None = None) -> np.ndarray:
    """IGRF-14 (tesla, simulator frame) at positions r_sim (m, (N, 3), simulator
    frame) at times t_s after `epoch` (T = 0): each point turned into the
    planet-fixed frame at its own time, the field evaluated in one ppigrf
    call at the date of `date_t_s` (default: the batch's middle time)."""
    t = np.atleast_1d(np.asarray(t_s, float))
    r = np.atleast_2d(np.asarray(r_sim, float))
    if r.shape != (len(t), 3):
        raise ValueError(f"field_sim: {len(t)} times for positions of shape {r.shape}")
    fixed = np.empty_like(r)
    mats = [orientation.fixed_to_frame_at(float(ti)) for ti in t]
    for i, m in enumerate(mats):
        fixed[i] = m.T @ r[i]
    mid = float(0.5 * (t[0] + t[-1])) if date_t_s is None else float(date_t_s)
    when = _naive(epoch) + dt.timedelta(seconds=mid)
    b_fixed = field_fixed(fixed, when)
    return np.array([m @ b for m, b in zip(mats, b_fixed)])


def check_date(when: dt.datetime) -> None:
    """IGRF-14 covers 1900..2030: a date outside is an error naming it."""
    w = _naive(when)
    if not dt.datetime(1900, 1, 1) <= w <= dt.datetime(2030, 1, 1):
        raise ValueError(f"the date {w.isoformat()} is outside IGRF-14 (1900-01-01 to "
                         "2030-01-01): the geomagnetic field is not defined there")


def dipole_coefficients(when: dt.datetime) -> np.ndarray:
    """IGRF-14's degree-1 coefficients (g11, h11, g10) at the date, tesla."""
    from ppigrf.ppigrf import read_shc
    with contextlib.redirect_stdout(io.StringIO()):
        g, h = read_shc()
    w = _naive(when)
    index = g.index.union([w])
    g = g.reindex(index).groupby(index).first().interpolate(method="time").loc[w]
    h = h.reindex(index).groupby(index).first().interpolate(method="time").loc[w]
    return np.array([g[(1, 1)], h[(1, 1)], g[(1, 0)]], float) * NT


REFERENCE_RADIUS_M = 6_371_200.0           # IGRF's reference radius a


def dipole_field_fixed(p_fixed: np.ndarray, g_vec: np.ndarray) -> np.ndarray:
    """The centred (tilted) dipole of IGRF's degree 1 at a planet-fixed point:
    from V = a^3 (g . r) / r^3, B = -grad V = (a/r)^3 [3 (g . rhat) rhat - g],
    g = (g11, h11, g10). What an on-board field model computes."""
    p = np.asarray(p_fixed, float)
    r = math.sqrt(float(p @ p))
    rhat = p / r
    return (REFERENCE_RADIUS_M / r) ** 3 * (3.0 * float(g_vec @ rhat) * rhat - g_vec)

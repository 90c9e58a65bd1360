"""The statistics of a campaign: a proportion's Wilson interval, the runs a
stated confidence needs, and the dispersion ellipses of impact points.

Wilson (1927) score interval of x successes in n trials, z the normal
quantile of the confidence (1.959964 for 95 %):
    centre = (p + z^2/2n) / (1 + z^2/n)
    half   = z / (1 + z^2/n) * sqrt(p (1 - p) / n + z^2 / 4n^2)
Runs with no failure that show a reliability R at confidence C (the
success-run theorem): n = ceil(ln(1 - C) / ln R); 299 for R = 0.99, C = 0.95.
An impact point's k-sigma ellipse is the contour of Mahalanobis distance k
of its 2-D covariance: semi-axes k sqrt(lambda_i) along the eigenvectors;
for a normal spread it holds 1 - exp(-k^2/2) of the points (39.3 %, 86.5 %,
98.9 % for k = 1, 2, 3).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np

from .. import constants as C


@dataclass(frozen=True)
class Proportion:
    successes: int
    trials: int
    estimate: float | None
    low: float | None
    high: float | None
    confidence: float


def wilson(successes: int, trials: int, confidence: float = 0.95) -> Proportion:
    """The Wilson score interval of successes/trials."""
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be within 0..1, got {confidence}")
    if trials < 0 or not 0 <= successes <= max(trials, 0):
        raise ValueError(f"need 0 <= successes <= trials, got {successes} of {trials}")
    if trials == 0:
        return Proportion(successes, trials, None, None, None, confidence)
    z = NormalDist().inv_cdf(0.5 + confidence / 2.0)
    n, p = float(trials), successes / trials
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n))
    return Proportion(successes, trials, p, max(0.0, centre - half), min(1.0, centre + half),
                      confidence)


def runs_needed(reliability: float, confidence: float) -> int:
    """Runs, all successful, that show `reliability` at `confidence`."""
    if not 0.0 < reliability < 1.0 or not 0.0 < confidence < 1.0:
        raise ValueError(f"reliability and confidence must be within 0..1 (exclusive), "
                         f"got {reliability} and {confidence}")
    n = math.log(1.0 - confidence) / math.log(reliability)
    return int(math.ceil(n - 1e-9))


@dataclass(frozen=True)
class Ellipse:
    k: float                  # sigmas
    semi_major_m: float
    semi_minor_m: float
    angle_deg: float          # of the major axis, from east towards north
    contains: float           # share of a normal spread inside (1 - exp(-k^2/2))

    def outline(self, n: int = 72) -> np.ndarray:
        """(n, 2) east/north points on the ellipse, about its centre."""
        a = np.linspace(0.0, 2.0 * math.pi, n)
        t = math.radians(self.angle_deg)
        x, y = self.semi_major_m * np.cos(a), self.semi_minor_m * np.sin(a)
        return np.column_stack([x * math.cos(t) - y * math.sin(t),
                                x * math.sin(t) + y * math.cos(t)])


def ellipse(cov: np.ndarray, k: float) -> Ellipse:
    """The k-sigma ellipse of a 2x2 covariance (m^2)."""
    cov = np.asarray(cov, dtype=float)
    if cov.shape != (2, 2) or not np.all(np.isfinite(cov)):
        raise ValueError(f"need a finite 2x2 covariance, got shape {cov.shape}")
    vals, vecs = np.linalg.eigh(0.5 * (cov + cov.T))
    vals = np.clip(vals, 0.0, None)
    major = vecs[:, 1]
    angle = math.degrees(math.atan2(major[1], major[0]))
    angle = (angle + 90.0) % 180.0 - 90.0         # an axis, not a direction
    return Ellipse(k, k * math.sqrt(vals[1]), k * math.sqrt(vals[0]), angle,
                   1.0 - math.exp(-k * k / 2.0))


def east_north_m(lat: np.ndarray, lon: np.ndarray, lat0: float, lon0: float,
                 radius: float = C.EARTH_RADIUS) -> np.ndarray:
    """(n, 2) east and north metres of points about (lat0, lon0), in the
    plane tangent there (equirectangular; good to a part in 1e3 over a few
    hundred km)."""
    dlon = (np.asarray(lon, float) - lon0 + 180.0) % 360.0 - 180.0
    east = radius * math.cos(math.radians(lat0)) * np.radians(dlon)
    north = radius * np.radians(np.asarray(lat, float) - lat0)
    return np.column_stack([east, north])


@dataclass(frozen=True)
class Dispersion:
    """The impact points of one stage over a campaign."""
    stage: int
    count: int
    mean_lat_deg: float
    mean_lon_deg: float
    cov_m2: np.ndarray
    ellipses: tuple[Ellipse, ...]
    points_m: np.ndarray          # (count, 2) east/north about the mean


def dispersion(stage: int, lat: np.ndarray, lon: np.ndarray,
               sigmas: tuple[float, ...] = (1.0, 2.0, 3.0)) -> Dispersion | None:
    """Mean point, covariance and ellipses of impact points (None below 3)."""
    lat, lon = np.asarray(lat, float), np.asarray(lon, float)
    keep = np.isfinite(lat) & np.isfinite(lon)
    lat, lon = lat[keep], lon[keep]
    if lat.size < 3:
        return None
    lat0 = float(lat.mean())
    ref = float(lon[0])
    lon0 = ref + float((((lon - ref + 180.0) % 360.0) - 180.0).mean())
    pts = east_north_m(lat, lon, lat0, lon0)
    cov = np.cov(pts, rowvar=False)
    return Dispersion(stage, int(lat.size), lat0, (lon0 + 180.0) % 360.0 - 180.0, cov,
                      tuple(ellipse(cov, k) for k in sigmas), pts)

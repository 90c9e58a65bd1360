"""The mission's declared safe area ([safe_area]): where the vehicle and its
jettisoned stages may come down.

```toml
[safe_area]                  # a circle on the ground
radius_m = 400e3
center = [28.2, -16.6]       # [lat, lon] deg; default: the launch site

[safe_area]                  # or a polygon
polygon = [[27.0, -18.0], [30.0, -18.0], [30.0, -10.0], [27.0, -10.0]]   # [lat, lon] deg
```

A circle is measured along the great circle; a polygon is tested in the
plane of latitude and longitude (it may not cross the antimeridian or a
pole), by the crossing-number rule.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..debris import ground_distance_m
from ..tomlsource import Table, TomlDocument


@dataclass(frozen=True)
class SafeArea:
    radius_m: float | None = None
    center: tuple[float, float] | None = None          # (lat, lon) deg; None: launch site
    polygon: tuple[tuple[float, float], ...] = ()      # (lat, lon) vertices

    def describe(self) -> str:
        if self.polygon:
            return f"polygon of {len(self.polygon)} vertices"
        where = ("the launch site" if self.center is None
                 else f"{self.center[0]:g}, {self.center[1]:g}")
        return f"circle of {self.radius_m / 1e3:g} km about {where}"

    def contains(self, lat: float, lon: float, site: tuple[float, float]) -> bool:
        """Is (lat, lon) inside? `site`: the launch site, the default centre."""
        if self.polygon:
            return point_in_polygon(lat, lon, self.polygon)
        c = self.center or site
        assert self.radius_m is not None
        return ground_distance_m(c[0], c[1], lat, lon) <= self.radius_m


def point_in_polygon(lat: float, lon: float,
                     polygon: tuple[tuple[float, float], ...]) -> bool:
    """Crossing number of a ray towards +lon; points on an edge count inside
    only as the rule gives them (measure zero)."""
    inside = False
    n = len(polygon)
    for k in range(n):
        (y1, x1), (y2, x2) = polygon[k], polygon[(k + 1) % n]
        if (y1 > lat) != (y2 > lat):
            x_cross = x1 + (lat - y1) * (x2 - x1) / (y2 - y1)
            if lon < x_cross:
                inside = not inside
    return inside


def parse_safe_area(doc: TomlDocument) -> SafeArea | None:
    root = Table.root(doc).sub("safe_area")
    if root is None:
        return None
    root.reject_unknown({"radius_m", "center", "polygon"})
    has_r, has_p = root.has("radius_m"), root.has("polygon")
    if has_r == has_p:
        raise root.error("safe_area needs either radius_m (with an optional center) "
                         "or polygon, not " + ("both" if has_r else "neither"))
    if has_r:
        radius = root.number("radius_m", required=True, positive=True)
        center = root.vector("center", 2)
        if center is not None and not (-90 <= center[0] <= 90 and -180 <= center[1] <= 360):
            raise root.error(f"safe_area.center must be [lat, lon] in degrees, got "
                             f"{list(center)}", "center")
        return SafeArea(radius_m=radius, center=center)
    if root.has("center"):
        raise root.error("safe_area.center goes with radius_m, not with polygon", "center")
    value = root.get("polygon")
    if (not isinstance(value, list) or len(value) < 3 or not all(
            isinstance(v, list) and len(v) == 2 and all(
                isinstance(c, (int, float)) and not isinstance(c, bool) for c in v)
            for v in value)):
        raise root.error("safe_area.polygon must be a list of at least 3 [lat, lon] pairs",
                         "polygon")
    points = tuple((float(a), float(b)) for a, b in value)
    if any(not -90 <= a <= 90 for a, _ in points):
        raise root.error("safe_area.polygon: a latitude outside -90..90", "polygon")
    return SafeArea(polygon=points)

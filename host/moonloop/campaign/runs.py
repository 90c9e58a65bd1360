"""One run of a campaign: draw, apply, fly, and the table row it gives.

`fly_run(index, spec)` is what a worker (a process of the pool, a Dask
worker) calls: a module-level function of picklable arguments, with no
state of its own; its row depends only on (spec, index), never on the
worker, except the wall time and the worker's name.
"""
from __future__ import annotations

import math
import os
import socket
import time
import traceback
from dataclasses import dataclass
from typing import Any

from .dispersions import Dispersions, apply, draw

DEFAULT_LINK = "inprocess"  # the link each run flies over: the firmware in this process
ORBIT_KEYS = ("perigee_altitude_m", "apogee_altitude_m", "semi_major_axis_m",
              "eccentricity", "inclination_deg", "period_s")
ERROR_KEYS = tuple(f"{c}_{s}" for c in ("attitude_error_deg", "estimate_error_deg")
                   for s in ("mean", "rms", "max"))
IMPACT_KEYS = ("lat_deg", "lon_deg", "t_s", "speed_m_s")
# columns that differ from one execution of the same run to the next
WALL_COLUMNS = ("wall_s", "worker")


@dataclass(frozen=True)
class CampaignSpec:
    """What a campaign flies: the mission, how many runs, the seed, the link."""
    mission: Any
    runs: int
    seed: int
    link: str = DEFAULT_LINK
    model: str = "auto"           # flight.MODELS

    def __post_init__(self) -> None:
        if isinstance(self.runs, bool) or not isinstance(self.runs, int) or self.runs < 1:
            raise ValueError(f"runs must be a whole number >= 1, got {self.runs!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be a whole number >= 0, got {self.seed!r}")

    @property
    def dispersions(self) -> Dispersions:
        return getattr(self.mission, "dispersions", None) or Dispersions()

    @property
    def n_stages(self) -> int:
        return len(self.mission.vehicle.stages)


def _link_options(shared_cores: bool) -> Any:
    """None (each link's defaults), or the options of a run among others."""
    if not shared_cores:
        return None
    from ..transports import LinkOptions
    return LinkOptions(sil_spin_us=0)


def fly_run(index: int, spec: CampaignSpec, shared_cores: bool = False) -> dict[str, Any]:
    """Run `index` of the campaign as one table row (never raises: a run that
    fails is a row with outcome "error" and the reason). `shared_cores`: other
    runs fly beside this one (a pool or a cluster's worker), so a black box
    over sil must not poll for its input (LinkOptions.sil_spin_us)."""
    from ..flight import fly_mission, six_dof_of
    t0 = time.perf_counter()
    d = draw(spec.dispersions, spec.seed, index)
    row: dict[str, Any] = {"run": index, "seed": spec.seed}
    row.update({f"in_{k}": v for k, v in d.values})
    row.update(_empty(spec))
    try:
        six = six_dof_of(spec.mission, spec.model)
        applied = apply(spec.mission, d.as_dict(), six, d.net_seed, d.sensor_seed)
        row["not_applied"] = ",".join(applied.not_applied)
        flight = fly_mission(applied.mission, link=spec.link, model=spec.model,
                             link_delay_s=applied.link_delay_s, link_loss=applied.link_loss,
                             net_seed=applied.net_seed,
                             link_options=_link_options(shared_cores))
        if (flight.aborted or "").startswith("interrupted by the user"):
            raise KeyboardInterrupt       # the campaign was stopped: no row for this run
        _fill(row, spec, applied.mission, flight)
    except Exception as e:          # a run's bug must not end the campaign
        row["outcome"] = "error"
        row["error"] = f"{type(e).__name__}: {e}"
        row["traceback"] = traceback.format_exc(limit=6)[-2000:]
    row["wall_s"] = time.perf_counter() - t0
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return row


def _empty(spec: CampaignSpec) -> dict[str, Any]:
    """Every column a row has, before it is flown (so that all rows match)."""
    out: dict[str, Any] = {"outcome": "", "error": "", "traceback": "", "not_applied": "",
                           "orbit": False, "link": spec.link, "steps": 0,
                           "t_end_s": math.nan, "apogee_m": math.nan,
                           "max_altitude_m": math.nan, "max_speed_m_s": math.nan,
                           "max_q_pa": math.nan}
    out.update({f"orbit_{k}": math.nan for k in ORBIT_KEYS})
    out.update({k: math.nan for k in ERROR_KEYS})
    for n in range(1, spec.n_stages + 1):
        out[f"stage{n}_fate"] = ""
        out.update({f"stage{n}_impact_{k}": math.nan for k in IMPACT_KEYS})
    out.update({"vehicle_impact_lat_deg": math.nan, "vehicle_impact_lon_deg": math.nan})
    if getattr(spec.mission, "safe_area", None) is not None:
        out["left_safe_area"] = False
    return out


def _number(value: Any) -> float:
    return float(value) if isinstance(value, (int, float)) and value is not None else math.nan


def _fill(row: dict[str, Any], spec: CampaignSpec, mission: Any, flight: Any) -> None:
    s = flight.summary
    row["outcome"] = s.get("outcome") or ""
    row["error"] = flight.aborted or ""
    row["link"] = flight.link
    row["steps"] = int(flight.steps)
    for key in ("t_end_s", "apogee_m", "max_altitude_m", "max_speed_m_s", "max_q_pa"):
        row[key] = _number(s.get(key))
    orbit = s.get("orbit")
    row["orbit"] = bool(orbit) and row["outcome"] == "orbit" and not flight.aborted
    if orbit:
        for key in ORBIT_KEYS:
            row[f"orbit_{key}"] = _number(orbit.get(key))
    for key, value in flight.error_stats.items():
        if key in row:
            row[key] = float(value)
    for n in range(1, spec.n_stages + 1):         # "": not propagated by this model
        row[f"stage{n}_fate"] = "attached" if flight.impacts_known else ""
    for impact in flight.impacts:
        prefix = f"stage{impact.stage}"
        row[f"{prefix}_fate"] = impact.outcome
        for key in IMPACT_KEYS:
            row[f"{prefix}_impact_{key}"] = _number(getattr(impact, key))
    if row["outcome"] in ("crashed", "landed"):
        row["vehicle_impact_lat_deg"] = _number(flight.final.get("lat"))
        row["vehicle_impact_lon_deg"] = _number(flight.final.get("lon"))
    area = getattr(mission, "safe_area", None)
    if area is not None:
        row["left_safe_area"] = left_safe_area(row, area, mission, spec.n_stages)


def left_safe_area(row: dict[str, Any], area: Any, mission: Any, n_stages: int) -> bool:
    """Did any piece that came down (a stage, the vehicle) land outside?"""
    site = (mission.init.lat_deg, mission.init.lon_deg)
    points = [(row[f"stage{n}_impact_lat_deg"], row[f"stage{n}_impact_lon_deg"])
              for n in range(1, n_stages + 1)]
    points.append((row["vehicle_impact_lat_deg"], row["vehicle_impact_lon_deg"]))
    return any(math.isfinite(lat) and math.isfinite(lon) and not area.contains(lat, lon, site)
               for lat, lon in points)

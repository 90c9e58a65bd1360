"""Where the jettisoned stages fall.

A stage that separates (simulator.Jettison) leaves with the stack's state
and flies on unpowered: its own dry mass, its own drag (the stage's cd and
reference area from the mission), the same gravity, atmosphere and planet
rotation as the flight. It is flown by the same simulator (one physics for
the vehicle and its pieces): a one-stage mission that never ignites, started
from the separation state, stepped until ground contact. A stage that
leaves on a closed orbit with its perigee above the mission's insertion
perigee does not come down within the flight's time frame: it has no impact
point ("orbit").
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from . import constants as C
from . import orbit, protocol
from .mission import Mission, with_changes
from .models.vehicle import StageSpec, ThrustCurve, Vehicle

DEBRIS_STEP_S = 0.25          # simulator step for a falling stage (the flight's own is finer)
DEBRIS_LIMIT_S = 4 * 3600.0   # no stage falls for longer than this after separation


@dataclass(frozen=True)
class Impact:
    """The fall of one jettisoned stage."""
    stage: int                    # 1-based
    separation_t_s: float
    outcome: str                  # "impact", "orbit" (stays up) or "time-limit"
    t_s: float | None = None      # impact time, s since launch
    lat_deg: float | None = None  # geocentric latitude of the impact point
    lon_deg: float | None = None
    speed_m_s: float | None = None  # speed relative to the air at impact


def debris_mission(mission: Mission, stage: int) -> Mission:
    """A mission whose only vehicle is stage `stage` (1-based) empty: its
    dry mass, its drag, no thrust; free of the pad."""
    spec = mission.vehicle.stages[stage - 1]
    init = mission.init
    shell = protocol.Stage(mass=spec.dry_kg, dry=spec.dry_kg, thrust=0.0, delay=0.0)
    piece = StageSpec(wet_kg=spec.dry_kg, dry_kg=spec.dry_kg, thrust_n=0.0, delay_s=0.0,
                      isp_s=spec.isp_s, exit_area_m2=0.0, cd=spec.cd,
                      reference_area_m2=spec.reference_area_m2, curve=ThrustCurve(),
                      engine=spec.engine)
    vehicle = Vehicle((piece,), 0.0, payload_cd=0.0, payload_reference_area_m2=0.0,
                      extra_kg=0.0)
    new_init = dataclasses.replace(init, time_step=DEBRIS_STEP_S, stages=(shell,),
                                   total_mass=spec.dry_kg, payload_mass=0.0)
    return with_changes(mission, init=new_init, vehicle=vehicle, held_on_pad=False,
                        name=f"{mission.name}-stage{stage}")


def fall(mission: Mission, jettison: "object") -> Impact:
    """Fly a jettisoned stage (simulator.Jettison) to the ground."""
    from .simulator import Simulator
    stage, t0 = jettison.stage, jettison.t
    r, v = jettison.position_m, jettison.velocity_m_s
    radius = C.EARTH_RADIUS
    if (mission.gravity and orbit.energy(*r, *v, mission.gm) < 0.0
            and orbit.perigee_radius(*r, *v, mission.gm) >= radius + mission.orbit_min_perigee_m):
        return Impact(stage, t0, "orbit")
    piece = debris_mission(mission, stage)
    piece = with_changes(piece, time_limit_s=t0 + DEBRIS_LIMIT_S)
    sim = Simulator(piece)
    sim.start_from(t0, r, v)
    for _ in range(int(DEBRIS_LIMIT_S / DEBRIS_STEP_S) + 2):
        if sim.finished:
            break
        sim.step()
    if sim.outcome not in ("crashed", "landed"):
        return Impact(stage, t0, "time-limit")
    row = sim.state_row()
    return Impact(stage, t0, "impact", t_s=row["t"], lat_deg=row["lat"], lon_deg=row["lon"],
                  speed_m_s=row["airspeed"])


def impacts(mission: Mission, jettisoned: list) -> list[Impact]:
    """Each jettisoned stage's fall, in order of separation."""
    return [fall(mission, j) for j in jettisoned]


def ground_distance_m(lat1: float, lon1: float, lat2: float, lon2: float,
                      radius: float = C.EARTH_RADIUS) -> float:
    """Great-circle distance on the sphere (haversine)."""
    p1, p2 = math.radians(lat1), math.radians(lat2)
    dp, dl = p2 - p1, math.radians(lon2 - lon1)
    a = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2.0 * radius * math.asin(min(1.0, math.sqrt(a)))

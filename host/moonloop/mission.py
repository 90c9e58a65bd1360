"""A mission: what INIT carries plus what Moon2.0 does not (per-stage Isp,
drag, nozzle exit area, thrust curve; time-outs; space weather; end rules).

Sources: a TOML file (see missions/wikilauncher.toml, every key documented
there and in docs/models.md), a file holding an INIT line, or an "INIT,..."
string. Anything wrong is a MissionError naming the key path and line, or
the INIT field.
"""
from __future__ import annotations

import dataclasses
import math
import pathlib
import tomllib
from dataclasses import dataclass
from typing import Any

from . import constants as C
from . import protocol
from .clock import CLOCKS, LATE_POLICIES, ClockSettings
from .frames import FRAME_NAMES
from .models.atmosphere import SpaceWeather
from .models.vehicle import (ENGINE_MODELS, StageSpec, ThrustCurve, Vehicle, start_curve,
                             with_engine)
from .tomlsource import TablePath, TomlDocument, TomlInputError

ATMOSPHERE_MODELS = ("standard+msis", "standard", "none")


# What a run can fly (docs/host.md). TimeStep: below 1 ms a 3-hour flight is
# over 10 million exchanges and DATA's time stamps run out of digits; above
# 1 s the guidance and staging happen too late to mean anything. The CTRL
# time-out: below 1 ms no link answers (a DATA alone takes 17 ms at 115200
# baud); above 10 minutes a dead box is indistinguishable from a slow one.
TIME_STEP_RANGE_S = (1e-3, 1.0)
TIMEOUT_RANGE_S = (1e-3, 600.0)
# INIT's Speed may sit below the ground's own speed (w R cos Lat) by this
# much before it means something other than "at rest on the pad".
GROUND_SPEED_SLACK_M_S = 0.5


def out_of_range(value: float, bounds: tuple[float, float]) -> bool:
    return not (math.isfinite(value) and bounds[0] <= value <= bounds[1])


class MissionError(ValueError):
    """A mission that cannot be flown; the message names what is wrong."""


@dataclass(frozen=True)
class Mission:
    init: protocol.Init          # what INIT carries
    name: str = "mission"
    frame: str = "moon2"         # "moon2" (Moon2.0's conventions) or "iau" (pyerfa)
    vehicle: Vehicle | None = None   # stages with their extras; built from init when None
    weather: SpaceWeather = SpaceWeather()
    atmosphere: str = "standard+msis"
    j2: bool = False
    gravity: bool = True                 # False: no gravity at all (analytic checks)
    gm: float = C.EARTH_GM               # G M of the planet (Moon2.0's by default)
    held_on_pad: bool = True             # False: free from T = 0 (air launch, start in orbit)
    time_limit_s: float = 10_800.0       # a run never goes on longer (simulated)
    orbit_min_perigee_m: float = 80_000.0    # insertion: osculating perigee above this
    landing_speed_m_s: float = 2.0       # ground contact slower than this is Landed
    timeout_s: float = 2.0               # how long the runner waits for a CTRL
    retries: int = 3                     # resends of the same DATA before giving up
    source: str = ""
    rigid: Any = None                    # sim.config.RigidSettings: the [rigid] table, if any
    clock: ClockSettings = ClockSettings()   # the [clock] table: lockstep or deadline
    satellite: Any = None                # sim.satconfig.SatelliteSettings: [satellite], if any
    dispersions: Any = None              # campaign.dispersions.Dispersions: [dispersions]
    safe_area: Any = None                # campaign.safearea.SafeArea: [safe_area], if any

    def __post_init__(self) -> None:
        if self.vehicle is None:
            object.__setattr__(self, "vehicle", default_vehicle(self.init))


# ---- defaults for what Moon2.0 does not carry --------------------------------
DEFAULT_ISP_S = 260.0
DEFAULT_CD = 0.5


DEFAULT_ENGINE = "moon2"


def default_vehicle(init: protocol.Init, extras: list[dict[str, Any]] | None = None,
                    payload: dict[str, Any] | None = None,
                    engine: str = DEFAULT_ENGINE) -> Vehicle:
    """The vehicle of an INIT, with per-stage extras (isp_s, exit_area_m2, cd,
    reference_area_m2, thrust_curve) where given, defaults elsewhere. The
    moon2 engine starts on Moon2.0's ramp unless a stage gives its own
    thrust curve; the exit-area engine at full flow."""
    extras = extras or [{} for _ in init.stages]
    payload = payload or {}
    start = start_curve(engine)
    stages = []
    for s, x in zip(init.stages, extras):
        stages.append(StageSpec(
            wet_kg=s.mass, dry_kg=s.dry, thrust_n=s.thrust, delay_s=s.delay,
            isp_s=x.get("isp_s", DEFAULT_ISP_S),
            exit_area_m2=x.get("exit_area_m2", 0.0),
            cd=x.get("cd", DEFAULT_CD),
            reference_area_m2=x.get("reference_area_m2", 0.0),
            curve=x.get("thrust_curve", start), engine=engine))
    listed = sum(s.mass for s in init.stages) + init.payload_mass
    return Vehicle(tuple(stages), init.payload_mass,
                   payload_cd=payload.get("cd", DEFAULT_CD),
                   payload_reference_area_m2=payload.get("reference_area_m2", 0.0),
                   extra_kg=max(0.0, init.total_mass - listed))


# ---- the TOML schema -----------------------------------------------------------
_POSITIVE = "a positive number"
_NONNEG = "a number >= 0"

# key -> (kind, description); kinds checked by _check_value.
_TOP = {"name": ("str", "a string"), "frame": ("frame", "moon2 or iau"),
        "init": ("str", "an INIT line"), "description": ("str", "a string")}
_TABLES: dict[str, dict[str, tuple[str, str]]] = {
    "link": {"timeout_s": ("pos", _POSITIVE), "retries": ("count", "a whole number >= 0")},
    "space_weather": {"f107": ("pos", _POSITIVE), "f107a": ("pos", _POSITIVE),
                      "ap": ("nonneg", _NONNEG)},
    "models": {"atmosphere": ("atmosphere", " or ".join(ATMOSPHERE_MODELS)),
               "j2": ("bool", "true or false"), "gravity": ("bool", "true or false"),
               "gm_m3_s2": ("pos", _POSITIVE),
               "engine": ("engine", " or ".join(ENGINE_MODELS))},
    "start": {"held_on_pad": ("bool", "true or false")},
    "clock": {"mode": ("clock", " or ".join(CLOCKS)), "deadline_ms": ("pos", _POSITIVE),
              "late": ("late", " or ".join(LATE_POLICIES))},
    "end": {"time_limit_s": ("pos", _POSITIVE), "orbit_min_perigee_m": ("nonneg", _NONNEG),
            "landing_speed_m_s": ("nonneg", _NONNEG)},
    "payload": {"cd": ("nonneg", _NONNEG), "reference_area_m2": ("nonneg", _NONNEG)},
}
_STAGE_KEYS = {"isp_s": ("pos", _POSITIVE), "exit_area_m2": ("nonneg", _NONNEG),
               "cd": ("nonneg", _NONNEG), "reference_area_m2": ("nonneg", _NONNEG),
               "thrust_curve": ("curve", "a list of [time_s, factor] pairs")}


class _Reader:
    def __init__(self, text: str, origin: str) -> None:
        self.origin = origin
        # Only its line finder is used: tomllib does not report positions.
        self.doc = TomlDocument(origin, text, {})

    def where(self, table: str | None = None, index: int | None = None,
              key: str | None = None) -> str:
        path: TablePath = () if table is None else tuple(table.split("."))
        if index is not None:
            path += (index,)
        line = self.doc.line_of(path, key)
        return self.origin + (f" line {line}" if line else "")

    def error(self, message: str, table: str | None = None, index: int | None = None,
              key: str | None = None) -> MissionError:
        return MissionError(f"{self.where(table, index, key)}: {message}")

    @staticmethod
    def path(table: str | None, index: int | None, key: str | None) -> str:
        p = table or ""
        if index is not None:
            p += f"[{index + 1}]"
        if key:
            p = f"{p}.{key}" if p else key
        return p

    def check(self, value: Any, kind: str, what: str, table: str | None,
              index: int | None, key: str) -> Any:
        name = self.path(table, index, key)
        bad = self.error(f"{name} must be {what}, got {value!r}", table, index, key)
        if kind == "str":
            if not isinstance(value, str):
                raise bad
            return value
        if kind == "bool":
            if not isinstance(value, bool):
                raise bad
            return value
        if kind == "count":
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise bad
            return value
        if kind in ("frame", "atmosphere", "engine", "clock", "late"):
            allowed = {"frame": FRAME_NAMES, "atmosphere": ATMOSPHERE_MODELS,
                       "engine": ENGINE_MODELS, "clock": CLOCKS, "late": LATE_POLICIES}[kind]
            if value not in allowed:
                raise bad
            return value
        if kind == "curve":
            return self.curve(value, bad)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise bad
        if (kind == "pos" and value <= 0) or (kind == "nonneg" and value < 0):
            raise bad
        return float(value)

    @staticmethod
    def curve(value: Any, bad: MissionError) -> ThrustCurve:
        try:
            points = [(float(t), float(f)) for t, f in value]
            return ThrustCurve(tuple(p[0] for p in points), tuple(p[1] for p in points))
        except (TypeError, ValueError) as exc:
            raise MissionError(f"{bad} ({exc})") from None

    def table(self, data: dict, table: str | None, index: int | None,
              schema: dict[str, tuple[str, str]]) -> dict[str, Any]:
        out = {}
        for key, value in data.items():
            if key not in schema:
                known = ", ".join(schema)
                raise self.error(f"unknown key {self.path(table, index, key)!r} "
                                 f"(known: {known})", table, index, key)
            kind, what = schema[key]
            out[key] = self.check(value, kind, what, table, index, key)
        return out


def _mission_from_toml(text: str, origin: str) -> Mission:
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MissionError(f"{origin}: not valid TOML: {exc}") from None
    r = _Reader(text, origin)
    top = {k: v for k, v in doc.items() if k in _TOP}
    for key, value in doc.items():
        if key in _TOP or key in _TABLES or key in _OWN_TABLES:
            continue
        raise r.error(f"unknown key {key!r} (known: {', '.join([*_TOP, *_TABLES, *_OWN_TABLES])})",
                      None, None, key)
    settings = r.table(top, None, None, _TOP)
    if "init" not in settings:
        raise r.error("missing key 'init' (the INIT line of the mission)")
    tables = {}
    for name, schema in _TABLES.items():
        value = doc.get(name, {})
        if not isinstance(value, dict):
            raise r.error(f"{name} must be a table [{name}]", None, None, name)
        tables[name] = r.table(value, name, None, schema)
    init = _parse_init(settings["init"], r.where(None, None, "init"))
    stages = doc.get("stage", [])
    if not isinstance(stages, list) or not all(isinstance(s, dict) for s in stages):
        raise r.error("stage must be an array of tables [[stage]]", None, None, "stage")
    if stages and len(stages) != len(init.stages):
        raise r.error(f"{len(stages)} [[stage]] tables but INIT has Stages = "
                      f"{len(init.stages)}: give one per stage, or none for the defaults",
                      "stage", len(stages) - 1, None)
    extras = [r.table(s, "stage", i, _STAGE_KEYS) for i, s in enumerate(stages)]
    link, weather, models, end, start = (tables[k] for k in (
        "link", "space_weather", "models", "end", "start"))
    vehicle = default_vehicle(init, extras or None, tables["payload"],
                              models.get("engine", DEFAULT_ENGINE))
    mission = Mission(
        init=init, name=settings.get("name", pathlib.Path(origin).stem),
        frame=settings.get("frame", "moon2"), vehicle=vehicle,
        weather=SpaceWeather(**weather), atmosphere=models.get("atmosphere", "standard+msis"),
        j2=models.get("j2", False), gravity=models.get("gravity", True),
        gm=models.get("gm_m3_s2", C.EARTH_GM),
        held_on_pad=start.get("held_on_pad", True), source=origin,
        rigid=_rigid_settings(text, origin, vehicle),
        clock=ClockSettings(tables["clock"].get("mode", "lockstep"),
                            (tables["clock"]["deadline_ms"] / 1e3
                             if "deadline_ms" in tables["clock"] else None),
                            tables["clock"].get("late", "apply")),
        satellite=_satellite_settings(text, origin),
        **_campaign_settings(text, origin, len(init.stages)),
        **{k: v for k, v in end.items()}, **{k: v for k, v in link.items()})
    return _checked(mission, origin)


# Tables parsed by their own modules (with their own schemas).
_OWN_TABLES = ("stage", "rigid", "satellite", "dispersions", "safe_area")


def _campaign_settings(text: str, origin: str, n_stages: int) -> dict[str, Any]:
    """The [dispersions] and [safe_area] tables (campaign/), parsed only
    when the mission has them."""
    if "dispersions" not in text and "safe_area" not in text:
        return {}
    from .campaign.dispersions import parse_dispersions
    from .campaign.safearea import parse_safe_area
    try:
        doc = TomlDocument.parse(text, origin)
        return {"dispersions": parse_dispersions(doc, n_stages),
                "safe_area": parse_safe_area(doc)}
    except TomlInputError as exc:
        raise MissionError(str(exc)) from None


def _rigid_settings(text: str, origin: str, vehicle: Vehicle) -> Any:
    """The [rigid] table (the 6-DOF launcher's settings), None without one."""
    from .sim.config import parse_rigid
    try:
        return parse_rigid(TomlDocument.parse(text, origin), vehicle)
    except TomlInputError as exc:
        raise MissionError(str(exc)) from None


def _satellite_settings(text: str, origin: str) -> Any:
    """The [satellite] table (the satellite in orbit), None without one."""
    from .sim.satconfig import parse_satellite
    try:
        return parse_satellite(TomlDocument.parse(text, origin), origin)
    except TomlInputError as exc:
        raise MissionError(str(exc)) from None


def _parse_init(text: str, origin: str) -> protocol.Init:
    try:
        init = protocol.parse_init(text.strip())
    except protocol.ProtocolError as exc:
        raise MissionError(f"{origin}: {exc}") from None
    return init


def _checked(mission: Mission, origin: str) -> Mission:
    """Physical sanity of INIT: what would make the flight meaningless."""
    i = mission.init
    problems = []
    if out_of_range(i.time_step, TIME_STEP_RANGE_S):
        problems.append(f"TimeStep must be within {TIME_STEP_RANGE_S[0]:g}.."
                        f"{TIME_STEP_RANGE_S[1]:g} s, got {i.time_step:g}")
    if out_of_range(mission.timeout_s, TIMEOUT_RANGE_S):
        problems.append(f"link.timeout_s must be within {TIMEOUT_RANGE_S[0]:g}.."
                        f"{TIMEOUT_RANGE_S[1]:g} s, got {mission.timeout_s:g}")
    problems += _speed_problems(mission)
    if not -90.0 <= i.lat_deg <= 90.0:
        problems.append(f"Lat must be within -90..90, got {i.lat_deg}")
    if not (i.alt_m >= 0.0 and math.isfinite(i.alt_m)):
        problems.append(f"Alt must be >= 0 (the ground is the sphere), got {i.alt_m}")
    for n, s in enumerate(i.stages, start=1):
        if not (s.mass > 0 and 0 <= s.dry <= s.mass):
            problems.append(f"Stage{n}: need Mass > 0 and 0 <= Dry <= Mass, got {s.mass}, {s.dry}")
        if not (s.thrust >= 0 and s.delay >= 0):
            problems.append(f"Stage{n}: Thrust and Delay must be >= 0, got {s.thrust}, {s.delay}")
    if not i.payload_mass >= 0:
        problems.append(f"PayloadMass must be >= 0, got {i.payload_mass}")
    listed = sum(s.mass for s in i.stages) + i.payload_mass
    if i.total_mass < listed * (1 - 1e-9):
        problems.append(f"TotalMass {i.total_mass} is less than the stages and payload ({listed})")
    for name in ("speed", "heading_deg", "start_angle_deg", "end_angle_deg",
                 "start_alt_m", "end_alt_m", "lon_deg", "total_mass"):
        if not math.isfinite(getattr(i, name)):
            problems.append(f"INIT {name} is not a finite number")
    if problems:
        raise MissionError(f"{origin}: " + "; ".join(problems))
    return mission


def ground_speed_m_s(lat_deg: float) -> float:
    """The speed of the ground itself at a latitude (w R cos Lat), inertial."""
    return C.EARTH_ROTATION_RATE * C.EARTH_RADIUS * math.cos(math.radians(lat_deg))


def _speed_problems(mission: Mission) -> list[str]:
    """INIT's Speed is inertial: a vehicle at rest on the pad has the
    ground's own speed. Below it, a vehicle held on the pad would slide west
    across the ground (a RocketPy user types 0 here)."""
    i = mission.init
    ground = ground_speed_m_s(i.lat_deg)
    if not mission.held_on_pad or not i.speed < ground - GROUND_SPEED_SLACK_M_S:
        return []
    return [f"INIT Speed {i.speed:g} m/s is below the ground's own speed at Lat "
            f"{i.lat_deg:g} ({ground:.3f} m/s, Earth's rotation): Speed is inertial, "
            f"so a vehicle at rest on the pad has {ground:.3f}; give that (or more, "
            f"for a carrier moving along the heading)"]


def mission_from_init(text: str, origin: str = "INIT", name: str = "mission") -> Mission:
    """A mission from an INIT block alone; everything else is the default."""
    return _checked(Mission(init=_parse_init(text, origin), name=name, source=origin), origin)


def load_mission(source: str | pathlib.Path) -> Mission:
    """A TOML file, a file holding an INIT line, or an "INIT,..." string."""
    if isinstance(source, str) and source.lstrip().upper().startswith("INIT"):
        return mission_from_init(source, "INIT string")
    path = pathlib.Path(source)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MissionError(f"{path}: no such mission file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MissionError(f"{path}: cannot read the mission: {exc}") from None
    if path.suffix.lower() == ".toml":
        return _mission_from_toml(text, str(path))
    for n, line in enumerate(text.splitlines(), start=1):
        if line.strip().upper().startswith("INIT"):
            return mission_from_init(line, f"{path} line {n}", name=path.stem)
    raise MissionError(f"{path}: no INIT line (and not a .toml mission)")


def with_changes(mission: Mission, **changes: Any) -> Mission:
    """A copy of the mission with some fields replaced (tests, Monte Carlo).
    A new `init` without a new `vehicle` rebuilds the vehicle from it with
    the default extras (the old stages no longer match). `engine` puts every
    stage on that engine model (models/vehicle.py)."""
    engine = changes.pop("engine", None)
    if "init" in changes and "vehicle" not in changes:
        changes["vehicle"] = None
    out = dataclasses.replace(mission, **changes)
    if engine is not None:
        out = dataclasses.replace(out, vehicle=with_engine(out.vehicle, engine))
    return out

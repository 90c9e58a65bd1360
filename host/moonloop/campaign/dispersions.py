"""The mission's [dispersions] table: which parameters of a flight vary from
run to run, and how; the draws of one run; a mission with them applied.

```toml
[dispersions.stage1_thrust]      # a factor on stage 1's vacuum thrust
dist = "normal"                  # normal | uniform | truncnormal
sigma = 0.02                     # mean: the nominal (1 for a factor, 0 for an offset)

[dispersions.launch_time_s]      # seconds added to INIT's launch time
dist = "uniform"
low = -600.0
high = 600.0

[dispersions.valve_dead_time_s]  # seconds added to the servo's dead time (6-DOF)
dist = "truncnormal"
sigma = 0.005
low = -0.01
high = 0.02
```

Each parameter (PARAMETERS) is a factor on a nominal value, an offset
added to it, or a value of its own (the link's delay and loss, whose
nominal is none). Run i of a campaign of seed S draws from
numpy.random.default_rng(SeedSequence(S, spawn_key=(i,))), one number per
parameter in the order of their names, then the seeds of its own random
processes (the network's delays and losses, the 6-DOF sensors): the draws
of a run depend on S, i and the table alone, never on which worker flies it
or when.

What does not apply to the 3-DOF point mass (the centre of pressure, the
nozzles, the sensors, the valves) is validated and drawn for every run, and
applied when the mission flies the 6-DOF model ([rigid]).
"""
from __future__ import annotations

import dataclasses
import datetime as dt
import math
import re
from dataclasses import dataclass
from statistics import NormalDist
from typing import Any, Mapping

import numpy as np

from ..tomlsource import Table, TomlDocument, TomlInputError

DISTRIBUTIONS = ("normal", "uniform", "truncnormal")
# A normal factor must stay this many sigmas above zero (else: truncnormal).
FACTOR_SIGMAS = 6.0


@dataclass(frozen=True)
class Parameter:
    """One dispersible parameter: how its drawn number acts."""
    name: str
    kind: str          # "factor" (x nominal), "offset" (+ nominal), "value" (replaces)
    unit: str          # of the drawn number ("" for a factor)
    model: str         # "3dof+6dof", "6dof" or "link": where it applies
    what: str
    low: float = -math.inf     # the drawn number must stay within [low, high]
    high: float = math.inf

    @property
    def nominal(self) -> float:
        return 1.0 if self.kind == "factor" else 0.0


_STAGE_PARAMS = {
    "thrust": ("factor", "", "3dof+6dof", "vacuum thrust of stage {n}"),
    "isp": ("factor", "", "3dof+6dof", "vacuum Isp of stage {n} (its flow at the same thrust)"),
    "dry_mass": ("factor", "", "3dof+6dof", "dry mass of stage {n}"),
    "propellant_mass": ("factor", "", "3dof+6dof", "propellant mass of stage {n}"),
    "cd": ("factor", "", "3dof+6dof", "drag coefficient of the stack on stage {n}"),
}
_FIXED_PARAMS = (
    Parameter("payload_mass", "factor", "", "3dof+6dof", "payload mass", 0.0),
    Parameter("payload_cd", "factor", "", "3dof+6dof", "drag coefficient of the payload alone", 0.0),
    Parameter("launch_time_s", "offset", "s", "3dof+6dof", "seconds added to INIT's launch time (to the whole second)"),
    Parameter("cp_offset_m", "offset", "m", "6dof",
              "metres added to the centre of pressure's distance behind the nose"),
    Parameter("nozzle_thrust", "factor", "", "6dof",
              "the control nozzles' thrust (their thrust coefficient)", 0.0),
    Parameter("gyro_noise", "factor", "", "6dof", "the gyro's noise density", 0.0),
    Parameter("gyro_bias", "factor", "", "6dof", "the gyro's bias spread (its sigma)", 0.0),
    Parameter("accel_noise", "factor", "", "6dof", "the accelerometer's noise density", 0.0),
    Parameter("accel_bias", "factor", "", "6dof", "the accelerometer's offset spread (sigma)", 0.0),
    Parameter("valve_dead_time_s", "offset", "s", "6dof", "seconds added to the valves' dead time"),
    Parameter("link_delay_ms", "value", "ms", "link",
              "one-way delay of each block on the link (the network wrapper)", 0.0),
    Parameter("link_loss", "value", "", "link",
              "probability that a block is lost, each way", 0.0, 1.0),
)
_STAGE_NAME = re.compile(r"stage([1-9][0-9]*)_([a-z_]+)")


def parameters(n_stages: int) -> dict[str, Parameter]:
    """Every parameter a mission with n_stages stages can disperse."""
    out: dict[str, Parameter] = {}
    for n in range(1, n_stages + 1):
        for key, (kind, unit, model, what) in _STAGE_PARAMS.items():
            name = f"stage{n}_{key}"
            out[name] = Parameter(name, kind, unit, model, what.format(n=n), 0.0)
    for p in _FIXED_PARAMS:
        out[p.name] = p
    return out


@dataclass(frozen=True)
class Distribution:
    kind: str                      # DISTRIBUTIONS
    mean: float = 0.0
    sigma: float = 0.0
    low: float = -math.inf
    high: float = math.inf

    def draw(self, rng: np.random.Generator) -> float:
        """One number; exactly one uniform or normal draw from rng, so that
        every parameter takes the same share of the run's stream."""
        if self.kind == "uniform":
            return float(rng.uniform(self.low, self.high))
        if self.kind == "normal":
            return float(self.mean + self.sigma * rng.standard_normal())
        # truncated normal by the inverse CDF: one uniform, no rejection loop
        unit = NormalDist()
        a = unit.cdf((self.low - self.mean) / self.sigma)
        b = unit.cdf((self.high - self.mean) / self.sigma)
        u = float(rng.uniform(a, b))
        u = min(max(u, 1e-300), 1.0 - 1e-16)
        x = self.mean + self.sigma * unit.inv_cdf(u)
        return min(max(x, self.low), self.high)

    def support(self) -> tuple[float, float]:
        """The range of the draws (a normal's: mean +- FACTOR_SIGMAS sigma)."""
        if self.kind == "normal":
            return (self.mean - FACTOR_SIGMAS * self.sigma, self.mean + FACTOR_SIGMAS * self.sigma)
        return (self.low, self.high)


@dataclass(frozen=True)
class Dispersions:
    """The [dispersions] table: parameter name -> distribution, by name."""
    table: tuple[tuple[str, Distribution], ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.table)

    def __bool__(self) -> bool:
        return bool(self.table)


# ---- parsing -----------------------------------------------------------------------
def parse_dispersions(doc: TomlDocument, n_stages: int) -> Dispersions:
    """The [dispersions] table of a mission document (empty without one).
    Raises TomlInputError naming the parameter or key and its line."""
    root = Table.root(doc).sub("dispersions")
    if root is None:
        return Dispersions()
    known = parameters(n_stages)
    out = []
    for name, value in root.values.items():
        if name not in known:
            raise doc.error(_unknown(name, known, n_stages), ("dispersions", name))
        if not isinstance(value, dict):
            raise root.error(f"dispersions.{name} must be a table, e.g. "
                             f"{name} = {{ dist = \"normal\", sigma = 0.01 }}", name)
        table = Table(doc, ("dispersions", name), value)
        out.append((name, _distribution(table, known[name])))
    return Dispersions(tuple(sorted(out)))


def _unknown(name: str, known: Mapping[str, Parameter], n_stages: int) -> str:
    m = _STAGE_NAME.fullmatch(name)
    if m and m.group(2) in _STAGE_PARAMS and int(m.group(1)) > n_stages:
        return (f"unknown parameter dispersions.{name}: the mission has {n_stages} "
                f"stage{'s' if n_stages != 1 else ''}")
    stage_keys = ", ".join(f"stageN_{k}" for k in _STAGE_PARAMS)
    fixed = ", ".join(p.name for p in _FIXED_PARAMS)
    return f"unknown parameter dispersions.{name} (known: {stage_keys}, {fixed})"


def _distribution(table: Table, param: Parameter) -> Distribution:
    where = f"dispersions.{param.name}"
    kind = table.string("dist", required=True)
    if kind not in DISTRIBUTIONS:
        raise table.error(f"{where}.dist must be one of {', '.join(DISTRIBUTIONS)}, "
                          f"not {kind!r}", "dist")
    allowed = {"normal": {"dist", "mean", "sigma"}, "uniform": {"dist", "low", "high"},
               "truncnormal": {"dist", "mean", "sigma", "low", "high"}}[kind]
    table.reject_unknown(allowed)
    if kind == "uniform":
        low = table.number("low", required=True)
        high = table.number("high", required=True)
        if not low < high:
            raise table.error(f"{where}: low must be below high, got {low:g} and {high:g}", "low")
        dist = Distribution(kind, 0.5 * (low + high), 0.0, low, high)
    else:
        mean = table.number("mean", param.nominal)
        sigma = table.number("sigma", required=True, positive=True)
        if kind == "normal":
            dist = Distribution(kind, mean, sigma)
        else:
            low = table.number("low", required=True)
            high = table.number("high", required=True)
            if not low < high:
                raise table.error(f"{where}: low must be below high, got {low:g} and {high:g}",
                                  "low")
            if not low <= mean <= high:
                raise table.error(f"{where}: mean {mean:g} must lie within low..high "
                                  f"({low:g}..{high:g})", "mean")
            dist = Distribution(kind, mean, sigma, low, high)
    lo, hi = dist.support()
    if lo < param.low or hi > param.high or (param.kind == "factor" and lo <= 0.0):
        bound = (f"above {param.low:g}" if param.kind == "factor" else
                 f"within {param.low:g}..{param.high:g}")
        hint = (f" (a normal reaches +-{FACTOR_SIGMAS:g} sigma: use truncnormal with bounds)"
                if dist.kind == "normal" else "")
        raise table.error(f"{where}: its draws must stay {bound}, but this distribution "
                          f"reaches {lo:g}..{hi:g}{hint}", "dist")
    return dist


# ---- drawing -------------------------------------------------------------------------
def run_generator(seed: int, index: int) -> np.random.Generator:
    """The generator of run `index` of a campaign of seed `seed`: the same
    stream as SeedSequence(seed).spawn(n)[index] for any n > index."""
    if seed < 0 or index < 0:
        raise ValueError(f"seed and run index must be >= 0, got {seed} and {index}")
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))


@dataclass(frozen=True)
class Draw:
    """What run `index` of a campaign drew."""
    index: int
    values: tuple[tuple[str, float], ...]   # parameter -> drawn number, by name
    net_seed: int                           # the network wrapper's own draws
    sensor_seed: int                        # the 6-DOF sensors' biases and noise

    def as_dict(self) -> dict[str, float]:
        return dict(self.values)


def draw(dispersions: Dispersions, seed: int, index: int) -> Draw:
    rng = run_generator(seed, index)
    values = tuple((name, dist.draw(rng)) for name, dist in dispersions.table)
    net_seed, sensor_seed = (int(x) for x in rng.integers(0, 2**31 - 1, size=2))
    return Draw(index, values, net_seed, sensor_seed)


# ---- applying ----------------------------------------------------------------------
@dataclass(frozen=True)
class Applied:
    """A mission with a run's draws in it, and what goes to the link."""
    mission: Any
    link_delay_s: float = 0.0
    link_loss: float = 0.0
    net_seed: int = 0
    not_applied: tuple[str, ...] = ()        # drawn, but not used by this model


def apply(mission: Any, values: Mapping[str, float], six_dof: bool,
          net_seed: int = 0, sensor_seed: int | None = None) -> Applied:
    """The mission with `values` (parameter -> number) in place. Names are
    checked against the mission's parameters (a ValueError names a wrong
    one); 6-DOF parameters are applied only when six_dof."""
    from ..mission import with_changes
    known = parameters(len(mission.vehicle.stages))
    for name in values:
        if name not in known:
            raise ValueError(_unknown(name, known, len(mission.vehicle.stages)))
    vehicle = mission.vehicle
    stages = list(vehicle.stages)
    for n, spec in enumerate(stages, start=1):
        f = {k: float(values.get(f"stage{n}_{k}", 1.0)) for k in _STAGE_PARAMS}
        dry = spec.dry_kg * f["dry_mass"]
        prop = (spec.wet_kg - spec.dry_kg) * f["propellant_mass"]
        stages[n - 1] = dataclasses.replace(
            spec, thrust_n=spec.thrust_n * f["thrust"], isp_s=spec.isp_s * f["isp"],
            dry_kg=dry, wet_kg=dry + prop, cd=spec.cd * f["cd"])
    vehicle = dataclasses.replace(
        vehicle, stages=tuple(stages),
        payload_kg=vehicle.payload_kg * float(values.get("payload_mass", 1.0)),
        payload_cd=vehicle.payload_cd * float(values.get("payload_cd", 1.0)))
    init = mission.init
    # INIT carries whole seconds (hh:mm:ss): the shift goes in rounded
    shift = round(float(values.get("launch_time_s", 0.0)))
    if shift:
        init = dataclasses.replace(init, launch=init.launch + dt.timedelta(seconds=shift))
    changes: dict[str, Any] = {"init": init, "vehicle": vehicle}
    not_applied = []
    rigid = getattr(mission, "rigid", None)
    six = [n for n in values if known[n].model == "6dof"]
    if six_dof and rigid is not None:
        changes["rigid"] = _rigid(rigid, values, sensor_seed)
    else:
        not_applied = sorted(six)
    out = with_changes(mission, **changes)
    delay_ms = float(values.get("link_delay_ms", 0.0))
    loss = float(values.get("link_loss", 0.0))
    return Applied(out, max(0.0, delay_ms) / 1e3, min(max(loss, 0.0), 1.0), net_seed,
                   tuple(not_applied))


def _rigid(rigid: Any, values: Mapping[str, float], sensor_seed: int | None) -> Any:
    """RigidSettings with the 6-DOF parameters in place."""
    r = rigid
    aero = dataclasses.replace(r.aero, cp_from_nose_m=r.aero.cp_from_nose_m
                               + float(values.get("cp_offset_m", 0.0)))
    gyro = dataclasses.replace(
        r.gyro, noise_density_deg_s_rt_hz=r.gyro.noise_density_deg_s_rt_hz
        * float(values.get("gyro_noise", 1.0)),
        bias_sigma_deg_s=r.gyro.bias_sigma_deg_s * float(values.get("gyro_bias", 1.0)))
    accel = dataclasses.replace(
        r.accel, noise_density_ug_rt_hz=r.accel.noise_density_ug_rt_hz
        * float(values.get("accel_noise", 1.0)),
        offset_sigma_mg=r.accel.offset_sigma_mg * float(values.get("accel_bias", 1.0)))
    servo = dataclasses.replace(r.servo, dead_time_s=max(
        0.0, r.servo.dead_time_s + float(values.get("valve_dead_time_s", 0.0))))
    nozzles = r.nozzles
    if nozzles is not None and "nozzle_thrust" in values:
        gas = dataclasses.replace(nozzles.gas, thrust_coefficient=nozzles.gas.thrust_coefficient
                                  * float(values["nozzle_thrust"]))
        nozzles = dataclasses.replace(nozzles, gas=gas)
    changes: dict[str, Any] = dict(aero=aero, gyro=gyro, accel=accel, servo=servo,
                                   nozzles=nozzles)
    if sensor_seed is not None:
        changes["seed"] = int(sensor_seed)
    return dataclasses.replace(r, **changes)


def check_against(dispersions: Dispersions, n_stages: int) -> None:
    """Every name of `dispersions` is a parameter of an n_stages mission."""
    known = parameters(n_stages)
    for name in dispersions.names:
        if name not in known:
            raise TomlInputError(_unknown(name, known, n_stages))

"""One flight in the library, with no run folder: a mission and a link in;
the summary, the states (optionally), the jettisoned stages' impact points
and the run's statistics out. The Python API (`moonloop.fly`) and the
campaigns (campaign/) fly through here; `moonloop run` writes a run folder
instead (session.py) over the same runner.

Links: every spelling of `moonloop run --link` (transports.make_link), and
"python": the Python reference of the firmware's guidance law called in
process (guidance.py; no C, no pipes), the cheapest stand-in for a box.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

from .runner import RunOptions, Runner, RunResult

PYTHON_LINK = "python"
MODELS = ("auto", "3dof", "6dof")
# state columns whose statistics a campaign row keeps (6-DOF: the attitude
# against the reference and the box's estimate against the truth)
ERROR_COLUMNS = ("attitude_error_deg", "estimate_error_deg")


class FlightError(ValueError):
    """A flight that cannot be set up (bad link, model or option)."""


@dataclass
class _Running:
    """Streaming mean / rms / max of one column."""
    n: int = 0
    total: float = 0.0
    squares: float = 0.0
    peak: float = -math.inf

    def add(self, x: float) -> None:
        if math.isfinite(x):
            self.n += 1
            self.total += x
            self.squares += x * x
            self.peak = max(self.peak, x)

    def as_dict(self, prefix: str) -> dict[str, float]:
        if not self.n:
            return {}
        return {f"{prefix}_mean": self.total / self.n,
                f"{prefix}_rms": math.sqrt(self.squares / self.n), f"{prefix}_max": self.peak}


class MemoryRecorder:
    """runner.Recorder that keeps the states in memory (or only the error
    columns' statistics) and drops the transcript."""

    def __init__(self, keep_states: bool) -> None:
        self.keep = keep_states
        self.rows: list[dict[str, Any]] = []
        self.errors: dict[str, _Running] = {}
        self.notes: list[str] = []

    def sent(self, t: float, wire: bytes) -> None: ...
    def sent_text(self, t: float, text: str) -> None: ...
    def received(self, t: float, block: bytes) -> None: ...
    def sensors(self, t: float, sample: Any) -> None: ...
    def flush(self) -> None: ...

    def note(self, t: float, text: str) -> None:
        if len(self.notes) < 64:
            self.notes.append(text)

    def state(self, row: dict[str, Any]) -> None:
        if self.keep:
            self.rows.append(dict(row))
        for key in ERROR_COLUMNS:
            value = row.get(key)
            if isinstance(value, float):
                self.errors.setdefault(key, _Running()).add(value)

    def error_stats(self) -> dict[str, float]:
        out: dict[str, float] = {}
        for key, running in self.errors.items():
            out.update(running.as_dict(key.removesuffix("_deg") + "_deg"))
        return out


@dataclass
class Flight:
    """What one flight gives."""
    summary: dict
    aborted: str | None
    impacts: list = field(default_factory=list)        # debris.Impact per jettisoned stage
    error_stats: dict[str, float] = field(default_factory=dict)
    rows: list[dict[str, Any]] = field(default_factory=list)
    wall_s: float = 0.0
    steps: int = 0
    link: str = ""
    final: dict[str, Any] = field(default_factory=dict)   # the last state row
    impacts_known: bool = True        # False: this model does not record its jettisons


def six_dof_of(mission: Any, model: str) -> bool:
    if model not in MODELS:
        raise FlightError(f"model {model!r}: expected one of {', '.join(MODELS)}")
    has_rigid = getattr(mission, "rigid", None) is not None
    if model == "6dof" and not has_rigid:
        raise FlightError("model 6dof: the mission has no [rigid] table")
    return has_rigid and model != "3dof"


def fly_mission(mission: Any, link: str = "sil", model: str = "auto",
                keep_states: bool = False, end_time: float | None = None,
                link_delay_s: float = 0.0, link_loss: float = 0.0, net_seed: int = 0,
                impacts: bool = True, link_options: Any = None) -> Flight:
    """Fly `mission` over `link`; see the module docstring."""
    from . import debris
    six = six_dof_of(mission, model)
    sim = build_simulator(mission, six, end_time)
    recorder = MemoryRecorder(keep_states)
    # A state row each step only when something reads it: the states kept,
    # or the 6-DOF error columns' statistics (the 3-DOF rows have none).
    # Otherwise the first and the last rows only: a campaign run of the
    # 3-DOF model spent 12 to 28 % of its CPU time on rows nobody read.
    every_row = keep_states or six
    wall0 = time.perf_counter()
    if link == PYTHON_LINK:
        if six:
            raise FlightError("link python flies the 3-DOF guidance law only (model 3dof)")
        if link_delay_s or link_loss:
            raise FlightError("link python has no wire: no link delay or loss")
        result = _fly_python(sim, recorder, every_row)
        name = PYTHON_LINK
    else:
        box = _make_link(link, six, link_delay_s, link_loss, net_seed, link_options)
        # per-step records only where they are kept or feed the error
        # statistics (the 6-DOF rows): else the in-process box flies the
        # simulator's compiled loop (Runner._fly_law)
        options = RunOptions(timeout_s=mission.timeout_s, retries=mission.retries,
                             diag=False, check_init=True, step_records=every_row)
        result = Runner(sim, box, recorder, options).run()
        name = box.name
    wall = time.perf_counter() - wall0
    # both vehicle models record each separated stage (simulator.Jettison)
    known = impacts and hasattr(sim, "jettisoned")
    falls = debris.impacts(mission, sim.jettisoned) if known else []
    return Flight(result.summary, result.aborted, falls, recorder.error_stats(),
                  recorder.rows, wall, result.stats.steps, name, sim.state_row(), known)


def build_simulator(mission: Any, six: bool, end_time: float | None) -> Any:
    """The vehicle model a mission flies: the rigid-body launcher (six) or
    the 3-DOF point mass. A mission the model refuses is a FlightError
    ("mission: ...")."""
    try:
        if six:
            from .sim.launcher import RigidLauncher
            return RigidLauncher(mission, end_time=end_time)
        from .simulator import Simulator
        return Simulator(mission, end_time=end_time)
    except ValueError as e:
        raise FlightError(f"mission: {e}") from None


def _make_link(spec: str, six: bool, delay_s: float, loss: float, net_seed: int,
               options: Any) -> Any:
    import dataclasses
    from .transports import LinkOptions, LinkSpecError, NetemConfig, make_link
    if options is None:
        options = LinkOptions()
    net = None
    if delay_s or loss:
        try:
            net = NetemConfig(delay_s, 0.0, loss, net_seed)
        except ValueError as e:
            raise FlightError(str(e)) from None
    options = dataclasses.replace(
        options, net=net or options.net, plant=six,
        app=options.app or ("launcher" if six and spec in ("sil", "inprocess", "simavr") else None))
    try:
        return make_link(spec, options)
    except LinkSpecError as e:
        raise FlightError(str(e)) from None


def _fly_python(sim: Any, recorder: MemoryRecorder, every_row: bool = True) -> RunResult:
    """The runner's data loop with the Python guidance law for the box
    (every step's state row, or the first and the last only)."""
    from .guidance import Guidance
    from .runner import RunStats
    box = Guidance(sim.init).command
    stats = RunStats()
    limit = int(sim.mission.time_limit_s / sim.init.time_step) + 10
    for _ in range(limit):
        if sim.finished:
            break
        ctrl = box(sim.data())
        sim.apply(ctrl)
        if every_row or not stats.steps:
            recorder.state(sim.state_row())
        stats.steps += 1
        sim.step()
    recorder.state(sim.state_row())
    return RunResult(stats, None, sim.summary(), sim.t)

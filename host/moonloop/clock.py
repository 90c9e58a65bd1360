"""Which clock a run keeps (docs/host.md, "Clocks").

lockstep (the default): the simulator waits for every CTRL; the link's delay,
loss and jitter cost wall time only, and the trajectory is the same over
every link.

deadline: the simulator advances regardless. Each CTRL takes effect at the
simulated time it arrives, its DATA's send time plus the link's latency:
  emulated  simavr: the emulated cycles from the DATA's first byte fed to the
            CTRL's last byte sent;
  ideal     sil (a process on pipes): the box computes in no simulated time;
            an answer counts as arriving at the step in which the runner read
            it (a box that answers DATA k after DATA k+N came has answered N
            steps late);
  wall      serial, tcp: the wall clock, the run paced in real time;
and netem, when it wraps an emulated or ideal link, adds its delay model in
simulated time (no wall-clock sleeps), with its seed's draws. A CTRL whose
latency exceeds the deadline (default one TimeStep) is late: it applies on
arrival (late = "apply") or is dropped ("drop"). A lost CTRL never comes.
Either way the previous command is held.

The 3-DOF point mass takes one command per TimeStep (as Moon2.0): a CTRL
arriving at T_k + L applies from the first step start at or after it. The
6-DOF plant loop applies it at the physics step it arrives in.

`CommandBook` is the bookkeeping of one deadline run: what was sent when,
what arrived when, which command is in effect, and the per-step columns
(cmd_age_ms, cmd_latency_ms, cmd_late, cmd_held) and the summary's "clock"
section.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, Generic, TypeVar

CLOCKS = ("lockstep", "deadline")
LATE_POLICIES = ("apply", "drop")
LINK_CLOCKS = ("emulated", "ideal", "wall")
# Two times closer than this are the same instant (the step grid is built
# from multiplications, the latencies from sums).
TIME_EPS_S = 1e-9

C = TypeVar("C")


class ClockError(ValueError):
    """A clock setting that cannot be used; the message names it."""


@dataclass(frozen=True)
class ClockSettings:
    mode: str = "lockstep"
    deadline_s: float | None = None      # None: one TimeStep
    late: str = "apply"                  # what a late CTRL does: apply on arrival, or drop

    def __post_init__(self) -> None:
        if self.mode not in CLOCKS:
            raise ClockError(f"clock {self.mode!r}: expected " + " or ".join(CLOCKS))
        if self.late not in LATE_POLICIES:
            raise ClockError(f"late CTRL policy {self.late!r}: expected "
                             + " or ".join(LATE_POLICIES))
        if self.deadline_s is not None and not (math.isfinite(self.deadline_s)
                                                and self.deadline_s > 0):
            raise ClockError(f"deadline {self.deadline_s!r} s: expected a positive time")

    @property
    def deadline(self) -> bool:
        return self.mode == "deadline"

    def deadline_for(self, time_step_s: float) -> float:
        return self.deadline_s if self.deadline_s is not None else float(time_step_s)


def link_clock(link: object) -> str:
    """How a link's latency is measured in deadline mode: 'emulated',
    'ideal' or 'wall' (see the module docstring). A netem wrapper has the
    clock of the link it wraps."""
    inner = getattr(link, "inner", None)
    if inner is not None and hasattr(link, "config") and hasattr(link, "counters"):
        return link_clock(inner)
    declared = getattr(link, "deadline_clock", None)
    if declared in LINK_CLOCKS:
        return declared
    from .transports.sil import SilLink
    if isinstance(link, SilLink):
        return "ideal"
    try:
        from .transports.simavr import SimavrLink
    except ImportError:           # pragma: no cover - simavr.py is always there
        return "wall"
    return "emulated" if isinstance(link, SimavrLink) else "wall"


def emulated_latency_s(cycles: dict[str, int], freq_hz: int) -> float | None:
    """simavr: from the cycle the DATA's first byte began to be fed
    ('xfer_start', where the MCU stood when the exchange began) to the cycle
    the CTRL's last byte was sent; None without the stamps."""
    start, tx_last = cycles.get("xfer_start"), cycles.get("tx_last")
    if start is None or not tx_last or tx_last < start:
        return None
    return (tx_last - start) / freq_hz


@dataclass
class Arrival(Generic[C]):
    key: float                  # the DATA's time stamp
    sent_t: float               # the DATA's send time (simulated)
    at_t: float                 # when the CTRL reaches the simulator (simulated)
    ctrl: C
    late: bool

    @property
    def latency_s(self) -> float:
        return self.at_t - self.sent_t


@dataclass
class ClockCounts:
    """summary.json's "clock" counts."""
    data_sent: int = 0
    arrived: int = 0            # CTRLs that reached the simulator (late ones included)
    on_time: int = 0
    late_applied: int = 0
    late_dropped: int = 0
    superseded: int = 0         # arrived after an answer to a newer DATA: never applied
    duplicate: int = 0          # a second answer for the same DATA
    foreign: int = 0            # an answer for a DATA never sent
    steps: int = 0              # rows written
    held_steps: int = 0         # steps in which no fresh command took effect
    late_steps: int = 0         # steps in which a late command took effect


class CommandBook(Generic[C]):
    """One deadline run's commands: sent, arrived, in effect."""

    def __init__(self, settings: ClockSettings, time_step_s: float) -> None:
        self.settings = settings
        self.time_step_s = float(time_step_s)
        self.deadline_s = settings.deadline_for(time_step_s)
        self.counts = ClockCounts()
        self.latencies_s: list[float] = []
        self._sent: dict[float, float] = {}        # key -> send time, not answered yet
        self._answered: set[float] = set()
        self._queue: list[Arrival[C]] = []         # arrived, not in effect yet (by at_t)
        self.current: Arrival[C] | None = None     # the command in effect
        self._newest_key = -math.inf               # the newest DATA answered so far
        self.worst_held_age_s = 0.0
        self._last_t = -math.inf                   # the last step's time

    # ---- events ------------------------------------------------------------
    def sent(self, key: float, t_s: float) -> None:
        self.counts.data_sent += 1
        if key not in self._sent and key not in self._answered:
            self._sent[key] = t_s

    def sent_time(self, key: float) -> float | None:
        return self._sent.get(key)

    def is_open(self, key: float) -> bool:
        """Sent and not answered yet."""
        return key in self._sent

    def classify(self, key: float) -> str:
        """'open', 'duplicate' or 'foreign' for a CTRL's time stamp."""
        if key in self._sent:
            return "open"
        return "duplicate" if key in self._answered else "foreign"

    def arrived(self, key: float, at_t: float, ctrl: C) -> Arrival[C] | None:
        """A CTRL for DATA `key` reaches the simulator at simulated time
        at_t. Returns its Arrival when it is queued to take effect, None
        when it was dropped (late under late = "drop") or not for an open
        DATA (counted)."""
        kind = self.classify(key)
        if kind != "open":
            setattr(self.counts, kind, getattr(self.counts, kind) + 1)
            return None
        sent_t = self._sent.pop(key)
        self._answered.add(key)
        at_t = max(at_t, sent_t)
        a = Arrival(key, sent_t, at_t, ctrl, late=at_t - sent_t > self.deadline_s + TIME_EPS_S)
        self.counts.arrived += 1
        self.latencies_s.append(a.latency_s)
        if a.late and self.settings.late == "drop":
            self.counts.late_dropped += 1
            return None
        self._queue.append(a)
        self._queue.sort(key=lambda x: x.at_t)
        return a

    def take_effect(self, until_t: float) -> list[Arrival[C]]:
        """The arrivals due by until_t, in order of arrival; the newest DATA's
        answer among them becomes the command in effect (an answer older than
        the command in effect is superseded, never applied)."""
        due = [a for a in self._queue if a.at_t <= until_t + TIME_EPS_S]
        self._queue = [a for a in self._queue if a.at_t > until_t + TIME_EPS_S]
        applied: list[Arrival[C]] = []
        for a in due:
            if a.key < self._newest_key:
                self.counts.superseded += 1
                continue
            self._newest_key = a.key
            self.current = a
            applied.append(a)
            if a.late:
                self.counts.late_applied += 1
            else:
                self.counts.on_time += 1
        return applied

    # ---- per step ------------------------------------------------------------
    def columns(self, t_s: float, applied: list[Arrival[C]]) -> dict[str, float]:
        """states.csv's columns for the step starting at t_s: the age of the
        command in effect (ms; NaN before the first), the latency of the
        newest command that took effect in this step (NaN when none did),
        and whether it was late, or held (no fresh command took effect)."""
        c = self.counts
        c.steps += 1
        self._last_t = max(self._last_t, t_s)
        held = not applied
        late = bool(applied) and applied[-1].late
        c.held_steps += held
        c.late_steps += late
        age = t_s - self.current.sent_t if self.current is not None else math.nan
        if held and self.current is not None:
            self.worst_held_age_s = max(self.worst_held_age_s, age)
        return {"cmd_age_ms": age * 1e3,
                "cmd_latency_ms": applied[-1].latency_s * 1e3 if applied else math.nan,
                "cmd_late": float(late), "cmd_held": float(held)}

    @property
    def in_flight(self) -> int:
        """Unanswered DATA blocks sent so recently (within the longest latency
        seen, or the deadline) that their answer could still have been on
        its way when the run ended."""
        window = max([self.deadline_s, *self.latencies_s])
        return sum(1 for t in self._sent.values() if t > self._last_t - window - TIME_EPS_S)

    @property
    def lost(self) -> int:
        """DATA blocks never answered, those still in flight at the end apart."""
        return len(self._sent) - self.in_flight

    def summary(self, link_clock_kind: str) -> dict[str, Any]:
        from .runner import latency_summary
        c = self.counts
        return {"mode": self.settings.mode, "link_clock": link_clock_kind,
                "deadline_ms": self.deadline_s * 1e3, "late_policy": self.settings.late,
                "data_sent": c.data_sent, "ctrl_arrived": c.arrived, "on_time": c.on_time,
                "late": c.late_applied + c.late_dropped, "late_applied": c.late_applied,
                "late_dropped": c.late_dropped, "lost": self.lost,
                "in_flight_at_end": self.in_flight,
                "superseded": c.superseded, "duplicate": c.duplicate, "foreign": c.foreign,
                "steps": c.steps, "held_steps": c.held_steps, "late_steps": c.late_steps,
                "latency": latency_summary(self.latencies_s),
                "worst_held_age_ms": self.worst_held_age_s * 1e3}


def lockstep_summary() -> dict[str, Any]:
    return {"mode": "lockstep"}


__all__ = ["Arrival", "CLOCKS", "ClockCounts", "ClockError", "ClockSettings", "CommandBook",
           "LATE_POLICIES", "LINK_CLOCKS", "emulated_latency_s", "link_clock",
           "lockstep_summary"]

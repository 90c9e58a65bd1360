"""The one loop that closes every link: send DATA, wait for the CTRL with a
time-out, match its Tt, apply it, step the simulator; log everything as it
goes.

On a time-out the runner goes to PAUSE: it logs it and resends the same DATA,
up to `retries` times; then it stops with RunAborted, whose message names the
link and the last good step. A CTRL whose Tt is not the DATA just sent is
discarded and counted:
  late       it answers an earlier DATA that was sent (for example the
             answer to a DATA the runner had already resent or given up on);
  duplicate  more answers for an earlier DATA than it was sent;
  foreign    a time stamp the runner never sent.
Tt is compared by value with the time stamp text sent, so `.05` and `0.05`
match and a float32 re-print (`0.050000001`) does not, as in Moon2.0.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
import logging
import math
import time
from typing import Any, Callable, Protocol

from . import protocol
from .clock import ClockSettings, CommandBook, emulated_latency_s, link_clock
from .models.pointmass import FLY_CTRL, FLY_LAW, FLY_STEP
from .protocol import Ctrl, ProtocolError
from .transports.base import Link, SensorSample, supports_plant, supports_split_plant

log = logging.getLogger(__name__)

HISTORY_STEPS = 4096          # past time stamps kept to classify stray CTRLs
STRAY_LOG_LIMIT = 32          # stray blocks written to the transcript per exchange


class RunAborted(RuntimeError):
    """The black box stopped answering (or the link died); names the link
    and the last good step."""


class SimulatorLike(Protocol):
    """What the runner needs of simulator.Simulator."""

    @property
    def init(self) -> protocol.Init: ...
    def data(self) -> protocol.Data: ...
    def apply(self, ctrl: Ctrl) -> None: ...
    def step(self) -> None: ...
    @property
    def finished(self) -> bool: ...
    def sensors(self) -> SensorSample: ...
    def state_row(self) -> dict[str, float]: ...
    def summary(self) -> dict: ...


class Recorder(Protocol):
    """Where a run goes (reports.RunRecorder writes out/<run-id>/)."""

    def sent(self, t: float, wire: bytes) -> None: ...
    def sent_text(self, t: float, text: str) -> None: ...
    def received(self, t: float, block: bytes) -> None: ...
    def sensors(self, t: float, sample: SensorSample) -> None: ...
    def note(self, t: float, text: str) -> None: ...
    def state(self, row: dict[str, Any]) -> None: ...
    def flush(self) -> None: ...


@dataclass
class RunOptions:
    timeout_s: float = 2.0            # wait for each CTRL
    retries: int = 3                  # resends of the same DATA after a time-out
    terminator: bytes = b"\x00"       # ends each block sent (NUL as Moon2.0)
    realtime: bool = False            # pace steps to the wall clock
    send_init: bool = True
    diag: bool = False                # ask the black box for DIAG at the end
    # After INIT, ask DIAG whether the box accepted it (moonloop's firmware
    # counts INITs since reset); resend it when not. A box that does not
    # answer DIAG (a foreign one) gets a warning instead.
    check_init: bool = True
    progress: Callable[[float], None] | None = None   # called with T now and then
    progress_every: int = 200         # steps between progress calls
    # False (campaigns): no per-step records; the transcript keeps INIT,
    # DIAG, the notes and every block that was not the step's CTRL, and
    # states.csv its first and last rows. summary.json is the same.
    step_records: bool = True
    # Plant loop: integrate each physics step while the box runs it, when the
    # link can start a step and finish it apart and the vehicle's actuators
    # lag by more than a step (the results are the same either way).
    overlap: bool = True
    # lockstep (wait for every CTRL) or deadline (fly on; clock.py)
    clock: ClockSettings = field(default_factory=ClockSettings)


@dataclass
class RunStats:
    """Counts of one run (summary.json "link" section)."""
    steps: int = 0                    # DATA blocks answered and applied
    data_sent: int = 0                # DATA blocks sent, resends included
    resends: int = 0
    timeouts: int = 0                 # waits that ended without the CTRL
    received: int = 0                 # blocks received
    late: int = 0
    duplicate: int = 0
    foreign: int = 0
    malformed: int = 0                # blocks that did not parse
    malformed_reasons: dict[str, int] = field(default_factory=dict)
    unexpected: int = 0               # well-formed blocks that are not CTRL
    not_unit: int = 0                 # accepted CTRLs whose vector is not unit
    realtime_overruns: int = 0        # steps that started late (--realtime)
    paced_steps: int = 0              # steps paced to the wall clock
    init_resends: int = 0             # INIT sent again: the box had not accepted it
    init_confirmed: bool | None = None  # DIAG said the box holds INIT (None: not asked/no answer)
    unlogged: int = 0                 # stray blocks counted but not written (a flood)
    plant_steps: int = 0              # physics steps exchanged with the box (plant mode)
    data_skipped: int = 0             # DATA times not sent: the last DATA was still unanswered
    latencies_s: list[float] = field(default_factory=list)

    def count_malformed(self, error: ProtocolError) -> None:
        self.malformed += 1
        reason = str(error).split(":")[0][:60]
        self.malformed_reasons[reason] = self.malformed_reasons.get(reason, 0) + 1


@dataclass
class RunResult:
    stats: RunStats
    aborted: str | None               # RunAborted's message, if it stopped early
    summary: dict                     # the simulator's summary
    last_good_t: float | None
    diag: dict[str, float] | None = None
    clock: dict[str, Any] = field(default_factory=lambda: {"mode": "lockstep"})


class _History:
    """How often each recent DATA time stamp was sent and answered."""

    def __init__(self) -> None:
        self.sent: dict[float, int] = {}
        self.answered: dict[float, int] = {}
        self._order: deque[float] = deque()

    def on_sent(self, key: float) -> None:
        if key not in self.sent:
            self._order.append(key)
            if len(self._order) > HISTORY_STEPS:
                old = self._order.popleft()
                self.sent.pop(old, None)
                self.answered.pop(old, None)
            self.sent[key] = 1
        else:
            self.sent[key] += 1

    def on_answer(self, key: float) -> None:
        self.answered[key] = self.answered.get(key, 0) + 1

    def classify(self, key: float) -> str:
        """'late', 'duplicate' or 'foreign' for a CTRL not matching now."""
        sent = self.sent.get(key)
        if sent is None:
            return "foreign"
        got = self.answered.get(key, 0) + 1
        self.answered[key] = got
        return "late" if got <= sent else "duplicate"


@dataclass(frozen=True)
class _InFlight:
    """A DATA sent in plant mode and not answered yet (times: the box's clock)."""
    key: float
    t_text: str
    text: str
    box_t: float                  # when it was first sent
    resent_at: float              # when it was last sent
    resends: int = 0


@dataclass
class _Strays:
    """Blocks of one exchange that were not its CTRL."""
    seen: int = 0
    unlogged: int = 0
    kinds: dict[str, int] = field(default_factory=dict)   # late/duplicate/foreign CTRLs

    def said(self) -> str:
        """', but 3 CTRLs with other time stamps came (2 foreign, 1 late)'"""
        n = sum(self.kinds.values())
        if not n:
            return ""
        parts = ", ".join(f"{v} {k}" for k, v in sorted(self.kinds.items()))
        return f", but {n} CTRL{'s' if n > 1 else ''} with other time stamps came ({parts})"


def _tt_key(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan


class Runner:
    """Runs one simulator against one link, recording as it goes."""

    def __init__(self, sim: SimulatorLike, link: Link, recorder: Recorder,
                 options: RunOptions | None = None) -> None:
        self.sim = sim
        self.link = link
        self.rec = recorder
        self.opt = options or RunOptions()
        self.stats = RunStats()
        self._history = _History()
        self._t0 = time.perf_counter()
        self._last_good_t: float | None = None
        self._last_good_text = "none"
        self._strays = _Strays()
        self._book: CommandBook[Ctrl] | None = None
        self._arrival_exchange: Any = None     # the link's stamps of the last CTRL read
        self._link_clock = link_clock(link)

    def _now(self) -> float:
        return time.perf_counter() - self._t0

    # ---- the loop -------------------------------------------------------------
    def run(self) -> RunResult:
        """Open the link, fly, close the link. LinkError and RunAborted end
        the run early; both are reported in the result, never raised."""
        from .transports.base import LinkError
        aborted: str | None = None
        diag = None
        self._t0 = time.perf_counter()
        try:
            if self.opt.clock.deadline:
                self._book = CommandBook(self.opt.clock, self.sim.init.time_step)
                # netem's delays in simulated time from the first block (INIT)
                set_virtual = getattr(self.link, "set_virtual", None)
                if self._link_clock != "wall" and callable(set_virtual):
                    set_virtual(True)
            self.link.open()
            self._t0 = time.perf_counter()
            if self.opt.send_init:
                self._send_text(protocol.format_init(self.sim.init))
                if self.opt.check_init and not supports_plant(self.link):
                    self._confirm_init()
            self._loop()
            if self.opt.diag:
                diag = self.query_diag()
                if diag is not None and self.opt.send_init and diag.get("inits") == 0:
                    raise RunAborted(
                        f"{self.link.name}: the black box no longer holds the mission's "
                        f"INIT (DIAG inits = 0 after {self.stats.steps} steps): it was "
                        "reset during the run and flew on without it")
        except (RunAborted, LinkError) as e:
            aborted = str(e)
            self.rec.note(self._now(), f"ABORT {aborted}")
            log.info("%s", aborted)      # the caller reports it
        except ProtocolError as e:       # a DATA the simulator cannot write
            aborted = (f"step {self.stats.steps} (T={self._last_good_text}): "
                       f"the simulator's state cannot be sent: {e}")
            self.rec.note(self._now(), f"ABORT {aborted}")
            log.info("%s", aborted)      # the caller reports it
        except KeyboardInterrupt:
            aborted = (f"interrupted by the user after step {self.stats.steps} "
                       f"(T={self._last_good_text})")
            self.rec.note(self._now(), f"ABORT {aborted}")
        finally:
            self._final_row()
            self.rec.note(self._now(), f"END steps {self.stats.steps}")
            self.rec.flush()
            try:
                self.link.close()
            except LinkError as e:       # closing a dead link says nothing new
                log.debug("closing %s: %s", self.link.name, e)
        clock = (self._book.summary(self._link_clock) if self._book is not None
                 else {"mode": self.opt.clock.mode})
        return RunResult(self.stats, aborted, self.sim.summary(),
                         self._last_good_t, diag, clock)

    def _loop(self) -> None:
        if supports_plant(self.link) and hasattr(self.sim, "advance"):
            self._plant_loop()
        elif self._book is not None:
            self._deadline_loop(self._book)
        else:
            self._data_loop()

    def _data_loop(self) -> None:
        sim, rec, opt, stats = self.sim, self.rec, self.opt, self.stats
        terminator = opt.terminator
        wall0 = time.perf_counter()
        t_first: float | None = None
        # Links with no virtual sensors (sil without a sensor source, serial,
        # tcp) say so; the others get the samples before each DATA.
        uses_sensors = getattr(self.link, "uses_sensors", True)
        law = self._compiled_law(uses_sensors)
        while not sim.finished:
            if law is not None and stats.steps and self._fly_law(law):
                continue
            data = sim.data()
            text = protocol.format_data(data)
            t_text = text[6:text.index(",", 6)]
            if opt.realtime:
                if t_first is None:
                    t_first, wall0 = data.T, time.perf_counter()
                self._pace(wall0 + (data.T - t_first))
            if uses_sensors:
                sample = sim.sensors()
                self.link.set_sensors(sample)
                rec.sensors(self._now(), sample)
            ctrl = self._exchange(text, t_text, terminator)
            exchange = self.link.last_exchange()
            latency = exchange.latency_s
            if latency is None:
                latency = self._measured_latency
            stats.latencies_s.append(latency)
            if not ctrl.is_unit:
                stats.not_unit += 1
            sim.apply(ctrl)
            if opt.step_records or not stats.steps:
                row = sim.state_row()
                row.update(_ctrl_columns(ctrl, latency))
                for k, v in exchange.cycles.items():
                    row["cycles_" + k] = v
                for k, v in exchange.actuators.items():
                    row["act_" + k] = v
                rec.state(row)           # flushed while the next DATA is answered
            stats.steps += 1
            self._last_good_t = data.T
            self._last_good_text = t_text
            if opt.progress is not None and stats.steps % opt.progress_every == 0:
                opt.progress(data.T)
            sim.step()
        if opt.progress is not None:
            opt.progress(self._last_good_t or 0.0)

    # ---- the compiled flight loop (in process, no records) ---------------------------
    def _compiled_law(self, uses_sensors: bool) -> Any:
        """The link's law as the simulator's compiled loop calls it, when
        this run can fly it there: a link that offers one (InProcessLink.
        law_entry), a simulator that has the loop (Simulator.fly_law), no
        per-step records, no pacing, no sensors. Else None."""
        opt = self.opt
        entry = getattr(self.link, "law_entry", None)
        fly = getattr(self.sim, "fly_law", None)
        if (opt.step_records or opt.realtime or uses_sensors or not callable(entry)
                or not callable(fly)):
            return None
        got = entry()
        if got is None:
            return None
        address, fields = got
        flight = getattr(self.sim, "_flight", None)
        if flight is None or fields & ~flight.data_fields:
            return None                  # the law reads a field the loop does not give
        return flight.law(address)

    def _fly_law(self, law: Any) -> bool:
        """Steps flown by the compiled loop up to the next one that needs the
        simulator, counted as the text path counts them (one DATA sent, one
        CTRL received and applied each; the latency, the loop's time per
        step). False when the law refused the DATA: that step goes through
        the text (which names the problem)."""
        sim, opt, stats = self.sim, self.opt, self.stats
        n = 1 << 40
        if opt.progress is not None:
            n = opt.progress_every - stats.steps % opt.progress_every
        start = time.perf_counter()
        run = sim.fly_law(law, n)
        took = time.perf_counter() - start
        flown = run.flown
        if not flown:
            return False
        stats.steps += flown
        stats.data_sent += flown
        stats.received += flown
        stats.not_unit += run.not_unit
        stats.latencies_s.extend([took / flown] * flown)
        self._last_good_t = run.t
        self._last_good_text = protocol.format_number(run.t)
        if run.reason == FLY_CTRL:            # a change of command: the simulator's
            assert run.ctrl is not None
            st, nt, rt, u, v, w = run.ctrl
            sim.apply(Ctrl(self._last_good_text, st, nt, rt, u, v, w,
                           protocol.unit_error(u, v, w)))
            sim.step()
        elif run.reason == FLY_STEP:          # a step with an event inside
            sim.step()
        if opt.progress is not None and stats.steps % opt.progress_every == 0:
            opt.progress(run.t)
        return run.reason != FLY_LAW

    # ---- the deadline clock (3-DOF) --------------------------------------------
    def _deadline_loop(self, book: "CommandBook[Ctrl]") -> None:
        """The simulator flies on: each step sends its DATA, reads what the
        box answered (placing each CTRL in simulated time by the link's
        clock, clock.py), applies the commands due by the step's start and
        steps. No PAUSE and no resend: a CTRL that does not come is lost and
        the previous command is held."""
        sim, rec, opt, stats = self.sim, self.rec, self.opt, self.stats
        dt = float(sim.init.time_step)
        wall = self._link_clock == "wall"
        paced = wall or opt.realtime          # a real board is always paced
        uses_sensors = getattr(self.link, "uses_sensors", True)
        wall0, t_first = time.perf_counter(), None
        up_delays: dict[float, float] = {}
        while not sim.finished:
            data = sim.data()
            text = protocol.format_data(data)
            t_text = text[6:text.index(",", 6)]
            key = float(t_text)
            if paced:
                if t_first is None:
                    t_first, wall0 = data.T, time.perf_counter()
                self._pace(wall0 + (data.T - t_first))
                stats.paced_steps += 1
            if uses_sensors:
                sample = sim.sensors()
                self.link.set_sensors(sample)
                rec.sensors(self._now(), sample)
            up = self._send_deadline(text, t_text, key, data.T, book)
            if up is not None:
                up_delays[key] = up
            if wall:
                assert t_first is not None
                self._collect_wall(book, wall0 + (data.T + dt - t_first), wall0, t_first)
            else:
                self._collect_virtual(book, key if up is not None else None, data.T, up_delays)
            applied = self._apply_taken(book.take_effect(data.T))
            row = sim.state_row()
            row.update(_current_columns(book))
            row.update(book.columns(data.T, applied))
            exchange = self._arrival_exchange or self.link.last_exchange()
            for k, v in exchange.cycles.items():
                row["cycles_" + k] = v
            for k, v in exchange.actuators.items():
                row["act_" + k] = v
            rec.state(row)
            if opt.progress is not None and book.counts.steps % opt.progress_every == 0:
                opt.progress(data.T)
            sim.step()
        if opt.progress is not None:
            opt.progress(self._last_good_t or 0.0)

    def _send_deadline(self, text: str, t_text: str, key: float, t: float,
                       book: "CommandBook[Ctrl]") -> float | None:
        """Sends one DATA; returns the network's one-way delay for it (0
        without netem in virtual mode), None when the network lost it."""
        wire = text.encode("ascii") + self.opt.terminator
        if len(wire) - len(self.opt.terminator) > protocol.BLOCK_MAX:
            raise ProtocolError(f"DATA T={t_text}: {len(wire)} bytes, over the "
                                f"{protocol.BLOCK_MAX}-byte block limit")
        self._history.on_sent(key)
        book.sent(key, t)
        self.link.send(wire)
        self.rec.sent_text(self._now(), text)
        self.rec.flush()
        self.stats.data_sent += 1
        self._strays = _Strays()
        if getattr(self.link, "virtual", False):
            return getattr(self.link, "sent_delay", 0.0)
        return 0.0

    def _deadline_ctrl(self, block: bytes, book: "CommandBook[Ctrl]") -> Ctrl | None:
        """The CTRL in block when it answers a DATA still open; strays are
        counted and logged as in lockstep."""
        self.stats.received += 1
        ctrl = self._parse_reply(block)
        if ctrl is None:
            return None
        key = _tt_key(ctrl.tt_text)
        kind = book.classify(key)
        if kind == "open":
            self.rec.received(self._now(), block)
            self._history.on_answer(key)
            return ctrl
        kind = "foreign" if kind == "foreign" else "duplicate"
        setattr(self.stats, kind, getattr(self.stats, kind) + 1)
        self._strays.kinds[kind] = self._strays.kinds.get(kind, 0) + 1
        self._log_stray(block, f"discarded {kind} CTRL Tt={ctrl.tt_text}")
        return None

    def _apply_taken(self, taken: list) -> list:
        """The deadline clock's commands that take effect now, applied in
        order and counted (the CTRL-driven loops' one bookkeeping)."""
        for a in taken:
            if not a.ctrl.is_unit:
                self.stats.not_unit += 1
            self.sim.apply(a.ctrl)
            self.stats.steps += 1
            self._last_good_t = a.key
            self._last_good_text = a.ctrl.tt_text
        return taken

    def _arrive(self, book: "CommandBook[Ctrl]", ctrl: Ctrl, at_t: float) -> None:
        key = _tt_key(ctrl.tt_text)
        before = book.counts.late_dropped
        arrival = book.arrived(key, at_t, ctrl)
        latency = book.latencies_s[-1] if book.latencies_s else 0.0
        self.stats.latencies_s.append(latency)
        if arrival is None and book.counts.late_dropped > before:
            self.rec.note(self._now(), f"late CTRL Tt={ctrl.tt_text} dropped: "
                          f"{latency * 1e3:.3f} ms > deadline {book.deadline_s * 1e3:g} ms")

    def _collect_virtual(self, book: "CommandBook[Ctrl]", key: float | None, t: float,
                         up_delays: dict[float, float]) -> None:
        """Emulated and ideal links: wait (up to timeout_s of wall time, when
        the DATA went out) for the box's answer, a CTRL for any open DATA,
        then take whatever else is already there; place each CTRL in
        simulated time."""
        link, opt = self.link, self.opt
        virtual = getattr(link, "virtual", False)
        wait = opt.timeout_s if key is not None else 0.0
        freq = _freq_hz(link)
        self._arrival_exchange = None
        for _ in range(STRAY_LOG_LIMIT * 8):
            block = link.receive(wait)
            if block is None:
                break
            ctrl = self._deadline_ctrl(block, book)
            if ctrl is None:
                continue
            tt = _tt_key(ctrl.tt_text)
            sent_t = book.sent_time(tt)
            assert sent_t is not None
            box = 0.0
            self._arrival_exchange = link.last_exchange()
            if self._link_clock == "emulated":
                box = emulated_latency_s(self._arrival_exchange.cycles, freq) or 0.0
                at = sent_t + up_delays.pop(tt, 0.0) + box
            else:           # ideal: computed at once, read in this step
                at = max(t, sent_t + up_delays.pop(tt, 0.0))
            if virtual:
                at += getattr(link, "received_delay", 0.0)
            self._arrive(book, ctrl, at)
            wait = 0.0          # the box has answered: take what else is there, no more
        self._close_strays()
        if key is not None and book.is_open(key) and not virtual:
            self.stats.timeouts += 1      # a wait that ran out (netem's losses are counted there)

    def _collect_wall(self, book: "CommandBook[Ctrl]", until_wall: float, wall0: float,
                      t_first: float) -> None:
        """A real board: read until the next step is due on the wall clock;
        each CTRL arrives at the simulated time of its wall-clock arrival."""
        for _ in range(STRAY_LOG_LIMIT * 8):
            remaining = until_wall - time.perf_counter()
            block = self.link.receive(max(0.0, remaining))
            if block is None:
                break
            ctrl = self._deadline_ctrl(block, book)
            if ctrl is not None:
                self._arrive(book, ctrl, t_first + (time.perf_counter() - wall0))
            if remaining <= 0:
                break
        self._close_strays()

    # ---- the physical loop (plant mode) -----------------------------------------
    def _plant_loop(self) -> None:
        """One exchange with the box per physics step (docs/physical-loop.md):
        the sensors from the truth go in, the valve and coil readback comes
        out, and the vehicle flies on its own dynamics. DATA goes out at each
        DATA time; its CTRL (St, Nt, Rt, and the box's attitude estimate) is
        applied from the end of the physics step it arrives in, measured on
        the box's own clock (the box sent it during that step). The physics
        never waits for the box: a DATA time whose predecessor is still
        unanswered sends nothing (data_skipped), and a box silent for
        timeout_s of its time is resent to, then given up.

        When the link can start a step and finish it apart and the vehicle's
        actuators lag by more than the step (sim.actuation_lags(): a servo
        dead time longer than physics_dt), the host integrates the step while
        the box runs it and commands the servos from the step's start after:
        the same numbers as in sequence, in about the time of the slower of
        the two instead of their sum."""
        sim, rec, opt, stats = self.sim, self.rec, self.opt, self.stats
        if self._book is not None:
            self._plant_deadline_loop(self._book)
            return
        split = opt.overlap and supports_split_plant(self.link)
        lags = getattr(sim, "actuation_lags", None)
        pending: _InFlight | None = None
        ctrl: Ctrl | None = None
        box_t = 0.0
        first_row = True
        while not sim.finished:
            data = sim.data()
            text = protocol.format_data(data)
            t_text = text[6:text.index(",", 6)]
            if pending is None:
                pending = self._send_data(text, t_text, box_t)
            else:
                stats.data_skipped += 1
            latency = None
            while True:
                if split and lags is not None and lags():
                    t0 = sim.t
                    self.link.plant_begin(sim.next_physics_dt, sim.sense())  # type: ignore[attr-defined]
                    reached = sim.advance()
                    readback = self.link.plant_end()  # type: ignore[attr-defined]
                    sim.actuate(readback, at=t0)
                else:
                    readback = self.link.plant_step(sim.next_physics_dt, sim.sense())
                    sim.actuate(readback)
                    reached = sim.advance()
                stats.plant_steps += 1
                box_t = readback.t_s
                if pending is not None:
                    got = self._collect(pending, box_t)
                    if got is not None:
                        ctrl, latency = got, box_t - pending.box_t
                        self._accept(ctrl, pending.t_text, latency)
                        pending = None
                    else:
                        pending = self._check_silence(pending, box_t)
                if reached:
                    break
            if opt.step_records or first_row:
                first_row = False
                row = sim.state_row()
                if ctrl is not None:
                    row.update(_ctrl_columns(ctrl, latency if latency is not None else math.nan))
                for k, v in self.link.last_exchange().actuators.items():
                    row["act_" + k] = v
                rec.state(row)
            if opt.progress is not None and stats.steps and stats.steps % opt.progress_every == 0:
                opt.progress(data.T)
        if opt.progress is not None:
            opt.progress(self._last_good_t or 0.0)

    def _plant_deadline_loop(self, book: "CommandBook[Ctrl]") -> None:
        """The physical loop under the deadline clock: every DATA goes out at
        its time (none skipped, none resent), each CTRL arrives at the end of
        the physics step whose blocks carried it (netem's delays, in virtual
        mode, on the same clock), and applies then unless it is late and
        late = "drop"; a lost one leaves the previous command held."""
        sim, rec, opt, stats = self.sim, self.rec, self.opt, self.stats
        box_t = 0.0
        while not sim.finished:
            data = sim.data()
            text = protocol.format_data(data)
            t_text = text[6:text.index(",", 6)]
            self._send_deadline(text, t_text, float(t_text), data.T, book)
            applied: list = []
            while True:
                readback = self.link.plant_step(sim.next_physics_dt, sim.sense())
                stats.plant_steps += 1
                box_t = readback.t_s
                sim.actuate(readback)
                for _ in range(STRAY_LOG_LIMIT * 8):
                    block = self.link.receive(0.0)
                    if block is None:
                        break
                    ctrl = self._deadline_ctrl(block, book)
                    if ctrl is not None:
                        self._arrive(book, ctrl, box_t)
                applied += self._apply_taken(book.take_effect(box_t))
                if sim.advance():
                    break
            self._close_strays()
            row = sim.state_row()
            row.update(_current_columns(book))
            row.update(book.columns(float(row.get("t", data.T)), applied))
            for k, v in self.link.last_exchange().actuators.items():
                row["act_" + k] = v
            rec.state(row)
            if opt.progress is not None and book.counts.steps % opt.progress_every == 0:
                opt.progress(data.T)
        if opt.progress is not None:
            opt.progress(self._last_good_t or 0.0)

    def _send_data(self, text: str, t_text: str, box_t: float) -> "_InFlight":
        wire = text.encode("ascii") + self.opt.terminator
        if len(wire) - len(self.opt.terminator) > protocol.BLOCK_MAX:
            raise ProtocolError(f"DATA T={t_text}: {len(wire)} bytes, over the "
                                f"{protocol.BLOCK_MAX}-byte block limit")
        key = float(t_text)
        self._history.on_sent(key)
        self.link.send(wire)
        if self.opt.step_records:
            self.rec.sent_text(self._now(), text)
        self.stats.data_sent += 1
        self._strays = _Strays()
        return _InFlight(key, t_text, text, box_t, box_t)

    def _collect(self, pending: "_InFlight", box_t: float) -> Ctrl | None:
        """The CTRL for `pending` among the blocks the box sent so far."""
        while (block := self.link.receive(0.0)) is not None:
            self.stats.received += 1
            ctrl = self._parse_reply(block)
            if ctrl is None:
                continue
            tt = _tt_key(ctrl.tt_text)
            if tt == pending.key:
                if self.opt.step_records:
                    self.rec.received(self._now(), block)
                self._history.on_answer(pending.key)
                self._close_strays()
                return ctrl
            kind = self._history.classify(tt)
            setattr(self.stats, kind, getattr(self.stats, kind) + 1)
            self._strays.kinds[kind] = self._strays.kinds.get(kind, 0) + 1
            self._log_stray(block, f"discarded {kind} CTRL Tt={ctrl.tt_text}")
        return None

    def _accept(self, ctrl: Ctrl, t_text: str, latency: float) -> None:
        stats = self.stats
        stats.latencies_s.append(latency)
        if not ctrl.is_unit:
            stats.not_unit += 1
        self.sim.apply(ctrl)
        stats.steps += 1
        self._last_good_t = float(t_text)
        self._last_good_text = t_text

    def _check_silence(self, pending: "_InFlight", box_t: float) -> "_InFlight":
        """After timeout_s of the box's time without the CTRL: PAUSE and
        resend the same DATA, up to `retries` times, then give up."""
        opt, stats = self.opt, self.stats
        if box_t - pending.resent_at < opt.timeout_s:
            return pending
        stats.timeouts += 1
        self._close_strays()
        if pending.resends >= opt.retries:
            raise RunAborted(
                f"{self.link.name}: no CTRL for DATA T={pending.t_text} after "
                f"{opt.retries} resends ({opt.timeout_s:g} s each, the box's time)"
                f"{self._strays.said()}; last good step {stats.steps} "
                f"(T={self._last_good_text})")
        message = (f"PAUSE {self.link.name}: no CTRL for DATA T={pending.t_text} within "
                   f"{opt.timeout_s:g} s{self._strays.said()}; resending "
                   f"({pending.resends + 1}/{opt.retries})")
        self.rec.note(self._now(), message)
        log.warning("%s", message)
        self._history.on_sent(pending.key)
        self.link.send(pending.text.encode("ascii") + opt.terminator)
        self.rec.sent_text(self._now(), pending.text)
        stats.data_sent += 1
        stats.resends += 1
        self._strays = _Strays()
        return _InFlight(pending.key, pending.t_text, pending.text, pending.box_t, box_t,
                         pending.resends + 1)

    def _pace(self, due: float) -> None:
        wait = due - time.perf_counter()
        if wait > 0:
            time.sleep(wait)
        elif wait < -0.5 * self.sim.init.time_step:
            self.stats.realtime_overruns += 1

    def _final_row(self) -> None:
        """The state after the last step (no command answers it)."""
        try:
            row = self.sim.state_row()
        except Exception as e:          # the report must survive a broken state
            log.debug("final state row: %s", e)
            return
        self.rec.state(row)

    # ---- one exchange -------------------------------------------------------
    _measured_latency = 0.0

    def _send_text(self, text: str) -> None:
        self.link.send(protocol.frame(text, self.opt.terminator))
        self.rec.sent_text(self._now(), text)

    def _exchange(self, text: str, t_text: str, terminator: bytes) -> Ctrl:
        """Send DATA and return its CTRL, resending on time-outs."""
        wire = text.encode("ascii") + terminator
        if len(wire) - len(terminator) > protocol.BLOCK_MAX:
            raise ProtocolError(f"DATA T={t_text}: {len(wire)} bytes, over the "
                                f"{protocol.BLOCK_MAX}-byte block limit")
        key = float(t_text)
        opt, stats = self.opt, self.stats
        for attempt in range(opt.retries + 1):
            self._history.on_sent(key)
            self.link.send(wire)
            sent_at = time.perf_counter()
            if opt.step_records:
                self.rec.sent_text(sent_at - self._t0, text)
                # The black box is working: flush the last step's records and
                # this DATA now, off the critical path.
                self.rec.flush()
            stats.data_sent += 1
            if attempt:
                stats.resends += 1
            self._strays = _Strays()
            ctrl = self._wait_ctrl(key, sent_at + opt.timeout_s)
            self._close_strays()
            if ctrl is not None:
                self._measured_latency = time.perf_counter() - sent_at
                return ctrl
            stats.timeouts += 1
            more = (f"resending ({attempt + 1}/{opt.retries})"
                    if attempt < opt.retries else "giving up")
            message = (f"PAUSE {self.link.name}: no CTRL for DATA T={t_text} "
                       f"within {opt.timeout_s:g} s{self._strays.said()}; {more}")
            self.rec.note(self._now(), message)
            self.rec.flush()
            log.warning("%s", message)
        raise RunAborted(
            f"{self.link.name}: no CTRL for DATA T={t_text} after "
            f"{opt.retries} resends ({opt.timeout_s:g} s each){self._strays.said()}; "
            f"last good step {self.stats.steps} (T={self._last_good_text})")

    def _close_strays(self) -> None:
        if self._strays.unlogged:
            self.stats.unlogged += self._strays.unlogged
            self.rec.note(self._now(), f"{self._strays.unlogged} more stray blocks "
                          "counted, not written")

    def _wait_ctrl(self, key: float, deadline: float) -> Ctrl | None:
        link, rec, stats = self.link, self.rec, self.stats
        while True:
            remaining = deadline - time.perf_counter()
            if remaining <= 0:
                return None
            block = link.receive(remaining)
            if block is None:
                return None
            stats.received += 1
            ctrl = self._parse_reply(block)
            if ctrl is None:
                continue
            tt = _tt_key(ctrl.tt_text)
            if tt == key:
                if self.opt.step_records:
                    rec.received(self._now(), block)
                self._history.on_answer(key)
                return ctrl
            kind = self._history.classify(tt)
            setattr(stats, kind, getattr(stats, kind) + 1)
            self._strays.kinds[kind] = self._strays.kinds.get(kind, 0) + 1
            self._log_stray(block, f"discarded {kind} CTRL Tt={ctrl.tt_text}")

    def _parse_reply(self, block: bytes) -> Ctrl | None:
        """The CTRL in block, or None (counted and logged) when it is not one."""
        if block[:5] != b"CTRL,":
            self._not_a_ctrl(block)
            return None
        try:
            return protocol.parse_ctrl(block)
        except ProtocolError as e:
            self.stats.count_malformed(e)
            self._log_stray(block, f"dropped: {e}")
            return None

    def _log_stray(self, block: bytes, note: str) -> None:
        """Writes a stray block and why, for the first few of an exchange;
        a box flooding the link is counted, not written (the transcript
        would grow at the link's rate)."""
        strays = self._strays
        strays.seen += 1
        if strays.seen > STRAY_LOG_LIMIT:
            strays.unlogged += 1
            return
        self.rec.received(self._now(), block)
        self.rec.note(self._now(), note)

    def _not_a_ctrl(self, block: bytes) -> None:
        try:
            protocol.parse_block(block)
        except ProtocolError as e:
            self.stats.count_malformed(e)
            self._log_stray(block, f"dropped: {e}")
            return
        self.stats.unexpected += 1
        self._log_stray(block, f"ignored {block[:4].decode('ascii')} block")

    # ---- INIT ---------------------------------------------------------------
    def _confirm_init(self) -> None:
        """Ask DIAG whether the box accepted INIT; resend INIT (up to
        `retries` times) while it says it did not. A box that never answers
        DIAG is warned about and flown as it is."""
        stats, opt = self.stats, self.opt
        init_text = protocol.format_init(self.sim.init)
        for attempt in range(opt.retries + 1):
            diag = self.query_diag(opt.timeout_s) or self.query_diag(opt.timeout_s)
            if diag is None or "inits" not in diag:
                message = (f"{self.link.name}: the black box does not answer DIAG (a "
                           "foreign box?): cannot confirm that it accepted INIT")
                self.rec.note(self._now(), "WARNING " + message)
                log.warning("%s", message)
                return
            if diag["inits"] >= 1:
                stats.init_confirmed = True
                return
            if attempt < opt.retries:
                stats.init_resends += 1
                self.rec.note(self._now(), f"the black box did not accept INIT (DIAG inits "
                              f"= 0); resending it ({attempt + 1}/{opt.retries})")
                self._send_text(init_text)
        stats.init_confirmed = False
        reasons = {k: int(diag[k]) for k in ("stages", "field_count", "bad_number", "too_long")
                   if diag.get(k)}
        why = f" (DIAG dropped: {reasons})" if reasons else ""
        raise RunAborted(f"{self.link.name}: the black box did not accept INIT after "
                         f"{opt.retries} resends{why}; it would fly without the mission")

    # ---- diagnostics ---------------------------------------------------------
    def query_diag(self, timeout_s: float = 1.0) -> dict[str, float] | None:
        """Our firmware's DIAG counters (None if the black box does not answer)."""
        self._send_text(protocol.DIAG_REQUEST)
        deadline = time.perf_counter() + timeout_s
        while (remaining := deadline - time.perf_counter()) > 0:
            block = self.link.receive(remaining)
            if block is None:
                break
            self.rec.received(self._now(), block)
            if block.startswith(b"DIAG,"):
                try:
                    return protocol.parse_diag(block).values
                except ProtocolError as e:
                    self.rec.note(self._now(), f"dropped: {e}")
                    return None
        self.rec.note(self._now(), "no DIAG answer")
        return None


def _freq_hz(link: object) -> int:
    """The MCU clock of a simavr link (inside a netem wrapper too)."""
    inner = getattr(link, "inner", None)
    if inner is not None and hasattr(link, "counters"):
        return _freq_hz(inner)
    return int(getattr(getattr(link, "config", None), "freq_hz", 16_000_000))


def _current_columns(book: "CommandBook[Ctrl]") -> dict[str, float]:
    """The command in effect, as _ctrl_columns; NaN before the first (the
    columns are there from the first row, which fixes states.csv's)."""
    if book.current is not None:
        return _ctrl_columns(book.current.ctrl, book.current.latency_s)
    return {k: math.nan for k in ("ctrl_St", "ctrl_Nt", "ctrl_Rt", "ctrl_Ut", "ctrl_Vt",
                                  "ctrl_Wt", "unit_error", "latency_ms")}


def _ctrl_columns(ctrl: Ctrl, latency_s: float) -> dict[str, float]:
    """The CTRL as received (the simulator's own columns say what it applied)."""
    return {"ctrl_St": ctrl.St, "ctrl_Nt": ctrl.Nt, "ctrl_Rt": ctrl.Rt,
            "ctrl_Ut": ctrl.Ut, "ctrl_Vt": ctrl.Vt, "ctrl_Wt": ctrl.Wt,
            "unit_error": ctrl.unit_error, "latency_ms": latency_s * 1e3}


def latency_summary(latencies_s: list[float]) -> dict[str, float | None]:
    """min / median / p99 / max in milliseconds."""
    if not latencies_s:
        return {"min_ms": None, "median_ms": None, "p99_ms": None, "max_ms": None,
                "mean_ms": None}
    import numpy as np
    a = np.asarray(latencies_s) * 1e3
    return {"min_ms": float(a.min()), "median_ms": float(np.median(a)),
            "p99_ms": float(np.percentile(a, 99)), "max_ms": float(a.max()),
            "mean_ms": float(a.mean())}

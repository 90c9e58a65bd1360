"""One run from end to end: a mission, a link and an output folder in; the
loop (runner.py), the records and the summary (reports.py) out. The CLI's
`moonloop run` is a thin shell over run_session()."""
from __future__ import annotations

from dataclasses import dataclass, field
import datetime as dt
import logging
import pathlib
import re
import time
from typing import Any, Callable, Sequence

from . import protocol, reports
from .reports import fmt_or_dash
from .runner import RunOptions, RunResult, Runner, latency_summary
from .transports.base import Link

log = logging.getLogger(__name__)


@dataclass
class SessionConfig:
    out_dir: pathlib.Path = pathlib.Path("out")
    run_id: str | None = None
    duration_s: float | None = None
    plots: bool = True
    options: RunOptions = field(default_factory=RunOptions)
    # progress(total_s) -> callable(T) and a close(); None: no progress bar
    progress_factory: Callable[[float | None], Any] | None = None


@dataclass
class SessionResult:
    run_dir: pathlib.Path
    summary: dict
    aborted: str | None
    plots: list[pathlib.Path]

    @property
    def ok(self) -> bool:
        return self.aborted is None


def link_counts(result: RunResult, link: Link) -> dict[str, Any]:
    """summary.json's "blocks": what was sent, received, dropped, late..."""
    s = result.stats
    counters = getattr(link, "counters", None)
    too_long = getattr(counters, "too_long", 0)
    garbage = getattr(counters, "garbage_bytes", 0)
    out = {
        "data_sent": s.data_sent, "resends": s.resends, "timeouts": s.timeouts,
        "received": s.received, "ctrl_accepted": s.steps,
        "dropped": s.malformed + too_long, "malformed": s.malformed,
        "malformed_reasons": s.malformed_reasons, "too_long": too_long,
        "garbage_bytes": garbage,
        "garbage_runs": getattr(counters, "garbage_runs", 0),
        "late": s.late, "duplicate": s.duplicate, "foreign": s.foreign,
        "unexpected": s.unexpected, "not_unit": s.not_unit, "unlogged": s.unlogged,
        "plant_steps": s.plant_steps, "data_skipped": s.data_skipped,
        "init_resends": s.init_resends,
        "realtime_overruns": s.realtime_overruns,
    }
    net = getattr(link, "config", None)
    if net is not None and hasattr(link, "counters") and hasattr(link.counters, "lost_up"):
        out["net_lost_up"] = link.counters.lost_up
        out["net_lost_down"] = link.counters.lost_down
        inner = getattr(link, "inner", None)
        inner_counters = getattr(inner, "counters", None)
        out["too_long"] = getattr(inner_counters, "too_long", 0)
        out["garbage_bytes"] = getattr(inner_counters, "garbage_bytes", 0)
        out["garbage_runs"] = getattr(inner_counters, "garbage_runs", 0)
        out["dropped"] = s.malformed + out["too_long"]
    return out


# summary.json's layout: 2 added schema_version, integer counters, the
# orbit's epoch and frame, states_units (docs/host.md).
SUMMARY_SCHEMA_VERSION = 2
# DIAG fields that are readings, not counters (written as they came)
DIAG_READINGS = frozenset({"temp_c", "gx", "gy", "gz", "ax", "ay", "az"})
ORBIT_FRAME = ("inertial; reference plane the planet's equator, angles from the "
               "equinox (its node on the ecliptic XY plane); frame model {model}")


@dataclass
class SummaryParts:
    """What the parts of summary.json are made from."""
    mission: Any
    link: Link
    run_dir: pathlib.Path
    started: dt.datetime
    config: SessionConfig
    result: RunResult | None = None
    wall_s: float = 0.0
    recorder: Any = None


def _run_part(p: SummaryParts) -> dict[str, Any]:
    opt = p.config.options
    return {"schema_version": SUMMARY_SCHEMA_VERSION, "run_id": p.run_dir.name,
            "status": "running", "mission": p.mission.name,
            "source": str(getattr(p.mission, "source", "")), "link": p.link.name,
            "started_utc": p.started.isoformat(timespec="seconds"),
            "init": protocol.format_init(p.mission.init),
            "time_step_s": p.mission.init.time_step, "timeout_s": opt.timeout_s,
            "retries": opt.retries, "duration_s": p.config.duration_s,
            "realtime": opt.realtime, "clock": {"mode": opt.clock.mode}}


def _flight_part(p: SummaryParts) -> dict[str, Any]:
    """The simulator's summary, with stage and phase codes as integers and
    the orbit's epoch and frame."""
    assert p.result is not None
    flight = dict(p.result.summary)
    flight["events"] = [{k: _whole(v) if k in ("St", "stage") else v for k, v in e.items()}
                        for e in flight.get("events") or []]
    flight["counts"] = {k: _whole(v) for k, v in (flight.get("counts") or {}).items()}
    if flight.get("orbit"):
        t = flight.get("t_end_s")
        launch = p.mission.init.launch
        epoch = launch + dt.timedelta(seconds=t) if isinstance(t, (int, float)) else None
        flight["orbit"] = {**flight["orbit"], "epoch_t_s": t,
                           "epoch_utc": _iso_utc(epoch) if epoch is not None else None,
                           "frame": ORBIT_FRAME.format(model=p.mission.frame)}
    return flight


def _run_end_part(p: SummaryParts) -> dict[str, Any]:
    r = p.result
    assert r is not None
    return {"run_id": p.run_dir.name, "mission": p.mission.name, "link": p.link.name,
            "status": "aborted" if r.aborted else "completed", "error": r.aborted,
            "last_good_t_s": r.last_good_t, "wall_time_s": p.wall_s,
            "steps_per_s": r.stats.steps / p.wall_s if p.wall_s > 0 else None}


def _link_part(p: SummaryParts) -> dict[str, Any]:
    assert p.result is not None
    diag = p.result.diag
    if isinstance(diag, dict):
        diag = {k: v if k in DIAG_READINGS else _whole(v) for k, v in diag.items()}
    return {"latency": latency_summary(p.result.stats.latencies_s),
            "blocks": {k: _whole(v) if not isinstance(v, dict) else
                       {kk: _whole(vv) for kk, vv in v.items()}
                       for k, v in link_counts(p.result, p.link).items()},
            "blackbox_diag": diag,
            # True: DIAG said the box accepted INIT; False: it never did;
            # None: not asked, or the box does not answer DIAG.
            "init_confirmed": p.result.stats.init_confirmed}


def _states_part(p: SummaryParts) -> dict[str, Any]:
    states = p.recorder.states
    part: dict[str, Any] = {"states_units": states.units}
    if states.extra_keys:
        part["states_extra_keys"] = sorted(states.extra_keys)
    return part


def _clock_part(p: SummaryParts) -> dict[str, Any]:
    """The clock (clock.py: counts, latency, worst held age in deadline
    mode) and the real-time pacing: a run whose steps started late is
    flagged, never silently stretched."""
    assert p.result is not None
    s = p.result.stats
    paced = s.paced_steps or (s.steps if p.config.options.realtime else 0)
    return {"clock": p.result.clock,
            "pacing": {"paced": bool(paced), "steps": paced,
                       "overruns": s.realtime_overruns,
                       "overrun_fraction": s.realtime_overruns / paced if paced else 0.0,
                       "flagged": s.realtime_overruns > 0}}


# In order; a later part's keys replace an earlier's. A new model adds its
# own part here (a function of SummaryParts returning a dict).
END_PARTS = (_run_part, _flight_part, _run_end_part, _link_part, _states_part, _clock_part)


def build_summary(parts: SummaryParts,
                  builders: Sequence[Callable[[SummaryParts], dict[str, Any]]] = END_PARTS
                  ) -> dict[str, Any]:
    """summary.json at the end of a run: the parts, in order."""
    summary: dict[str, Any] = {}
    for build in builders:
        summary.update(build(parts))
    return summary


def _whole(value: Any) -> Any:
    """A counter as an integer (a float that holds a whole number)."""
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value


def _iso_utc(when: dt.datetime) -> str:
    if when.tzinfo is not None:
        when = when.astimezone(dt.timezone.utc).replace(tzinfo=None)
    return when.isoformat(timespec="milliseconds") + "Z"


def run_session(mission: Any, sim: Any, link: Link,
                config: SessionConfig | None = None) -> SessionResult:
    """Fly `sim` (built from `mission`) over `link`, writing out/<run-id>/."""
    config = config or SessionConfig()
    run_id = config.run_id or reports.make_run_id(mission.name, link.name)
    run_dir = reports.new_run_dir(config.out_dir, run_id)
    started = dt.datetime.now(dt.timezone.utc)
    opt = config.options
    header: dict[str, str | bytes] = {
        "run": run_dir.name, "link": link.name, "mission": mission.name,
        "source": str(getattr(mission, "source", "")) or "-",
        "started": started.isoformat(timespec="seconds"), "terminator": opt.terminator,
        "format": "<seconds since start> <kind: > sent, < received, "
                  "s sensors, ! note> <block as on the wire>"}
    recorder = reports.RunRecorder(run_dir, header, opt.terminator,
                                   epoch=mission.init.launch)
    parts = SummaryParts(mission, link, run_dir, started, config, recorder=recorder)
    base = _run_part(parts)
    reports.write_summary(run_dir, base)

    bar = None
    if config.progress_factory is not None:
        # the end is known only with --duration (orbit or landing end a run early)
        bar = config.progress_factory(config.duration_s)
        opt.progress = bar
    wall0 = time.perf_counter()
    try:
        result = Runner(sim, link, recorder, opt).run()
    except Exception as e:            # a bug: say so in the summary, then raise
        reports.write_summary(run_dir, {**base, "status": "failed",
                                        "error": f"{type(e).__name__}: {e}"})
        raise
    finally:
        recorder.close()
        if bar is not None and hasattr(bar, "close"):
            bar.close()
    parts.result, parts.wall_s = result, time.perf_counter() - wall0
    summary = build_summary(parts)
    reports.write_summary(run_dir, summary)
    plots: list[pathlib.Path] = []
    if config.plots:
        try:
            plots = reports.plot_run(run_dir)
        except Exception as e:        # a plot must never cost the run its summary
            log.warning("plots of %s not drawn: %s", run_dir, e)
    return SessionResult(run_dir, summary, result.aborted, plots)


def short_report(summary: dict, run_dir: pathlib.Path) -> list[str]:
    """The lines `moonloop run` and `make run` print."""
    lines = [f"mission {_one_line(summary.get('mission'))} over {summary.get('link')}: "
             f"{summary.get('outcome', '?')} at T = {fmt_or_dash(summary.get('t_end_s'), '.2f')} s"
             f" ({summary.get('status')})"]
    if summary.get("error"):
        lines.append(f"  stopped: {summary['error']}")
    if not (summary.get("blocks") or {}).get("ctrl_accepted", 1):
        lines.append(f"  report: {run_dir}/")       # nothing was flown
        return lines
    if summary.get("model") == "satellite":          # its own lines (satreport.py)
        from .satreport import short_lines
        lines.extend(short_lines(summary))
    else:
        _launch_lines(summary, lines)
    _link_lines(summary, lines)
    lines.append(f"  report: {run_dir}/")
    return lines


def _launch_lines(summary: dict, lines: list[str]) -> None:
    apogee = summary.get("apogee_m")
    lines.append(f"  apogee {fmt_or_dash(apogee and apogee / 1e3, '.2f')} km, max altitude "
                 f"{fmt_or_dash(_km(summary.get('max_altitude_m')), '.2f')} km, "
                 f"max speed {fmt_or_dash(summary.get('max_speed_m_s'), '.1f')} m/s")
    events = summary.get("events") or []
    stage_events = [e for e in events if e.get("name") in ("burnout", "separation", "ignition")]
    if stage_events:
        lines.append("  staging: " + ", ".join(
            f"{e['name']} {fmt_or_dash(e.get('t'), '.2f')} s" for e in stage_events))
    orbit = summary.get("orbit")
    if orbit:
        lines.append(f"  orbit: perigee {fmt_or_dash(_km(orbit.get('perigee_altitude_m')), '.1f')} km, "
                     f"apogee {fmt_or_dash(_km(orbit.get('apogee_altitude_m')), '.1f')} km, "
                     f"period {fmt_or_dash(orbit.get('period_s'), '.1f')} s, inclination "
                     f"{fmt_or_dash(orbit.get('inclination_deg'), '.2f')} deg")
    else:
        lines.append("  orbit: none")
    verdict = summary.get("n_prize")
    if isinstance(verdict, dict):
        lines.append(f"  N-Prize: {'yes' if verdict.get('ok') else 'no'}"
                     + (f" ({verdict.get('reason')})" if verdict.get("reason") else ""))


def _link_lines(summary: dict, lines: list[str]) -> None:
    lat = summary.get("latency") or {}
    if lat.get("median_ms") is not None:
        lines.append(f"  latency ms: min {lat['min_ms']:.3f}, median {lat['median_ms']:.3f}, "
                     f"p99 {lat['p99_ms']:.3f}, max {lat['max_ms']:.3f}")
    lines += _clock_lines(summary)
    b = summary.get("blocks") or {}
    lines.append(f"  blocks: {b.get('ctrl_accepted', 0)} CTRL accepted, {b.get('dropped', 0)} "
                 f"dropped, {b.get('late', 0)} late, {b.get('duplicate', 0)} duplicate, "
                 f"{b.get('foreign', 0)} foreign, {b.get('timeouts', 0)} timed out, "
                 f"{b.get('garbage_bytes', 0)} garbage bytes")
    if summary.get("steps_per_s"):
        lines.append(f"  {summary.get('steps', 0)} steps in {summary['wall_time_s']:.2f} s "
                     f"wall ({summary['steps_per_s']:.0f} steps/s)")


def _clock_lines(summary: dict) -> list[str]:
    """The deadline clock's counts and the real-time overruns, when they apply."""
    lines = []
    clock = summary.get("clock") or {}
    if clock.get("mode") == "deadline":
        lat = clock.get("latency") or {}
        median = fmt_or_dash(lat.get("median_ms"), ".3f")
        lines.append(
            f"  clock deadline ({clock.get('link_clock')}, deadline "
            f"{fmt_or_dash(clock.get('deadline_ms'), 'g')} ms, late CTRLs {clock.get('late_policy')}): "
            f"{clock.get('on_time', 0)} on time, {clock.get('late', 0)} late, "
            f"{clock.get('lost', 0)} lost; {clock.get('held_steps', 0)} of "
            f"{clock.get('steps', 0)} steps held, worst held age "
            f"{fmt_or_dash(clock.get('worst_held_age_ms'), '.1f')} ms; median latency {median} ms")
    pacing = summary.get("pacing") or {}
    if pacing.get("paced"):
        if pacing.get("flagged"):
            lines.append(f"  REAL TIME NOT KEPT: {pacing.get('overruns')} of "
                         f"{pacing.get('steps')} steps started late by more than half a step")
        else:
            lines.append(f"  real time kept: {pacing.get('steps')} steps, no overrun")
    return lines


def _one_line(text: Any) -> str:
    """A name as the user wrote it, its control characters escaped."""
    return re.sub(r"[\x00-\x1f\x7f]", lambda m: repr(m.group())[1:-1], str(text))


def _km(metres: Any) -> Any:
    return metres / 1e3 if isinstance(metres, (int, float)) else None



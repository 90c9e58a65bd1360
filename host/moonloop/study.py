"""The link study: one flight per combination of network delay, loss and
jitter, under the deadline clock with netem in simulated time, and what each
did to the control (docs/host.md, "The link study").

On a bench mission (a [rigid.bench] pivot) each case gives the step
response's overshoot, settling time and steady-state error; on an ascent,
its outcome, apogee and perigee. Per loss and jitter, the study names the
smallest delay at which the mission fails: an ascent that ends otherwise than
the case with no delay, no loss and no jitter (the reference), a bench
response that never settles.

Each case is an ordinary run (session.run_session) in the study's folder,
`runs/<case>/`, so every row of the table can be checked against its run's
summary.json.
"""
from __future__ import annotations

import csv
import dataclasses
import datetime as dt
import io
import itertools
import json
import pathlib
import time
from dataclasses import dataclass, field
from typing import Any, Callable

from .clock import ClockSettings


class StudyError(ValueError):
    """A study that cannot be flown; the message says why."""


@dataclass
class LinkStudy:
    mission: Any
    link: str = "sil"
    six_dof: bool = False
    delays_s: list[float] = field(default_factory=lambda: [0.0, 0.02, 0.05, 0.1, 0.2])
    losses: list[float] = field(default_factory=lambda: [0.0])
    jitters_s: list[float] = field(default_factory=lambda: [0.0])
    seed: int = 1
    clock: ClockSettings = field(default_factory=lambda: ClockSettings("deadline"))
    duration_s: float | None = None
    timeout_s: float | None = None
    out_dir: pathlib.Path = pathlib.Path("out")
    study_id: str | None = None

    def cases(self) -> list[tuple[float, float, float]]:
        """(delay_s, loss, jitter_s) in the table's order."""
        return list(itertools.product(self.delays_s, self.losses, self.jitters_s))


@dataclass
class StudyResult:
    study_dir: pathlib.Path
    rows: list[dict[str, Any]]
    fails_at: list[dict[str, Any]]
    kind: str                      # "bench" or "ascent"
    wall_s: float
    markdown: str


BENCH_COLUMNS = ("overshoot_deg", "settling_time_s", "steady_state_error_deg")
ASCENT_COLUMNS = ("outcome", "apogee_km", "perigee_km", "orbit_apogee_km", "max_altitude_km")
CLOCK_COLUMNS = ("on_time", "late", "lost", "held_steps", "steps", "median_latency_ms",
                 "worst_held_age_ms")


def case_id(delay_s: float, loss: float, jitter_s: float) -> str:
    return f"d{delay_s * 1e3:g}ms-l{loss:g}-j{jitter_s * 1e3:g}ms"


def case_row(summary: dict[str, Any], delay_s: float, loss: float, jitter_s: float,
             wall_s: float) -> dict[str, Any]:
    """One row of the table, from a run's summary.json."""
    row: dict[str, Any] = {"case": case_id(delay_s, loss, jitter_s),
                           "delay_ms": delay_s * 1e3, "loss": loss, "jitter_ms": jitter_s * 1e3}
    bench = summary.get("bench")
    if bench:
        for k in BENCH_COLUMNS:
            row[k] = bench.get(k)
    else:
        orbit = summary.get("orbit") or {}
        apogee = summary.get("apogee_m")
        perigee = orbit.get("perigee_altitude_m")
        orbit_apogee = orbit.get("apogee_altitude_m")
        row.update({"outcome": summary.get("outcome"),
                    "apogee_km": apogee / 1e3 if apogee is not None else None,
                    "perigee_km": perigee / 1e3 if perigee is not None else None,
                    "orbit_apogee_km": orbit_apogee / 1e3 if orbit_apogee is not None else None,
                    "max_altitude_km": (summary.get("max_altitude_m") or 0.0) / 1e3})
        attitude = summary.get("attitude_error_deg")
        if isinstance(attitude, dict):       # the 6-DOF vehicle: its attitude truth
            row["attitude_error_rms_deg"] = attitude.get("rms")
    clock = summary.get("clock") or {}
    row.update({"on_time": clock.get("on_time"), "late": clock.get("late"),
                "lost": clock.get("lost"), "held_steps": clock.get("held_steps"),
                "steps": clock.get("steps"),
                "median_latency_ms": (clock.get("latency") or {}).get("median_ms"),
                "worst_held_age_ms": clock.get("worst_held_age_ms"),
                "status": summary.get("status"), "wall_s": round(wall_s, 2)})
    return row


def failed(row: dict[str, Any], reference: dict[str, Any]) -> bool:
    """A bench that never settled; an ascent that ended otherwise than the
    reference case; a run that stopped early."""
    if row.get("status") != "completed":
        return True
    if "settling_time_s" in row:
        return row["settling_time_s"] is None
    return row.get("outcome") != reference.get("outcome")


def fails_at(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per loss and jitter: the smallest delay whose case failed (None: none did)."""
    reference = next((r for r in rows if r["delay_ms"] == 0 and r["loss"] == 0
                      and r["jitter_ms"] == 0), rows[0] if rows else {})
    out = []
    groups: dict[tuple[float, float], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["loss"], r["jitter_ms"]), []).append(r)
    for (loss, jitter), group in groups.items():
        bad = sorted(r["delay_ms"] for r in group if failed(r, reference))
        out.append({"loss": loss, "jitter_ms": jitter,
                    "fails_at_delay_ms": bad[0] if bad else None,
                    "reference_outcome": reference.get("outcome", "settled")})
    return out


def _cell(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def to_markdown(rows: list[dict[str, Any]], fails: list[dict[str, Any]], kind: str,
                title: str) -> str:
    metrics = list(BENCH_COLUMNS if kind == "bench" else ASCENT_COLUMNS)
    if any("attitude_error_rms_deg" in r for r in rows):
        metrics.append("attitude_error_rms_deg")
    cols = ["delay_ms", "loss", "jitter_ms", *metrics, *CLOCK_COLUMNS, "wall_s"]
    lines = [f"### {title}", "", "| " + " | ".join(cols) + " |",
             "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join(_cell(r.get(c)) for c in cols) + " |")
    lines += ["", "| loss | jitter_ms | fails at delay (ms) |", "|---|---|---|"]
    for f in fails:
        lines.append(f"| {_cell(f['loss'])} | {_cell(f['jitter_ms'])} | "
                     f"{_cell(f['fails_at_delay_ms']) if f['fails_at_delay_ms'] is not None else 'none of these'} |")
    return "\n".join(lines) + "\n"


def to_csv(rows: list[dict[str, Any]]) -> str:
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: "" if r.get(k) is None else r.get(k) for k in keys})
    return buf.getvalue()


def plot(rows: list[dict[str, Any]], kind: str, path: pathlib.Path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    metrics = (("overshoot_deg", "overshoot (deg)"), ("settling_time_s", "settling time (s)"),
               ("steady_state_error_deg", "steady-state error (deg)")) if kind == "bench" else \
        (("apogee_km", "apogee (km)"), ("perigee_km", "perigee (km)"),
         ("worst_held_age_ms", "worst held age (ms)"))
    fig, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 3.6))
    groups: dict[tuple[float, float], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["loss"], r["jitter_ms"]), []).append(r)
    for ax, (key, label) in zip(axes, metrics):
        for (loss, jitter), group in groups.items():
            xs = [r["delay_ms"] for r in group if r.get(key) is not None]
            ys = [r[key] for r in group if r.get(key) is not None]
            ax.plot(xs, ys, "o-", label=f"loss {loss:g}, jitter {jitter:g} ms")
        ax.set_xlabel("one-way delay (ms)")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_case(study: LinkStudy, delay_s: float, loss: float, jitter_s: float,
             runs_dir: pathlib.Path) -> tuple[dict[str, Any], float]:
    """Flies one case; returns its summary and wall time."""
    from .runner import RunOptions
    from .session import SessionConfig, run_session
    from .transports import LinkOptions, NetemConfig, make_link
    mission = study.mission
    if study.six_dof:
        from .sim.launcher import RigidLauncher
        sim: Any = RigidLauncher(mission, end_time=study.duration_s)
    else:
        from .simulator import Simulator
        sim = Simulator(mission, end_time=study.duration_s)
    app = "launcher" if study.six_dof and study.link in ("sil", "simavr") else None
    link = make_link(study.link, LinkOptions(
        net=NetemConfig(delay_s, jitter_s, loss, study.seed), plant=study.six_dof, app=app))
    options = RunOptions(timeout_s=study.timeout_s or mission.timeout_s,
                         retries=mission.retries, diag=False, clock=study.clock)
    config = SessionConfig(out_dir=runs_dir, run_id=case_id(delay_s, loss, jitter_s),
                           duration_s=study.duration_s, plots=False, options=options)
    t0 = time.perf_counter()
    result = run_session(mission, sim, link, config)
    return result.summary, time.perf_counter() - t0


def run_link_study(study: LinkStudy,
                   progress: Callable[[str], None] | None = None) -> StudyResult:
    if not study.clock.deadline:
        raise StudyError("the link study needs the deadline clock (in lockstep the link "
                         "costs wall time only)")
    if not study.delays_s or not study.losses or not study.jitters_s:
        raise StudyError("the study needs at least one delay, one loss and one jitter")
    from . import reports
    stamp = dt.datetime.now(dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    study_id = study.study_id or f"study-link-{study.mission.name}-{stamp}"
    try:
        study_dir = reports.new_run_dir(study.out_dir, study_id)
    except reports.ReportError as e:
        raise StudyError(str(e)) from None
    runs_dir = study_dir / "runs"
    runs_dir.mkdir()
    rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    for delay_s, loss, jitter_s in study.cases():
        summary, wall = run_case(study, delay_s, loss, jitter_s, runs_dir)
        row = case_row(summary, delay_s, loss, jitter_s, wall)
        rows.append(row)
        if progress is not None:
            progress(f"{row['case']}: " + ", ".join(
                f"{k} {_cell(row.get(k))}" for k in (*BENCH_COLUMNS, *ASCENT_COLUMNS)
                if k in row) + f" ({wall:.1f} s wall)")
    wall_s = time.perf_counter() - t0
    kind = "bench" if rows and "settling_time_s" in rows[0] else "ascent"
    fails = fails_at(rows)
    title = (f"link study: {study.mission.name} over {study.link} + netem (seed {study.seed}), "
             f"deadline clock, deadline "
             f"{study.clock.deadline_for(study.mission.init.time_step) * 1e3:g} ms, late "
             f"CTRLs {study.clock.late}; {len(rows)} runs in {wall_s:.1f} s wall")
    markdown = to_markdown(rows, fails, kind, title)
    (study_dir / "study.md").write_text(markdown)
    (study_dir / "study.csv").write_text(to_csv(rows))
    (study_dir / "study.json").write_text(json.dumps(
        {"mission": study.mission.name, "link": study.link, "seed": study.seed,
         "clock": dataclasses.asdict(study.clock), "kind": kind, "wall_s": wall_s,
         "rows": rows, "fails_at": fails}, indent=1))
    try:
        plot(rows, kind, study_dir / "study.png", title)
    except Exception as e:        # the table must survive a plot that fails
        (study_dir / "plot-error.txt").write_text(f"{type(e).__name__}: {e}\n")
    return StudyResult(study_dir, rows, fails, kind, wall_s, markdown)


__all__ = ["LinkStudy", "StudyError", "StudyResult", "case_id", "case_row", "fails_at",
           "run_link_study", "to_csv", "to_markdown"]

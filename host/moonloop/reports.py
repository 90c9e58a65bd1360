"""What a run leaves in out/<run-id>/: transcript.txt (see transcript.py),
states.csv (one row per step, flushed every step), summary.json (written
when the run starts, rewritten when it ends) and PNG plots drawn from
states.csv at the end (or later with `moonloop plot RUN_DIR`)."""
from __future__ import annotations

import csv
import datetime as dt
import json
import math
import os
import pathlib
import re
from dataclasses import dataclass
from typing import Any, Callable, IO

from .transcript import TranscriptWriter, escape
from .transports.base import SensorSample

TRANSCRIPT = "transcript.txt"
STATES = "states.csv"
SUMMARY = "summary.json"
UTC_COLUMN = "utc"

# The unit of each states.csv column (docs/host.md has the table); a column
# not named here (a later model's) has no unit in summary.json's
# "states_units" until it is added. Exact names first, then prefixes.
STATE_UNITS = {
    "t": "s", "x": "m", "y": "m", "z": "m", "vx": "m/s", "vy": "m/s", "vz": "m/s",
    "altitude": "m", "speed": "m/s", "airspeed": "m/s", "mass": "kg", "thrust": "N",
    "stage": "1-based index", "propellant": "kg", "St": "phase code", "Rt": "0..1",
    "Ut": "unit vector", "Vt": "unit vector", "Wt": "unit vector", "lat": "deg",
    "lon": "deg", "q": "Pa", "perigee_alt": "m", "ctrl_St": "phase code",
    "ctrl_Nt": "stage number", "ctrl_Rt": "0..1", "ctrl_Ut": "unit vector",
    "ctrl_Vt": "unit vector", "ctrl_Wt": "unit vector", "unit_error": "1",
    "latency_ms": "ms", UTC_COLUMN: "ISO 8601 UTC",
    # the rigid launcher (sim/launcher.py): attitude truth, reference, valves
    "qw": "quaternion, body to simulator frame", "qx": "quaternion", "qy": "quaternion",
    "qz": "quaternion", "pitch_deg": "deg from the local vertical", "wx": "rad/s",
    "wy": "rad/s", "wz": "rad/s", "ref_x": "unit vector", "ref_y": "unit vector",
    "ref_z": "unit vector", "attitude_error_deg": "deg", "estimate_error_deg": "deg",
    # the deadline clock (clock.py): the command in effect
    "cmd_age_ms": "ms", "cmd_latency_ms": "ms", "cmd_late": "0 or 1", "cmd_held": "0 or 1",
}
STATE_UNIT_PREFIXES = (("cycles_", "CPU cycles"), ("act_servo", "us"), ("act_coil", "-1..1"),
                       ("valve", "opening 0..1"))


def state_unit(column: str) -> str | None:
    if column in STATE_UNITS:
        return STATE_UNITS[column]
    return next((unit for prefix, unit in STATE_UNIT_PREFIXES
                 if column.startswith(prefix)), None)


class ReportError(RuntimeError):
    """A run folder that cannot be written or read; names the path."""


def make_run_id(mission_name: str, link_name: str,
                now: dt.datetime | None = None) -> str:
    now = now or dt.datetime.now(dt.timezone.utc)
    link_kind = link_name.split(":")[0].split(" ")[0]
    # a valid run id whatever the mission's name ("..", a newline, 300 letters)
    slug = re.sub(r"[^A-Za-z0-9_.-]+", "-", f"{mission_name}-{link_kind}").strip("-.")
    return f"{slug[:80].rstrip('-.') or 'run'}-{now.strftime('%Y%m%dT%H%M%S')}"


RUN_ID = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}")


def check_run_id(run_id: str | None) -> None:
    """A run id names one folder inside --out: letters, digits, '_', '.',
    '-', not starting with '.' or '-' (no '..', no '/', no newline)."""
    if run_id is not None and RUN_ID.fullmatch(run_id) is None:
        raise ReportError(f"run id {run_id!r}: use 1 to 100 letters, digits, '_', '.' "
                          "or '-', not starting with '.' or '-' (it names a folder in --out)")


def new_run_dir(out: pathlib.Path, run_id: str) -> pathlib.Path:
    """out/run_id, or out/run_id-2, -3... if taken."""
    check_run_id(run_id)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ReportError(f"cannot create {out}: {e.strerror}") from None
    for n in range(1, 1000):
        path = out / (run_id if n == 1 else f"{run_id}-{n}")
        try:
            path.mkdir()
            return path
        except FileExistsError:
            continue
        except OSError as e:
            raise ReportError(f"cannot create {path}: {e.strerror}") from None
    raise ReportError(f"{out}: too many runs named {run_id}")


def fmt_or_dash(value: Any, spec: str) -> str:
    """A summary value for a report line: "-" when absent, as it is when the
    format does not fit it."""
    if value is None:
        return "-"
    try:
        return format(value, spec)
    except (TypeError, ValueError):
        return str(value)


def _cell(value: Any) -> str:
    return "%.12g" % value if isinstance(value, float) else str(value)


class StateLog:
    """states.csv: the columns of the first row; later rows fill what they
    have (missing cells empty, unknown keys noted in extra_keys). Numbers
    with 12 significant digits. With an `epoch` (the launch, UTC), a last
    column `utc` gives each row's instant, epoch + t, to the millisecond."""

    def __init__(self, stream: IO[str], epoch: dt.datetime | None = None) -> None:
        self._out = stream
        self.columns: list[str] | None = None
        self.extra_keys: set[str] = set()
        self.rows = 0
        self._epoch = _naive_utc(epoch) if epoch is not None else None

    def _utc(self, row: dict[str, Any]) -> str:
        t = row.get("t")
        if self._epoch is None or not isinstance(t, (int, float)) or not math.isfinite(t):
            return ""
        return (self._epoch + dt.timedelta(seconds=t)).isoformat(timespec="milliseconds") + "Z"

    def write(self, row: dict[str, Any]) -> None:
        if self.columns is None:
            self.columns = list(row)
            self._keys = tuple(self.columns)
            self._index = {k: i for i, k in enumerate(self.columns)}
            # 12 significant digits: 10 um at an orbit's radius, and 2.5x
            # faster than repr on the hot path
            self._format = ",".join(["%.12g"] * len(self.columns))
            utc = [UTC_COLUMN] if self._epoch is not None else []
            self._out.write(",".join(self.columns + utc) + "\n")
        end = ("," + self._utc(row) if self._epoch is not None else "") + "\n"
        if tuple(row) == self._keys:       # the usual row: one %-format
            try:
                self._out.write(self._format % tuple(row.values()) + end)
                self.rows += 1
                return
            except TypeError:
                pass
        cells = [""] * len(self.columns)
        for k, v in row.items():
            i = self._index.get(k)
            if i is None:
                self.extra_keys.add(k)
            else:
                cells[i] = _cell(v)
        self._out.write(",".join(cells) + end)
        self.rows += 1

    @property
    def units(self) -> dict[str, str | None]:
        """Each column of the file and its unit (summary.json's states_units)."""
        names = (self.columns or []) + ([UTC_COLUMN] if self._epoch is not None else [])
        return {name: state_unit(name) for name in names}


def _naive_utc(when: dt.datetime) -> dt.datetime:
    if when.tzinfo is None:
        return when
    return when.astimezone(dt.timezone.utc).replace(tzinfo=None)

    def flush(self) -> None:
        self._out.flush()


class RunRecorder:
    """Implements runner.Recorder over the files of one run folder."""

    def __init__(self, run_dir: pathlib.Path, header: dict[str, str | bytes],
                 terminator: bytes = b"\x00", epoch: dt.datetime | None = None) -> None:
        self.run_dir = run_dir
        self._terminator = escape(terminator)
        try:
            self._transcript_file = (run_dir / TRANSCRIPT).open(
                "w", encoding="ascii", newline="\n")
            self._states_file = (run_dir / STATES).open("w", encoding="ascii",
                                                        newline="\n")
        except OSError as e:
            raise ReportError(f"cannot write in {run_dir}: {e.strerror}") from None
        self.transcript = TranscriptWriter(self._transcript_file, header)
        self.states = StateLog(self._states_file, epoch)

    # runner.Recorder
    def sent(self, t: float, wire: bytes) -> None:
        self.transcript.sent(t, wire)

    def sent_text(self, t: float, text: str) -> None:
        self.transcript.sent_text(t, text, self._terminator)

    def received(self, t: float, block: bytes) -> None:
        self.transcript.received(t, block)

    def sensors(self, t: float, sample: SensorSample) -> None:
        self.transcript.sensors(t, sample)

    def note(self, t: float, text: str) -> None:
        self.transcript.note(t, text)

    def state(self, row: dict[str, Any]) -> None:
        self.states.write(row)

    def flush(self) -> None:
        self._transcript_file.flush()
        self._states_file.flush()

    def close(self) -> None:
        for f in (self._transcript_file, self._states_file):
            try:
                f.close()
            except OSError:
                pass

    def write_summary(self, summary: dict) -> pathlib.Path:
        return write_summary(self.run_dir, summary)


def _jsonable(value: Any) -> Any:
    """Summaries hold floats that may be NaN/inf, dataclasses, numpy types."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if hasattr(value, "__dataclass_fields__"):
        return _jsonable({k: getattr(value, k) for k in value.__dataclass_fields__})
    if hasattr(value, "item") and callable(value.item):      # numpy scalar
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    if isinstance(value, (dt.datetime, dt.date)):
        return value.isoformat()
    return str(value)


def write_summary(run_dir: pathlib.Path, summary: dict) -> pathlib.Path:
    """summary.json, replaced atomically (a reader never sees half a file)."""
    path = run_dir / SUMMARY
    tmp = run_dir / (SUMMARY + ".tmp")
    try:
        tmp.write_text(json.dumps(_jsonable(summary), indent=2) + "\n",
                       encoding="utf-8")
        os.replace(tmp, path)
    except OSError as e:
        raise ReportError(f"cannot write {path}: {e.strerror}") from None
    return path


def read_states(path: pathlib.Path) -> dict[str, "Any"]:
    """states.csv as columns of floats (empty cells NaN). Tolerates a last
    line cut short by a killed run."""
    import numpy as np
    try:
        text = path.read_text(encoding="ascii", errors="replace")
    except OSError as e:
        raise ReportError(f"cannot read {path}: {e.strerror}") from None
    lines = text.split("\n")
    lines.pop()            # after the last newline: empty, or a row cut short
    reader = csv.reader(lines)
    header = next(reader, None)
    if header is None:
        raise ReportError(f"{path}: empty, no header")
    rows = [r for r in reader if len(r) == len(header)]

    def number(cell: str) -> float:
        try:
            return float(cell) if cell else math.nan
        except ValueError:
            return math.nan
    table = np.array([[number(c) for c in r] for r in rows], dtype=float)
    if table.size == 0:
        table = np.zeros((0, len(header)))
    return {name: table[:, i] for i, name in enumerate(header)}


# ---- plots -------------------------------------------------------------------
# Candidate column names, first found wins (the simulator's state_row names
# them; DATA's names are the fallback).
_TIME = ("t", "T", "time_s")
_ALT = ("altitude", "alt_m", "eA")
_SPEED = ("speed", "speed_m_s", "eVR")
_AIRSPEED = ("airspeed", "airspeed_m_s", "eVA")
_MASS = ("mass", "mass_kg", "M")
_THRUST = ("thrust", "thrust_n", "F")
_Q = ("q", "q_pa")
_LATENCY = ("latency_ms",)
_LAT = ("lat", "lat_deg")
_LON = ("lon", "lon_deg")
# the command as the black box sent it; the simulator's applied one else
_COMMAND = (("ctrl_Ut", "ctrl_Vt", "ctrl_Wt"), ("Ut", "Vt", "Wt"))
# events marked on flight.png and ground_track.png (summary.json's names)
MARKED_EVENTS = ("burnout", "separation", "ignition", "insertion", "apogee")
COASTLINES = pathlib.Path(__file__).resolve().parent / "data" / "coastlines-50m.npz"


def _pick(cols: dict[str, Any], names: tuple[str, ...]):
    for n in names:
        if n in cols:
            return cols[n]
    return None


def _has_data(y: Any) -> bool:
    import numpy as np
    return y is not None and bool(np.any(np.isfinite(y)))


Series = list[tuple[str, Any, dict]]       # (legend label, y, plot keywords)


@dataclass(frozen=True)
class Panel:
    """One row of flight.png against time: `series(columns)` gives the lines
    to draw; a panel with none (columns not logged) is left out."""
    ylabel: str
    series: Callable[[dict[str, Any]], Series]


def _one(names: tuple[str, ...], scale: float = 1.0) -> Callable[[dict[str, Any]], Series]:
    def series(cols: dict[str, Any]) -> Series:
        y = _pick(cols, names)
        return [("", y * scale, {})] if _has_data(y) else []
    return series


def _speeds(cols: dict[str, Any]) -> Series:
    out: Series = []
    for label, names, style in (("inertial", _SPEED, {}),
                                ("relative to the air", _AIRSPEED, {"ls": "--"})):
        y = _pick(cols, names)
        if _has_data(y):
            out.append((label, y, style))
    return out


def _command(cols: dict[str, Any]) -> Series:
    names = next((n for n in _COMMAND if all(c in cols for c in n)), ())
    return [(n.replace("ctrl_", ""), cols[n], {}) for n in names if _has_data(cols[n])]


def _body_rates(cols: dict[str, Any]) -> Series:
    import numpy as np
    return [(n, np.degrees(cols[n]), {}) for n in ("wx", "wy", "wz")
            if n in cols and _has_data(cols[n])]


def _attitude_errors(cols: dict[str, Any]) -> Series:
    out: Series = []
    for label, name, style in (("truth vs program", "attitude_error_deg", {}),
                               ("estimate vs truth", "estimate_error_deg", {"ls": "--"})):
        if name in cols and _has_data(cols[name]):
            out.append((label, cols[name], style))
    return out


def _valves(cols: dict[str, Any]) -> Series:
    """Each valve's opening, offset by its index so the four do not overlap."""
    return [(f"valve {k}", cols[f"valve{k}"] * 0.8 + k, {"drawstyle": "steps-post"})
            for k in range(4) if f"valve{k}" in cols and _has_data(cols[f"valve{k}"])]


# flight.png, top to bottom; a model adds its rows here
FLIGHT_PANELS: tuple[Panel, ...] = (
    Panel("altitude (km)", _one(_ALT, 1e-3)),
    Panel("speed (m/s)", _speeds),
    Panel("mass (kg)", _one(_MASS)),
    Panel("thrust (N)", _one(_THRUST)),
    Panel("dynamic pressure (kPa)", _one(_Q, 1e-3)),
    Panel("attitude command", _command),
    Panel("CTRL latency (ms)", _one(_LATENCY)),
    Panel("attitude error (deg)", _attitude_errors),
    Panel("body rates (deg/s)", _body_rates),
    Panel("valves (k + opening)", _valves),
)


def _read_summary(run_dir: pathlib.Path) -> dict:
    try:
        return json.loads((run_dir / SUMMARY).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def _marked_events(summary: dict) -> list[tuple[str, float]]:
    return [(str(e["name"]), float(e["t"])) for e in summary.get("events") or []
            if e.get("name") in MARKED_EVENTS and isinstance(e.get("t"), (int, float))]


def _title(summary: dict, run_dir: pathlib.Path) -> str:
    mission = re.sub(r"[\x00-\x1f\x7f]", " ", str(summary.get("mission", "?")))
    return (f"{mission} over {summary.get('link', '?')}, run {summary.get('run_id', run_dir.name)}"
            + (f": {summary['outcome']}" if summary.get("outcome") else ""))


def pitch_from_vertical_deg(cols: dict[str, Any]) -> Any:
    """The angle between the command and the local vertical (deg): the
    vertical is the position's direction (states.csv's x, y, z)."""
    import numpy as np
    names = next((n for n in _COMMAND if all(c in cols for c in n)), None)
    if names is None or not all(c in cols for c in "xyz"):
        return None
    r = np.stack([cols["x"], cols["y"], cols["z"]])
    u = np.stack([cols[n] for n in names])
    cosine = np.sum(r * u, axis=0) / (np.linalg.norm(r, axis=0) * np.linalg.norm(u, axis=0))
    return np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))


def _program_deg(summary: dict, altitude: Any) -> Any:
    """INIT's pitch program at each altitude, when the summary has the INIT."""
    import numpy as np
    from . import protocol
    from .guidance import PitchProgram
    try:
        program = PitchProgram.from_init(protocol.parse_init(summary["init"]))
    except (KeyError, TypeError, protocol.ProtocolError):
        return None
    return np.array([program.angle_deg(a) if math.isfinite(a) else math.nan for a in altitude])


def plot_run(run_dir: pathlib.Path) -> list[pathlib.Path]:
    """flight.png (FLIGHT_PANELS against time, with the events marked, and
    the pitch against altitude beside INIT's program) and ground_track.png,
    from states.csv and summary.json. A run with fewer than two states (it
    never started) draws nothing. Returns the files written."""
    import matplotlib
    matplotlib.use("Agg")

    cols = read_states(run_dir / STATES)
    t = _pick(cols, _TIME)
    if t is None or len(t) < 2:
        return []
    summary = _read_summary(run_dir)
    if summary.get("model") == "satellite":          # its own plots (satreport.py)
        from .satreport import plot
        return plot(run_dir, cols, t, summary)
    written = [_flight_png(run_dir, cols, t, summary)]
    track = _ground_track_png(run_dir, cols, t, summary)
    if track is not None:
        written.append(track)
    return written


def _save(fig: Any, path: pathlib.Path) -> pathlib.Path:
    import matplotlib.pyplot as plt
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _flight_png(run_dir: pathlib.Path, cols: dict[str, Any], t: Any,
                summary: dict) -> pathlib.Path:
    return _save(flight_figure(cols, t, summary, run_dir), run_dir / "flight.png")


def flight_figure(cols: dict[str, Any], t: Any, summary: dict, run_dir: pathlib.Path) -> Any:
    """flight.png's figure: the panels that have data, the events, the title."""
    import matplotlib.pyplot as plt
    drawn = [(panel, lines) for panel in FLIGHT_PANELS if (lines := panel.series(cols))]
    altitude = _pick(cols, _ALT)
    pitch = pitch_from_vertical_deg(cols)
    side = altitude is not None and _has_data(pitch)
    rows = max(len(drawn), 1)
    fig = plt.figure(figsize=(14 if side else 8, 1.7 * rows + 1.2), layout="constrained")
    grid = fig.add_gridspec(rows, 2 if side else 1, width_ratios=[3, 2] if side else [1])
    events = _marked_events(summary)
    axes = []
    for row, (panel, lines) in enumerate(drawn):
        ax = fig.add_subplot(grid[row, 0], sharex=axes[0] if axes else None)
        for label, y, style in lines:
            ax.plot(t, y, lw=1, label=label or None, **style)
        if any(label for label, _, _ in lines):
            ax.legend(loc="best", fontsize=7)
        ax.set_ylabel(panel.ylabel, fontsize=8)
        ax.grid(True, alpha=0.3)
        _mark_events(ax, events, label=row == 0)
        axes.append(ax)
    if axes:
        axes[-1].set_xlabel("time since launch (s)")
    if side:
        _pitch_panel(fig.add_subplot(grid[:, 1]), altitude, pitch, summary)
    fig.suptitle(_title(summary, run_dir), fontsize=10)
    return fig


def _mark_events(ax: Any, events: list[tuple[str, float]], label: bool) -> None:
    for name, when in events:
        ax.axvline(when, color="0.5", lw=0.6, ls=":")
        if label:
            ax.text(when, 1.0, f" {name}", transform=ax.get_xaxis_transform(),
                    rotation=90, va="top", ha="right", fontsize=6, color="0.3")


def _pitch_panel(ax: Any, altitude: Any, pitch: Any, summary: dict) -> None:
    km = altitude * 1e-3
    ax.plot(pitch, km, lw=1, label="commanded (from the local vertical)")
    program = _program_deg(summary, altitude)
    if program is not None:
        ax.plot(program, km, lw=1, ls="--", color="k", label="INIT's program")
    ax.set_xlabel("pitch from the local vertical (deg)")
    ax.set_ylabel("altitude (km)")
    ax.set_title("pitch against altitude", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=7)


def load_coastlines(path: pathlib.Path = COASTLINES) -> list[Any]:
    """The coastlines shipped with the package (tools/make_coastlines.py):
    lines of (lon, lat) degrees; empty if the file is missing."""
    import numpy as np
    try:
        with np.load(path) as data:
            points, starts = data["points"] / 100.0, data["starts"]
    except (OSError, KeyError, ValueError):
        return []
    return np.split(points, starts[1:])


def track_window(lon: Any, lat: Any, margin_deg: float = 4.0) -> tuple[float, float, float, float]:
    """lon0, lon1, lat0, lat1 around the track (lon unwrapped), with a margin
    and at least 10 deg a side, clipped to the poles."""
    import numpy as np
    lo, hi = float(np.nanmin(lon)), float(np.nanmax(lon))
    la, lb = float(np.nanmin(lat)), float(np.nanmax(lat))
    pad_lon = max(margin_deg, (10.0 - (hi - lo)) / 2, 0.1 * (hi - lo))
    pad_lat = max(margin_deg, (10.0 - (lb - la)) / 2, 0.1 * (lb - la))
    return lo - pad_lon, hi + pad_lon, max(la - pad_lat, -90.0), min(lb + pad_lat, 90.0)


def _ground_track_png(run_dir: pathlib.Path, cols: dict[str, Any], t: Any,
                      summary: dict) -> pathlib.Path | None:
    fig = ground_track_figure(cols, t, summary, run_dir)
    return _save(fig, run_dir / "ground_track.png") if fig is not None else None


def ground_track_figure(cols: dict[str, Any], t: Any, summary: dict,
                        run_dir: pathlib.Path) -> Any:
    """ground_track.png's figure, zoomed to the track; None without lat/lon."""
    import matplotlib.pyplot as plt
    import numpy as np
    lat, lon = _pick(cols, _LAT), _pick(cols, _LON)
    if not (_has_data(lat) and _has_data(lon)):
        return None
    ok = np.isfinite(lat) & np.isfinite(lon)
    t, lat = t[ok], lat[ok]
    lon = np.degrees(np.unwrap(np.radians(lon[ok])))      # continuous across the date line
    lon0, lon1, lat0, lat1 = track_window(lon, lat)
    fig, ax = plt.subplots(figsize=(9, 6), layout="constrained")
    shifts = [k * 360.0 for k in range(int(np.floor((lon0 + 180) / 360)),
                                       int(np.floor((lon1 + 180) / 360)) + 1)]
    for line in load_coastlines():
        for shift in shifts:
            ax.plot(line[:, 0] + shift, line[:, 1], lw=0.6, color="0.35")
    ax.plot(lon, lat, lw=1.4, color="tab:red", label="ground track")
    ax.plot(lon[:1], lat[:1], "k^", label="launch")
    ax.plot(lon[-1:], lat[-1:], "ko", label="end")
    for name, when in _marked_events(summary):
        x, y = np.interp(when, t, lon), np.interp(when, t, lat)
        ax.plot([x], [y], "|", color="k", ms=8)
        ax.annotate(name, (x, y), xytext=(2, 4), textcoords="offset points", fontsize=6,
                    rotation=45)
    ax.set_xlim(lon0, lon1)
    ax.set_ylim(lat0, lat1)
    ax.set_aspect(1.0 / max(math.cos(math.radians((lat0 + lat1) / 2)), 0.2))
    ax.set_xlabel("longitude (deg, east)")
    ax.set_ylabel("latitude (deg)")
    ax.set_title(f"ground track: {_title(summary, run_dir)}\ncoastlines: Natural Earth 1:50m",
                 fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    return fig

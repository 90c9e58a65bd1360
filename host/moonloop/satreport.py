"""The satellite run's report: its lines in the short report and its plots
(satellite.png: body rates, pointing error, coil duty, the field in the
body frame, the altitude and perigee; ground_track.png: the orbits flown
over the coastlines). reports.plot_run and session.short_report call these
for a summary whose model is "satellite"."""
from __future__ import annotations

import math
import pathlib
from typing import Any

from .reports import fmt_or_dash


def short_lines(summary: dict) -> list[str]:
    """The satellite's lines of `moonloop run`'s short report."""
    lines = []
    t_det = summary.get("detumble_time_s")
    det_orbits = summary.get("detumble_orbits")
    lines.append(f"  detumbled (body rate below 1 deg/s): "
                 + (f"{t_det:.0f} s ({det_orbits:.3f} orbits)" if t_det is not None
                    else "not within the run"))
    p = summary.get("pointing_error_deg")
    if isinstance(p, dict):
        lines.append(f"  pointing error (camera +Y to nadir, after detumbling): max "
                     f"{fmt_or_dash(p.get('max'), '.3f')}, rms {fmt_or_dash(p.get('rms'), '.3f')}, p99 "
                     f"{fmt_or_dash(p.get('p99'), '.3f')} deg; longest under "
                     f"{fmt_or_dash(p.get('threshold_deg'), 'g')} deg: {fmt_or_dash(p.get('longest_under_s'), '.1f')} s "
                     f"(camera needs {fmt_or_dash(p.get('required_hold_s'), 'g')} s: "
                     f"{'met' if (p.get('longest_under_s') or 0) >= (p.get('required_hold_s') or 14) else 'not met'})")
    else:
        lines.append("  pointing error: none (never detumbled)")
    orb = summary.get("orbit") or {}
    lines.append(f"  orbits flown {fmt_or_dash(summary.get('orbits_flown'), '.2f')}, min perigee "
                 f"{fmt_or_dash(summary.get('min_perigee_km'), '.1f')} km, min altitude "
                 f"{fmt_or_dash(summary.get('min_altitude_km'), '.1f')} km; final orbit "
                 f"{fmt_or_dash((orb.get('perigee_altitude_m') or math.nan) / 1e3, '.1f')} x "
                 f"{fmt_or_dash((orb.get('apogee_altitude_m') or math.nan) / 1e3, '.1f')} km")
    life = summary.get("lifetime_days")
    beyond = summary.get("lifetime_beyond_days")
    lines.append("  predicted lifetime (perigee to 99.99 km): "
                 + (f"over {beyond:.0f} days" if beyond else "-" if life is None
                    else f"{life:.2f} days"))
    v = summary.get("n_prize") or {}
    lines.append(f"  N-Prize (flown orbits): {'yes' if v.get('ok') else 'no'}"
                 + (f" ({v.get('reason')})" if v.get("reason") else ""))
    duty = summary.get("coil_duty")
    if duty:
        lines.append(f"  coil duty (mean |duty|): X {duty[0]:.3f}, Z {duty[1]:.3f}")
    return lines


def plot(run_dir: pathlib.Path, cols: dict[str, Any], t: Any, summary: dict) -> list[pathlib.Path]:
    import matplotlib.pyplot as plt
    import numpy as np
    written = []
    fig, axes = plt.subplots(5, 1, figsize=(9, 12), sharex=True, layout="constrained")
    hours = t / 3600.0
    ax = axes[0]
    for k, c in (("wx", "tab:blue"), ("wy", "tab:orange"), ("wz", "tab:green")):
        if k in cols:
            ax.plot(hours, np.degrees(cols[k]), lw=0.7, color=c, label=k)
    ax.set_ylabel("body rate (deg/s)")
    ax.legend(fontsize=7, loc="upper right")
    ax = axes[1]
    if "pointing_error_deg" in cols:
        ax.semilogy(hours, np.maximum(cols["pointing_error_deg"], 1e-4), lw=0.7)
        ax.axhline(summary.get("pointing_error_deg", {}).get("threshold_deg", 0.043)
                   if isinstance(summary.get("pointing_error_deg"), dict) else 0.043,
                   color="r", ls="--", lw=0.8, label="camera requirement")
        ax.legend(fontsize=7, loc="upper right")
    ax.set_ylabel("pointing error (deg)")
    ax = axes[2]
    for k, c in (("coil_x", "tab:blue"), ("coil_z", "tab:green")):
        if k in cols:
            ax.plot(hours, cols[k], lw=0.5, color=c, label=k)
    ax.set_ylabel("coil duty")
    ax.legend(fontsize=7, loc="upper right")
    ax = axes[3]
    for k, c in (("bx_body", "tab:blue"), ("by_body", "tab:orange"), ("bz_body", "tab:green")):
        if k in cols:
            ax.plot(hours, cols[k] * 1e6, lw=0.6, color=c, label=k)
    ax.set_ylabel("field, body (uT)")
    ax.legend(fontsize=7, loc="upper right")
    ax = axes[4]
    if "altitude" in cols:
        ax.plot(hours, cols["altitude"] / 1e3, lw=0.6, label="altitude")
    if "perigee_alt" in cols:
        ax.plot(hours, cols["perigee_alt"] / 1e3, lw=0.9, label="osculating perigee")
    ax.axhline(99.99, color="r", ls="--", lw=0.8, label="99.99 km")
    ax.set_ylabel("km")
    ax.set_xlabel("time (h)")
    ax.legend(fontsize=7, loc="upper right")
    axes[0].set_title(f"{summary.get('mission')} over {summary.get('link')}: "
                      f"{summary.get('outcome')}", fontsize=9)
    path = run_dir / "satellite.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    written.append(path)
    track = _ground_track(run_dir, cols, summary)
    if track is not None:
        written.append(track)
    return written


def _pieces(lon: Any) -> list[tuple[int, int]]:
    """Index ranges of a polyline between its jumps across +-180 deg."""
    import numpy as np
    breaks = np.nonzero(np.abs(np.diff(lon)) > 180.0)[0] + 1
    return list(zip(np.r_[0, breaks].tolist(), np.r_[breaks, len(lon)].tolist()))


def _ground_track(run_dir: pathlib.Path, cols: dict[str, Any], summary: dict
                  ) -> pathlib.Path | None:
    import matplotlib.pyplot as plt
    import numpy as np

    from .reports import load_coastlines
    if "lat" not in cols or "lon" not in cols:
        return None
    lat, lon = cols["lat"], cols["lon"]
    ok = np.isfinite(lat) & np.isfinite(lon)
    lat, lon = lat[ok], lon[ok]
    if len(lat) < 2:
        return None
    fig, ax = plt.subplots(figsize=(11, 6), layout="constrained")
    for line in load_coastlines():
        for a, b in _pieces(line[:, 0]):          # a line crossing the date line, in two
            ax.plot(line[a:b, 0], line[a:b, 1], lw=0.5, color="0.4")
    for i, (a, b) in enumerate(_pieces(lon)):
        ax.plot(lon[a:b], lat[a:b], lw=0.9, color="tab:red", label="ground track" if i == 0 else None)
    ax.plot(lon[:1], lat[:1], "k^", label="start")
    ax.plot(lon[-1:], lat[-1:], "ko", label="end")
    ax.set_xlim(-180, 180)
    ax.set_ylim(-90, 90)
    ax.set_aspect(1.0)
    ax.set_xlabel("longitude (deg, east)")
    ax.set_ylabel("latitude (deg)")
    ax.set_title(f"ground track, {fmt_or_dash(summary.get('orbits_flown'), '.2f')} orbits: "
                 f"{summary.get('mission')} ({summary.get('link')})\n"
                 "coastlines: Natural Earth 1:50m", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    path = run_dir / "ground_track.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path

"""The summary of a campaign folder (`moonloop montecarlo report DIR`, also
written at the end of a campaign): report.json, report.txt and the plots
orbits.png (perigee and apogee) and impacts.png (each stage's impact points
with their 1-, 2- and 3-sigma ellipses, the launch site, the safe area).
"""
from __future__ import annotations

import json
import math
import pathlib
from typing import Any

import numpy as np

from . import stats
from .engine import META, CampaignError, read_table

CONFIDENCE = 0.95
# (reliability, confidence) pairs the report says the zero-failure runs of
NEEDED = ((0.9, 0.95), (0.99, 0.95), (0.999, 0.95), (0.99, 0.99))
SIGMAS = (1.0, 2.0, 3.0)
WIDE_M = 300e3      # a spread past this is beyond the tangent plane's good range


def _meta(out_dir: pathlib.Path) -> dict[str, Any]:
    try:
        return json.loads((out_dir / META).read_text())
    except FileNotFoundError:
        return {}
    except (OSError, ValueError) as e:
        raise CampaignError(f"{out_dir / META}: unreadable ({e})") from None


def _distribution(values: Any) -> dict[str, float | int | None]:
    a = np.asarray(values, dtype=float)
    a = a[np.isfinite(a)]
    if not a.size:
        return {"count": 0}
    q = np.percentile(a, [5, 50, 95])
    return {"count": int(a.size), "mean": float(a.mean()),
            "std": float(a.std(ddof=1)) if a.size > 1 else 0.0, "min": float(a.min()),
            "p5": float(q[0]), "median": float(q[1]), "p95": float(q[2]), "max": float(a.max())}


def _proportion(p: stats.Proportion) -> dict[str, Any]:
    return {"count": p.successes, "runs": p.trials, "estimate": p.estimate,
            "wilson_low": p.low, "wilson_high": p.high, "confidence": p.confidence}


def summarize(out_dir: pathlib.Path) -> dict[str, Any]:
    """The report of a campaign folder as a dictionary (report.json)."""
    out_dir = pathlib.Path(out_dir)
    frame, table_meta = read_table(out_dir)
    if frame is None or not len(frame):
        raise CampaignError(f"{out_dir}: no campaign table ({out_dir / 'campaign.parquet'})")
    meta = {**table_meta, **_meta(out_dir)}
    n = int(len(frame))
    errors = int((frame["outcome"] == "error").sum())
    aborted = int(((frame["error"].astype(str) != "") & (frame["outcome"] != "error")).sum())
    orbit = stats.wilson(int(frame["orbit"].sum()), n, CONFIDENCE)
    outcomes = {str(k): int(v) for k, v in frame["outcome"].value_counts().items()}
    in_orbit = frame[frame["orbit"]]
    report: dict[str, Any] = {
        "campaign": {k: meta.get(k) for k in ("mission", "source", "seed", "runs", "link",
                                               "model", "engine", "dispersions")},
        "runs_in_table": n, "errors": errors, "aborted": aborted, "outcomes": outcomes,
        "p_orbit": _proportion(orbit),
        "perigee_altitude_m": _distribution(in_orbit["orbit_perigee_altitude_m"]),
        "apogee_altitude_m": _distribution(in_orbit["orbit_apogee_altitude_m"]),
        "inclination_deg": _distribution(in_orbit["orbit_inclination_deg"]),
        "wall_s_per_run": _distribution(frame["wall_s"]),
        "impacts": [], "safe_area": None,
        "not_applied": sorted({p for s in frame.get("not_applied", []) for p in str(s).split(",")
                               if p}),
        "runs_needed": [{"reliability": r, "confidence": c,
                         "runs_without_failure": stats.runs_needed(r, c)} for r, c in NEEDED],
    }
    failures = n - int(frame["orbit"].sum())
    report["demonstrated_reliability"] = (
        {"confidence": CONFIDENCE, "reliability": (1.0 - CONFIDENCE) ** (1.0 / n)}
        if failures == 0 else None)
    stage = 1
    while f"stage{stage}_fate" in frame:
        fates = {str(k): int(v) for k, v in frame[f"stage{stage}_fate"].value_counts().items()
                 if str(k)}
        d = stats.dispersion(stage, frame[f"stage{stage}_impact_lat_deg"],
                             frame[f"stage{stage}_impact_lon_deg"], SIGMAS)
        entry: dict[str, Any] = {"stage": stage, "fates": fates}
        if d is not None:
            entry.update({"impacts": d.count, "mean_lat_deg": d.mean_lat_deg,
                          "mean_lon_deg": d.mean_lon_deg,
                          "sigma_east_m": math.sqrt(d.cov_m2[0, 0]),
                          "sigma_north_m": math.sqrt(d.cov_m2[1, 1]),
                          "correlation": float(d.cov_m2[0, 1] / math.sqrt(
                              d.cov_m2[0, 0] * d.cov_m2[1, 1]))
                          if d.cov_m2[0, 0] > 0 and d.cov_m2[1, 1] > 0 else None,
                          "ellipses": [{"sigmas": e.k, "semi_major_m": e.semi_major_m,
                                        "semi_minor_m": e.semi_minor_m,
                                        "angle_deg_from_east": e.angle_deg,
                                        "normal_share_inside": e.contains,
                                        "share_inside": _inside(d.points_m, d.cov_m2, e.k)}
                                       for e in d.ellipses]})
        report["impacts"].append(entry)
        stage += 1
    if "left_safe_area" in frame:
        left = stats.wilson(int(frame["left_safe_area"].sum()), n, CONFIDENCE)
        report["safe_area"] = {"area": meta.get("safe_area"), **_proportion(left)}
    return report


def _inside(points: np.ndarray, cov: np.ndarray, k: float) -> float | None:
    """The share of the points within Mahalanobis distance k of their mean."""
    try:
        inv = np.linalg.inv(cov)
    except np.linalg.LinAlgError:
        return None
    d = points - points.mean(axis=0)
    m2 = np.einsum("ij,jk,ik->i", d, inv, d)
    return float(np.mean(m2 <= k * k))


def write_report(out_dir: pathlib.Path, plots: bool = True) -> dict[str, Any]:
    """report.json, report.txt and the plots in out_dir; the report."""
    out_dir = pathlib.Path(out_dir)
    report = summarize(out_dir)
    (out_dir / "report.json").write_text(json.dumps(_clean(report), indent=2) + "\n")
    (out_dir / "report.txt").write_text("\n".join(text(report)) + "\n")
    if plots:
        report["plots"] = [str(p) for p in draw_plots(out_dir, report)]
    return report


def _clean(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "item"):
        return _clean(value.item())
    return value


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.2f} %"


def _km(x: float | None) -> str:
    return "-" if x is None else f"{x / 1e3:.1f}"


def text(r: dict[str, Any]) -> list[str]:
    """report.txt, the lines `moonloop montecarlo` prints."""
    c = r["campaign"]
    po = r["p_orbit"]
    lines = [f"campaign {c.get('mission')} seed {c.get('seed')}: {r['runs_in_table']} runs over "
             f"{c.get('link')} ({c.get('engine') or '-'}); {r['errors']} errors, "
             f"{r['aborted']} aborted",
             "  outcomes: " + ", ".join(f"{k} {v}" for k, v in sorted(r["outcomes"].items())),
             f"  P(orbit) = {_pct(po['estimate'])} ({po['count']}/{po['runs']}), Wilson 95 % "
             f"{_pct(po['wilson_low'])} .. {_pct(po['wilson_high'])}"]
    for key, name in (("perigee_altitude_m", "perigee"), ("apogee_altitude_m", "apogee")):
        d = r[key]
        if d.get("count"):
            lines.append(f"  {name} km: mean {_km(d['mean'])}, sd {_km(d['std'])}, "
                         f"5 % {_km(d['p5'])}, median {_km(d['median'])}, 95 % {_km(d['p95'])} "
                         f"(min {_km(d['min'])}, max {_km(d['max'])})")
    for imp in r["impacts"]:
        fates = ", ".join(f"{k} {v}" for k, v in sorted(imp["fates"].items()))
        lines.append(f"  stage {imp['stage']}: {fates}")
        if imp.get("ellipses"):
            lines.append(f"    mean impact {imp['mean_lat_deg']:.4f}, {imp['mean_lon_deg']:.4f} deg; "
                         f"sigma east {_km(imp['sigma_east_m'])} km, north "
                         f"{_km(imp['sigma_north_m'])} km")
            if max(imp["sigma_east_m"], imp["sigma_north_m"]) > WIDE_M:
                lines.append("    (spread over thousands of km: the ellipses, drawn in the "
                             "plane tangent at the mean point, are only indicative)")
            for e in imp["ellipses"]:
                inside = e["share_inside"]
                lines.append(f"    {e['sigmas']:.0f}-sigma ellipse: {_km(e['semi_major_m'])} x "
                             f"{_km(e['semi_minor_m'])} km (semi-axes), major axis "
                             f"{e['angle_deg_from_east']:.1f} deg from east; holds "
                             f"{_pct(inside)} of the impacts ({_pct(e['normal_share_inside'])} "
                             "for a normal spread)")
    sa = r.get("safe_area")
    if sa:
        lines.append(f"  P(leaving the safe area) = {_pct(sa['estimate'])} ({sa['count']}/"
                     f"{sa['runs']}), Wilson 95 % {_pct(sa['wilson_low'])} .. "
                     f"{_pct(sa['wilson_high'])}")
    else:
        lines.append("  safe area: none declared ([safe_area] in the mission)")
    if r.get("not_applied"):
        lines.append("  drawn but not applied (3-DOF model): " + ", ".join(r["not_applied"]))
    need = "; ".join(f"{n['reliability']:g} at {n['confidence']:.0%}: {n['runs_without_failure']}"
                     for n in r["runs_needed"])
    lines.append(f"  runs without failure needed (reliability at confidence): {need}")
    demo = r.get("demonstrated_reliability")
    if demo:
        lines.append(f"  no run failed: reliability >= {demo['reliability']:.4f} shown at "
                     f"{demo['confidence']:.0%} confidence")
    return lines


def draw_plots(out_dir: pathlib.Path, report: dict[str, Any]) -> list[pathlib.Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    frame, _ = read_table(out_dir)
    meta = _meta(out_dir)
    written = []
    in_orbit = frame[frame["orbit"]]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key, name in ((axes[0], "orbit_perigee_altitude_m", "perigee"),
                          (axes[1], "orbit_apogee_altitude_m", "apogee")):
        values = np.asarray(in_orbit[key], float) / 1e3
        values = values[np.isfinite(values)]
        if values.size:
            ax.hist(values, bins=min(40, max(5, values.size // 5)), color="tab:blue", alpha=0.8)
        ax.set_xlabel(f"{name} altitude (km)")
        ax.set_ylabel("runs")
        ax.set_title(f"{name}: {values.size} runs in orbit")
    fig.tight_layout()
    path = out_dir / "orbits.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)

    site = meta.get("site")
    colours = ("tab:red", "tab:orange", "tab:green", "tab:purple")
    falling = [imp["stage"] for imp in report["impacts"] if imp.get("ellipses")]
    fig, axes = plt.subplots(1, 1 + len(falling), figsize=(8 + 5 * len(falling), 6),
                             squeeze=False)
    ax = axes[0][0]
    for zoom, n in zip(axes[0][1:], falling):     # each stage's spread, in km
        lat = np.asarray(frame[f"stage{n}_impact_lat_deg"], float)
        lon = np.asarray(frame[f"stage{n}_impact_lon_deg"], float)
        d = stats.dispersion(n, lat, lon, SIGMAS)
        colour = colours[(n - 1) % len(colours)]
        zoom.plot(d.points_m[:, 0] / 1e3, d.points_m[:, 1] / 1e3, ".", ms=3, color=colour)
        for e, style in zip(d.ellipses, ("-", "--", ":")):
            pts = e.outline() / 1e3
            zoom.plot(pts[:, 0], pts[:, 1], style, color=colour, lw=1,
                      label=f"{e.k:.0f}-sigma: {e.semi_major_m / 1e3:.1f} x "
                            f"{e.semi_minor_m / 1e3:.1f} km")
        zoom.set_aspect("equal", adjustable="datalim")
        zoom.set_xlabel("east of the mean impact (km)")
        zoom.set_ylabel("north (km)")
        zoom.set_title(f"stage {n}: {d.count} impacts about {d.mean_lat_deg:.3f}, "
                       f"{d.mean_lon_deg:.3f} deg")
        zoom.grid(True, alpha=0.3)
        zoom.legend(fontsize=7, loc="best")
    for imp in report["impacts"]:
        n = imp["stage"]
        lat = np.asarray(frame[f"stage{n}_impact_lat_deg"], float)
        lon = np.asarray(frame[f"stage{n}_impact_lon_deg"], float)
        keep = np.isfinite(lat) & np.isfinite(lon)
        if not keep.any():
            continue
        colour = colours[(n - 1) % len(colours)]
        ax.plot(lon[keep], lat[keep], ".", ms=3, color=colour, label=f"stage {n} impacts")
        d = stats.dispersion(n, lat, lon, SIGMAS)
        if d is None:
            continue
        scale_lat = math.degrees(1.0 / stats.C.EARTH_RADIUS)
        scale_lon = scale_lat / math.cos(math.radians(d.mean_lat_deg))
        for e, style in zip(d.ellipses, ("-", "--", ":")):
            pts = e.outline()
            ax.plot(d.mean_lon_deg + pts[:, 0] * scale_lon, d.mean_lat_deg + pts[:, 1] * scale_lat,
                    style, color=colour, lw=1, label=f"stage {n} {e.k:.0f}-sigma")
    if site:
        ax.plot([site[1]], [site[0]], "k^", label="launch site")
    area = meta.get("safe_area")
    if area:
        _draw_area(ax, area, site)
    if site:
        ax.set_aspect(1.0 / max(0.1, math.cos(math.radians(site[0]))), adjustable="datalim")
    ax.set_xlabel("longitude (deg)")
    ax.set_ylabel("latitude (deg, geocentric)")
    ax.set_title("impact points of the jettisoned stages")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    path = out_dir / "impacts.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    return written


def _draw_area(ax: Any, area: dict[str, Any], site: Any) -> None:
    if area.get("polygon"):
        pts = np.asarray(list(area["polygon"]) + [area["polygon"][0]], float)
        ax.plot(pts[:, 1], pts[:, 0], "k-", lw=1, label="safe area")
        return
    centre = area.get("center") or site
    if not centre or not area.get("radius_m"):
        return
    # the circle's outline: points at the radius along each bearing
    lat0, lon0 = (math.radians(c) for c in centre)
    d = area["radius_m"] / stats.C.EARTH_RADIUS
    b = np.linspace(0.0, 2.0 * math.pi, 181)
    lat = np.arcsin(math.sin(lat0) * math.cos(d) + math.cos(lat0) * math.sin(d) * np.cos(b))
    lon = lon0 + np.arctan2(np.sin(b) * math.sin(d) * math.cos(lat0),
                            math.cos(d) - math.sin(lat0) * np.sin(lat))
    ax.plot(np.degrees(lon), np.degrees(lat), "k-", lw=1, label="safe area")

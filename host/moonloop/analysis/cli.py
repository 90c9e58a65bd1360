"""`moonloop analyze inertia|camera|faulttree|pid|rotation`: a thin layer
over the analysis library. `register(subparsers)` adds the `analyze` command
to the main `moonloop` parser; each sub-command's handler is `args.func`,
returns the exit status (0, or 2 for bad input, with a one-line message on
stderr and no traceback). `main(argv)` runs it on its own.
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import sys
from typing import Any, Callable

import numpy as np

from . import camera as cam
from . import faulttree, inertia, pid, pulley, rotation, text
from ..tomlsource import TomlInputError, Table, TomlDocument

EXIT_BAD_INPUT = 2


def jsonable(value: Any) -> Any:
    """Plain JSON types; NaN and infinities become null."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    return value


def _handler(name: str, compute: Callable[[argparse.Namespace], dict],
             render: Callable[[dict], str]) -> Callable[[argparse.Namespace], int]:
    def handle(args: argparse.Namespace) -> int:
        try:
            result = jsonable(compute(args))
        except (TomlInputError, ValueError) as exc:
            print(f"moonloop analyze {name}: error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        if args.json:
            print(json.dumps(result, indent=2, allow_nan=False))
        else:
            print(render(result), end="")
        return 0
    return handle


# --- inertia -----------------------------------------------------------------

PULLEY_OPTIONS = {"hanging_mass": "kg", "drum_radius": "m", "g": "m/s^2",
                  "coefficient_with_body": "m/s^2", "coefficient_empty": "m/s^2",
                  "coefficient_resolution": "m/s^2"}
PRINTED_PULLEY = ("printed_with_body", "printed_empty", "printed_body")


def _inertia(args: argparse.Namespace) -> dict:
    doc = TomlDocument.load(args.body)
    report = inertia.inertia_report_from_document(doc)
    out = report.to_dict()
    out["pulley"] = None
    if args.pulley:
        root = Table.root(doc)
        table = root.sub("pulley")
        values = dict(table.values) if table else {}
        overrides = {k: getattr(args, k) for k in PULLEY_OPTIONS if getattr(args, k) is not None}
        if overrides:
            # The printed results belong to the document's own inputs.
            values = {k: v for k, v in values.items() if k not in PRINTED_PULLEY}
        values.update(overrides)
        table = Table(doc, ("pulley",), values)
        out["pulley"] = pulley.pulley_study_from_table(table, report.body).to_dict()
    return out


def _render_inertia(d: dict) -> str:
    out = text.inertia(d)
    if d["pulley"] is not None:
        out += "\n" + text.pulley(d["pulley"])
    return out


def _add_inertia(sub) -> None:
    p = sub.add_parser("inertia", help="mass, centre of mass, inertia tensor and principal axes of a body",
                       description="Mass properties of a body made of simple solids (TOML); with --pulley, "
                                   "the falling-mass experiment of its [pulley] table.")
    p.add_argument("body", help="body TOML, e.g. missions/wikisat-v3.toml")
    p.add_argument("--pulley", action="store_true", help="also evaluate the falling-mass experiment")
    for key, unit in PULLEY_OPTIONS.items():
        p.add_argument("--" + key.replace("_", "-"), dest=key, type=float, metavar=unit.upper().replace("/", "_"),
                       help=f"pulley {key.replace('_', ' ')} ({unit}); overrides the file")
    p.add_argument("--json", action="store_true", help="print JSON (SI units)")
    p.set_defaults(func=_handler("inertia", _inertia, _render_inertia))


# --- camera ------------------------------------------------------------------

def _camera(args: argparse.Namespace) -> dict:
    if args.file:
        report = cam.report_from_document(TomlDocument.load(args.file))
    else:
        report = cam.CameraReport(cam.CameraBudget(cam.TCM8230MD, cam.Pass(250e3)))
    camera_changes: dict[str, Any] = {}
    if args.pixels:
        camera_changes.update(pixels_h=args.pixels[0], pixels_v=args.pixels[1])
    if args.fov:
        camera_changes.update(fov_h_deg=args.fov[0], fov_v_deg=args.fov[1])
    if args.bits is not None:
        camera_changes["bits_per_pixel"] = args.bits
    pass_changes = {k: v for k, v in (("altitude", args.altitude), ("period", args.period),
                                      ("ground_perimeter", args.perimeter),
                                      ("repeat_orbits", args.repeat_orbits),
                                      ("link_budget", args.link_budget)) if v is not None}
    if args.kepler:
        pass_changes["period"] = None
    changed = bool(camera_changes or pass_changes)
    if changed:
        report = cam.with_overrides(report, camera_changes, pass_changes)
        if report.printed is not None:
            report = cam.CameraReport(report.budget, None, report.name)
    out = report.to_dict()
    if changed and args.file:
        out["notes"].append("inputs changed on the command line: the printed figures are not checked")
    return out


def _add_camera(sub) -> None:
    p = sub.add_parser("camera", help="Earth-observation budget of a nadir camera",
                       description="Attitude accuracy, footprint, pixel, tiles, tile time, bandwidth and memory "
                                   "of a camera in a circular orbit. Without FILE: the thesis' TCM8230MD at 250 km, "
                                   "Kepler period, 2 pi R perimeter.")
    p.add_argument("file", nargs="?", help="camera budget TOML, e.g. missions/tcm8230md-250km.toml")
    p.add_argument("--altitude", type=float, metavar="M", help="orbit altitude (m)")
    p.add_argument("--period", type=float, metavar="S", help="orbital period to use (s)")
    p.add_argument("--kepler", action="store_true", help="use Kepler's period at the altitude")
    p.add_argument("--pixels", type=int, nargs=2, metavar=("H", "V"), help="pixel counts")
    p.add_argument("--fov", type=float, nargs=2, metavar=("H", "V"), help="field of view (deg)")
    p.add_argument("--bits", type=int, metavar="N", help="bits per pixel")
    p.add_argument("--perimeter", type=float, metavar="M", help="ground-track length per orbit (m)")
    p.add_argument("--repeat-orbits", type=int, metavar="N", help="orbits per ground-track repeat")
    p.add_argument("--link-budget", type=float, metavar="BIT_S", help="downlink budget (bit/s)")
    p.add_argument("--json", action="store_true", help="print JSON (SI units)")
    p.set_defaults(func=_handler("camera", _camera, text.camera))


# --- fault tree --------------------------------------------------------------

def _faulttree(args: argparse.Namespace) -> dict:
    report = faulttree.tree_from_document(TomlDocument.load(args.tree))
    if args.from_campaign is None:
        return report.to_dict()
    from ..campaign.engine import CampaignError
    from ..campaign.report import summarize
    try:
        campaign = summarize(Path(args.from_campaign))
    except CampaignError as exc:
        raise ValueError(str(exc)) from None
    area = campaign.get("safe_area")
    if not area:
        raise ValueError(f"campaign {args.from_campaign}: its mission declares no [safe_area], "
                         "so it measured no P(leaving the safe area)")
    value = area["wilson_high"] if args.campaign_value == "upper" else area["estimate"]
    said = ("Wilson 95 % upper bound" if args.campaign_value == "upper" else "estimate")
    label = (f"from campaign {args.from_campaign}: {area['count']} of {area['runs']} runs left "
             f"the safe area; {said}")
    out = faulttree.with_leaf(report, args.campaign_event, float(value), label).to_dict()
    out["notes"].append(f"{args.campaign_event}: P = {value:.4g}, {label} (interval "
                        f"{area['wilson_low']:.4g} .. {area['wilson_high']:.4g})")
    out["campaign"] = {"folder": str(args.from_campaign), "event": args.campaign_event,
                       "value": args.campaign_value, **{k: area[k] for k in (
                           "count", "runs", "estimate", "wilson_low", "wilson_high")}}
    return out


def _add_faulttree(sub) -> None:
    p = sub.add_parser("faulttree", help="fault tree: exact top probability, cut sets, importance",
                       description="A fault tree (TOML) of independent basic events and AND, OR, k-of-n gates.")
    p.add_argument("tree", help="fault tree TOML, e.g. missions/wikilauncher-faults.toml")
    p.add_argument("--from-campaign", metavar="DIR", default=None,
                   help="a Monte Carlo campaign folder (moonloop montecarlo): its measured "
                        "P(leaving the safe area) replaces the tree's assumed node")
    p.add_argument("--campaign-event", metavar="NAME", default="exited_safe_area",
                   help="the event or gate it replaces (default exited_safe_area)")
    p.add_argument("--campaign-value", choices=("upper", "estimate"), default="upper",
                   help="the campaign's Wilson 95 %% upper bound (default; a campaign with no "
                        "run outside still bounds it) or its point estimate")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_handler("faulttree", _faulttree, text.faulttree))


# --- pid ---------------------------------------------------------------------

def parse_sweep(spec: str) -> pid.Sweep:
    """GAIN:V1,V2,...[:KP,KI,KD] (the held gains; the swept one is ignored)."""
    parts = spec.split(":")
    if len(parts) not in (2, 3) or parts[0].lower() not in pid.GAINS:
        raise ValueError(f"--sweep {spec!r}: expected GAIN:V1,V2,... [:KP,KI,KD] with GAIN kp, ki or kd")
    gain = parts[0].lower()
    try:
        values = tuple(float(v) for v in parts[1].split(","))
        held = tuple(float(v) for v in parts[2].split(",")) if len(parts) == 3 else (0.0, 0.0, 0.0)
    except ValueError:
        raise ValueError(f"--sweep {spec!r}: the values must be numbers") from None
    if len(held) != 3:
        raise ValueError(f"--sweep {spec!r}: the held gains are three numbers KP,KI,KD")
    base = pid.Gains(*held).with_gain(gain, 0.0)
    return pid.Sweep(gain, values, base)


def _pid(args: argparse.Namespace) -> dict:
    study = pid.study_from_document(TomlDocument.load(args.file)) if args.file else pid.DEFAULT_STUDY
    if args.num or args.den:
        study = pid.PidStudy(pid.Plant(tuple(args.num or study.plant.num), tuple(args.den or study.plant.den)),
                             study.sweeps, "")
    if args.sweep:
        study = pid.PidStudy(study.plant, tuple(parse_sweep(s) for s in args.sweep), study.name)
    result = study.run()
    out = result.to_dict()
    out["plots"] = []
    if args.plot:
        from .plots import pid_step_plots
        out["plots"] = [str(p) for p in pid_step_plots(result, args.plot)]
    return out


def _add_pid(sub) -> None:
    p = sub.add_parser("pid", help="PID step responses and gain sweeps against the thesis' table 2",
                       description="Sweeps of Kp, Ki and Kd each alone on a plant G(s): peak time, overshoot, "
                                   "settling time, steady-state error, stability. Default: 1/(s^2 + 10 s + 20).")
    p.add_argument("file", nargs="?", help="PID study TOML, e.g. missions/pid-type1-third-order.toml")
    p.add_argument("--num", type=float, nargs="+", metavar="C", help="plant numerator, highest power first")
    p.add_argument("--den", type=float, nargs="+", metavar="C", help="plant denominator, highest power first")
    p.add_argument("--sweep", action="append", metavar="GAIN:V1,V2,..[:KP,KI,KD]",
                   help="a sweep (repeatable), replacing the study's; e.g. ki:50,100,200:10,0,0")
    p.add_argument("--plot", metavar="DIR", help="write pid_kp.png, pid_ki.png, pid_kd.png there")
    p.add_argument("--json", action="store_true", help="print JSON (SI units)")
    p.set_defaults(func=_handler("pid", _pid, text.pid))


# --- rotation ----------------------------------------------------------------

def _rotation(args: argparse.Namespace) -> dict:
    axes, angles = args.axis or [], args.angle or []
    if len(axes) != len(angles):
        raise ValueError(f"give one --angle per --axis ({len(axes)} axes, {len(angles)} angles)")
    if not axes:
        raise ValueError("give at least one --axis 1|2|3 --angle DEG")
    for a in angles:
        if not math.isfinite(a):
            raise ValueError(f"angle must be finite, not {a}")
    steps = tuple((axis, math.radians(angle)) for axis, angle in zip(axes, angles))
    report = rotation.RotationReport(steps, args.error_bound)
    out = report.to_dict()
    out["plots"] = []
    if args.plot:
        from .plots import rotation_error_plot
        out["plots"] = [str(rotation_error_plot(args.error_bound, out["max_angle_rad"], args.plot))]
    return out


def _add_rotation(sub) -> None:
    p = sub.add_parser("rotation", help="R1, R2, R3 (thesis convention), compositions, small-angle error",
                       description="Frame rotations about X (1), Y (2), Z (3), right-hand positive. Repeat "
                                   "--axis/--angle for successive rotations (first given, first applied).")
    p.add_argument("--axis", type=int, choices=(1, 2, 3), action="append", help="rotation axis (repeatable)")
    p.add_argument("--angle", type=float, action="append", metavar="DEG", help="rotation angle (deg, repeatable)")
    p.add_argument("--error-bound", type=float, default=0.01, metavar="E",
                   help="small-angle error bound for the largest angle (default 0.01)")
    p.add_argument("--plot", metavar="DIR", help="write rotation_small_angle_error.png there")
    p.add_argument("--json", action="store_true", help="print JSON (angles in rad and deg)")
    p.set_defaults(func=_handler("rotation", _rotation, text.rotation))


def register(subparsers) -> argparse.ArgumentParser:
    """Add `analyze` and its sub-commands to the main parser's subparsers."""
    analyze = subparsers.add_parser(
        "analyze", help="mission analyses: inertia, camera, faulttree, pid, rotation",
        description="Mission analysis toolkit (docs/analysis.md). Every analysis prints a table, "
                    "or JSON with --json.")
    sub = analyze.add_subparsers(dest="analysis", metavar="ANALYSIS", required=True)
    for add in (_add_inertia, _add_camera, _add_faulttree, _add_pid, _add_rotation):
        add(sub)
    return analyze


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="moonloop")
    register(parser.add_subparsers(dest="command", metavar="COMMAND", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())

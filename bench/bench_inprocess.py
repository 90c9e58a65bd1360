#!/usr/bin/env python3
"""The firmware in process (issue 11): steps per second of a full ascent
with the C guidance law and the 3-DOF model, in process against over pipes,
measured in the same run; the rigid-body launcher in process; and where an
in-process step's time goes.

1. The default mission (missions/wikilauncher.toml) end to end, each way
   run `--repeat` times in turn (the machine is shared: best and median):
     sil                 `moonloop run --link sil`: the native black box on
                         pipes, every record written and flushed each step;
     inprocess           the same with build/native/libblackbox-guidance.so
                         in this process, every record written;
     inprocess, campaign the same without per-step records
                         (RunOptions(step_records=False), as a campaign
                         runs; summary.json is the same): the simulator's
                         compiled loop (sim/flight.c) with the firmware's
                         law called on DATA's fields (inproc_law_step),
                         back in Python only at the events;
     simulator alone     the simulator and the Python guidance, no link, no
                         records (bench_simulator.py's figure).
   Target: inprocess (campaign) >= 10 x sil (the ratio of the medians of
   the same, interleaved runs).
2. The rigid-body launcher (missions/wikilauncher-6dof.toml, the launcher
   law in plant mode) for --rigid-seconds: DATA steps and physics steps per
   second, in process and over sil.
3. cProfile of one in-process campaign ascent: the time per step by part.

Prints figures; never fails on them. Usage:
    .venv/bin/python bench/bench_inprocess.py [--repeat 3] [--rigid-seconds 20]
"""
from __future__ import annotations

import argparse
import cProfile
import pathlib
import pstats
import statistics
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "host"))
from moonloop import protocol  # noqa: E402
from moonloop.guidance import Guidance  # noqa: E402
from moonloop.mission import load_mission  # noqa: E402
from moonloop.runner import RunOptions  # noqa: E402
from moonloop.session import SessionConfig, run_session  # noqa: E402
from moonloop.simulator import Simulator  # noqa: E402
from moonloop.transports import LinkOptions, make_link  # noqa: E402

MISSION = REPO / "missions" / "wikilauncher.toml"
RIGID = REPO / "missions" / "wikilauncher-6dof.toml"
TARGET_RATIO = 10.0


def ascent(spec: str, out: pathlib.Path, step_records: bool = True) -> tuple[float, dict]:
    """Steps per second of one whole ascent over `spec` (the session's own
    wall time, as summary.json reports it), and its summary."""
    mission = load_mission(MISSION)
    result = run_session(mission, Simulator(mission), make_link(spec, LinkOptions()),
                         SessionConfig(out_dir=out, plots=False, options=RunOptions(
                             timeout_s=mission.timeout_s, retries=mission.retries,
                             diag=True, step_records=step_records)))
    if result.aborted:
        raise SystemExit(f"bench: {spec} run stopped: {result.aborted}")
    s = result.summary
    return s["steps"] / s["wall_time_s"], s


def simulator_alone() -> float:
    """Steps per second of the simulator with the Python guidance, no link."""
    mission = load_mission(MISSION)
    sim, law = Simulator(mission), Guidance(mission.init)
    start, n = time.perf_counter(), 0
    while not sim.finished:
        data = sim.data()
        sim.apply(law.command(data, protocol.format_number(data.T)))
        sim.step()
        n += 1
    return n / (time.perf_counter() - start)


def rigid(spec: str, out: pathlib.Path, seconds: float, step_records: bool) -> dict[str, float]:
    from moonloop.sim.launcher import RigidLauncher
    mission = load_mission(RIGID)
    sim = RigidLauncher(mission, end_time=seconds)
    link = make_link(spec, LinkOptions(plant=True, app="launcher"))
    start = time.perf_counter()
    result = run_session(mission, sim, link, SessionConfig(
        out_dir=out, plots=False, duration_s=seconds, options=RunOptions(
            timeout_s=mission.timeout_s, retries=mission.retries, step_records=step_records)))
    wall = time.perf_counter() - start
    if result.aborted:
        raise SystemExit(f"bench: {spec} rigid run stopped: {result.aborted}")
    b = result.summary["blocks"]
    return {"steps_per_s": result.summary["steps"] / wall,
            "plant_steps_per_s": b["plant_steps"] / wall, "wall_s": wall,
            "plant_steps": b["plant_steps"], "steps": result.summary["steps"]}


# The compiled flight loop (sim/flight.c, the law in the firmware's library)
# runs inside FlightState.fly's cffi call (models/pointmass.py), which
# cProfile cannot see into: its time is that function's own.
LOOP = ("compiled loop: steps + the law, in C (FlightState.fly)", "fly")
PARTS = (("runner loop (runner.py)", "moonloop/runner.py"),
         ("protocol: DATA writer, CTRL parser, splitter", "moonloop/protocol.py"),
         ("simulator bookkeeping (simulator.py)", "moonloop/simulator.py"),
         ("compiled dynamics (models/pointmass.py + C)", "moonloop/models/pointmass.py"),
         ("in-process link (+ the firmware in C)", "moonloop/transports/"),
         ("models: atmosphere, vehicle, orbit", "moonloop/models/"),
         ("orbit elements", "moonloop/orbit.py"))


def profile(out: pathlib.Path) -> tuple[int, dict[str, float]]:
    mission = load_mission(MISSION)
    sim = Simulator(mission)
    link = make_link("inprocess", LinkOptions())
    prof = cProfile.Profile()
    prof.enable()
    result = run_session(mission, sim, link, SessionConfig(
        out_dir=out, plots=False, options=RunOptions(step_records=False, diag=True)))
    prof.disable()
    stats = pstats.Stats(prof).stats          # type: ignore[attr-defined]
    spent: dict[str, float] = {name: 0.0 for name, _ in PARTS}
    spent["the rest (builtins, dataclasses, records)"] = 0.0
    spent[LOOP[0]] = 0.0
    for (path, _, function), (_, _, tottime, _, _) in stats.items():
        if function == LOOP[1] and path.endswith("moonloop/models/pointmass.py"):
            spent[LOOP[0]] += tottime
            continue
        for name, needle in PARTS:
            if needle in path:
                spent[name] += tottime
                break
        else:
            spent["the rest (builtins, dataclasses, records)"] += tottime
    return result.summary["steps"], spent


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs of each way (default 3)")
    ap.add_argument("--rigid-seconds", type=float, default=20.0,
                    help="simulated seconds of the rigid-body ascent (default 20)")
    ap.add_argument("--no-profile", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = pathlib.Path(tmpdir)
        rates: dict[str, list[float]] = {"sil": [], "inprocess": [], "inprocess, campaign": [],
                                         "simulator alone": []}
        summaries: dict[str, dict] = {}
        for i in range(args.repeat):          # interleaved: the same load on each way
            r, summaries["sil"] = ascent("sil", tmp / f"sil{i}")
            rates["sil"].append(r)
            r, summaries["inprocess"] = ascent("inprocess", tmp / f"in{i}")
            rates["inprocess"].append(r)
            r, summaries["campaign"] = ascent("inprocess", tmp / f"camp{i}", step_records=False)
            rates["inprocess, campaign"].append(r)
            rates["simulator alone"].append(simulator_alone())
        s = summaries["sil"]
        print(f"default mission, full ascent ({s['steps']} steps, {s['t_end_s']:.1f} s "
              f"simulated, outcome {s['outcome']}), {args.repeat} runs each, interleaved:")
        for name, values in rates.items():
            print(f"  {name:22s} best {max(values):9,.0f} steps/s ({1e6 / max(values):6.1f} us/step)"
                  f", median {statistics.median(values):9,.0f}")
        same = all(summaries[k]["apogee_m"] == s["apogee_m"] and summaries[k]["orbit"] == s["orbit"]
                   for k in ("inprocess", "campaign"))
        print(f"  the same flight each way (apogee, orbit): {same}")
        for name in ("inprocess", "inprocess, campaign"):
            ratio = statistics.median(rates[name]) / statistics.median(rates["sil"])
            best = max(rates[name]) / max(rates["sil"])
            print(f"  {name} / sil: {ratio:.1f}x (medians), {best:.1f}x (bests); target "
                  f">= {TARGET_RATIO:g}x: {'met' if ratio >= TARGET_RATIO else 'NOT met'}")

        print(f"rigid-body launcher, wikilauncher-6dof, first {args.rigid_seconds:g} s "
              "(launcher law, plant mode):")
        for spec, records in (("inprocess:launcher", False), ("inprocess:launcher", True),
                              ("sil:launcher", True)):
            r = rigid(spec, tmp / f"rigid-{spec.replace(':', '-')}-{records}",
                      args.rigid_seconds, records)
            label = spec + ("" if records else ", campaign")
            print(f"  {label:30s} {r['steps_per_s']:8,.0f} DATA steps/s, "
                  f"{r['plant_steps_per_s']:8,.0f} physics steps/s ({r['plant_steps']} physics "
                  f"steps in {r['wall_s']:.2f} s)")

        if args.no_profile:
            return 0
        steps, spent = profile(tmp / "profile")
        total = sum(spent.values())
        print(f"where an in-process campaign step goes (cProfile, own time; {steps} steps, "
              f"{total / steps * 1e6:.1f} us/step under the profiler):")
        for name, cost in sorted(spent.items(), key=lambda kv: -kv[1]):
            print(f"  {name:48s} {cost / steps * 1e6:6.1f} us  ({cost / total:5.1%})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

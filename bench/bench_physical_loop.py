"""Speed of the whole physical loop (issue 8), printed, not asserted.

The 6-DOF missions flown by the launcher firmware through the runner's
plant loop (docs/physical-loop.md), physics_dt 5 ms, no plots: the rigid
body, its sensor models, one exchange with the box per physics step and the
run records, as `moonloop run MISSION --link sil|simavr` flies them. Each
mission is flown in SIL and under simavr in the same run, and each in both
of the runner's orders:

- overlap (the default): the host integrates each physics step while the
  box runs it (RunOptions.overlap; possible because the servos' 20 ms dead
  time is longer than the step);
- serial: the host waits for the box, then integrates.

Both orders give the same numbers (tests/hil/test_physical_loop.py); only
the wall time differs. Figures: emulated seconds over the runner's wall time
(x real time, target >= 10 under simavr), wall time per physics step, and
for simavr the emulated AVR cycles per wall second (16 MHz x the ratio).
With two processes in lockstep the overlap can at best hide the shorter of
the two halves, and only when a second core is free: on a shared machine
the spread between runs is other work's, so each figure is the best of
--repeat runs.

Then the two halves alone, for the budget: the host's physics step with a
fixed readback (no box), and the board replaying the same kind of steps
(bench_plant.py's flight: the transcript's DATA every 50 ms, a sample that
changes every step) with nothing to wait for on the host; and which half
limits the loop (the larger CPU a step under simavr).

With --before DIR (an older commit's tree, e.g. `mkdir /tmp/before && git
archive 422d8d6 | tar -x -C /tmp/before`: the last commit with the rigid
body's step in Python),
the host alone is also measured on DIR's package, alternately with this
tree's (best of --repeat each), in a child process (--tree DIR
--host-alone: the same function on that package, the compiled library of
this tree): before/after figures from the same machine at the same time.

Run: .venv/bin/python bench/bench_physical_loop.py [--seconds 20] [--repeat 3]
     [--missions vector-bench,wikilauncher-6dof] [--links sil,simavr] [--before DIR]
"""
from __future__ import annotations

import argparse
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _tree() -> Path:
    """The tree whose package is measured (--tree, read before the imports)."""
    if "--tree" in sys.argv[:-1]:
        return Path(sys.argv[sys.argv.index("--tree") + 1]).resolve()
    return REPO


sys.path.insert(0, str(_tree() / "host"))
from moonloop.mission import load_mission  # noqa: E402
from moonloop.runner import RunOptions  # noqa: E402
from moonloop.session import SessionConfig, run_session  # noqa: E402
from moonloop.signals import ActuatorReadback  # noqa: E402
from moonloop.sim.launcher import RigidLauncher  # noqa: E402
from moonloop.transports import LinkOptions, make_link  # noqa: E402
from moonloop.transports.simavr import DEFAULT_FREQ_HZ, LAUNCHER_ELF  # noqa: E402

sys.path.insert(0, str(REPO / "bench"))
import bench_plant  # noqa: E402

# A tree from before RunOptions.overlap (for before/after figures: copy this
# file into it) has the serial order only.
HAS_OVERLAP = "overlap" in RunOptions.__dataclass_fields__
MISSIONS = {"vector-bench": _tree() / "missions" / "vector-bench.toml",
            "wikilauncher-6dof": _tree() / "missions" / "wikilauncher-6dof.toml"}
CLOSED = (1000.0, 1000.0, 1000.0, 1000.0)


def _children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def fly(path: Path, spec: str, seconds: float, overlap: bool, out: Path
        ) -> tuple[float, float, int, float, float]:
    """(emulated s, runner wall s, physics steps, host CPU s, box CPU s) of
    one flight. The CPU times (this process', and the box process' once it
    has exited) say what each half costs whatever else the machine runs."""
    cpu0, box0 = time.process_time(), _children_cpu()
    mission = load_mission(path)
    link = make_link(spec, LinkOptions(plant=True, app="launcher"))
    result = run_session(mission, RigidLauncher(mission, end_time=seconds), link, SessionConfig(
        out_dir=out, run_id=f"{path.stem}-{spec}-{'overlap' if overlap else 'serial'}-"
                            f"{time.monotonic_ns()}",
        plots=False, duration_s=seconds,
        options=RunOptions(timeout_s=mission.timeout_s, retries=mission.retries,
                           **({"overlap": overlap} if HAS_OVERLAP else {}))))
    if not result.ok:
        sys.exit(f"bench_physical_loop: {path.name} over {spec} failed: {result.aborted}")
    s = result.summary
    return (float(s["t_end_s"]), float(s["wall_time_s"]), int(s["blocks"]["plant_steps"]),
            time.process_time() - cpu0, _children_cpu() - box0)


def host_alone(path: Path, seconds: float) -> tuple[float, float]:
    """(emulated s, wall s) of the rigid body's physics steps with the
    valves closed and no box."""
    mission = load_mission(path)
    sim = RigidLauncher(mission, end_time=seconds)
    start = time.perf_counter()
    while not sim.finished:
        sim.sense()
        sim.actuate(ActuatorReadback(sim.t, CLOSED))
        sim.advance()
    return sim.t, time.perf_counter() - start


def host_alone_us(path: Path, seconds: float, repeat: int) -> float:
    """The host alone's best wall time a physics step (us)."""
    t, wall = min((host_alone(path, seconds) for _ in range(repeat)), key=lambda r: r[1] / r[0])
    return wall / (t / 0.005) * 1e6


def host_alone_before(tree: Path, name: str, seconds: float, repeat: int) -> float:
    """host_alone_us on another tree's package (a child process)."""
    if not (tree / "host" / "moonloop").is_dir():
        sys.exit(f"bench_physical_loop: --before {tree}: no host/moonloop package there")
    env = dict(os.environ, MOONLOOP_SIM_LIBRARY=str(REPO / "build" / "native" / "libmoonsim.so"))
    out = subprocess.run([sys.executable, __file__, "--tree", str(tree), "--host-alone",
                          "--missions", name, "--seconds", str(seconds), "--repeat", str(repeat)],
                         env=env, check=True, capture_output=True, text=True, timeout=600).stdout
    return float(out.split()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="emulated seconds a flight")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--missions", default="vector-bench,wikilauncher-6dof")
    parser.add_argument("--links", default="sil,simavr")
    parser.add_argument("--before", type=Path, default=None,
                        help="an older checkout: its host alone measured too")
    parser.add_argument("--tree", type=Path, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--host-alone", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.host_alone:          # the child of --before: one figure, on --tree's package
        print(f"{host_alone_us(MISSIONS[args.missions], args.seconds, max(1, args.repeat)):.1f}")
        return
    subprocess.run(["make", "-s", "sim-lib"], cwd=REPO, check=True)
    subprocess.run(["make", "-s", "firmware", "APP=launcher"], cwd=REPO, check=True)
    subprocess.run(["make", "-s", "hil", "native", "APP=launcher"], cwd=REPO, check=True)
    repeat = max(1, args.repeat)
    links = [l for l in args.links.split(",") if l]
    print(f"physical loop, launcher firmware, physics_dt 5 ms, {args.seconds:g} s a flight, "
          f"best of {repeat}")
    with tempfile.TemporaryDirectory(prefix="bench-loop-") as tmp:
        for name in [m for m in args.missions.split(",") if m]:
            path = MISSIONS[name]
            ratios: dict[tuple[str, bool], float] = {}
            cpus: dict[tuple[str, bool], tuple[float, float]] = {}
            for spec in links:
                for overlap in ((True, False) if HAS_OVERLAP else (False,)):
                    runs = [fly(path, spec, args.seconds, overlap, Path(tmp)) for _ in range(repeat)]
                    t, wall, steps, host_cpu, box_cpu = min(runs, key=lambda r: r[1] / r[0])
                    ratios[(spec, overlap)] = t / wall
                    cpus[(spec, overlap)] = (host_cpu / steps * 1e6, box_cpu / steps * 1e6)
                    line = (f"  {name:18s} {spec:6s} {'overlap' if overlap else 'serial ':7s}: "
                            f"{t:g} s in {wall:.2f} s wall = {t / wall:5.1f}x real time, "
                            f"{wall / steps * 1e6:4.0f} us a physics step")
                    if spec == "simavr":
                        line += f", {DEFAULT_FREQ_HZ * t / wall / 1e6:.0f} M emulated cycles/s"
                    line += (f"; CPU a step: host {host_cpu / steps * 1e6:.0f} us, "
                             f"box {box_cpu / steps * 1e6:.0f} us")
                    print(line)
            for overlap in (True, False):
                if ("sil", overlap) in ratios and ("simavr", overlap) in ratios:
                    print(f"  {name:18s} simavr / SIL ({'overlap' if overlap else 'serial'}): "
                          f"{ratios[('simavr', overlap)] / ratios[('sil', overlap)]:.2f}")
            if ("simavr", True) in cpus:
                host, box = cpus[("simavr", True)]
                print(f"  {name:18s} simavr overlap limited by the "
                      f"{'board' if box >= host else 'host'}: CPU a step host {host:.0f} us, "
                      f"box {box:.0f} us (10x real time needs <= 500 us a step of each, "
                      "and a core for each)")
            if args.before is not None:
                before = now = math.inf       # alternately, so both see the same load
                for _ in range(repeat):
                    before = min(before, host_alone_before(args.before, name, args.seconds, 1))
                    now = min(now, host_alone_us(path, args.seconds, 1))
                print(f"  {name:18s} host alone, before ({args.before}): {0.005e6 / before:5.1f}x "
                      f"real time, {before:4.0f} us a physics step; now: {0.005e6 / now:5.1f}x, "
                      f"{now:4.0f} us ({before / now:.1f} times cheaper)")
            else:
                now = host_alone_us(path, args.seconds, repeat)
                print(f"  {name:18s} host alone (rigid body, valves closed, no box): "
                      f"{0.005e6 / now:5.1f}x real time, {now:4.0f} us a physics step")
    if "simavr" in links:
        wall, steps, _ = min(bench_plant.fly(LAUNCHER_ELF, args.seconds, 0.005)
                             for _ in range(repeat))
        print(f"  board alone (bench_plant.py's flight, launcher): {args.seconds / wall:5.1f}x "
              f"real time, {wall / steps * 1e6:4.0f} us a step, "
              f"{DEFAULT_FREQ_HZ * args.seconds / wall / 1e6:.0f} M emulated cycles/s")


if __name__ == "__main__":
    main()

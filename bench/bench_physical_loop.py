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
changes every step) with nothing to wait for on the host.

Run: .venv/bin/python bench/bench_physical_loop.py [--seconds 20] [--repeat 3]
     [--missions vector-bench,wikilauncher-6dof] [--links sil,simavr]
"""
from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "host"))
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
MISSIONS = {"vector-bench": REPO / "missions" / "vector-bench.toml",
            "wikilauncher-6dof": REPO / "missions" / "wikilauncher-6dof.toml"}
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="emulated seconds a flight")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--missions", default="vector-bench,wikilauncher-6dof")
    parser.add_argument("--links", default="sil,simavr")
    args = parser.parse_args()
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
            for spec in links:
                for overlap in ((True, False) if HAS_OVERLAP else (False,)):
                    runs = [fly(path, spec, args.seconds, overlap, Path(tmp)) for _ in range(repeat)]
                    t, wall, steps, host_cpu, box_cpu = min(runs, key=lambda r: r[1] / r[0])
                    ratios[(spec, overlap)] = t / wall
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
            t, wall = min((host_alone(path, args.seconds) for _ in range(repeat)),
                          key=lambda r: r[1] / r[0])
            print(f"  {name:18s} host alone (rigid body, valves closed, no box): "
                  f"{t / wall:5.1f}x real time, {wall / (t / 0.005) * 1e6:4.0f} us a physics step")
    if "simavr" in links:
        wall, steps, _ = min(bench_plant.fly(LAUNCHER_ELF, args.seconds, 0.005)
                             for _ in range(repeat))
        print(f"  board alone (bench_plant.py's flight, launcher): {args.seconds / wall:5.1f}x "
              f"real time, {wall / steps * 1e6:4.0f} us a step, "
              f"{DEFAULT_FREQ_HZ * args.seconds / wall / 1e6:.0f} M emulated cycles/s")


if __name__ == "__main__":
    main()

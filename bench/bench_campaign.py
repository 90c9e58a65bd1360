#!/usr/bin/env python3
"""Campaign throughput on K workers against K times the single-run rate,
measured in the same bench run, and the overhead per run of each engine.

Every engine flies the same campaign (K x R runs of the default mission's
dispersions, seed 2): the runs differ (a crashed run falls for minutes, an
orbit ends at insertion), so only the same runs compare.

1. The single-run rate: the K x R runs one after the other in this process
   (Engine(workers=1)), after one untimed run (the imports, the model
   tables): runs per second, and this process's CPU time per run
   (steadier than the wall time on a loaded machine; over sil it leaves
   out the black box's own process).
2. The local process pool of K workers: the same runs; its throughput, and
   that throughput over K x the single-run rate (target >= 80 %).
3. A dask.distributed LocalCluster of K single-threaded worker processes
   (started, and warmed by K untimed runs, before the clock runs): the same.

Overhead per run of an engine: the time its busiest worker (the one whose
runs flew longest; this process for the single engine) spent not flying,
over its runs: (wall - that worker's flight time) / its runs. It is what
the engine adds to each run (spawning, pickling the mission and the row,
the scheduler, saving the table), without the idle time at the end, when
the other workers have no runs left: that is the imbalance, printed apart
as the share of K x wall the workers spent idle or in overhead.

The figures mean what the machine lets them mean: on a machine whose cores
are shared with other work, K workers do not get K cores. Prints figures;
never fails on them. Usage:
    .venv/bin/python bench/bench_campaign.py [--workers 2] [--runs-per-worker 3]
                                             [--link sil|inprocess|python] [--no-dask]
"""
from __future__ import annotations

import argparse
import os
import pathlib
import tempfile
import time
from dataclasses import dataclass

REPO = pathlib.Path(__file__).resolve().parents[1]
MISSION = REPO / "missions" / "wikilauncher.toml"

from moonloop.campaign.engine import Engine, run_campaign  # noqa: E402
from moonloop.campaign.runs import CampaignSpec  # noqa: E402
from moonloop.mission import load_mission  # noqa: E402


@dataclass(frozen=True)
class Timing:
    runs: int
    wall_s: float
    flying_s: float          # the runs' own wall times, summed
    busiest_s: float         # the flight time of the worker that flew longest
    busiest_runs: int        # and its runs

    @property
    def overhead_ms(self) -> float:
        """What the engine adds to each run of its busiest worker."""
        return 1e3 * (self.wall_s - self.busiest_s) / self.busiest_runs


def timed(spec: CampaignSpec, out: pathlib.Path, engine: Engine) -> Timing:
    t0 = time.perf_counter()
    table = run_campaign(spec, out, engine)
    wall = time.perf_counter() - t0
    bad = table[table["outcome"] == "error"]
    if len(bad):
        raise SystemExit(f"bench: {len(bad)} runs failed: {bad['error'].iloc[0]}")
    per_worker = table.groupby("worker")["wall_s"].agg(["sum", "count"])
    busiest = per_worker.loc[per_worker["sum"].idxmax()]
    return Timing(len(table), wall, float(table["wall_s"].sum()), float(busiest["sum"]),
                  int(busiest["count"]))


def report(name: str, t: Timing, k: int, single: Timing) -> None:
    """The throughput over K x the single rate is, to within rounding, the
    single run's flight time over this engine's (below 1 when the K
    workers do not get K free cores) times the share of K x wall spent
    flying (the rest is overhead and idle workers)."""
    rate, single_rate = t.runs / t.wall_s, single.runs / single.wall_s
    print(f"{name:<22} {t.runs:>4} runs in {t.wall_s:7.2f} s: {rate:6.3f} runs/s = "
          f"{100 * rate / (k * single_rate):5.1f} % of {k} x single (target >= 80 %); "
          f"overhead {t.overhead_ms:7.1f} ms/run; "
          f"not flying {100 * (1 - t.flying_s / (k * t.wall_s)):4.1f} % of {k} x wall; "
          f"a run flies in {t.flying_s / single.flying_s:4.2f} x its single time")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--runs-per-worker", type=int, default=3)
    ap.add_argument("--link", default="sil")
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args()
    k, r = args.workers, args.runs_per_worker
    mission = load_mission(MISSION)
    print(f"campaign bench: {MISSION.name} over {args.link}, K = {k} workers, "
          f"{os.cpu_count()} cores on this machine (load {os.getloadavg()[0]:.1f})")
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp)
        # one campaign of one run untimed: the imports (pyarrow, pymsis...) and
        # the model tables once, inherited by the pool's forked workers
        run_campaign(CampaignSpec(mission, 1, 0, args.link), out / "warm", Engine(workers=1))
        many = CampaignSpec(mission, k * r, 2, args.link)
        cpu0 = time.process_time()       # this process flies them: its CPU time, per run
        single = timed(many, out / "single", Engine(workers=1))
        cpu = (time.process_time() - cpu0) / single.runs
        rate1 = single.runs / single.wall_s
        print(f"{'single (in process)':<22} {single.runs:>4} runs in {single.wall_s:7.2f} s: "
              f"{rate1:6.3f} runs/s ({single.flying_s / single.runs:.2f} s of flight per run, "
              f"{cpu:.3f} s CPU; overhead {single.overhead_ms:.1f} ms/run)")
        report(f"process pool K={k}", timed(many, out / "pool", Engine(workers=k)), k, single)
        if not args.no_dask:
            from distributed import Client, LocalCluster
            t0 = time.perf_counter()
            with LocalCluster(n_workers=k, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster, Client(cluster) as client:
                start = time.perf_counter() - t0
                # each worker is a fresh process: its imports and tables, untimed
                run_campaign(CampaignSpec(mission, k, 3, args.link), out / "dask-warm",
                             Engine(client=client))
                pooled = timed(many, out / "dask", Engine(client=client))
            report(f"dask LocalCluster K={k}", pooled, k, single)
            print(f"  (the cluster's start, not counted: {start:.2f} s)")


if __name__ == "__main__":
    main()

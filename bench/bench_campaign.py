#!/usr/bin/env python3
"""Campaign throughput on K workers against K times the single-run rate,
measured in the same bench run, and the overhead per run of each engine.

1. The single-run rate: R runs of the default mission's dispersions, one
   after the other in this process (Engine(workers=1)), after one untimed
   run (the imports, the model tables): runs per second.
2. The local process pool of K workers: K x R runs; its throughput, and
   that throughput over K x the single-run rate (target >= 80 %).
3. A dask.distributed LocalCluster of K single-threaded worker processes
   (started, and warmed by K untimed runs, before the clock runs): the same.
Overhead per run of an engine: the worker time not spent flying,
(wall x K - the runs' own wall times) / runs: spawning, pickling the
mission, the scheduler, writing the table.

The figures mean what the machine lets them mean: on a machine whose cores
are shared with other work, K workers do not get K cores. Prints figures;
never fails on them. Usage:
    .venv/bin/python bench/bench_campaign.py [--workers 2] [--runs-per-worker 3]
                                             [--link sil|python] [--no-dask]
"""
from __future__ import annotations

import argparse
import os
import pathlib
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
MISSION = REPO / "missions" / "wikilauncher.toml"

from moonloop.campaign.engine import Engine, run_campaign  # noqa: E402
from moonloop.campaign.runs import CampaignSpec  # noqa: E402
from moonloop.mission import load_mission  # noqa: E402


def timed(spec: CampaignSpec, out: pathlib.Path, engine: Engine) -> tuple[float, float]:
    """(wall s, sum of the runs' own wall s)."""
    t0 = time.perf_counter()
    table = run_campaign(spec, out, engine)
    wall = time.perf_counter() - t0
    bad = table[table["outcome"] == "error"]
    if len(bad):
        raise SystemExit(f"bench: {len(bad)} runs failed: {bad['error'].iloc[0]}")
    return wall, float(table["wall_s"].sum())


def report(name: str, runs: int, k: int, wall: float, flying: float, single_rate: float) -> None:
    rate = runs / wall
    print(f"{name:<22} {runs:>4} runs in {wall:7.2f} s: {rate:6.3f} runs/s = "
          f"{100 * rate / (k * single_rate):5.1f} % of {k} x single "
          f"(target >= 80 %); overhead {1e3 * (wall * k - flying) / runs:7.1f} ms/run")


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
        single = CampaignSpec(mission, r, 1, args.link)
        wall1, fly1 = timed(single, out / "single", Engine(workers=1))
        rate1 = r / wall1
        print(f"{'single (in process)':<22} {r:>4} runs in {wall1:7.2f} s: {rate1:6.3f} runs/s "
              f"({fly1 / r:.2f} s of flight per run; overhead "
              f"{1e3 * (wall1 - fly1) / r:.1f} ms/run)")
        many = CampaignSpec(mission, k * r, 2, args.link)
        wall, flying = timed(many, out / "pool", Engine(workers=k))
        report(f"process pool K={k}", k * r, k, wall, flying, rate1)
        if not args.no_dask:
            from distributed import Client, LocalCluster
            t0 = time.perf_counter()
            with LocalCluster(n_workers=k, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster, Client(cluster) as client:
                start = time.perf_counter() - t0
                # each worker is a fresh process: its imports and tables, untimed
                run_campaign(CampaignSpec(mission, k, 3, args.link), out / "dask-warm",
                             Engine(client=client))
                wall, flying = timed(many, out / "dask", Engine(client=client))
            report(f"dask LocalCluster K={k}", k * r, k, wall, flying, rate1)
            print(f"  (the cluster's start, not counted: {start:.2f} s)")


if __name__ == "__main__":
    main()

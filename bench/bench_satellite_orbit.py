"""The satellite in orbit over nine orbits (issue 9), printed, not asserted.

In-process (no link), the Python reference law (moonloop.sim.satlaw) in the
firmware's structure: without a magnetometer, the attitude propagated from
the gyro samples (from the true start attitude) and a tilted-dipole field
model (IGRF-14 degree 1) at the true position every DATA step, the
cross-product law; with the magnetometer, B-dot on its samples.

For each case: the detumble time (body rate below 1 deg/s), the rate across
the field and along it at the end, the pointing statistics, orbits flown,
minimum perigee, the N-Prize verdict and the predicted lifetime, and the
wall time. Then (with --links) `moonloop run MISSION --link sil` and
`--link simavr` over nine orbits, their wall time (target under 15 minutes
under simavr), which needs the firmware's satellite application.

Run: .venv/bin/python bench/bench_satellite_orbit.py [--case orbit|mag|250km|all] [--links]
         [--duration S] [--no-j2] [--ideal]
"""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "host"))
from moonloop import frames  # noqa: E402
from moonloop.mission import load_mission, with_changes  # noqa: E402
from moonloop.sim import geomag, quaternion, state  # noqa: E402
from moonloop.sim.satellite import SatellitePlant  # noqa: E402
from moonloop.sim.satlaw import BdotLaw, CrossProductLaw, GyroFieldModelBox  # noqa: E402

CASES = {"orbit": "wikisat-orbit.toml", "mag": "wikisat-orbit-mag.toml",
         "250km": "wikisat-250km.toml"}


def fly_reference(path: Path, duration: float | None, j2: bool = True, ideal: bool = False
                  ) -> tuple[dict, float, dict]:
    mission = load_mission(path)
    if not j2:
        mission = with_changes(mission, j2=False)
    sim = SatellitePlant(mission, end_time=duration)
    orient = frames.planet_orientation(mission.frame, mission.init.launch)
    g = geomag.dipole_coefficients(mission.init.launch)
    box = GyroFieldModelBox(sim.y[state.Q], CrossProductLaw())
    bdot = BdotLaw()
    magnetometer = mission.satellite.magnetometer is not None
    next_data = 0.0
    wall0 = time.perf_counter()
    while not sim.finished:
        sample = sim.sense()
        w = np.array(sample.rates_rad_s)
        if ideal:                       # what the law does knowing the truth
            duty = box.law.duty(sim.y[state.W], sim.field_body())
        elif magnetometer:
            duty = bdot.duty(sim.t, np.array(sample.magnetic_field_T))
        else:
            if sim.t >= next_data - 1e-9:          # DATA: the on-board model at its position
                y = sim.y
                m = orient.fixed_to_frame_at(sim.t)
                box.field_sim_T = m @ geomag.dipole_field_fixed(m.T @ y[state.R], g)
                next_data += mission.init.time_step
            duty = box.duty(w)
        sim.set_duty(duty)
        h = sim.next_physics_dt
        sim.advance()
        box.propagate(w, h)
    wall = time.perf_counter() - wall0
    y = sim.y
    w = np.degrees(y[state.W])
    b = sim.field_body()
    bh = b / np.linalg.norm(b)
    end = {"rate_deg_s": float(np.linalg.norm(w)), "along_field_deg_s": float(abs(w @ bh)),
           "across_field_deg_s": float(np.linalg.norm(w - (w @ bh) * bh))}
    return sim.summary(), wall, end


def fly_link(path: Path, link: str, duration: float | None) -> None:
    cmd = [sys.executable, "-m", "moonloop", "run", str(path), "--link", link, "--no-plots",
           "--out", str(REPO / "out" / "bench-satellite"), "--quiet"]
    if duration:
        cmd += ["--duration", str(duration)]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    print(f"  {link}: exit {done.returncode}, wall {wall:.1f} s")
    if done.returncode:
        print("   ", (done.stderr or done.stdout).strip().splitlines()[-1:])


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--case", default="all", choices=[*CASES, "all"])
    p.add_argument("--links", action="store_true")
    p.add_argument("--duration", type=float, default=None)
    p.add_argument("--no-j2", action="store_true", help="fly without J2 (the lifetime check)")
    p.add_argument("--ideal", action="store_true",
                   help="the cross-product law on the true rates and the true body field")
    args = p.parse_args()
    names = list(CASES) if args.case == "all" else [args.case]
    for name in names:
        path = REPO / "missions" / CASES[name]
        s, wall, end = fly_reference(path, args.duration, j2=not args.no_j2, ideal=args.ideal)
        pe = s["pointing_error_deg"] or {}
        print(f"{name}: {s['outcome']} at T = {s['t_end_s']:.0f} s, {s['orbits_flown']:.2f} orbits,"
              f" wall {wall:.1f} s ({s['steps'] / wall:.0f} DATA steps/s)")
        print(f"  detumble (<1 deg/s): {s['detumble_time_s']} s"
              f" ({s['detumble_orbits'] if s['detumble_orbits'] is None else round(s['detumble_orbits'], 3)} orbits);"
              f" at the end {end['rate_deg_s']:.3f} deg/s ({end['across_field_deg_s']:.3f} across the"
              f" field, {end['along_field_deg_s']:.3f} along it)")
        if pe:
            print(f"  pointing: max {pe['max']:.2f}, rms {pe['rms']:.2f}, p99 {pe['p99']:.2f} deg,"
                  f" longest under {pe['threshold_deg']} deg: {pe['longest_under_s']:.1f} s")
        print(f"  min perigee {s['min_perigee_km']:.2f} km, min altitude {s['min_altitude_km']:.2f} km,"
              f" lifetime {s['lifetime_days']} days; N-Prize {s['n_prize']['ok']}:"
              f" {s['n_prize']['reason']}")
        print(f"  coil duty {np.round(s['coil_duty'], 4).tolist()}, field batches {s['field_batches']}")
        print("  " + json.dumps({k: s[k] for k in ("detumble_time_s", "orbits_flown",
                                                  "min_perigee_km", "lifetime_days")}))
        if args.links and name != "250km":
            for link in ("sil", "simavr"):
                fly_link(path, link, args.duration)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Figures of the satellite application (docs/control.md, "The satellite
law"), printed, not asserted: what nine orbits (48,300 s) cost in wall time
on each link, the firmware and the link alone (a fixed sensor sample, no
plant model: the host's physics comes on top).

For each link (simavr:satellite, sil:satellite), each physics step (1 s and
0.1 s) and each configuration (without and with the magnetometer), the box
flies STEPS steps in plant mode, one DATA per step as the runner sends it,
the gyros at 0.1 rad/s about a tilted axis (detumbling: the coils driven,
the worst case for simavr, which steps Timer2's PWM count by count), and
the wall time per emulated second is scaled to 48,300 s; so is the CPU
time (this process and the box's), which the shared machine's load does
not inflate.

Run: .venv/bin/python bench/bench_satellite.py [STEPS]  (after `make hil`,
`make firmware APP=satellite`, `make native APP=satellite`)
"""
from __future__ import annotations

import os
import sys
import time

from moonloop.signals import SensorSample
from moonloop.transports import LinkOptions, make_link

NINE_ORBITS_S = 48_300.0
INIT = ("INIT, 1,2025-01-01,00:00:00, 0, 0, 400000, 7668, 90, 0, 0, 0, 0, 1, .02, 1, .02, "
        ".02, 0, 0, .02")


def data(t: float) -> str:
    return (f"DATA, {t:.15g}, .02, .02, .02, 0, 0, 8.68, 6778137, -6778137, 0, 0, 400000, "
            "400000, 7668, 0, 7668, 0, 7668, 0, 7668, 0")


def wall_per_emulated_s(spec: str, dt: float, steps: int, field: bool) -> tuple[float, float]:
    """Wall time and CPU time (this process and the box's, which the shared
    machine's load does not inflate) per emulated second."""
    link = make_link(spec, LinkOptions(plant=True))
    term = b"\n" if spec.startswith("sil") else b"\0"
    link.open()
    try:
        link.send(INIT.encode() + term)
        sample = SensorSample((0.1, -0.05, 0.07), (0.0, 0.0, 0.0), 20.0,
                              (2e-5, -1e-5, 3e-5) if field else None)
        start = time.perf_counter()
        cpu0 = os.times()
        for k in range(steps):
            link.send(data(k * dt).encode() + term)
            link.plant_step(dt, sample)
            while link.receive(0.0) is not None:
                pass
        wall = time.perf_counter() - start
    finally:
        link.close()
    cpu1 = os.times()   # the box has exited: its time is in the children's
    cpu = (cpu1.user + cpu1.system + cpu1.children_user + cpu1.children_system
           - cpu0.user - cpu0.system - cpu0.children_user - cpu0.children_system)
    return wall / (steps * dt), cpu / (steps * dt)


def main() -> None:
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 300
    print(f"{'link':18} {'step':>6} {'magnetometer':>12} {'wall/emulated s':>16} "
          f"{'nine orbits':>12} {'cpu/emulated s':>15} {'nine orbits':>12}")
    for spec in ("simavr:satellite", "sil:satellite"):
        for dt in (1.0, 0.1):
            for field in (False, True):
                w, c = wall_per_emulated_s(spec, dt, steps, field)
                print(f"{spec:18} {dt:6.1f} {'yes' if field else 'no':>12} {w:16.5f} "
                      f"{w * NINE_ORBITS_S / 60:8.1f} min {c:15.5f} "
                      f"{c * NINE_ORBITS_S / 60:8.1f} min", flush=True)


if __name__ == "__main__":
    main()

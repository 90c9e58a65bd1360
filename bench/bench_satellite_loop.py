"""A stand-in closed loop for the satellite application's own figures
(docs/control.md, "The satellite law", "In the loop"), printed, not
asserted: the firmware on a link, a rigid body with WikiSat v3's 1.773e-5
kg m^2 about each axis, a circular 400 km orbit at 51.6 deg, the full
IGRF-14 (ppigrf, one batched call along the track) as the truth, ideal
gyros (the ITG-3200's quantisation on the link is the only error),
physics step DT, the coils' m x B held over each step, 10 deg/s about a
random axis at the start, the start attitude the orbit frame the law
assumes. The mission's figures come from the host's satellite model
(host/moonloop/sim/satellite.py); this is the firmware half's check
that the laws do what docs/control.md says before that model exists.

Run: .venv/bin/python bench/bench_satellite_loop.py [nomag|mag] [STEPS] [DT] [LINK]
(after `make native APP=satellite`, and `make hil firmware APP=satellite`
for LINK simavr:satellite)
"""
from __future__ import annotations

import datetime as dt
import math
import sys
import time
from dataclasses import dataclass

import numpy as np
import ppigrf

from moonloop import frames
from moonloop.signals import SensorSample
from moonloop.transports import LinkOptions, make_link

INERTIA = np.diag([1.773e-5] * 3)
RADIUS_M = 6778137.0
GM = 6.67428e-11 * 5.9736e24
INCLINATION = math.radians(51.6)
COS_E = 0.9175
SIN_E = math.sqrt(1 - COS_E * COS_E)
EARTH_RATE = 7.292115840742e-5
DATE = dt.datetime(2025, 3, 20)
INIT = "INIT, 1,2025-03-20,00:00:00, 0, 0, 400000, 7668, 90, 0, 0, 0, 0, 1, .02, 1, .02, .02, 0, 0, .02"


def eq_to_frame(v: np.ndarray) -> np.ndarray:
    return np.array([v[0], COS_E * v[1] + SIN_E * v[2], -SIN_E * v[1] + COS_E * v[2]])


def frame_to_fixed(v: np.ndarray, th: float) -> np.ndarray:
    y, z = COS_E * v[1] - SIN_E * v[2], SIN_E * v[1] + COS_E * v[2]
    return np.array([math.cos(th) * v[0] + math.sin(th) * y, -math.sin(th) * v[0] + math.cos(th) * y, z])


def fixed_to_frame(v: np.ndarray, th: float) -> np.ndarray:
    x = math.cos(th) * v[0] - math.sin(th) * v[1]
    y = math.sin(th) * v[0] + math.cos(th) * v[1]
    return eq_to_frame(np.array([x, y, v[2]]))


@dataclass(frozen=True)
class Orbit:
    rate: float = math.sqrt(GM / RADIUS_M ** 3)

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        u = self.rate * t
        ci, si = math.cos(INCLINATION), math.sin(INCLINATION)
        r = RADIUS_M * np.array([math.cos(u), math.sin(u) * ci, math.sin(u) * si])
        v = RADIUS_M * self.rate * np.array([-math.sin(u), math.cos(u) * ci, math.cos(u) * si])
        return eq_to_frame(r), eq_to_frame(v)


def igrf_along(orbit: Orbit, times: np.ndarray, g0: float) -> np.ndarray:
    """The full IGRF-14 (tesla, simulator frame) at each time, one ppigrf call."""
    fixed = np.array([frame_to_fixed(orbit.state(t)[0], g0 + EARTH_RATE * t) for t in times])
    r = np.linalg.norm(fixed, axis=1)
    colat = np.degrees(np.arccos(fixed[:, 2] / r))
    lon = np.degrees(np.arctan2(fixed[:, 1], fixed[:, 0]))
    br, bt, bp = (np.ravel(x) for x in ppigrf.igrf_gc(r / 1000, colat, lon, DATE))
    th, ph = np.radians(colat), np.radians(lon)
    b = (br[:, None] * np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], 1)
         + bt[:, None] * np.stack([np.cos(th) * np.cos(ph), np.cos(th) * np.sin(ph), -np.sin(th)], 1)
         + bp[:, None] * np.stack([-np.sin(ph), np.cos(ph), 0 * ph], 1)) * 1e-9
    return np.array([fixed_to_frame(bi, g0 + EARTH_RATE * t) for bi, t in zip(b, times)])


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Body to frame."""
    return qmul(qmul(q, np.r_[0.0, v]), q * np.array([1, -1, -1, -1]))[1:]


def rotate_inverse(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    return rotate(q * np.array([1, -1, -1, -1]), v)


def quat_of_axes(m: np.ndarray) -> np.ndarray:
    """The quaternion of a rotation matrix whose columns are the body axes."""
    w = math.sqrt(max(0.0, 1 + np.trace(m))) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + m[0, 0] - m[1, 1] - m[2, 2])) / 2, m[2, 1] - m[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1 - m[0, 0] + m[1, 1] - m[2, 2])) / 2, m[0, 2] - m[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1 - m[0, 0] - m[1, 1] + m[2, 2])) / 2, m[1, 0] - m[0, 1])
    q = np.array([w, x, y, z])
    return q / np.linalg.norm(q)


def fly(magnetometer: bool, steps: int, step_s: float, spec: str) -> None:
    orbit = Orbit()
    times = np.arange(steps + 1) * step_s
    field = igrf_along(orbit, times, frames.moon2_greenwich_angle(DATE))
    r0, v0 = orbit.state(0.0)
    yb = -r0 / RADIUS_M
    zb = v0 - yb * (v0 @ yb)
    zb /= np.linalg.norm(zb)
    q = quat_of_axes(np.stack([np.cross(yb, zb), yb, zb], 1))
    axis = np.random.default_rng(1).normal(size=3)
    w = axis / np.linalg.norm(axis) * math.radians(10.0)
    link = make_link(spec, LinkOptions(plant=True))
    term = b"\n" if spec.startswith("sil") else b"\0"
    link.open()
    detumbled = None
    start = time.perf_counter()
    try:
        link.send(INIT.encode() + term)
        for k in range(steps):
            t = times[k]
            r, v = orbit.state(t)
            values = [t, .02, .02, .02, 0, 0, GM / RADIUS_M ** 2, RADIUS_M, *(-r),
                      RADIUS_M - 6378137, RADIUS_M - 6378137, np.linalg.norm(v), *v,
                      np.linalg.norm(v), *v]
            link.send(("DATA, " + ", ".join("%.15g" % x for x in values)).encode() + term)
            b_body = rotate_inverse(q, field[k])
            sample = SensorSample(tuple(w), (0.0, 0.0, 0.0), 20.0,
                                  tuple(b_body) if magnetometer else None)
            cx, cz = link.plant_step(step_s, sample).coil_duty or (0.0, 0.0)
            estimate = None
            while (block := link.receive(0.0)) is not None:
                if block.startswith(b"CTRL"):
                    estimate = np.array([float(x) for x in block.strip(b"\0\n").split(b",")[5:8]])
            m = np.array([cx * 0.02, 0.0, cz * 0.02])
            sub = 10
            for s in range(sub):
                b = rotate_inverse(q, field[k] + (field[k + 1] - field[k]) * (s + 0.5) / sub)
                torque = np.cross(m, b)
                w = w + np.linalg.solve(INERTIA, torque - np.cross(w, INERTIA @ w)) * step_s / sub
                angle = np.linalg.norm(w) * step_s / sub
                if angle > 0:
                    q = qmul(q, np.r_[math.cos(angle / 2), w / np.linalg.norm(w) * math.sin(angle / 2)])
                    q /= np.linalg.norm(q)
            rate = math.degrees(np.linalg.norm(w))
            if detumbled is None and rate < 1.0:
                detumbled = t + step_s
            if k % max(1, steps // 20) == 0:
                camera = rotate(q, np.array([0.0, 1.0, 0.0]))
                nadir = -orbit.state(t + step_s)[0] / RADIUS_M
                err = math.degrees(math.acos(max(-1.0, min(1.0, camera @ nadir))))
                est = (math.degrees(math.acos(max(-1.0, min(1.0, estimate @ camera))))
                       if estimate is not None else float("nan"))
                print(f"t={t + step_s:7.0f} s  rate {rate:7.3f} deg/s  duty ({cx:+.3f}, {cz:+.3f})  "
                      f"camera off nadir {err:6.2f} deg  estimate off {est:6.2f} deg", flush=True)
    finally:
        link.close()
    print(f"below 1 deg/s at {detumbled} s; wall {time.perf_counter() - start:.1f} s")


def main() -> None:
    args = sys.argv[1:]
    fly(magnetometer=bool(args) and args[0] == "mag",
        steps=int(args[1]) if len(args) > 1 else 3000,
        step_s=float(args[2]) if len(args) > 2 else 1.0,
        spec=args[3] if len(args) > 3 else "sil:satellite")


if __name__ == "__main__":
    main()

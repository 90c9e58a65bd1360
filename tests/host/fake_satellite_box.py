#!/usr/bin/env python3
"""A satellite black box on the host's clock, for the SIL plant-loop tests
of the satellite (until the firmware's satellite application lands): it
speaks the TICK/ACT contract of docs/physical-loop.md and flies the Python
reference law (moonloop.sim.satlaw), structured as the firmware's
no-magnetometer mode is: the attitude propagated from the gyro (from the
start attitude given with --q0), the field from an on-board tilted-dipole
model (IGRF-14 degree 1 at INIT's date) at DATA's position and time, the
cross-product law on the X and Z coils.

    fake_satellite_box.py --sensors fd:N --readback fd:M --q0 w,x,y,z [--gain K]
                          [--dipole g11,h11,g10]

--dipole gives the degree-1 coefficients (tesla) instead of reading them
from IGRF-14 at INIT's date (ppigrf imports pandas: seconds of start-up,
more than the link's 5 s for the first TICK on a loaded machine).

Each DATA on stdin is answered `CTRL,<T>, 1, 0, 0, ux, uy, uz` (the
camera axis +Y as the box estimates it, simulator frame) during the next
TICK; each TICK gets `ACT,<t_us>,1500,1500,1500,1500,cx,cz`.
"""
from __future__ import annotations

import argparse
import datetime as dt
import os
import re
import sys

import numpy as np

from moonloop import frames, protocol
from moonloop.sim import geomag, quaternion
from moonloop.sim.satlaw import CrossProductLaw, GyroFieldModelBox

from fake_plant_box import descriptor, serve  # this folder: the same TICK/ACT loop

TERMINATORS = re.compile(rb"[\x00\n]")


class SatBox:
    def __init__(self, readback: int, q0: np.ndarray, gain: float,
                 dipole: np.ndarray | None = None) -> None:
        self.readback = readback
        self.box = GyroFieldModelBox(q0, CrossProductLaw(gain=gain))
        self.replies: list[bytes] = []
        self.buffer = b""
        self.launch: dt.datetime | None = None
        self.g_vec: np.ndarray | None = dipole
        self.orient = None
        self.last_t_us = 0

    def on_stdin(self, data: bytes) -> None:
        *blocks, self.buffer = TERMINATORS.split(self.buffer + data)
        for block in blocks:
            if block.startswith(b"INIT,"):
                init = protocol.parse_init(block)
                self.launch = init.launch
                if self.g_vec is None:
                    self.g_vec = geomag.dipole_coefficients(init.launch)
                self.orient = frames.planet_orientation("moon2", init.launch)
            elif block.startswith(b"DATA,") and self.orient is not None:
                d = protocol.parse_data(block)
                r_sim = -np.array([d.eX, d.eY, d.eZ])
                m = self.orient.fixed_to_frame_at(d.T)
                self.box.field_sim_T = m @ geomag.dipole_field_fixed(m.T @ r_sim, self.g_vec)
                cam = quaternion.to_matrix(self.box.q)[:, 1]
                t_text = block.split(b",")[1].strip()
                self.replies.append(b"CTRL,%s, 1, 0, 0, %.9f, %.9f, %.9f\n"
                                    % (t_text, cam[0], cam[1], cam[2]))

    def on_tick(self, line: bytes) -> None:
        fields = line.split(b",")
        t_us = int(fields[1])
        w = np.array([float(v) for v in fields[2:5]])
        self.box.propagate(w, (t_us - self.last_t_us) / 1e6)
        self.last_t_us = t_us
        for reply in self.replies:
            os.write(1, reply)
        self.replies.clear()
        cx, cz = self.box.duty(w)
        os.write(self.readback, b"ACT,%d,1500,1500,1500,1500,%.6f,%.6f\n" % (t_us, cx, cz))


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--sensors", type=descriptor, required=True)
    parser.add_argument("--readback", type=descriptor, required=True)
    parser.add_argument("--q0", required=True)
    parser.add_argument("--gain", type=float, default=8.865e-7)
    parser.add_argument("--dipole", default=None)
    args = parser.parse_args()
    q0 = np.array([float(v) for v in args.q0.split(",")])
    dipole = np.array([float(v) for v in args.dipole.split(",")]) if args.dipole else None
    box = SatBox(args.readback, q0 / np.linalg.norm(q0), args.gain, dipole)
    return serve(box, args.sensors)


if __name__ == "__main__":
    sys.exit(main())

"""Sensors from the truth: each model reads only the truth (body rates,
the specific force the integrator used) and writes only what the part
would show, in the order 42 uses: mounting, scale factor, bias, noise,
quantisation, saturation. Every output is exactly representable by the
part (a whole number of counts times its LSB), since the simavr parts and
the native build's virtual bus convert it back to counts.

Each run passes one seeded `numpy.random.Generator` to every model.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ...frames import ROTATIONS


def mounting_matrix(steps: Sequence[tuple[int, float]]) -> np.ndarray:
    """Body -> sensor axes from successive frame rotations [(axis 1|2|3,
    angle deg), ...] (frames.R1..R3, the thesis' convention): the board's
    axes are the body axes turned by these, in order."""
    m = np.eye(3)
    for axis, angle_deg in steps:
        m = ROTATIONS[int(axis)](math.radians(angle_deg)) @ m
    return m


def quantised(values: np.ndarray, lsb: float, max_counts: int, min_counts: int | None = None
              ) -> np.ndarray:
    """Whole counts of lsb, saturated, back in the input's unit."""
    low = -max_counts if min_counts is None else min_counts
    counts = np.rint(np.asarray(values, float) / lsb)
    # np.minimum/maximum: np.clip's result at a tenth of its overhead.
    return np.minimum(np.maximum(counts, low), max_counts) * lsb

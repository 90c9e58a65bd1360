"""Unit quaternions, scalar first: q = (w, x, y, z) rotates body vectors into
the simulator frame, v_sim = q v_body q*."""
from __future__ import annotations

import numpy as np


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The Hamilton product a b."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw])


def to_matrix(q: np.ndarray) -> np.ndarray:
    """The rotation matrix R (body -> simulator) of a unit quaternion."""
    w, x, y, z = q.tolist() if isinstance(q, np.ndarray) else q   # floats: numpy scalars cost 3x
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)]])


def from_matrix(m: np.ndarray) -> np.ndarray:
    """The unit quaternion (w >= 0) of a rotation matrix (Shepperd's method:
    divide by the largest of the four candidates, never by a small one)."""
    m = np.asarray(m, dtype=float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    candidates = (trace, m[0, 0], m[1, 1], m[2, 2])
    i = int(np.argmax(candidates))
    if i == 0:
        s = 2.0 * np.sqrt(1.0 + trace)
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s,
                      (m[1, 0] - m[0, 1]) / s])
    elif i == 1:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = np.array([(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s,
                      (m[0, 2] + m[2, 0]) / s])
    elif i == 2:
        s = 2.0 * np.sqrt(1.0 - m[0, 0] + m[1, 1] - m[2, 2])
        q = np.array([(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s,
                      (m[1, 2] + m[2, 1]) / s])
    else:
        s = 2.0 * np.sqrt(1.0 - m[0, 0] - m[1, 1] + m[2, 2])
        q = np.array([(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s,
                      (m[1, 2] + m[2, 1]) / s, 0.25 * s])
    q = q / float(np.sqrt(q @ q))
    return -q if q[0] < 0 else q


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """q v q*: a body vector in the simulator frame."""
    return to_matrix(q) @ np.asarray(v, dtype=float)


def rate(q: np.ndarray, w_body: np.ndarray) -> np.ndarray:
    """dq/dt = q (0, w) / 2, w the body rates (rad/s, body axes)."""
    return 0.5 * multiply(q, np.array([0.0, w_body[0], w_body[1], w_body[2]]))


def about_axis(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """The rotation by angle about a unit axis."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / float(np.sqrt(axis @ axis))
    h = 0.5 * angle_rad
    return np.concatenate(([np.cos(h)], np.sin(h) * axis))

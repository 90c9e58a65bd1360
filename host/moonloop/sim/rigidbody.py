"""The rigid body's equations of motion and its RK4 step, compiled:
sim/rigidbody.c, in build/native/libmoonsim.so beside the point mass
(`make inprocess`, `make sim-lib`), loaded through cffi in ABI mode with the
point mass's loader (models/pointmass.py). The one implementation the rigid
launcher (launcher.py) and the analytic free body (dynamics.free_body) fly.

A `Body` is one rb_body: what stays constant over an integrated segment
(planet, air, the stack's mass properties as linear functions of the active
grain, engine, aerodynamics, nozzles, the command). The owner sets each part
when it changes (`set_planet`, `set_stack`, `set_engine`, `set_aero`,
`set_nozzles`, `command`) and calls `rk4` / `evaluate` with the state.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..models import pointmass
from ..models.vehicle import StageSpec
from . import state
from .effectors.nozzles import N_NOZZLES, NozzleGas, NozzleGeometry

RB_VERSION = 1               # sim/rigidbody.h
MAX_PROPELLANT = 8           # RB_MAX_PROP

_CDEF = """
typedef struct {
    double gm, j2, radius, w_earth, axis[3];
    const pm_atmosphere *atmosphere;
    double mass, first[3], about[9], grain_first[3], grain_about[9];
    int32_t n_prop, active;
    int32_t burning;
    double throttle, thrust_n, kp, engine_exit_area, mass_flow, t_ign;
    double exit_station, dir[3];
    const pm_curve *curve;
    double cd, area, cn_alpha, cp_station, cmq, ref_length;
    int32_t nozzles_on;
    double openings[4], feed_pa, cf, throat_area, exit_area;
    double nozzle_dir[12], nozzle_pos[12];
    double torque[3];
} rb_body;
typedef struct {
    double force[3], torque[3], gravity[3], mass, com[3], inertia[9], flow, density, pressure;
} rb_eval;
int rb_version(void);
void rb_command(rb_body *b, int32_t burning, double throttle, double t_ign,
                int32_t nozzles_on, double o0, double o1, double o2, double o3);
void rb_evaluate(const rb_body *b, double t, const double *y, rb_eval *out);
void rb_derivative(const rb_body *b, double t, const double *y, double *dy);
void rb_rk4(const rb_body *b, double t0, const double *y, double h, double *out);
void rb_propagate(const rb_body *b, double t0, const double *y, double h, int32_t steps,
                  double *out);
void rb_held(const rb_body *b, double t, const double r0[3], const double q0[4],
             double out[13]);
void rb_engine_ft(double thrust, const double dir[3], double exit_station,
                  const double com[3], double ft[6]);
void rb_aero_ft(const rb_body *b, double density, const double air_body[3],
                const double w[3], const double com[3], double ft[6]);
void rb_nozzles_ft(const rb_body *b, double pressure, const double com[3], double ft[6]);
"""


@functools.lru_cache(maxsize=1)
def library() -> tuple[Any, Any]:
    """(ffi, lib) of the rigid body, on the point mass's declarations (its
    atmosphere and thrust curve structs) in the same library file."""
    import cffi
    pm_ffi, _ = pointmass.library()       # the file is there and the point mass's version fits
    ffi = cffi.FFI()
    ffi.include(pm_ffi)
    ffi.cdef(_CDEF)
    path = pointmass.library_path()
    try:
        lib = ffi.dlopen(str(path))
        version = lib.rb_version()
    except (OSError, AttributeError):
        raise pointmass.SimLibraryError(
            f"{path} has no rigid body (sim/rigidbody.c): rebuild it with `make inprocess`"
        ) from None
    if version != RB_VERSION:
        raise pointmass.SimLibraryError(f"{path} has rigid body version {version}, this "
                                        f"package wants {RB_VERSION}: rebuild it with "
                                        "`make inprocess`")
    return ffi, lib


@dataclass(frozen=True)
class Evaluation:
    """What the derivative sums at one (t, y)."""
    force: np.ndarray          # every effector, body axes (N)
    torque: np.ndarray         # about the centre of mass, body axes (N m)
    gravity: np.ndarray        # simulator frame (m/s^2)
    mass: float
    centre_of_mass: np.ndarray
    inertia: np.ndarray
    flow: float                # the active stage's propellant flow (kg/s)
    density: float
    pressure: float


class Body:
    """One rb_body and its buffers. `n_prop`: propellant slots in the state."""

    def __init__(self, n_prop: int) -> None:
        if not 0 <= n_prop <= MAX_PROPELLANT:
            raise ValueError(f"the compiled rigid body carries 0 to {MAX_PROPELLANT} "
                             f"propellant masses, not {n_prop}")
        ffi, lib = library()
        self._ffi, self._lib = ffi, lib
        self.n = state.PROPELLANT + n_prop
        self._c = ffi.new("rb_body *")
        self._c.n_prop = n_prop
        self._c.active = -1
        self._c.mass = 1.0
        self._keep: dict[str, Any] = {}   # cffi objects the struct points to
        self._in = np.zeros(self.n)
        self._out = np.zeros(self.n)
        self._pin = ffi.from_buffer("double[]", self._in)
        self._pout = ffi.from_buffer("double[]", self._out)
        self._eval = ffi.new("rb_eval *")
        self._rk4 = lib.rb_rk4
        self._command = lib.rb_command
        self._evaluate = lib.rb_evaluate

    # ---- the parts -------------------------------------------------------------------
    def set_planet(self, gm: float, radius: float, w_earth: float, axis, j2: float = 0.0,
                   atmosphere: pointmass.Atmosphere | None = None) -> None:
        c = self._c
        c.gm, c.radius, c.w_earth, c.j2 = gm, radius, w_earth, j2
        c.axis[0], c.axis[1], c.axis[2] = (float(a) for a in axis)
        self._keep["atmosphere"] = atmosphere
        c.atmosphere = atmosphere.c if atmosphere is not None else self._ffi.NULL

    def set_stack(self, mass: float, first, about, grain_first, grain_about,
                  active: int) -> None:
        """Mass properties linear in the active slot's grain: mass + g, first
        + g grain_first, about + g grain_about (about the body origin)."""
        if not (math.isfinite(mass) and mass >= 0.0):
            raise ValueError(f"stack mass must be finite and >= 0, not {mass}")
        c = self._c
        c.mass = mass
        first, grain_first = np.asarray(first, float), np.asarray(grain_first, float)
        about = np.asarray(about, float).reshape(9)
        grain_about = np.asarray(grain_about, float).reshape(9)
        for i in range(3):
            c.first[i], c.grain_first[i] = float(first[i]), float(grain_first[i])
        for i in range(9):
            c.about[i], c.grain_about[i] = float(about[i]), float(grain_about[i])
        c.active = active if 0 <= active < c.n_prop else -1

    def set_engine(self, stage: StageSpec | None, exit_station: float = 0.0,
                   direction=(0.0, 0.0, 1.0)) -> None:
        """The active stage's engine (None: none), its thrust curve copied
        into C once per curve."""
        c = self._c
        if stage is None:
            c.thrust_n = c.kp = c.engine_exit_area = c.mass_flow = 0.0
            c.curve = self._ffi.NULL
            return
        kp, _ = stage.pressure_terms(1.0)
        c.thrust_n, c.kp, c.mass_flow = stage.thrust_n, kp, stage.mass_flow
        c.engine_exit_area = 0.0 if stage.engine == "moon2" else stage.exit_area_m2
        curves = self._keep.setdefault("curves", {})
        held = curves.get(id(stage.curve))
        if held is None or held[0] is not stage.curve:
            held = (stage.curve, pointmass.Curve(stage.curve))
            curves[id(stage.curve)] = held
        c.curve = held[1].c
        c.exit_station = exit_station
        c.dir[0], c.dir[1], c.dir[2] = (float(d) for d in direction)

    def set_aero(self, cd: float, area: float, cn_alpha: float, cp_station: float, cmq: float,
                 reference_length: float) -> None:
        c = self._c
        c.cd, c.area, c.cn_alpha, c.cp_station, c.cmq, c.ref_length = (
            cd, area, cn_alpha, cp_station, cmq, reference_length)

    def set_nozzles(self, geometry: NozzleGeometry | None, gas: NozzleGas | None,
                    feed_pa: float = 0.0) -> None:
        c = self._c
        if geometry is None or gas is None:
            c.cf = c.throat_area = c.exit_area = c.feed_pa = 0.0
            return
        c.cf, c.throat_area, c.exit_area = gas.thrust_coefficient, gas.throat_area_m2, gas.exit_area_m2
        c.feed_pa = feed_pa
        dirs, pos = geometry.directions(), geometry.positions()
        for k in range(N_NOZZLES):
            for i in range(3):
                c.nozzle_dir[3 * k + i] = float(dirs[k][i])
                c.nozzle_pos[3 * k + i] = float(pos[k][i])

    def set_torque(self, torque) -> None:
        c = self._c
        c.torque[0], c.torque[1], c.torque[2] = (float(v) for v in torque)

    def command(self, burning: bool, throttle: float, t_ign: float, nozzles_on: bool,
                openings) -> None:
        """The engine's state and the valves' mean openings over the step."""
        o = openings
        self._command(self._c, 1 if burning else 0, throttle, t_ign, 1 if nozzles_on else 0,
                      o[0], o[1], o[2], o[3])

    # ---- the numbers -------------------------------------------------------------------
    def _check(self, y: np.ndarray) -> None:
        if y.shape != (self.n,):
            raise ValueError(f"a rigid-body state of {self.n} values, not shape {y.shape}")

    def rk4(self, t0: float, y: np.ndarray, h: float) -> np.ndarray:
        """One RK4 step of h from (t0, y), the quaternion renormalised (a new array)."""
        self._check(y)
        self._in[:] = y
        self._rk4(self._c, t0, self._pin, h, self._pout)
        return self._out.copy()

    def propagate(self, t0: float, y: np.ndarray, h: float, steps: int) -> np.ndarray:
        """`steps` RK4 steps of h from (t0, y): the final state."""
        self._check(y)
        if not 0 <= steps < 2 ** 31:
            raise ValueError(f"steps must be 0 .. 2^31 - 1, not {steps}")
        self._in[:] = y
        self._lib.rb_propagate(self._c, t0, self._pin, h, steps, self._pout)
        return self._out.copy()

    def derivative(self, t: float, y: np.ndarray) -> np.ndarray:
        self._check(y)
        self._in[:] = y
        self._lib.rb_derivative(self._c, t, self._pin, self._pout)
        return self._out.copy()

    def specific_force(self, t: float, y: np.ndarray) -> tuple[float, float, float]:
        """The effectors' force over the mass at (t, y), body axes."""
        self._check(y)
        self._in[:] = y
        e = self._eval
        self._evaluate(self._c, t, self._pin, e)
        m = e.mass
        return e.force[0] / m, e.force[1] / m, e.force[2] / m

    def evaluate(self, t: float, y: np.ndarray) -> Evaluation:
        self._check(y)
        self._in[:] = y
        e = self._eval
        self._evaluate(self._c, t, self._pin, e)
        return Evaluation(np.array(list(e.force)), np.array(list(e.torque)),
                          np.array(list(e.gravity)), e.mass, np.array(list(e.com)),
                          np.array(list(e.inertia)).reshape(3, 3), e.flow, e.density,
                          e.pressure)

    def hold_from(self, r0, q0) -> None:
        """Where and how the body stood at T = 0, for held()."""
        self._r0 = np.array(r0, float).reshape(3)
        self._q0 = np.array(q0, float).reshape(4)
        self._held_out = np.empty(state.PROPELLANT)
        ffi = self._ffi
        self._held_args = (ffi.from_buffer("double[]", self._r0),
                           ffi.from_buffer("double[]", self._q0),
                           ffi.from_buffer("double[]", self._held_out))

    def held(self, t: float) -> np.ndarray:
        """r, v, q, w (13 values) at time t of the body held turning with the
        planet since T = 0 from hold_from's r0, q0 (the pad, the bench's
        pivot): a new array."""
        self._lib.rb_held(self._c, t, *self._held_args)
        return self._held_out.copy()

    def __deepcopy__(self, memo: dict) -> "Body":
        """A copy of a launcher gets a body of its own (cffi memory is not
        copied by deepcopy): the same settings, on the same immutable air
        table and thrust curves."""
        twin = Body(self._c.n_prop)
        self._ffi.memmove(twin._c, self._c, self._ffi.sizeof("rb_body"))
        twin._keep = {"atmosphere": self._keep.get("atmosphere"),
                      "curves": dict(self._keep.get("curves", {}))}
        if hasattr(self, "_r0"):
            twin.hold_from(self._r0, self._q0)
        return twin


def _split(ft: list[float]) -> tuple[np.ndarray, np.ndarray]:
    return np.array(ft[0:3]), np.array(ft[3:6])


def engine_force_torque(thrust_n: float, direction, exit_station: float,
                        centre_of_mass) -> tuple[np.ndarray, np.ndarray]:
    """The engine's force and torque about the centre of mass (C)."""
    ffi, lib = library()
    ft = ffi.new("double[6]")
    lib.rb_engine_ft(thrust_n, [float(v) for v in direction], exit_station,
                     [float(v) for v in centre_of_mass], ft)
    return _split(ffi.unpack(ft, 6))


def aero_force_torque(cd: float, area: float, cn_alpha: float, cp_station: float, cmq: float,
                      reference_length: float, density: float, air_body, w,
                      centre_of_mass) -> tuple[np.ndarray, np.ndarray]:
    """Drag, normal force and pitch damping (C)."""
    ffi, lib = library()
    b = ffi.new("rb_body *")
    b.cd, b.area, b.cn_alpha, b.cp_station, b.cmq, b.ref_length = (
        cd, area, cn_alpha, cp_station, cmq, reference_length)
    ft = ffi.new("double[6]")
    lib.rb_aero_ft(b, density, [float(v) for v in air_body], [float(v) for v in w],
                   [float(v) for v in centre_of_mass], ft)
    return _split(ffi.unpack(ft, 6))


def nozzles_force_torque(openings, feed_pa: float, pressure: float, geometry: NozzleGeometry,
                         gas: NozzleGas, centre_of_mass) -> tuple[np.ndarray, np.ndarray]:
    """The four nozzles' force and torque about the centre of mass (C)."""
    ffi, lib = library()
    body = Body(0)
    body.set_nozzles(geometry, gas, feed_pa)
    for k in range(N_NOZZLES):
        body._c.openings[k] = float(openings[k])
    ft = ffi.new("double[6]")
    lib.rb_nozzles_ft(body._c, pressure, [float(v) for v in centre_of_mass], ft)
    return _split(ffi.unpack(ft, 6))

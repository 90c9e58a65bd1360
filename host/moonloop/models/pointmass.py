"""The point mass's equations of motion and its RK4 step, compiled:
sim/pointmass.c, built as build/native/libmoonsim.so by `make inprocess`
(and `make test`, `make run`), loaded here through cffi in ABI mode (no
compiler at import time). simulator.Simulator integrates every flight
segment with it, whatever the link, so a campaign flies the same physics as
`moonloop run`: one implementation.

The library holds no state: each call gets its Segment (what stays constant
over one integrated segment) and the state. It is loaded once per process
and shared by every simulator in it.

Models (docs/models.md): gravity GM r / r^3 (+ J2 about the spin axis),
drag -1/2 rho Cd A |v_air| v_air in the co-rotating air, thrust
Rt factor(t) F_vac (1 - kp p) - p A_loss along the commanded direction,
mass m0 - flow (integral of the factor); the atmosphere table of
models/atmosphere.py and the thrust curve of models/vehicle.py, copied into
C arrays once per simulator."""
from __future__ import annotations

import functools
import os
import pathlib
from typing import Any

from .. import constants as C
from .atmosphere import AtmosphereTable
from .vehicle import ThrustCurve

REPO_ROOT = pathlib.Path(__file__).resolve().parents[3]
# Found from the package's place in the repository (as the native black
# box is); MOONLOOP_SIM_LIBRARY names another build.
DEFAULT_LIBRARY = REPO_ROOT / "build" / "native" / "libmoonsim.so"
PM_VERSION = 3               # sim/pointmass.h

_CDEF = """
typedef struct {
    double split_m, low_step_m, high_step_m;
    const double *low_log_rho, *low_log_p;
    const double *high_log_rho, *high_log_p;
    int32_t low_n, high_n;
} pm_atmosphere;
typedef struct { const double *times, *factors, *cumulative; int32_t n; } pm_curve;
typedef struct {
    double gm, radius, w, axis[3], j2, cda, t0, m0, flow, thrust, kp, loss, u[3], t_ign, top_m;
    int32_t burning, constant;
    const pm_atmosphere *atmosphere;
    const pm_curve *curve;
} pm_segment;
int pm_version(void);
void pm_segment_set(pm_segment *seg, double cda, double t0, double m0, int32_t burning,
                    double flow, double thrust, double kp, double loss, double ux, double uy,
                    double uz, const pm_curve *curve, double t_ign, int32_t constant);
double pm_curve_factor(const pm_curve *c, double tau);
double pm_curve_integral(const pm_curve *c, double tau);
void pm_air(const pm_atmosphere *a, double alt_m, double out[2]);
double pm_mass_at(const pm_segment *seg, double t);
void pm_acc(const pm_segment *seg, double t, const double s[6], double out[3]);
void pm_rk4(const pm_segment *seg, double t0, const double s[6], double h, double out[6]);
typedef _Bool (*pm_law_fn)(const double *data, double *ctrl);
typedef struct {
    pm_segment seg;
    const pm_curve *curve;
    double dt, gm, floor_r, limit, standard_top_m;
    int32_t gravity, has_end_time, n_stages;
    int32_t active, stage_state, aborted, on_pad, inserted, finished, has_st;
    double st, rt, u[3], u_prev[3], cda, mass_base, mt, mf, full_flow, full_thrust, kp, loss;
    double t_ign, sep_due, t;
    int64_t step_index;
    double s[6], prop, max_alt, max_speed, max_q;
    int64_t bad_attitude, not_unit;
    double ctrl[6], law_t;
} pm_flight;
int pm_flight_size(void);
int32_t pm_flight_step(pm_flight *f, int32_t *end);
int32_t pm_flight_after(pm_flight *f);
int32_t pm_flight_fly(pm_flight *f, pm_law_fn law, int64_t n, int64_t *flown);
void pm_flight_attitude(pm_flight *f, double u, double v, double w);
uint32_t pm_flight_data_fields(void);
void pm_flight_data(const pm_flight *f, double *data);
"""
# pm_flight_fly's reasons (sim/flight.h)
FLY_COUNT, FLY_CTRL, FLY_STEP, FLY_END, FLY_LAW, FLY_FINISHED = range(6)
# pm_flight.stage_state
STAGE_STATES = {"ready": 0, "burning": 1, "coasting": 2, "spent": 3}


class SimLibraryError(RuntimeError):
    """The compiled dynamics cannot be loaded; says how to build them."""


def library_path() -> pathlib.Path:
    override = os.environ.get("MOONLOOP_SIM_LIBRARY")
    return pathlib.Path(override) if override else DEFAULT_LIBRARY


@functools.lru_cache(maxsize=1)
def library() -> tuple[Any, Any]:
    """(ffi, lib): the declarations and the loaded library (pure functions,
    so one copy serves the whole process)."""
    import cffi
    path = library_path()
    if not path.is_file():
        raise SimLibraryError(f"{path} not found: the simulator's dynamics are compiled "
                              "C (sim/pointmass.c); build them with `make inprocess`")
    ffi = cffi.FFI()
    ffi.cdef(_CDEF)
    try:
        lib = ffi.dlopen(str(path))
    except OSError as e:
        raise SimLibraryError(f"cannot load {path}: {e}") from None
    try:
        version = lib.pm_version()
    except AttributeError:
        raise SimLibraryError(f"{path} is not moonloop's point-mass library") from None
    if version != PM_VERSION:
        raise SimLibraryError(f"{path} is version {version}, this package wants "
                              f"{PM_VERSION}: rebuild it with `make inprocess`")
    if lib.pm_flight_size() != ffi.sizeof("pm_flight"):
        raise SimLibraryError(f"{path}: its pm_flight is {lib.pm_flight_size()} bytes, this "
                              f"package's {ffi.sizeof('pm_flight')}: rebuild it with "
                              "`make inprocess`")
    return ffi, lib


class Atmosphere:
    """An AtmosphereTable as the C integrator reads it (the arrays are kept
    alive here)."""

    def __init__(self, table: AtmosphereTable) -> None:
        ffi, _ = library()
        self.table = table
        self._arrays = [ffi.new("double[]", list(v)) for v in (
            table.low_log_rho, table.low_log_p, table.high_log_rho, table.high_log_p)]
        c = ffi.new("pm_atmosphere *")
        c.split_m, c.low_step_m, c.high_step_m = table.split_m, table.low_step_m, table.high_step_m
        c.low_log_rho, c.low_log_p, c.high_log_rho, c.high_log_p = self._arrays
        c.low_n, c.high_n = len(table.low_log_rho), len(table.high_log_rho)
        self.c = c

    def density_pressure(self, alt_m: float) -> tuple[float, float]:
        ffi, lib = library()
        out = ffi.new("double[2]")
        lib.pm_air(self.c, alt_m, out)
        return out[0], out[1]


class Curve:
    """A ThrustCurve as the C integrator reads it."""

    def __init__(self, curve: ThrustCurve) -> None:
        ffi, _ = library()
        self.curve = curve
        self._arrays = [ffi.new("double[]", list(v)) for v in (
            curve.times, curve.factors, curve._cumulative)]   # type: ignore[attr-defined]
        c = ffi.new("pm_curve *")
        c.times, c.factors, c.cumulative = self._arrays
        c.n = len(curve.times)
        self.c = c

    def factor(self, tau: float) -> float:
        return library()[1].pm_curve_factor(self.c, tau)

    def integral(self, tau: float) -> float:
        return library()[1].pm_curve_integral(self.c, tau)


class Segment:
    """One simulator's integrator: the planet and the air fixed at
    construction, the vehicle and the command set per segment (set()), then
    rk4() and mass_at() as often as the segment needs."""

    def __init__(self, atmosphere: AtmosphereTable, gm: float, radius: float, w: float,
                 axis: tuple[float, float, float], j2: bool) -> None:
        ffi, lib = library()
        self._args = (atmosphere, gm, radius, w, axis, j2)
        self._atmosphere = Atmosphere(atmosphere)
        self._curves: dict[int, tuple[ThrustCurve, Curve]] = {}
        seg = ffi.new("pm_segment *")
        seg.gm, seg.radius, seg.w = gm, radius, w
        seg.axis[0], seg.axis[1], seg.axis[2] = axis
        seg.j2 = C.EARTH_J2 if j2 else 0.0
        seg.top_m = atmosphere.top_m
        seg.atmosphere = self._atmosphere.c
        self._seg = seg
        self._in = ffi.new("double[6]")
        self._out = ffi.new("double[6]")
        self._pm_rk4 = lib.pm_rk4
        self._pm_set = lib.pm_segment_set
        self._null = ffi.NULL
        self._pm_mass_at = lib.pm_mass_at

    def __deepcopy__(self, memo: dict) -> "Segment":
        """A copy of a simulator gets an integrator of its own (cffi memory
        is not copied), on the same (immutable) planet and air."""
        return Segment(*self._args)

    def _curve(self, curve: ThrustCurve) -> Curve:
        held = self._curves.get(id(curve))
        if held is None or held[0] is not curve:
            held = (curve, Curve(curve))
            self._curves[id(curve)] = held
        return held[1]

    def set(self, cda: float, t0: float, m0: float, burning: bool, flow: float = 0.0,
            thrust: float = 0.0, kp: float = 0.0, loss: float = 0.0,
            u: tuple[float, float, float] = (0.0, 0.0, 1.0), curve: ThrustCurve | None = None,
            t_ign: float = 0.0) -> None:
        constant = curve is None or curve.is_constant
        c_curve = self._null if constant else self._curve(curve).c   # type: ignore[arg-type]
        self._pm_set(self._seg, cda, t0, m0, 1 if burning else 0, flow, thrust, kp, loss,
                     u[0], u[1], u[2], c_curve, t_ign, 1 if constant else 0)

    def rk4(self, t0: float, s: tuple, h: float) -> tuple:
        """One RK4 step of h seconds from (t0, s = x, y, z, vx, vy, vz)."""
        buf, out = self._in, self._out
        buf[0], buf[1], buf[2], buf[3], buf[4], buf[5] = s
        self._pm_rk4(self._seg, t0, buf, h, out)
        return (out[0], out[1], out[2], out[3], out[4], out[5])

    def acc(self, t: float, s: tuple) -> tuple[float, float, float]:
        ffi, lib = library()
        buf, out = self._in, ffi.new("double[3]")
        buf[0], buf[1], buf[2], buf[3], buf[4], buf[5] = s
        lib.pm_acc(self._seg, t, buf, out)
        return out[0], out[1], out[2]

    def mass_at(self, t: float) -> float:
        return self._pm_mass_at(self._seg, t)


class FlightState:
    """One simulator's pm_flight (sim/flight.h): its steady step and its
    flight loop, on the planet and air of `segment`. The simulator loads its
    state into `c` before a call and reads it back after."""

    def __init__(self, segment: Segment) -> None:
        ffi, lib = library()
        self.segment = segment
        f = ffi.new("pm_flight *")
        seg = segment._seg                      # planet and air, copied
        f.seg.gm, f.seg.radius, f.seg.w, f.seg.j2 = seg.gm, seg.radius, seg.w, seg.j2
        f.seg.axis[0], f.seg.axis[1], f.seg.axis[2] = seg.axis[0], seg.axis[1], seg.axis[2]
        f.seg.top_m, f.seg.atmosphere = seg.top_m, seg.atmosphere
        self.c = f
        self.end = ffi.new("int32_t *")
        self.flown = ffi.new("int64_t *")
        self.step = lib.pm_flight_step
        self.after = lib.pm_flight_after
        self.attitude = lib.pm_flight_attitude
        self.data = lib.pm_flight_data
        self.fields = ffi.new("double[21]")
        self.unpack = ffi.unpack
        self._fly = lib.pm_flight_fly
        self._ffi = ffi
        self.data_fields = int(lib.pm_flight_data_fields())
        self.stage_key: tuple[int, float] | None = None   # what the stage's part was set for

    def __deepcopy__(self, memo: dict) -> "FlightState":
        """A copy of its own: the same numbers, on the copied integrator's
        air; the stage's part (its thrust curve) set afresh on first use."""
        import copy
        twin = FlightState(copy.deepcopy(self.segment, memo))
        atmosphere = twin.c.seg.atmosphere
        twin.c[0] = self.c[0]
        twin.c.seg.atmosphere = atmosphere
        twin.c.curve = self._ffi.NULL
        twin.stage_key = None
        return twin

    def law(self, address: int) -> Any:
        """A law function at `address` (another library's, e.g. the
        in-process firmware's inproc_law_step) as this library calls it."""
        return self._ffi.cast("pm_law_fn", address)

    def fly(self, law: Any, n: int) -> tuple[int, int]:
        """pm_flight_fly: (reason, law calls)."""
        reason = self._fly(self.c, law, n, self.flown)
        return int(reason), int(self.flown[0])

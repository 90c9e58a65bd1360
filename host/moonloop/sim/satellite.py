"""The femto-satellite in orbit: the plant of the satellite mission, with
the rigid launcher's interface (docs/physical-loop.md, docs/satellite.md).

    sim.apply(ctrl)
    while True:
        readback = link.plant_step(sim.next_physics_dt, sim.sense())
        sim.actuate(readback)
        if sim.advance():          # True at the next DATA time (or the end)
            break

One state array (position, velocity, attitude quaternion, body rates; no
propellant) and one RK4 step of `physics_dt` over it. Each derivative
evaluation: gravity (two-body and J2), drag (NRLMSIS 2.1 along the track,
the mission's Cd A, the air turning with the planet), and the torques about
the centre of mass in body axes: the coils (m x B, the dipole from the
duty read back), the residual dipole (m x B), the gravity gradient
(3 GM / r^5 r_b x I r_b) and the drag's moment about the centre of mass
(the centre-of-pressure offset x the drag force). The field and density
come from the track environment (sim/track.py).

The camera looks along body +Y; the pointing error is the angle between
+Y and the nadir (-r / |r|).
"""
from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass

import numpy as np

from .. import constants as C
from .. import frames, orbit, protocol
from ..mission import Mission
from ..models import atmosphere, gravity
from ..signals import ActuatorReadback, SensorSample
from ..simulator import Event
from . import integrate, quaternion, state, vec
from .dynamics import derivative
from .satconfig import SatelliteSettings
from .sensors.hmc5883l import Hmc5883l
from .sensors.itg3200 import Itg3200
from .track import TrackEnvironment

_EPS_T = 1e-9
# How a satellite run ends: its orbits flown, below reentry_km, or --duration.
OUTCOMES = ("orbits", "reentry", "duration", "diverged")
MAX_TURN_RAD = 0.05         # rotation per RK4 sub-step, at most (the minor axis
                            # couples the others at rates above |w|: 0.2 rad left 1e-4)
MAX_SUBSTEPS = 4000
N_PRIZE_MIN_ALTITUDE_M = orbit.N_PRIZE_MIN_ALTITUDE_M


@dataclass(frozen=True)
class StartState:
    """Where a satellite run starts: position and velocity in the simulator
    frame at the mission's epoch (INIT's date and time)."""
    r: np.ndarray
    v: np.ndarray
    source: str


def elements_to_state(el, axis: np.ndarray, gm: float, radius: float
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity (simulator frame) of the orbit's elements about
    the equator whose pole is `axis` (orbit.equatorial_basis)."""
    rp, ra = radius + el.perigee_km * 1e3, radius + el.apogee_km * 1e3
    a, e = 0.5 * (rp + ra), (ra - rp) / (ra + rp)
    p = a * (1.0 - e * e)
    nu = math.radians(el.true_anomaly_deg)
    r_pf = p / (1.0 + e * math.cos(nu)) * np.array([math.cos(nu), math.sin(nu), 0.0])
    v_pf = math.sqrt(gm / p) * np.array([-math.sin(nu), e + math.cos(nu), 0.0])
    O, i, w = (math.radians(el.raan_deg), math.radians(el.inclination_deg),
               math.radians(el.argp_deg))
    rot = frames.R3(-O) @ frames.R1(-i) @ frames.R3(-w)   # perifocal -> equatorial
    ex, ey, ez = orbit.equatorial_basis(axis)
    eq_to_sim = np.column_stack([ex, ey, ez])
    return eq_to_sim @ rot @ r_pf, eq_to_sim @ rot @ v_pf


def gravity_gradient_torque(r_body: np.ndarray, inertia: np.ndarray, gm: float) -> np.ndarray:
    """3 GM / |r|^5 (r_b x I r_b), r_b the position in body axes."""
    r2 = float(r_body @ r_body)
    return 3.0 * gm / (r2 * r2 * math.sqrt(r2)) * vec.cross(r_body, inertia @ r_body)


def coil_dipole(duty: tuple[float, float] | None, dipole_a_m2: float) -> np.ndarray:
    """The coils' dipole (body axes): duty x the full-duty dipole along X and Z."""
    if duty is None:
        return np.zeros(3)
    cx, cz = (0.0 if not math.isfinite(d) else max(-1.0, min(1.0, float(d))) for d in duty)
    return np.array([cx * dipole_a_m2, 0.0, cz * dipole_a_m2])


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    c = float(a @ b) / (vec.norm(a) * vec.norm(b))
    if not math.isfinite(c):            # min/max would turn NaN into 1 (0 deg)
        return math.nan
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def longest_run_below(values: np.ndarray, threshold: float, dt_s: float) -> float:
    """The longest stretch (s) of consecutive samples below `threshold`."""
    best = run = 0
    for below in np.asarray(values) < threshold:
        run = run + 1 if below else 0
        best = max(best, run)
    return best * dt_s


def random_unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / float(np.linalg.norm(v))


class SatellitePlant:
    """See the module docstring. `start` overrides the mission's elements
    (a launch run's final state); `end_time` ends the run earlier than its
    orbits (tests, --duration)."""

    def __init__(self, mission: Mission, end_time: float | None = None,
                 settings: SatelliteSettings | None = None, start: StartState | None = None,
                 rng: np.random.Generator | None = None) -> None:
        if end_time is not None and not end_time > 0:
            raise ValueError(f"end_time must be > 0 s, got {end_time}")
        settings = settings if settings is not None else getattr(mission, "satellite", None)
        if settings is None:
            raise ValueError(f"mission {mission.name!r} has no [satellite] table")
        self.mission, self.settings = mission, settings
        self.events: list[Event] = []
        self._init = mission.init
        self._rng = rng if rng is not None else np.random.default_rng(settings.seed)
        self._dt = float(self._init.time_step)
        self._h = float(settings.physics_dt_s)
        self._gm, self._radius = mission.gm, C.EARTH_RADIUS
        self._j2 = bool(mission.j2)
        self._orient = frames.planet_orientation(mission.frame, self._init.launch)
        self._axis = np.asarray(self._orient.axis, float)
        self._axis_t = tuple(self._axis.tolist())
        self._w_earth = self._orient.rotation_rate
        veh = mission.vehicle
        self.mass_kg = float(veh.upper_mass(len(veh.stages)))
        cd = settings.cd if settings.cd is not None else veh.payload_cd
        area = settings.area_m2 if settings.area_m2 is not None else veh.payload_reference_area_m2
        self.cd_area_m2 = float(cd * area)
        self.inertia = np.asarray(settings.inertia, float)
        self._dipole_residual = np.asarray(settings.residual_dipole_A_m2, float)
        self._cp = np.asarray(settings.cp_offset_m, float)
        self._cp_t = tuple(self._cp.tolist())
        self._inertia_t = tuple(tuple(row) for row in self.inertia.tolist())
        self._inertia_inv_t = tuple(tuple(row) for row in np.linalg.inv(self.inertia).tolist())
        # the start
        if start is None:
            if settings.elements is None:
                raise ValueError("the mission starts from a launch run ([satellite] start = "
                                 "'launch-run'): give one (moonloop run MISSION --from out/RUN)")
            r0, v0 = elements_to_state(settings.elements, self._axis, self._gm, self._radius)
            self.start_source = "elements"
        else:
            r0, v0 = np.asarray(start.r, float), np.asarray(start.v, float)
            self.start_source = start.source
        q0 = self._initial_attitude(r0, v0)
        axis = (np.asarray(settings.rate_axis, float) / np.linalg.norm(settings.rate_axis)
                if settings.rate_axis is not None else random_unit(self._rng))
        w0 = math.radians(settings.initial_rate_deg_s) * axis
        self._y = state.make(r0, v0, q0, w0, [])
        el0 = self.elements()
        if not el0.closed or el0.perigee_altitude_m < 0.0:
            raise ValueError(f"the starting orbit is not a closed orbit above the ground "
                             f"(perigee {el0.perigee_altitude_m / 1e3:.1f} km)")
        self.initial_period_s = el0.period_s
        self._orbits_target = settings.orbits
        self._end_time = end_time
        # the world along the track
        self._air_table = self._air(mission)
        self.env = TrackEnvironment(self._orient, self._init.launch, mission.weather,
                                    self._radius, self._accel, self._air_table,
                                    msis=mission.atmosphere == "standard+msis",
                                    step_s=settings.field_step_s, window_s=settings.field_window_s)
        # sensors and actuators
        self._gyro = Itg3200(settings.gyro, self._rng)
        self._mag = (Hmc5883l(settings.magnetometer, self._rng)
                     if settings.magnetometer is not None else None)
        self._duty: tuple[float, float] = (0.0, 0.0)
        self._dipole = np.zeros(3)
        self._dipole_total = tuple(self._dipole_residual.tolist())
        self._duty_abs_time = np.zeros(2)
        # the run
        self._t = 0.0
        self._step_index = 0
        self._finished = False
        self._outcome: str | None = None
        self._swept = 0.0                      # angle swept in the orbit plane (rad)
        self._min_perigee = el0.perigee_altitude_m
        self._min_alt = self._alt()
        self._detumble_t: float | None = 0.0 if self._rate_deg_s() < settings.detumbled_deg_s else None
        self._pointing: list[float] = []       # deg, every physics step after detumbling
        self._pointing_dt: list[float] = []
        self._estimate: np.ndarray | None = None
        self._counts = {"bad_attitude": 0, "bad_duty": 0}
        self._n_prize_fail_t: float | None = None
        self._substeps = 0
        self._max_rate = self._rate_deg_s()

    # ---- set-up ------------------------------------------------------------------------
    @staticmethod
    def _air(mission: Mission):
        i = mission.init
        if mission.atmosphere == "none":
            table = atmosphere.vacuum_table()
        elif mission.atmosphere == "standard":
            table = atmosphere.standard_only_table()
        else:
            table = atmosphere.build_table(i.launch, i.lat_deg, i.lon_deg, mission.weather)
        lookup = table.lookup
        return lambda alt: lookup(alt)[0]

    def _initial_attitude(self, r: np.ndarray, v: np.ndarray) -> np.ndarray:
        if self.settings.initial_attitude == "nadir":
            y_b = -r / vec.norm(r)                      # camera down
            z_b = v - float(v @ y_b) * y_b
            z_b = z_b / vec.norm(z_b)                   # along the track
            x_b = vec.cross(y_b, z_b)
            return quaternion.from_matrix(np.column_stack([x_b, y_b, z_b]))
        q = self._rng.normal(size=4)
        q = q / float(np.linalg.norm(q))
        return -q if q[0] < 0 else q

    # ---- the runner's API ----------------------------------------------------------------
    @property
    def init(self) -> protocol.Init:
        return self._init

    @property
    def finished(self) -> bool:
        return self._finished

    @property
    def physics_dt(self) -> float:
        return self._h

    @property
    def t(self) -> float:
        return self._t

    @property
    def y(self) -> np.ndarray:
        return self._y.copy()

    @property
    def next_physics_dt(self) -> float:
        target = (self._step_index + 1) * self._dt
        return max(0.0, min(self._h, target - self._t))

    def data(self) -> protocol.Data:
        """The DATA block of docs/protocol.md, the satellite's mass as M, Mt, Mf."""
        y = self._y
        r_vec, v_vec = y[state.R], y[state.V]
        r = vec.norm(r_vec)
        alt = r - self._radius
        air = self._air_velocity(r_vec, v_vec)
        m = self.mass_kg
        return protocol.Data(
            self._t, m, m, m, 0.0, 0.0, self._gm / (r * r),
            r, -r_vec[0], -r_vec[1], -r_vec[2], alt, alt,
            vec.norm(v_vec), v_vec[0], v_vec[1], v_vec[2],
            vec.norm(air), air[0], air[1], air[2])

    def apply(self, ctrl: protocol.Ctrl) -> None:
        """CTRL's Ut, Vt, Wt: the box's attitude estimate (logged, never flown)."""
        e = np.array([ctrl.Ut, ctrl.Vt, ctrl.Wt], float)
        n = float(np.linalg.norm(e)) if np.all(np.isfinite(e)) else math.nan
        if not 1e-12 < n < math.inf:
            self._counts["bad_attitude"] += 1
            return
        self._estimate = e / n

    def step(self) -> None:
        """Physics steps to the next DATA time (the coils as last read back)."""
        for _ in range(int(math.ceil(self._dt / self._h)) + 2):
            if self.advance():
                return

    def sense(self) -> SensorSample:
        """The gyro (and magnetometer, if any) for the coming physics step."""
        y = self._y
        rates = self._gyro.read(self._t, y[state.W])
        field = None
        if self._mag is not None:
            self._env_now()
            b_body = self._field_body(self._t, y)
            field = tuple(float(b) for b in self._mag.read(self._t, b_body))
        return SensorSample(tuple(float(v) for v in rates), (0.0, 0.0, 0.0),
                            self.settings.temperature_c, field)

    def sensors(self) -> SensorSample:
        return self.sense()

    def actuate(self, readback: ActuatorReadback | None) -> None:
        """The coil duties the board drives from now on."""
        if readback is None or readback.coil_duty is None:
            return
        cx, cz = readback.coil_duty
        if not (math.isfinite(cx) and math.isfinite(cz)):
            self._counts["bad_duty"] += 1
            cx, cz = 0.0, 0.0
        self.set_duty((cx, cz))

    def set_duty(self, duty: tuple[float, float]) -> None:
        cx, cz = (max(-1.0, min(1.0, float(d))) for d in duty)
        self._duty = (cx, cz)
        self._dipole = coil_dipole(self._duty, self.settings.coil_dipole_A_m2)
        self._dipole_total = tuple((self._dipole + self._dipole_residual).tolist())

    def advance(self) -> bool:
        if self._finished:
            return True
        h = self.next_physics_dt
        if h > _EPS_T:
            self._physics_step(h)
        target = (self._step_index + 1) * self._dt
        if self._finished or self._t >= target - _EPS_T * max(1.0, target):
            if not self._finished:
                self._t = target
            self._step_index += 1
            self._after_data_step()
            return True
        return False

    # ---- physics -----------------------------------------------------------------------
    def _physics_step(self, h: float) -> None:
        y0, t0 = self._y, self._t
        self.env.prepare(t0, h, y0[state.R], y0[state.V])
        # A body spun up past what one RK4 step resolves (a law pumping
        # energy in) is integrated in sub-steps of at most MAX_TURN_RAD of
        # rotation each (the duty held), up to MAX_SUBSTEPS.
        turn = vec.norm(y0[state.W]) * h
        n = max(1, int(math.ceil(turn / MAX_TURN_RAD)))
        if n > MAX_SUBSTEPS:
            self._diverged(f"the body turns {math.degrees(turn / h):.0f} deg/s, beyond "
                           f"{MAX_SUBSTEPS} sub-steps of physics_dt")
            return
        y1, hs = y0, h / n
        for i in range(n):
            y1 = integrate.rk4_step(self._derivative, t0 + i * hs, y1, hs)
        if not np.all(np.isfinite(y1)):
            self._diverged("the state is no longer finite")
            return
        if n > 1:
            self._substeps += n - 1
        self._y, self._t = y1, t0 + h
        self._duty_abs_time += np.abs(self._duty) * h
        r0, r1 = y0[state.R], y1[state.R]
        self._swept += math.atan2(vec.norm(vec.cross(r0, r1)), float(r0 @ r1))
        rate = self._rate_deg_s()
        self._max_rate = max(self._max_rate, rate)
        if self._detumble_t is None and rate < self.settings.detumbled_deg_s:
            self._detumble_t = self._t
            self._event("detumbled", rate_deg_s=rate)
        if self._detumble_t is not None:
            self._pointing.append(self.pointing_error_deg())
            self._pointing_dt.append(h)
        alt = self._alt()
        self._min_alt = min(self._min_alt, alt)
        if alt < self.settings.reentry_km * 1e3:
            self._event("reentry", altitude_m=alt)
            self._finish("reentry")

    def _accel(self, t: float, r: np.ndarray, v: np.ndarray, rho: float) -> np.ndarray:
        """Translational acceleration (simulator frame): two-body, J2, drag."""
        rn = vec.norm(r)
        a = -self._gm / (rn * rn * rn) * r
        if self._j2:
            a = a + np.array(gravity.j2(*r, tuple(self._axis), self._gm, self._radius))
        if rho > 0.0:
            air = self._air_velocity(r, v)
            a = a - 0.5 * rho * self.cd_area_m2 / self.mass_kg * vec.norm(air) * air
        return a

    def _field_body(self, t: float, y: np.ndarray) -> np.ndarray:
        return quaternion.to_matrix(y[state.Q]).T @ self.env.field(t)

    def _env_now(self) -> None:
        """The track environment ready for the coming physics step."""
        y = self._y
        self.env.prepare(self._t, self._h, y[state.R], y[state.V])

    def _derivative(self, t: float, y: np.ndarray) -> np.ndarray:
        """The state's derivative in plain floats (four times a physics
        step: numpy's per-call overhead on 3-vectors would dominate). The
        same sums as derivative_reference (tests/host/test_satellite.py
        holds them equal)."""
        x, yy, z, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz = y.tolist()
        # R (body -> simulator), rows
        r00 = 1.0 - 2.0 * (qy * qy + qz * qz); r01 = 2.0 * (qx * qy - qw * qz)
        r02 = 2.0 * (qx * qz + qw * qy); r10 = 2.0 * (qx * qy + qw * qz)
        r11 = 1.0 - 2.0 * (qx * qx + qz * qz); r12 = 2.0 * (qy * qz - qw * qx)
        r20 = 2.0 * (qx * qz - qw * qy); r21 = 2.0 * (qy * qz + qw * qx)
        r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
        r2 = x * x + yy * yy + z * z
        rn = math.sqrt(r2)
        k = -self._gm / (r2 * rn)
        ax, ay, az = k * x, k * yy, k * z
        if self._j2:
            jx, jy, jz = gravity.j2(x, yy, z, self._axis_t, self._gm, self._radius)
            ax, ay, az = ax + jx, ay + jy, az + jz
        tx = ty = tz = 0.0
        rho = self.env.density(t)
        if rho > 0.0:
            e0, e1, e2 = self._axis_t
            w_e = self._w_earth
            ux = vx - w_e * (e1 * z - e2 * yy)
            uy = vy - w_e * (e2 * x - e0 * z)
            uz = vz - w_e * (e0 * yy - e1 * x)
            c = -0.5 * rho * self.cd_area_m2 * math.sqrt(ux * ux + uy * uy + uz * uz)
            dx, dy, dz = c * ux, c * uy, c * uz
            m = self.mass_kg
            ax, ay, az = ax + dx / m, ay + dy / m, az + dz / m
            fx = r00 * dx + r10 * dy + r20 * dz          # R^T drag
            fy = r01 * dx + r11 * dy + r21 * dz
            fz = r02 * dx + r12 * dy + r22 * dz
            cx, cy, cz = self._cp_t
            tx, ty, tz = cy * fz - cz * fy, cz * fx - cx * fz, cx * fy - cy * fx
        bx_s, by_s, bz_s = self.env.field(t).tolist()
        bx = r00 * bx_s + r10 * by_s + r20 * bz_s
        by = r01 * bx_s + r11 * by_s + r21 * bz_s
        bz = r02 * bx_s + r12 * by_s + r22 * bz_s
        mx, my, mz = self._dipole_total
        tx += my * bz - mz * by
        ty += mz * bx - mx * bz
        tz += mx * by - my * bx
        # gravity gradient: 3 GM / r^5 (r_b x I r_b)
        pbx = r00 * x + r10 * yy + r20 * z
        pby = r01 * x + r11 * yy + r21 * z
        pbz = r02 * x + r12 * yy + r22 * z
        (i00, i01, i02), (i10, i11, i12), (i20, i21, i22) = self._inertia_t
        ix = i00 * pbx + i01 * pby + i02 * pbz
        iy = i10 * pbx + i11 * pby + i12 * pbz
        iz = i20 * pbx + i21 * pby + i22 * pbz
        g3 = 3.0 * self._gm / (r2 * r2 * rn)
        tx += g3 * (pby * iz - pbz * iy)
        ty += g3 * (pbz * ix - pbx * iz)
        tz += g3 * (pbx * iy - pby * ix)
        # Euler: I dw/dt = tau - w x I w
        hx = i00 * wx + i01 * wy + i02 * wz
        hy = i10 * wx + i11 * wy + i12 * wz
        hz = i20 * wx + i21 * wy + i22 * wz
        ex, ey, ez = tx - (wy * hz - wz * hy), ty - (wz * hx - wx * hz), tz - (wx * hy - wy * hx)
        (n00, n01, n02), (n10, n11, n12), (n20, n21, n22) = self._inertia_inv_t
        return np.array([
            vx, vy, vz, ax, ay, az,
            0.5 * (-qx * wx - qy * wy - qz * wz), 0.5 * (qw * wx + qy * wz - qz * wy),
            0.5 * (qw * wy - qx * wz + qz * wx), 0.5 * (qw * wz + qx * wy - qy * wx),
            n00 * ex + n01 * ey + n02 * ez, n10 * ex + n11 * ey + n12 * ez,
            n20 * ex + n21 * ey + n22 * ez])

    def derivative_reference(self, t: float, y: np.ndarray) -> np.ndarray:
        """The derivative from the model layer's vector pieces (dynamics.derivative,
        gravity_gradient_torque, vec.cross): the check of _derivative."""
        r, v = y[state.R], y[state.V]
        rotation = quaternion.to_matrix(y[state.Q])
        rho = self.env.density(t)
        rn = vec.norm(r)
        g = -self._gm / (rn * rn * rn) * r
        if self._j2:
            g = g + np.array(gravity.j2(*r, tuple(self._axis), self._gm, self._radius))
        force_body = np.zeros(3)
        torque = np.zeros(3)
        if rho > 0.0:
            air = self._air_velocity(r, v)
            drag = -0.5 * rho * self.cd_area_m2 * vec.norm(air) * air
            force_body = rotation.T @ drag
            torque = torque + vec.cross(self._cp, force_body)
        b_body = rotation.T @ self.env.field(t)
        torque = torque + vec.cross(self._dipole + self._dipole_residual, b_body)
        torque = torque + gravity_gradient_torque(rotation.T @ r, self.inertia, self._gm)
        return derivative(y, g, force_body, torque, self.mass_kg, self.inertia, np.zeros(0),
                          rotation)

    def _after_data_step(self) -> None:
        y = self._y
        if orbit.energy(*y[state.R], *y[state.V], self._gm) < 0.0:
            rp = orbit.perigee_radius(*y[state.R], *y[state.V], self._gm)
            self._min_perigee = min(self._min_perigee, rp - self._radius)
        if (self._n_prize_fail_t is None
                and min(self._min_perigee, self._min_alt) < N_PRIZE_MIN_ALTITUDE_M):
            self._n_prize_fail_t = self._t
        if self._finished:
            return
        if self._end_time is not None:
            if self._t >= self._end_time - 1e-9:
                self._finish("duration")
        elif self.orbits_flown >= self._orbits_target:
            self._event("orbits", orbits=self.orbits_flown)
            self._finish("orbits")

    def _finish(self, outcome: str) -> None:
        self._finished, self._outcome = True, outcome

    def _diverged(self, why: str) -> None:
        self._event("diverged", reason=why, rate_deg_s=self._rate_deg_s())
        self._finish("diverged")

    def _event(self, name: str, **detail: float) -> Event:
        ev = Event(name, self._t, detail)
        self.events.append(ev)
        return ev

    # ---- read-outs ----------------------------------------------------------------------
    @property
    def orbits_flown(self) -> float:
        return self._swept / (2.0 * math.pi)

    @property
    def detumble_time_s(self) -> float | None:
        return self._detumble_t

    def pointing_error_deg(self) -> float:
        """The camera axis (+Y) against the nadir, deg."""
        y = self._y
        return _angle_deg(quaternion.to_matrix(y[state.Q])[:, 1], -y[state.R])

    def field_body(self) -> np.ndarray:
        """The true field in body axes now (tesla)."""
        self._env_now()
        return self._field_body(self._t, self._y)

    def elements(self) -> orbit.Elements:
        y = self._y
        return orbit.elements(tuple(y[state.R]), tuple(y[state.V]), tuple(self._axis),
                              self._gm, self._radius)

    def _rate_deg_s(self) -> float:
        return math.degrees(vec.norm(self._y[state.W]))

    def _alt(self) -> float:
        return vec.norm(self._y[state.R]) - self._radius

    def _air_velocity(self, r: np.ndarray, v: np.ndarray) -> np.ndarray:
        return v - self._w_earth * vec.cross(self._axis, r)

    def state_row(self) -> dict[str, float]:
        y = self._y
        r_vec, v_vec = y[state.R], y[state.V]
        r = vec.norm(r_vec)
        lat, lon = frames.latitude_longitude(self._orient, r_vec, self._t)
        el = self.elements()
        qv, w = y[state.Q], y[state.W]
        self._env_now()
        b = self._field_body(self._t, y)
        est = self._estimate if self._estimate is not None else np.full(3, math.nan)
        cam = quaternion.to_matrix(qv)[:, 1]
        row = {"t": self._t, "x": r_vec[0], "y": r_vec[1], "z": r_vec[2],
               "vx": v_vec[0], "vy": v_vec[1], "vz": v_vec[2], "altitude": r - self._radius,
               "speed": vec.norm(v_vec), "mass": self.mass_kg, "lat": lat, "lon": lon,
               "perigee_alt": el.perigee_altitude_m, "apogee_alt": el.apogee_altitude_m,
               "qw": qv[0], "qx": qv[1], "qy": qv[2], "qz": qv[3],
               "wx": w[0], "wy": w[1], "wz": w[2], "rate_deg_s": self._rate_deg_s(),
               "pointing_error_deg": self.pointing_error_deg(),
               "bx_body": b[0], "by_body": b[1], "bz_body": b[2],
               "coil_x": self._duty[0], "coil_z": self._duty[1],
               "Ut": est[0], "Vt": est[1], "Wt": est[2],
               "estimate_error_deg": (_angle_deg(est, cam) if np.all(np.isfinite(est))
                                      else math.nan),
               "orbits": self.orbits_flown, "density": self.env.density(self._t)}
        return {k: float(v) for k, v in row.items()}

    def pointing_stats(self) -> dict[str, float] | None:
        if not self._pointing:
            return None
        a = np.asarray(self._pointing)
        dt_s = float(np.median(self._pointing_dt))
        return {"max": float(a.max()), "rms": float(np.sqrt(np.mean(a * a))),
                "p99": float(np.percentile(a, 99.0)),
                "longest_under_s": longest_run_below(a, self.settings.pointing_deg, dt_s),
                "threshold_deg": self.settings.pointing_deg,
                "required_hold_s": self.settings.pointing_hold_s,
                "samples": int(a.size), "since_t_s": self._detumble_t}

    def n_prize(self) -> dict:
        """The N-Prize from the flown orbits: nine orbits, no part below 99.99 km."""
        flown = self.orbits_flown
        low = min(self._min_perigee, self._min_alt)
        enough = flown >= 9.0 - 1e-9
        ok = enough and low >= N_PRIZE_MIN_ALTITUDE_M
        if ok:
            reason = f"{flown:.2f} orbits flown, the perigee never below 99.99 km"
        elif low < N_PRIZE_MIN_ALTITUDE_M:
            reason = (f"the perigee fell below 99.99 km at T = {self._n_prize_fail_t:.0f} s, "
                      f"after {self._orbits_at_fail():.2f} orbits")
        else:
            reason = f"only {flown:.2f} orbits flown (9 needed)"
        return {"ok": ok, "reason": reason, "orbits_flown": flown,
                "min_perigee_km": self._min_perigee / 1e3, "min_altitude_km": self._min_alt / 1e3,
                "rule": "at least 9 orbits, no part of any below 99.99 km (from the flown orbits)"}

    def _orbits_at_fail(self) -> float:
        if self._n_prize_fail_t is None or self.initial_period_s <= 0:
            return self.orbits_flown
        return min(self.orbits_flown, self._n_prize_fail_t / self.initial_period_s)

    def summary(self) -> dict:
        from .lifetime import predict_lifetime_days
        el = self.elements()
        flown = max(self._t, 1e-12)
        try:
            lifetime = (0.0 if self._outcome == "reentry" else
                        predict_lifetime_days(self, el))
        except Exception as e:          # a prediction must never cost the summary
            lifetime = None
            self._counts["lifetime_error"] = 1
            _ = e
        return {
            "outcome": self._outcome or "running",
            "mission": self.mission.name, "frame": self.mission.frame,
            "model": "satellite", "start": self.start_source,
            "t_end_s": self._t, "steps": self._step_index, "physics_dt_s": self._h,
            "events": [e.as_dict() for e in self.events],
            "orbit": el.as_dict() if el.closed else None,
            "orbits_flown": self.orbits_flown,
            "min_perigee_km": self._min_perigee / 1e3,
            "min_altitude_km": self._min_alt / 1e3,
            "lifetime_days": lifetime,       # null: beyond a century (or no prediction)
            "lifetime_beyond_days": (lifetime_cap() if lifetime == math.inf else None),
            "n_prize": self.n_prize(),
            "detumble_time_s": self._detumble_t,
            "detumble_orbits": (self._detumble_t / self.initial_period_s
                                if self._detumble_t is not None else None),
            "pointing_error_deg": self.pointing_stats(),
            "coil_duty": [float(d) / flown for d in self._duty_abs_time],
            "magnetometer": self._mag is not None,
            "inertia_kg_m2": self.inertia.tolist(),
            "cd_area_m2": self.cd_area_m2, "mass_kg": self.mass_kg,
            "field_batches": self.env.batches,
            "attitude_substeps": self._substeps,
            "max_rate_deg_s": self._max_rate,
            "counts": dict(self._counts),
        }


def lifetime_cap() -> float:
    from .lifetime import MAX_DAYS
    return MAX_DAYS


def fly(mission: Mission, law=None, end_time: float | None = None,
        settings: SatelliteSettings | None = None, start: StartState | None = None
        ) -> SatellitePlant:
    """Fly the satellite in-process with no link: `law(sample, t) -> duty`
    is called once per physics step (default: the coils off)."""
    sim = SatellitePlant(mission, end_time, settings, start)
    for _ in range(10 ** 9):
        if sim.finished:
            break
        sample = sim.sense()
        if law is not None:
            sim.set_duty(law(sample, sim.t))
        sim.advance()
    return sim


class StartError(ValueError):
    """A launch run the satellite cannot start from; the message says why."""


def start_from_run(run_dir, mission: Mission) -> tuple[Mission, StartState]:
    """The final state of a launch run (out/RUN: summary.json and the last
    row of states.csv) as the satellite's start, and the mission with its
    INIT's date and time moved to that instant (T = 0 of the satellite run).
    The simulator frame is inertial, so the position and velocity carry
    over as they are; the launch run must have flown in the same frame."""
    import dataclasses
    import json
    import pathlib

    from .. import reports
    run = pathlib.Path(run_dir)
    summary_path, states_path = run / "summary.json", run / "states.csv"
    if not summary_path.is_file() or not states_path.is_file():
        raise StartError(f"--from {run}: not a run folder (no summary.json and states.csv)")
    try:
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise StartError(f"--from {run}: summary.json cannot be read: {e}") from None
    frame = summary.get("frame")
    if frame is not None and frame != mission.frame:
        raise StartError(f"--from {run}: the launch run flew in the {frame!r} frame, the "
                         f"satellite mission in {mission.frame!r}")
    try:
        cols = reports.read_states(states_path)
    except Exception as e:
        raise StartError(f"--from {run}: states.csv cannot be read: {e}") from None
    need = ("t", "x", "y", "z", "vx", "vy", "vz")
    missing = [k for k in need if k not in cols or not len(cols[k])]
    if missing:
        raise StartError(f"--from {run}: states.csv has no {', '.join(missing)} column")
    row = {k: float(cols[k][-1]) for k in need}
    if not all(math.isfinite(v) for v in row.values()):
        raise StartError(f"--from {run}: the last state row is not finite")
    init_text = summary.get("init")
    if not isinstance(init_text, str):
        raise StartError(f"--from {run}: summary.json has no INIT")
    try:
        launch_init = protocol.parse_init(init_text)
    except protocol.ProtocolError as e:
        raise StartError(f"--from {run}: its INIT does not parse: {e}") from None
    epoch = launch_init.launch + dt.timedelta(seconds=row["t"])
    epoch = epoch.replace(microsecond=0)          # INIT carries whole seconds
    init = dataclasses.replace(mission.init, launch=epoch)
    r = np.array([row["x"], row["y"], row["z"]])
    v = np.array([row["vx"], row["vy"], row["vz"]])
    el = orbit.elements(tuple(r), tuple(v), tuple(frames.planet_orientation(
        mission.frame, epoch).axis), mission.gm, C.EARTH_RADIUS)
    if not el.closed:
        raise StartError(f"--from {run}: the launch run did not end in a closed orbit "
                         f"(outcome {summary.get('outcome')!r})")
    return dataclasses.replace(mission, init=init), StartState(r, v, f"launch run {run.name}")

"""The rigid launcher: the 6-DOF composition with the 3-DOF simulator's API.

The runner's DATA loop is the same as for `simulator.Simulator`:
`data()` -> the black box -> `apply(ctrl)` -> `step()`. Where a link can
feed the box's sensors and read its outputs (docs/physical-loop.md), the
runner replaces `step()` by one exchange per physics step:

    sim.apply(ctrl)
    while True:
        readback = link.plant_step(sim.next_physics_dt, sim.sense())
        sim.actuate(readback)
        if sim.advance():          # True at the next DATA time (or the end)
            break

(with `actuation_lags()` true, the runner may call advance() before it has
the readback and actuate(readback, at=the step's start) after: the same
numbers, while the box runs the step.)

Each `advance()` follows 42's SimStep order: the environment at the truth,
the actuators (servo valves from the last readback), forces and torques
(engine, nozzles, aerodynamics, each about the current centre of mass),
then one RK4 step of the whole state. Events (ignition, lift-off, burnout,
separation, apogee, insertion, ground contact) are found at physics-step
granularity, their times interpolated inside the step.

CTRL's St, Nt and Rt are honoured as the 3-DOF simulator does; its Ut, Vt,
Wt are the box's attitude *estimate*, logged against the truth, never flown.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import constants as C
from .. import frames, guidance, orbit, protocol
from ..mission import Mission
from ..models import atmosphere, pointmass, vehicle
from ..signals import ActuatorReadback, SensorSample
from ..simulator import Event, Jettison, MissionCommands
from . import quaternion, rigidbody, state, vec
from .config import RigidSettings, default_settings
from .effectors import aero, engine, nozzles
from .effectors.servo import Servo
from .massprops import MassProperties, Solid, axial_solid, mass_properties
from .sensors.itg3200 import Itg3200
from .sensors.lis331hh import Lis331hh

_MAX_SEGMENTS = 4           # per physics step: burnout, lift-off, the rest
_EPS_T = 1e-9
_EYE3 = np.eye(3)
_EYE3.flags.writeable = False


@dataclass(frozen=True)
class _Linear:
    """Mass properties that are linear in one grain's mass: the fixed solids'
    mass, first moment and tensor about the origin, and the grain's per kg."""
    mass: float
    first: np.ndarray
    about_origin: np.ndarray
    grain_first: np.ndarray
    grain_about_origin: np.ndarray

    def at(self, grain_kg: float) -> MassProperties:
        m = self.mass + grain_kg
        first = self.first + grain_kg * self.grain_first
        com = first / m
        about_origin = self.about_origin + grain_kg * self.grain_about_origin
        inertia = about_origin - m * (float(com @ com) * _EYE3 - com[:, None] * com[None, :])
        return MassProperties(m, com, inertia)


def _about_origin(solids: list[Solid]) -> tuple[float, np.ndarray, np.ndarray]:
    if not solids:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    p = mass_properties(solids)
    c = p.centre_of_mass
    return p.mass, p.mass * c, p.inertia + p.mass * (float(c @ c) * np.eye(3) - np.outer(c, c))


def stack_solids(settings: RigidSettings, veh: vehicle.Vehicle, active: int
                 ) -> tuple[list[Solid], Solid | None]:
    """The solids of the stack whose lowest stage is `active` (later stages
    full), and the active stage's full grain (None once all are spent)."""
    fixed: list[Solid] = []
    grain = None
    for i in range(active, len(veh.stages)):
        g, s = settings.stages[i], veh.stages[i]
        base = settings.stage_base(i)
        if s.dry_kg > 0:
            fixed.append(axial_solid(f"stage {i + 1} structure", "tube", s.dry_kg,
                                     base + g.length_m / 2.0, radius=g.diameter_m / 2.0,
                                     length=g.length_m))
        if s.propellant_kg > 0:
            solid = axial_solid(f"stage {i + 1} grain", "cylinder", s.propellant_kg,
                                base + g.length_m / 2.0, radius=g.grain_diameter_m / 2.0,
                                length=g.grain_length_m)
            if i == active:
                grain = solid
            else:
                fixed.append(solid)
    top = veh.payload_kg + veh.extra_kg
    if top > 0:
        p = settings.payload
        fixed.append(axial_solid("payload", "cylinder", top,
                                 settings.stage_base(len(veh.stages)) + p.length_m / 2.0,
                                 radius=p.diameter_m / 2.0, length=p.length_m))
    return fixed, grain


def linear_mass_properties(settings: RigidSettings, veh: vehicle.Vehicle, active: int) -> _Linear:
    fixed, grain = stack_solids(settings, veh, active)
    m, first, about = _about_origin(fixed)
    if grain is not None:
        gm, gfirst, gabout = _about_origin([grain])
        return _Linear(m, first, about, gfirst / gm, gabout / gm)
    return _Linear(m, first, about, np.zeros(3), np.zeros((3, 3)))


def _angle_deg(a, b) -> float:
    """The angle between two 3-vectors (in floats: it runs every physics step)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    c = (a0 * b0 + a1 * b1 + a2 * b2) / (math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
                                         * math.sqrt(b0 * b0 + b1 * b1 + b2 * b2))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def step_response(trace: list[tuple[float, float]], target_deg: float,
                  band: float = 0.1) -> dict[str, float | None] | None:
    """Overshoot, settling time and steady-state error of an angle's step
    response from 0 to target_deg: overshoot past the target (deg and as a
    fraction of the step); settling, the last time the angle was outside
    +-band x the step around the target (None: it never settled); the
    steady-state error, the mean |angle - target| over the last quarter."""
    if len(trace) < 4 or not target_deg:
        return None
    t = np.array([p[0] for p in trace])
    a = np.array([p[1] for p in trace])
    peak = float(np.max(a))
    outside = np.nonzero(np.abs(a - target_deg) > band * abs(target_deg))[0]
    settled = None if outside.size and outside[-1] == len(a) - 1 else (
        float(t[outside[-1] + 1]) if outside.size else float(t[0]))
    tail = a[len(a) * 3 // 4:]
    return {"target_deg": float(target_deg), "peak_deg": peak,
            "overshoot_deg": max(0.0, peak - target_deg),
            "overshoot_fraction": max(0.0, peak - target_deg) / abs(target_deg),
            "settling_band_deg": band * abs(target_deg), "settling_time_s": settled,
            "steady_state_error_deg": float(np.mean(np.abs(tail - target_deg))),
            "rise_time_s": float(t[np.argmax(a >= 0.9 * target_deg)]) if peak >= 0.9 * target_deg
            else None}


def _stats(values: list[float]) -> dict[str, float] | None:
    if not values:
        return None
    a = np.asarray(values)
    return {"max": float(a.max()), "rms": float(np.sqrt(np.mean(a * a))),
            "p99": float(np.percentile(a, 99.0))}


class RigidLauncher(MissionCommands):
    """See the module docstring. `settings` defaults to the mission's
    [rigid] table, or to a geometry sized from the mission's stages;
    `rng` to a generator seeded with the settings' seed."""

    def __init__(self, mission: Mission, end_time: float | None = None,
                 settings: RigidSettings | None = None,
                 rng: np.random.Generator | None = None) -> None:
        if end_time is not None and not end_time > 0:
            raise ValueError(f"end_time must be > 0 s, got {end_time}")
        self.mission = mission
        self.events: list[Event] = []
        self._init = mission.init
        self._veh = mission.vehicle
        if settings is None:
            settings = getattr(mission, "rigid", None) or default_settings(self._veh)
        if len(settings.stages) != len(self._veh.stages):
            raise ValueError(f"rigid settings for {len(settings.stages)} stages, "
                             f"the mission has {len(self._veh.stages)}")
        self.settings = settings
        self._rng = rng if rng is not None else np.random.default_rng(settings.seed)
        self._dt = float(self._init.time_step)
        self._h = float(settings.physics_dt_s)
        self._end_time = end_time
        self._limit = end_time if end_time is not None else mission.time_limit_s
        self._gm, self._radius = mission.gm, C.EARTH_RADIUS
        self._gm_dyn = self._gm if mission.gravity else 0.0
        self._orient = frames.planet_orientation(mission.frame, self._init.launch)
        self._axis = np.asarray(self._orient.axis, float)
        self._axis_tuple = tuple(self._axis.tolist())
        self._w_earth = self._orient.rotation_rate
        air_table = self._air_table(mission)
        self._air = air_table.lookup
        self._program = guidance.PitchProgram.from_init(self._init)
        # Stages and command.
        self._n_stages = len(self._veh.stages)
        self._active = 0
        self._stage_state = "ready" if self._n_stages else "spent"
        self._ignition_t = 0.0
        self._sep_due = math.inf
        self._rt = 0.0
        self._st: float | None = None
        self._aborted = False
        self._linear = linear_mass_properties(settings, self._veh, 0)
        self._stage_bases = [settings.stage_base(i) for i in range(self._n_stages)]
        self._aero_now = self._aero_spec()
        self._tilts = [tuple(math.radians(a) for a in g.misalignment_deg) for g in settings.stages]
        self._counts = {"bad_attitude": 0, "bad_throttle": 0, "late_stage_request": 0}
        # Actuators and sensors.
        self._servos = [Servo(settings.servo) for _ in range(nozzles.N_NOZZLES)]
        self._openings = np.zeros(nozzles.N_NOZZLES)          # the valves now
        self._step_openings = np.zeros(nozzles.N_NOZZLES)     # their mean over the physics step
        self._any_open = False                                # any of them above 0
        self._open_time = np.zeros(nozzles.N_NOZZLES)
        self._gas_kg = 0.0
        # The equations of motion, compiled (sim/rigidbody.c): the planet and
        # the air once, the stack at each separation, the command per step.
        self._body = rigidbody.Body(self._n_stages)
        self._body.set_planet(self._gm_dyn, self._radius, self._w_earth, self._axis,
                              C.EARTH_J2 if mission.j2 and mission.gravity else 0.0,
                              pointmass.Atmosphere(air_table))
        self._stack_to_body()
        self._gyro = Itg3200(settings.gyro, self._rng)
        self._accel = Lis331hh(settings.accel, self._rng)
        # The truth.
        self._place_on_pad()
        self._step_index = 0
        self._t = 0.0
        self._finished = False
        self._outcome: str | None = None
        self._inserted = False
        self._lifted = not self._on_pad
        self._max = {"altitude_m": self._alt(), "speed_m_s": self._speed(), "q_pa": 0.0}
        self._first_apogee: Event | None = None
        self.jettisoned: list[Jettison] = []      # each separated stage, as it left (debris.py)
        self._attitude_errors: list[float] = []
        self._bench_trace: list[tuple[float, float]] = []   # (t, angle from the vertical), bench only
        self._estimate_errors: list[float] = []
        self._estimate: np.ndarray | None = None
        self._last_readback: ActuatorReadback | None = None
        # DATA's F and Te: means over the DATA step just flown, as Moon2.0
        # reports them (its recorded F is the ramp's mid-step value).
        self._impulse = 0.0
        self._burnt = 0.0
        self._step_mean: tuple[float, float] | None = None

    # ---- set-up ---------------------------------------------------------------------
    @staticmethod
    def _air_table(mission: Mission) -> atmosphere.AtmosphereTable:
        i = mission.init
        if mission.atmosphere == "none":
            return atmosphere.vacuum_table()
        if mission.atmosphere == "standard":
            return atmosphere.standard_only_table()
        return atmosphere.build_table(i.launch, i.lat_deg, i.lon_deg, mission.weather)

    def _place_on_pad(self) -> None:
        i = self._init
        r = np.asarray(frames.site_position(self._orient, i.lat_deg, i.lon_deg, i.alt_m,
                                            self._radius), float)
        v = np.asarray(frames.corotation_velocity(self._orient, r), float)
        up = r / vec.norm(r)
        east = np.asarray(guidance.local_east(tuple(up), tuple(self._axis)))
        north = vec.cross(up, east)
        h = math.radians(i.heading_deg)
        along = math.cos(h) * north + math.sin(h) * east
        extra = i.speed - self._w_earth * self._radius * math.cos(math.radians(i.lat_deg))
        if abs(extra) > 1e-6:
            v = v + extra * along            # a moving balloon or carrier, as the 3-DOF does
        x_b, z_b = along, up
        rotation = np.column_stack([x_b, vec.cross(z_b, x_b), z_b])
        q = quaternion.from_matrix(rotation)
        w_body = rotation.T @ (self._w_earth * self._axis)     # turning with the planet
        bench = self.settings.bench
        if bench is not None:        # on the pivot, turned off the pad attitude, not turning
            turn = quaternion.about_axis(np.eye(3)[bench.axis], math.radians(bench.initial_deg))
            q = quaternion.multiply(q, turn)
            w_body = np.zeros(3)
        props = [s.propellant_kg for s in self._veh.stages]
        self._y = state.make(r, v, q, w_body, props)
        self._pad_r0, self._pad_q0 = r.copy(), q.copy()
        self._body.hold_from(r, q)
        self._on_pad = self.mission.held_on_pad

    # ---- the 3-DOF simulator's API ------------------------------------------------------
    @property
    def physics_dt(self) -> float:
        return self._h

    @property
    def mass_properties(self) -> MassProperties:
        """Mass, centre of mass and inertia of the stack now (body axes)."""
        return self._linear.at(max(0.0, self._propellant()))

    @property
    def attitude(self) -> np.ndarray:
        """R (body -> simulator) now: column 2 is z_b."""
        return self._rotation()

    @property
    def body_rates(self) -> np.ndarray:
        return self._y[state.W].copy()

    @property
    def reference_direction(self) -> np.ndarray:
        """The pitch program's direction now (simulator frame)."""
        return self._reference_direction()

    @property
    def next_physics_dt(self) -> float:
        """The length of the next advance(): physics_dt, or less to land on
        the next DATA time."""
        target = (self._step_index + 1) * self._dt
        return max(0.0, min(self._h, target - self._t))

    def data(self) -> protocol.Data:
        y = self._y
        r_vec, v_vec = y[state.R], y[state.V]
        r = float(vec.norm(r_vec))
        alt = r - self._radius
        air = self._air_velocity(r_vec, v_vec)
        m, mt, mf = self._masses()
        f, te = self._data_thrust_flow(alt)
        return protocol.Data(
            self._t, m, mt, mf, f, te, self._gm_dyn / (r * r),
            r, -r_vec[0], -r_vec[1], -r_vec[2], alt, alt,
            float(vec.norm(v_vec)), v_vec[0], v_vec[1], v_vec[2],
            float(vec.norm(air)), air[0], air[1], air[2])

    def apply(self, ctrl: protocol.Ctrl) -> None:
        """The command for the coming DATA step: St, Nt, Rt as the 3-DOF
        simulator honours them; Ut, Vt, Wt logged as the box's estimate."""
        self._apply_phase(ctrl.St)
        self._apply_stage_request(ctrl.Nt)
        self._apply_throttle(ctrl.Rt)
        self._log_estimate(ctrl.Ut, ctrl.Vt, ctrl.Wt)

    def step(self) -> None:
        """Advance physics steps to the next DATA time (the actuators as
        last read back)."""
        for _ in range(int(math.ceil(self._dt / self._h)) + 2):
            if self.advance():
                return

    # ---- the physics-step API -----------------------------------------------------------
    def sense(self) -> SensorSample:
        """What the board's gyro and accelerometer show for the coming
        physics step (their own axes), from the truth now."""
        rates = self._gyro.read(self._t, self._y[state.W])
        accel = self._accel       # the specific force only when the part samples (50 Hz)
        force = (accel.read(self._t, self._specific_force_body()) if accel.due(self._t)
                 else accel.held)
        return SensorSample(tuple(rates.tolist()), tuple(force.tolist()),
                            self.settings.temperature_c)

    def sensors(self) -> SensorSample:
        """The runner's DATA-rate hook (runner.SimulatorLike): the same as
        sense(), for links that take one sample per DATA."""
        return self.sense()

    def actuate(self, readback: ActuatorReadback | None, at: float | None = None) -> None:
        """What the board drove: the servo pulses command the valves from now
        (or from `at`, the start of a step already advanced over, when
        actuation_lags() said that step could not feel them)."""
        self._last_readback = readback
        if readback is None or readback.valve_us is None:
            return
        t = self._t if at is None else at
        for servo, pulse in zip(self._servos, readback.valve_us):
            servo.command(t, float(pulse))

    def actuation_lags(self) -> bool:
        """Whether the next advance() is the same whatever actuate() is given
        now: every servo's dead time is longer than the step, so the runner
        may advance first and actuate after, while the box runs the step."""
        return all(s.lags(self.next_physics_dt) for s in self._servos)

    def advance(self) -> bool:
        """One physics step (cut at the next DATA time). True when it
        reached a DATA time or the run finished."""
        if self._finished:
            return True
        h = self.next_physics_dt
        if h > _EPS_T:
            self._physics_step(h)
        target = (self._step_index + 1) * self._dt
        if self._finished:
            self._step_index += 1
            self._after_data_step()
            return True
        if self._t >= target - _EPS_T * max(1.0, target):
            self._t = target
            self._step_index += 1
            self._after_data_step()
            return True
        return False

    def state_row(self) -> dict[str, float]:
        y = self._y
        r_vec, v_vec = y[state.R], y[state.V]
        r = float(vec.norm(r_vec))
        alt = r - self._radius
        air = self._air_velocity(r_vec, v_vec)
        rho, p = self._air(alt)
        lat, lon = self._lat_lon()
        z_b = self._rotation()[:, 2]
        ref = self._reference_direction()
        up = r_vec / r
        est = self._estimate if self._estimate is not None else np.full(3, math.nan)
        row = {"t": self._t, "x": r_vec[0], "y": r_vec[1], "z": r_vec[2],
               "vx": v_vec[0], "vy": v_vec[1], "vz": v_vec[2], "altitude": alt,
               "speed": float(vec.norm(v_vec)), "airspeed": float(vec.norm(air)),
               "mass": self._masses()[0], "thrust": self._engine_output(self._t, p).thrust_n,
               "stage": float(min(self._active + 1, self._n_stages)),
               "propellant": self._propellant(), "St": self._st if self._st is not None else math.nan,
               "Rt": self._rt, "Ut": est[0], "Vt": est[1], "Wt": est[2],
               "lat": lat, "lon": lon, "q": 0.5 * rho * float(air @ air),
               "perigee_alt": orbit.perigee_radius(*r_vec, *v_vec, self._gm) - self._radius}
        qv, w = y[state.Q], y[state.W]
        row.update({"qw": qv[0], "qx": qv[1], "qy": qv[2], "qz": qv[3],
                    "pitch_deg": _angle_deg(z_b, up), "wx": w[0], "wy": w[1], "wz": w[2],
                    "ref_x": ref[0], "ref_y": ref[1], "ref_z": ref[2],
                    "attitude_error_deg": _angle_deg(z_b, ref),
                    "estimate_error_deg": (_angle_deg(est, z_b) if np.all(np.isfinite(est))
                                           else math.nan)})
        for k, opening in enumerate(self._openings):
            row[f"valve{k}"] = float(opening)
        return {k: float(v) for k, v in row.items()}

    def summary(self) -> dict:
        el = self.elements()
        in_orbit = el.closed and el.perigee_altitude_m >= self.mission.orbit_min_perigee_m
        first_apogee = self._first_apogee.detail["altitude_m"] if self._first_apogee else None
        flown = max(self._t, 1e-12)
        return {
            "outcome": self._outcome or "running",
            "mission": self.mission.name,
            "frame": self.mission.frame,
            "model": "rigid-6dof",
            "t_end_s": self._t,
            "steps": self._step_index,
            "physics_dt_s": self._h,
            "events": [e.as_dict() for e in self.events],
            "apogee_m": first_apogee,
            "max_altitude_m": self._max["altitude_m"],
            "max_speed_m_s": self._max["speed_m_s"],
            "max_q_pa": self._max["q_pa"],
            "final": {"altitude_m": self._alt(), "speed_m_s": self._speed(),
                      "mass_kg": self._masses()[0],
                      "stage": min(self._active + 1, self._n_stages),
                      "stages_spent": self._active},
            "orbit": el.as_dict() if in_orbit else None,
            "n_prize": orbit.n_prize_verdict(el if in_orbit else None),
            "counts": dict(self._counts),
            "attitude_error_deg": _stats(self._attitude_errors),
            "estimate_error_deg": _stats(self._estimate_errors),
            "valve_duty": [float(v) / flown for v in self._open_time],
            "gas_used_kg": self._gas_kg,
            "bench": (step_response(self._bench_trace, self._init.start_angle_deg)
                      if self.settings.bench is not None else None),
        }

    def elements(self) -> orbit.Elements:
        y = self._y
        return orbit.elements(tuple(y[state.R]), tuple(y[state.V]), tuple(self._axis),
                              self._gm, self._radius)

    # ---- commands ------------------------------------------------------------------------
    def _jettison_early(self) -> None:
        self._separate(self._t, early=True)

    def _apply_throttle(self, rt: float) -> None:
        if not rt == rt:
            self._counts["bad_throttle"] += 1
            rt = 0.0
        rt = min(1.0, max(0.0, rt))
        if self._stage_state == "burning" and self._propellant() > 0.0:
            if self._rt > 0.0 and rt == 0.0:
                self._event("cutoff", stage=self._active + 1, propellant_kg=self._propellant())
            elif self._rt == 0.0 and rt > 0.0 and not self._aborted:
                self._event("restart", stage=self._active + 1)
        self._rt = rt

    def _log_estimate(self, u: float, v: float, w: float) -> None:
        e = np.array([u, v, w], float)
        n = float(vec.norm(e)) if np.all(np.isfinite(e)) else math.nan
        if not 1e-12 < n < math.inf:
            self._counts["bad_attitude"] += 1
            return
        self._estimate = e / n
        if self._lifted:
            self._estimate_errors.append(_angle_deg(self._estimate, self._rotation()[:, 2]))

    # ---- one physics step ----------------------------------------------------------------
    def _physics_step(self, h: float) -> None:
        t0 = self._t
        self._valves_over(t0, h)
        t_end = t0 + h
        for _ in range(_MAX_SEGMENTS):
            if self._finished or self._t >= t_end - _EPS_T:
                break
            self._maybe_ignite(self._t)
            self._segment(self._t, t_end)
        self._t = t_end if not self._finished else self._t
        if self.settings.bench is not None:
            self._hold_on_bench()
        if self._lifted and not self._finished:
            qw, qx, qy, qz = self._y[state.Q].tolist()       # z_b: R's third column
            z_b = (2.0 * (qx * qz + qw * qy), 2.0 * (qy * qz - qw * qx),
                   1.0 - 2.0 * (qx * qx + qy * qy))
            self._attitude_errors.append(_angle_deg(z_b, self._reference_tuple()))

    def _hold_on_bench(self) -> None:
        """The pivot's reactions: the body stays where the pivot is (turning
        with the planet) and turns only about the bench axis (the other
        rates are removed; the planet's own 7e-5 rad/s with them)."""
        y, axis = self._y, self.settings.bench.axis
        y[0:6] = self._body.held(self._t)[0:6]
        w = y[state.W]
        y[state.W] = np.where(np.arange(3) == axis, w, 0.0)

    def _valves_over(self, t0: float, h: float) -> None:
        """Servo positions over the step: their mean is what the nozzles see."""
        after = [s.advance(t0, h) for s in self._servos]
        if not self._any_open and not any(after) and not self._openings.any():
            return              # closed and staying closed: nothing moves, nothing flows
        after = np.array(after)
        self._step_openings = 0.5 * (self._openings + after)      # exact for a ramp
        self._any_open = bool(np.any(self._step_openings > 0.0))
        self._openings = after
        self._open_time += self._step_openings * h
        if self.settings.nozzles is not None:
            flow = self.settings.nozzles.gas.flow(self._feed_pa())
            self._gas_kg += float(self._step_openings.sum()) * h * flow

    def _segment(self, t0: float, t_end: float) -> None:
        """Integrate from t0 towards t_end, stopping at burnout or lift-off."""
        t1 = t_end
        burnout = False
        burning = self._burning()
        if burning:
            flow = self._engine_output(t0, self._pressure()).flow_kg_s
            prop = self._propellant()
            if flow > 0.0 and t0 + prop / flow < t1 - _EPS_T:
                t1, burnout = t0 + prop / flow, True
        elif self._stage_state == "coasting" and self._sep_due < t1:
            t1 = max(t0, self._sep_due)
        if self._on_pad:
            t_stop = self._pad_segment(t0, t1)
            burnout = burnout and t_stop >= t1      # lift-off first: burnout is later
            t1 = t_stop
        else:
            y0 = self._y
            y1 = self._rk4(t0, y0, t1 - t0)
            if self._flight_events(t0, y0, t1, y1):
                return
            self._y = y1
        if burning:
            mid = self._engine_output(0.5 * (t0 + t1), self._pressure())
            self._impulse += mid.thrust_n * (t1 - t0)
            self._burnt += mid.flow_kg_s * (t1 - t0)
        self._t = t1
        if burnout or (self._stage_state == "burning" and self._propellant() <= 1e-12):
            self._burnout(t1)
        if self._stage_state == "coasting" and self._sep_due <= t1 + _EPS_T:
            self._separate(t1, early=False)

    def _pad_segment(self, t0: float, t1: float) -> float:
        """Held on the pad until thrust exceeds weight; returns where the
        segment ends (the lift-off time, or t1)."""
        t_lo = None
        if self._burning():
            m0, m1 = self._margin(t0), self._margin(t1)
            if m0 > 0.0:
                t_lo = t0
            elif m1 > 0.0:
                t_lo = t0 + (t1 - t0) * (-m0) / (m1 - m0)
        t_stop = t1 if t_lo is None else t_lo
        if t_stop > t0:
            y1 = self._rk4(t0, self._y, t_stop - t0)
            self._y = self._pad_state(t_stop, y1[state.PROPELLANT:])
        if t_lo is not None:
            self._on_pad = False
            self._lifted = True
            self._event("liftoff", t=t_lo, mass_kg=self._masses()[0])
        return t_stop

    def _pad_state(self, t: float, propellant: np.ndarray) -> np.ndarray:
        """The held vehicle at time t: turned with the planet since T = 0."""
        return np.concatenate((self._body.held(t), propellant))

    def _margin(self, t: float) -> float:
        """Thrust less weight, on the pad."""
        r2 = float(self._y[state.R] @ self._y[state.R])
        out = self._engine_output(t, self._pressure())
        return out.thrust_n - self._masses()[0] * self._gm_dyn / r2

    # ---- forces and the state derivative (compiled: sim/rigidbody.c) ---------------------
    def _stack_to_body(self) -> None:
        """The stack now (after a separation) into the compiled body: mass
        properties linear in the active grain, engine, aerodynamics, nozzles."""
        body, lin, active = self._body, self._linear, self._active
        body.set_stack(lin.mass, lin.first, lin.about_origin, lin.grain_first,
                       lin.grain_about_origin, active)
        if active < self._n_stages:
            body.set_engine(self._veh.stages[active], self._stage_bases[active],
                            engine.thrust_direction(self._tilts[active]))
        else:
            body.set_engine(None)
        a = self._aero_now
        body.set_aero(a.cd, a.reference_area_m2, a.cn_alpha_per_rad, a.cp_station_m, a.cmq,
                      a.reference_length_m)
        n = self.settings.nozzles
        body.set_nozzles(n.geometry if n else None, n.gas if n else None, self._feed_pa())

    def _command_to_body(self) -> None:
        """The engine's state and the valves' mean openings over the step:
        the effectors the derivative sums (engine while burning and the
        grain lasts; nozzles on the stages below theirs while a valve is
        open; aerodynamics in air)."""
        n = self.settings.nozzles
        self._body.command(self._burning(), self._rt, self._ignition_t,
                           n is not None and self._active < n.stage and self._any_open,
                           self._step_openings)

    def _rk4(self, t0: float, y: np.ndarray, h: float) -> np.ndarray:
        """One RK4 step of the whole state (sim/rigidbody.c)."""
        self._command_to_body()
        return self._body.rk4(t0, y, h)

    def _aero_spec(self) -> aero.AeroSpec:
        cda = self._veh.drag_area(self._active)
        if self._active < self._n_stages:
            s = self._veh.stages[self._active]
            area, d = s.reference_area_m2, self.settings.stages[self._active].diameter_m
        else:
            area, d = self._veh.payload_reference_area_m2, self.settings.payload.diameter_m
        a = self.settings.aero
        cd = cda / area if area > 0 else 0.0
        return aero.AeroSpec(cd, area, a.cn_alpha_per_rad,
                             self.settings.top_station_m - a.cp_from_nose_m, a.cmq, d)

    def _feed_pa(self) -> float:
        return (self.settings.feed_before_separation_pa if self._active == 0
                else self.settings.feed_after_separation_pa)

    def _specific_force_body(self) -> np.ndarray:
        """Non-gravitational acceleration in body axes: on the pad the pad's
        reaction (the centripetal acceleration less gravity), in flight the
        force sum the integrator uses, over the mass."""
        y = self._y
        if self._on_pad:
            r = y[state.R]
            centripetal = self._w_earth * vec.cross(self._axis, y[state.V])
            g = -self._gm_dyn / float(vec.norm(r)) ** 3 * r
            return self._rotation().T @ (centripetal - g)
        self._command_to_body()
        return np.array(self._body.specific_force(self._t, y))

    # ---- engine and stages ---------------------------------------------------------------
    def _engine_output(self, t: float, pressure: float) -> engine.EngineOutput:
        if not self._burning():
            return engine.EngineOutput(0.0, 0.0)
        return engine.thrust(self._veh.stages[self._active], t - self._ignition_t, self._rt,
                             pressure)

    def _data_thrust_flow(self, alt: float) -> tuple[float, float]:
        """(F, Te) for DATA: the means over the last DATA step while the
        engine burnt in it; before ignition Te is the full-thrust flow."""
        if self._active >= self._n_stages:
            return 0.0, 0.0
        if self._stage_state == "ready":
            return 0.0, self._veh.stages[self._active].mass_flow
        if self._step_mean is not None:
            return self._step_mean
        out = self._engine_output(self._t, self._air(alt)[1])
        return out.thrust_n, out.flow_kg_s

    def _burning(self) -> bool:
        return (self._stage_state == "burning" and self._rt > 0.0 and not self._aborted
                and self._propellant() > 0.0)

    def _maybe_ignite(self, t: float) -> None:
        if (self._stage_state == "ready" and self._active < self._n_stages
                and self._rt > 0.0 and not self._aborted):
            self._stage_state = "burning"
            self._ignition_t = t
            self._event("ignition", t=t, stage=self._active + 1)
            if self._propellant() <= 0.0:
                self._burnout(t)

    def _burnout(self, t: float) -> None:
        stage = self._veh.stages[self._active]
        self._y[state.PROPELLANT + self._active] = 0.0
        self._stage_state = "coasting"
        self._sep_due = t + stage.delay_s
        self._event("burnout", t=t, stage=self._active + 1, **self._flight_detail())

    def _separate(self, t: float, early: bool) -> None:
        # the stage leaves with the stack's state, as the 3-DOF simulator's
        # does: debris.py flies it down (the same Jettison, the same fall)
        y = self._y
        self.jettisoned.append(Jettison(self._active + 1, t,
                                        tuple(float(c) for c in y[state.R]),
                                        tuple(float(c) for c in y[state.V])))
        detail = {"stage": self._active + 1, **self._flight_detail()}
        if early:
            detail.update(early=True, propellant_left_kg=self._propellant())
        self._event("separation", t=t, **detail)
        if self._active < self._n_stages:
            self._y[state.PROPELLANT + self._active] = 0.0
        self._active += 1
        self._sep_due = math.inf
        self._stage_state = "ready" if self._active < self._n_stages else "spent"
        self._linear = linear_mass_properties(self.settings, self._veh, self._active)
        self._aero_now = self._aero_spec()
        self._stack_to_body()

    def _propellant(self) -> float:
        if self._active >= self._n_stages:
            return 0.0
        return float(self._y[state.PROPELLANT + self._active])

    def _masses(self) -> tuple[float, float, float]:
        return vehicle.masses(self._veh, self._active, max(0.0, self._propellant()))

    # ---- events inside a physics step ----------------------------------------------------
    def _flight_events(self, t0: float, y0: np.ndarray, t1: float, y1: np.ndarray) -> bool:
        """Apogee, insertion and ground contact in [t0, t1], times
        interpolated. True when the vehicle hit the ground (the state is
        then at contact)."""
        x0, y0_, z0, vx0, vy0, vz0 = s0_ = y0[0:6].tolist()      # floats: every physics step
        x1, y1_, z1, vx1, vy1, vz1 = s1_ = y1[0:6].tolist()
        alt0 = math.sqrt(x0 * x0 + y0_ * y0_ + z0 * z0) - self._radius
        alt1 = math.sqrt(x1 * x1 + y1_ * y1_ + z1 * z1) - self._radius
        if alt1 < 0.0:
            f = alt0 / (alt0 - alt1) if alt0 > alt1 else 1.0
            yc = state.normalised(y0 + f * (y1 - y0))
            self._y = yc
            self._t = t0 + f * (t1 - t0)
            self._ground_contact()
            return True
        s0 = x0 * vx0 + y0_ * vy0 + z0 * vz0
        s1 = x1 * vx1 + y1_ * vy1 + z1 * vz1
        # On the bench the pivot puts the body back after every step: the
        # radial speed within a step is the nozzles' push, not a flight.
        if s0 > 0.0 >= s1 and self.settings.bench is None:
            f = s0 / (s0 - s1)
            ta = t0 + f * (t1 - t0)
            ev = self._event("apogee", t=ta, altitude_m=_hermite_radius(y0, y1, t1 - t0, f) - self._radius)
            if self._first_apogee is None:
                self._first_apogee = ev
        if self._burning() and not self._inserted and self.mission.gravity:
            floor = self.mission.orbit_min_perigee_m + self._radius
            g1 = orbit.perigee_radius(*s1_, self._gm) - floor
            if g1 >= 0.0 and orbit.energy(*s1_, self._gm) < 0.0:
                g0 = orbit.perigee_radius(*s0_, self._gm) - floor
                f = 0.0 if g0 >= 0.0 else (-g0) / (g1 - g0)
                yi = y0 + f * (y1 - y0)
                self._inserted = True
                el = orbit.elements(tuple(yi[state.R]), tuple(yi[state.V]), tuple(self._axis),
                                    self._gm, self._radius)
                self._event("insertion", t=t0 + f * (t1 - t0), stage=self._active + 1,
                            perigee_altitude_m=el.perigee_altitude_m,
                            apogee_altitude_m=el.apogee_altitude_m)
        return False

    def _ground_contact(self) -> None:
        speed = float(vec.norm(self._air_velocity(self._y[state.R], self._y[state.V])))
        landed = speed <= self.mission.landing_speed_m_s
        self._event("landed" if landed else "crashed", speed_m_s=speed)
        self._finish("landed" if landed else "crashed")

    # ---- after each DATA step --------------------------------------------------------------
    def _after_data_step(self) -> None:
        if self.settings.bench is not None:
            up = self._y[state.R] / float(vec.norm(self._y[state.R]))
            self._bench_trace.append((self._t, _angle_deg(self._rotation()[:, 2], up)))
        self._step_mean = (self._impulse / self._dt, self._burnt / self._dt)
        self._impulse = self._burnt = 0.0
        alt, speed = self._alt(), self._speed()
        mx = self._max
        mx["altitude_m"] = max(mx["altitude_m"], alt)
        mx["speed_m_s"] = max(mx["speed_m_s"], speed)
        if alt < atmosphere.STANDARD_TOP_M:
            rho, _ = self._air(alt)
            air = self._air_velocity(self._y[state.R], self._y[state.V])
            mx["q_pa"] = max(mx["q_pa"], 0.5 * rho * float(air @ air))
        self._check_end()

    def _in_orbit(self) -> bool:
        if not self.mission.gravity:
            return False
        r, v = self._y[state.R], self._y[state.V]
        return (orbit.energy(*r, *v, self._gm) < 0.0 and orbit.perigee_radius(*r, *v, self._gm)
                >= self._radius + self.mission.orbit_min_perigee_m)

    def _finish(self, outcome: str) -> None:
        self._finished = True
        self._outcome = outcome

    # ---- helpers ---------------------------------------------------------------------------

    def _flight_detail(self) -> dict[str, float]:
        r, v = self._y[state.R], self._y[state.V]
        return {"altitude_m": self._alt(), "speed_m_s": self._speed(),
                "perigee_altitude_m": orbit.perigee_radius(*r, *v, self._gm) - self._radius}

    def _rotation(self) -> np.ndarray:
        return quaternion.to_matrix(self._y[state.Q])

    def _alt(self) -> float:
        return float(vec.norm(self._y[state.R])) - self._radius

    def _pressure(self) -> float:
        return self._air(self._alt())[1]

    def _speed(self) -> float:
        return float(vec.norm(self._y[state.V]))

    def _air_velocity(self, r: np.ndarray, v: np.ndarray) -> np.ndarray:
        return v - self._w_earth * vec.cross(self._axis, r)

    def _reference_direction(self) -> np.ndarray:
        """The pitch program's direction (guidance.py) at the current place."""
        return np.asarray(self._reference_tuple())

    def _reference_tuple(self) -> tuple[float, float, float]:
        x, y, z = self._y[state.R].tolist()
        r = math.sqrt(x * x + y * y + z * z)
        angle = self._program.angle_deg(r - self._radius)
        return guidance.thrust_direction((x / r, y / r, z / r), self._init.heading_deg, angle,
                                         self._axis_tuple)

    def _lat_lon(self) -> tuple[float, float]:
        fixed = self._orient.fixed_to_frame_at(self._t).T @ self._y[state.R]
        return (math.degrees(math.atan2(fixed[2], math.hypot(fixed[0], fixed[1]))),
                math.degrees(math.atan2(fixed[1], fixed[0])))


def _radial_speed(y: np.ndarray) -> float:
    return float(y[state.R] @ y[state.V])


def _hermite_radius(y0: np.ndarray, y1: np.ndarray, h: float, f: float) -> float:
    """|r| at the fraction f of a step, cubic Hermite on |r| and its rate."""
    r0, r1 = float(vec.norm(y0[state.R])), float(vec.norm(y1[state.R]))
    d0, d1 = _radial_speed(y0) / r0 * h, _radial_speed(y1) / r1 * h
    f2, f3 = f * f, f * f * f
    return ((2 * f3 - 3 * f2 + 1) * r0 + (f3 - 2 * f2 + f) * d0
            + (-2 * f3 + 3 * f2) * r1 + (f3 - f2) * d1)


def fly(mission: Mission, end_time: float | None = None, box=None, stop=None,
        max_steps: int | None = None, settings: RigidSettings | None = None) -> RigidLauncher:
    """Fly the rigid launcher in-process with no link (no sensors read, the
    valves closed): `box` maps each DATA to a CTRL (default: the Python
    guidance law). Returns the launcher."""
    sim = RigidLauncher(mission, end_time, settings)
    if box is None:
        box = guidance.Guidance(mission.init).command
    limit = max_steps if max_steps is not None else int(1e9)
    for _ in range(limit):
        if sim.finished or (stop is not None and stop(sim)):
            break
        sim.apply(box(sim.data()))
        sim.step()
    return sim

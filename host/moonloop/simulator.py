"""The launch and orbit simulator: a point mass in the inertial simulator
frame, stepped at INIT's TimeStep by RK4, producing Moon2.0's DATA and
honouring the black box's CTRL (St, Nt, Rt and the attitude vector).

One step of the runner's loop: `data()` -> the black box -> `apply(ctrl)`
-> `step()`. A step is cut into segments at every discontinuity inside it
(liftoff, burnout, separation, thrust-curve points), each integrated by one
RK4 step, so these happen at their exact times; apogee, orbit insertion and
ground contact are located inside the segment by bisection on a re-integrated
RK4 sub-step. The equations of motion and the RK4 step are compiled C
(sim/pointmass.c through models/pointmass.py), and so is a steady step (one
with nothing inside it), DATA's fields and the attitude command
(sim/flight.c, the same code the in-process campaign's flight loop runs:
fly_law); the segments and events of the other steps, the stages and the
commands are here. See docs/models.md for the models and their validation.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from . import constants as C
from . import frames, orbit, protocol
from .mission import Mission
from .models import atmosphere, pointmass, vehicle
from .transports.base import SensorSample

PHASES = {-2: "Crashed", -1: "Landed", 0: "Aborted", 1: "Launch", 2: "TakeOff",
          3: "Transfer", 4: "Landing", 5: "Revert", 6: "Satellite", 7: "StandBy"}
OUTCOMES = ("orbit", "landed", "crashed", "duration", "time-limit", "no-liftoff")

# | |u| - 1 | beyond which a CTRL's vector is not a direction: ten times what
# six printed decimals can be off by, far beyond float32 rounding (1e-7).
# Applied by the compiled step (sim/flight.c, PM_ATTITUDE_TOLERANCE).
ATTITUDE_TOLERANCE = 1e-4
_BISECTIONS = 48                 # halves a 0.05 s segment to ~2e-16 s
_MAX_SEGMENTS = 64               # per step: a bound, never reached in practice


@dataclass(frozen=True)
class Event:
    name: str
    t: float
    detail: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"name": self.name, "t": self.t, **self.detail}


@dataclass(frozen=True)
class Jettison:
    """A stage as it separated: 1-based stage number, time (s since launch)
    and the inertial state it shares with the stack at that instant."""
    stage: int
    t: float
    position_m: tuple[float, float, float]
    velocity_m_s: tuple[float, float, float]


@dataclass(frozen=True)
class LawRun:
    """What Simulator.fly_law did: `reason` (models/pointmass.FLY_*), the
    steps whose DATA the law answered (`flown`), of them those whose vector
    was not unit within float32 rounding, the last CTRL's numbers (St, Nt,
    Rt, Ut, Vt, Wt) and the T of its DATA. FLY_CTRL: that CTRL changes St,
    Nt or Rt and is not applied yet (the caller applies it, then steps);
    FLY_STEP: it is applied, the step is not taken (the caller steps);
    FLY_LAW: the law refused the last DATA (not counted in flown)."""
    reason: int
    flown: int
    not_unit: int
    ctrl: tuple[float, float, float, float, float, float] | None
    t: float


class MissionCommands:
    """How both vehicle models honour CTRL's St and Nt, and record events:
    a change of St is an event, St = 0 aborts for good, an Nt ahead of the
    active stage jettisons early, one behind it is counted. A class using it
    keeps _init, _st, _aborted, _active, _n_stages, _counts, _t, _finished,
    _outcome and events, and says how to jettison now (_jettison_early)."""

    def _jettison_early(self) -> None:
        raise NotImplementedError

    # ---- the runner's read-outs (runner.SimulatorLike) ---------------------------
    @property
    def init(self) -> protocol.Init:
        return self._init

    @property
    def t(self) -> float:
        return self._t

    @property
    def finished(self) -> bool:
        return self._finished

    @property
    def outcome(self) -> str | None:
        return self._outcome

    def _apply_phase(self, st: float) -> None:
        if st != self._st and st == st:
            label = PHASES.get(int(st), "unknown") if math.isfinite(st) else "unknown"
            self._event("phase", St=st, phase=label)
            self._st = st
        if st == 0 and not self._aborted:
            self._aborted = True
            self._event("abort", stage=self._active + 1)

    def _apply_stage_request(self, nt: float) -> None:
        if not math.isfinite(nt):
            return
        wanted = int(round(nt)) - 1           # 0-based stage the box wants active
        if wanted < self._active < self._n_stages:
            self._counts["late_stage_request"] += 1   # e.g. the step after a jettison
        while self._active < min(wanted, self._n_stages):
            self._jettison_early()

    def _event(self, name: str, t: float | None = None, **detail) -> Event:
        ev = Event(name, self._t if t is None else t, detail)
        self.events.append(ev)
        return ev

    def _check_end(self) -> None:
        """After a step: in orbit once the last stage is spent (unless the
        run has a set length), never off the pad, or out of time. Needs
        _end_time, _on_pad, _limit, _in_orbit(), elements() and _finish()."""
        if self._finished:
            return
        spent = self._active >= self._n_stages
        if self._end_time is None and spent and self._in_orbit():
            self._event("orbit", **{k: v for k, v in self.elements().as_dict().items()
                                    if k in ("perigee_altitude_m", "apogee_altitude_m",
                                             "period_s", "inclination_deg")})
            self._finish("orbit")
        elif self._on_pad and spent:
            self._finish("no-liftoff")
        elif self._t >= self._limit - 1e-9:
            self._finish("duration" if self._end_time is not None else "time-limit")


class Simulator(MissionCommands):
    """See the module docstring. `end_time` (s) makes the run last that long
    (unless the vehicle hits the ground), going on in orbit; without it a run
    ends at ground contact, in orbit once the last stage is spent, or at the
    mission's time limit."""

    def __init__(self, mission: Mission, end_time: float | None = None) -> None:
        if end_time is not None and not end_time > 0:
            raise ValueError(f"end_time must be > 0 s, got {end_time}")
        self.mission = mission
        self.events: list[Event] = []
        self._init = mission.init
        self._veh: vehicle.Vehicle = mission.vehicle
        self._dt = float(self._init.time_step)
        self._end_time = end_time
        self._limit = end_time if end_time is not None else mission.time_limit_s
        self._gm, self._radius = mission.gm, C.EARTH_RADIUS
        self._gravity = mission.gravity
        self._gm_dyn = self._gm if mission.gravity else 0.0    # what the dynamics feel
        self._orient = frames.planet_orientation(mission.frame, self._init.launch)
        self._axis = tuple(float(a) for a in self._orient.axis)
        self._w = self._orient.rotation_rate
        self._fixed_rows = [tuple(float(v) for v in row) for row in self._orient.fixed_to_frame.T]
        if mission.atmosphere == "none":
            self._atm = atmosphere.vacuum_table()
        elif mission.atmosphere == "standard":
            self._atm = atmosphere.standard_only_table()
        else:
            self._atm = atmosphere.build_table(self._init.launch, self._init.lat_deg,
                                               self._init.lon_deg, mission.weather)
        self._atm_top = self._atm.top_m
        self._air = self._atm.lookup          # (density, pressure) at an altitude
        # The equations of motion, compiled (sim/pointmass.c).
        self._integrator = pointmass.Segment(self._atm, self._gm_dyn, self._radius, self._w,
                                             self._axis, bool(mission.j2 and self._gravity))
        self._place_on_pad()
        # Stages and command.
        self._n_stages = len(self._veh.stages)
        self._active = 0
        self._prop = self._veh.stages[0].propellant_kg if self._n_stages else 0.0
        self._stage_state = "ready"          # ready | burning | coasting
        self._ignition_t = 0.0
        self._sep_due = math.inf
        self._rt = 0.0
        self._st: float | None = None
        self._aborted = False
        self._u = self._up()
        self._u_prev = self._u
        self._masses_key: tuple[int, float] | None = None
        self._masses_now = (0.0, 0.0, 0.0)
        self._counts = {"bad_attitude": 0, "bad_throttle": 0, "late_stage_request": 0}
        # Run state.
        self._step_index = 0
        self._t = 0.0
        self._finished = False
        self._outcome: str | None = None
        self._inserted = False
        self._max = {"altitude_m": self._alt(), "speed_m_s": self._speed(), "q_pa": 0.0}
        self._first_apogee: Event | None = None
        self.jettisoned: list[Jettison] = []      # each separated stage, as it left
        # The steady step and the flight loop, compiled (sim/flight.c): every
        # step that has no event inside it is flown there, whatever the link.
        self._flight = pointmass.FlightState(self._integrator)
        f = self._flight.c
        f.dt, f.gm, f.limit = self._dt, self._gm, self._limit
        f.floor_r = self._radius + mission.orbit_min_perigee_m
        f.standard_top_m = atmosphere.STANDARD_TOP_M
        f.gravity, f.has_end_time = bool(self._gravity), end_time is not None
        f.n_stages = self._n_stages

    # ---- set-up --------------------------------------------------------------------
    def _place_on_pad(self) -> None:
        i = self._init
        r = frames.site_position(self._orient, i.lat_deg, i.lon_deg, i.alt_m, self._radius)
        v = frames.corotation_velocity(self._orient, r)
        extra = i.speed - self._w * self._radius * math.cos(math.radians(i.lat_deg))
        if abs(extra) > 1e-6:
            # INIT's Speed beyond the planet's own (w R cos Lat): a ground
            # speed along the launch heading (a moving balloon or carrier).
            try:
                east, north = frames.east_north(r / float(sum(r * r)) ** 0.5, self._orient.axis)
                h = math.radians(i.heading_deg)
                v = v + extra * (math.cos(h) * north + math.sin(h) * east)
            except ValueError:
                pass                      # at a pole: no heading to move along
        self._x, self._y, self._z = (float(c) for c in r)
        self._vx, self._vy, self._vz = (float(c) for c in v)
        self._on_pad = self.mission.held_on_pad

    def start_from(self, t: float, position_m: tuple[float, float, float],
                   velocity_m_s: tuple[float, float, float]) -> None:
        """Put the vehicle at an inertial state at time t (s since launch),
        free of the pad: a jettisoned stage flown on from its separation
        (debris.py). Steps then go on from t on the same time grid."""
        if not (math.isfinite(t) and t >= 0.0):
            raise ValueError(f"start time must be >= 0 s, got {t}")
        self._x, self._y, self._z = (float(c) for c in position_m)
        self._vx, self._vy, self._vz = (float(c) for c in velocity_m_s)
        self._t = float(t)
        self._step_index = int(math.floor(t / self._dt + 1e-9))
        self._on_pad = False
        self._u = self._u_prev = self._up()
        self._max = {"altitude_m": self._alt(), "speed_m_s": self._speed(), "q_pa": 0.0}

    # ---- the API the runner uses ---------------------------------------------------
    def data(self) -> protocol.Data:
        """DATA now: its fields by the compiled loop's own code
        (pm_flight_data), with F and Te, the step-mean thrust and flow."""
        fl = self._flight
        self._load()
        fl.data(fl.c, fl.fields)
        v = fl.unpack(fl.fields, 21)
        v[4] = self._reported_thrust(self._air(v[11])[1])
        v[5] = self._te_now()
        return protocol.Data(*v)

    def apply(self, ctrl: protocol.Ctrl) -> None:
        """The command for the coming step."""
        self._apply_phase(ctrl.St)
        self._apply_stage_request(ctrl.Nt)
        self._apply_throttle(ctrl.Rt)
        self._apply_attitude(ctrl.Ut, ctrl.Vt, ctrl.Wt)

    def step(self) -> None:
        """Advance by TimeStep (or less, to the instant of ground contact):
        the compiled steady step (sim/flight.c) when nothing happens inside
        the step, else the segments and events below."""
        if self._finished:
            return
        fl = self._flight
        self._load()
        if fl.step(fl.c, fl.end):
            self._store()
            if fl.end[0]:
                self._check_end()
            return
        target = (self._step_index + 1) * self._dt
        for _ in range(_MAX_SEGMENTS):
            if self._finished or self._t >= target - 1e-12 * max(1.0, target):
                break
            self._segment(target)
        self._step_index += 1
        if not self._finished:
            self._t = target
        self._after_step()

    def sensors(self) -> SensorSample:
        """What body-fixed gyros and accelerometers would read: the body's z
        axis is the commanded thrust direction (perfect attitude control),
        x = normalize(axis x z); specific force = non-gravitational
        acceleration (thrust, drag, the pad's reaction)."""
        zb = self._u
        xb = _unit(_cross(self._axis, zb)) or _unit(_cross((1.0, 0.0, 0.0), zb)) or (0.0, 1.0, 0.0)
        yb = _cross(zb, xb)
        f = self._specific_force()
        rate = _scale(_cross(self._u_prev, self._u), 1.0 / self._dt)
        return SensorSample(rates_rad_s=(_dot(rate, xb), _dot(rate, yb), _dot(rate, zb)),
                            specific_force_m_s2=(_dot(f, xb), _dot(f, yb), _dot(f, zb)))

    def state_row(self) -> dict[str, float]:
        x, y, z, vx, vy, vz = self._x, self._y, self._z, self._vx, self._vy, self._vz
        r = math.sqrt(x * x + y * y + z * z)
        alt = r - self._radius
        ax, ay, az = self._air_velocity()
        air2 = ax * ax + ay * ay + az * az
        rho, p = self._air(alt)
        lat, lon = self._lat_lon()
        u = self._u
        return {"t": self._t, "x": x, "y": y, "z": z, "vx": vx, "vy": vy, "vz": vz,
                "altitude": alt, "speed": math.sqrt(vx * vx + vy * vy + vz * vz),
                "airspeed": math.sqrt(air2), "mass": self._mass(), "thrust": self._thrust_at_pressure(p),
                "stage": float(min(self._active + 1, self._n_stages)),
                "propellant": self._prop, "St": self._st if self._st is not None else math.nan,
                "Rt": self._rt, "Ut": u[0], "Vt": u[1], "Wt": u[2],
                "lat": lat, "lon": lon, "q": 0.5 * rho * air2,
                "perigee_alt": orbit.perigee_radius(x, y, z, vx, vy, vz, self._gm) - self._radius}

    def summary(self) -> dict:
        el = self.elements()
        in_orbit = el.closed and el.perigee_altitude_m >= self.mission.orbit_min_perigee_m
        first_apogee = self._first_apogee.detail["altitude_m"] if self._first_apogee else None
        return {
            "outcome": self._outcome or "running",
            "mission": self.mission.name,
            "frame": self.mission.frame,
            "t_end_s": self._t,
            "steps": self._step_index,
            "events": [e.as_dict() for e in self.events],
            "apogee_m": first_apogee,
            "max_altitude_m": self._max["altitude_m"],
            "max_speed_m_s": self._max["speed_m_s"],
            "max_q_pa": self._max["q_pa"],
            "final": {"altitude_m": self._alt(), "speed_m_s": self._speed(),
                      "mass_kg": self._mass(),
                      "stage": min(self._active + 1, self._n_stages),
                      "stages_spent": self._active},
            "orbit": el.as_dict() if in_orbit else None,
            "n_prize": orbit.n_prize_verdict(el if in_orbit else None),
            "counts": dict(self._counts),
        }

    def elements(self) -> orbit.Elements:
        """Osculating elements of the current state."""
        return orbit.elements((self._x, self._y, self._z), (self._vx, self._vy, self._vz),
                              self._axis, self._gm, self._radius)

    # ---- commands --------------------------------------------------------------
    def _jettison_early(self) -> None:
        self._separate(early=True)

    def _apply_throttle(self, rt: float) -> None:
        if not rt == rt:
            self._counts["bad_throttle"] += 1
            rt = 0.0
        rt = min(1.0, max(0.0, rt))
        if self._stage_state == "burning" and self._prop > 0.0:
            if self._rt > 0.0 and rt == 0.0:
                self._event("cutoff", stage=self._active + 1, propellant_kg=self._prop)
            elif self._rt == 0.0 and rt > 0.0 and not self._aborted:
                self._event("restart", stage=self._active + 1)
        self._rt = rt

    def _apply_attitude(self, u: float, v: float, w: float) -> None:
        """A unit vector (within ATTITUDE_TOLERANCE) is flown, renormalised;
        anything else keeps the last valid direction and is counted."""
        fl = self._flight
        f = fl.c
        f.u[0], f.u[1], f.u[2] = self._u
        f.bad_attitude = 0
        fl.attitude(f, u, v, w)            # the compiled loop's own (sim/flight.c)
        self._u_prev = self._u
        if f.bad_attitude:
            self._counts["bad_attitude"] += 1
            return
        self._u = (f.u[0], f.u[1], f.u[2])

    # ---- integration -----------------------------------------------------------
    def _segment(self, target: float) -> None:
        t0 = self._t
        self._maybe_ignite(t0)
        burning = self._burning()
        t1, boundary = target, None
        if burning:
            t_bo = self._burnout_time(t0)
            if t_bo <= t1:
                t1, boundary = t_bo, "burnout"
            stage = self._veh.stages[self._active]
            if not stage.curve.is_constant:
                for bp in stage.curve.breakpoints:
                    tb = self._ignition_t + bp
                    if t0 + 1e-12 < tb < t1:
                        t1, boundary = tb, None
                        break
        elif self._stage_state == "coasting" and self._sep_due <= t1:
            t1, boundary = max(t0, self._sep_due), "separation"
        if self._on_pad:
            if self._pad_segment(t0, t1, burning):
                return                      # lifted off at self._t: fly the rest
        else:
            rk4, _ = self._dynamics(t0, burning)
            s0 = (self._x, self._y, self._z, self._vx, self._vy, self._vz)
            s1 = rk4(t0, s0, t1 - t0)
            if self._flight_events(rk4, t0, s0, t1, s1, burning):
                return                      # ground contact ended the run
            self._x, self._y, self._z, self._vx, self._vy, self._vz = s1
        self._consume(t0, t1, burning, boundary == "burnout")
        self._t = t1
        if boundary == "burnout":
            self._burnout(t1)
        if self._stage_state == "coasting" and self._sep_due <= t1 + 1e-12:
            self._separate(early=False)

    def _burning(self) -> bool:
        return (self._stage_state == "burning" and self._rt > 0.0 and not self._aborted
                and self._prop > 0.0)

    def _maybe_ignite(self, t: float) -> None:
        if (self._stage_state == "ready" and self._active < self._n_stages
                and self._rt > 0.0 and not self._aborted):
            self._stage_state = "burning"
            self._ignition_t = t
            self._event("ignition", stage=self._active + 1)
            if self._prop <= 0.0:             # a stage with no propellant burns out at once
                self._burnout(t)

    def _burnout_time(self, t0: float) -> float:
        stage = self._veh.stages[self._active]
        flow = self._rt * stage.mass_flow
        if not flow > 0.0:                      # a stage with no thrust never burns out
            return math.inf
        curve = stage.curve
        if curve.is_constant:
            return t0 + self._prop / flow
        tau0 = t0 - self._ignition_t
        return self._ignition_t + curve.time_of_integral(curve.integral(tau0) + self._prop / flow)

    def _consumed(self, t0: float, t1: float) -> float:
        stage = self._veh.stages[self._active]
        curve = stage.curve
        if curve.is_constant:
            q = t1 - t0
        else:
            q = curve.integral(t1 - self._ignition_t) - curve.integral(t0 - self._ignition_t)
        return self._rt * stage.mass_flow * q

    def _consume(self, t0: float, t1: float, burning: bool, burnout: bool) -> None:
        if not burning:
            return
        self._prop = 0.0 if burnout else max(0.0, self._prop - self._consumed(t0, t1))

    def _burnout(self, t: float) -> None:
        stage = self._veh.stages[self._active]
        self._prop = 0.0
        self._stage_state = "coasting"
        self._sep_due = t + stage.delay_s
        self._event("burnout", stage=self._active + 1, **self._flight_detail())

    def _separate(self, early: bool) -> None:
        # the stage leaves with the stack's state: debris.py flies it down
        self.jettisoned.append(Jettison(self._active + 1, self._t,
                                        (self._x, self._y, self._z),
                                        (self._vx, self._vy, self._vz)))
        detail = {"stage": self._active + 1, **self._flight_detail()}
        if early:
            detail.update(early=True, propellant_left_kg=self._prop)
        self._event("separation", **detail)
        self._active += 1
        self._sep_due = math.inf
        if self._active < self._n_stages:
            self._prop = self._veh.stages[self._active].propellant_kg
            self._stage_state = "ready"
        else:
            self._prop = 0.0
            self._stage_state = "spent"

    def _dynamics(self, t0: float, burning: bool):
        """The segment's integrator set up from t0 (compiled C,
        models/pointmass.py): its RK4 step rk4(t0, s, h) and its mass
        function mass_at(t)."""
        seg = self._integrator
        cda = self._veh.drag_area(self._active)
        if burning:
            stage = self._veh.stages[self._active]
            rt = self._rt
            kp, loss = stage.pressure_terms(rt)
            seg.set(cda, t0, self._mass(), True, flow=rt * stage.mass_flow,
                    thrust=rt * stage.thrust_n, kp=kp, loss=loss, u=self._u,
                    curve=stage.curve, t_ign=self._ignition_t)
        else:
            seg.set(cda, t0, self._mass(), False)
        return seg.rk4, seg.mass_at

    # ---- the pad ---------------------------------------------------------------
    def _pad_segment(self, t0: float, t1: float, burning: bool) -> bool:
        """Held on the pad (turning with the planet) until thrust exceeds
        weight. True when the vehicle lifted off at self._t (< t1)."""
        if burning:
            _, mass_at = self._dynamics(t0, burning)

            def margin(t: float) -> float:      # thrust - weight
                return self._thrust_at(t) - mass_at(t) * self._gm_dyn / self._r2()
            if margin(t0) > 0.0:
                self._liftoff(t0)
                return True
            if margin(t1) > 0.0:
                lo, hi = t0, t1
                for _ in range(_BISECTIONS):
                    mid = 0.5 * (lo + hi)
                    lo, hi = (lo, mid) if margin(mid) > 0.0 else (mid, hi)
                self._turn_with_planet(hi - t0)
                self._consume(t0, hi, True, False)
                self._t = hi
                self._liftoff(hi)
                return True
        self._turn_with_planet(t1 - t0)
        return False

    def _thrust_at(self, t: float) -> float:
        stage = self._veh.stages[self._active]
        factor = stage.curve.factor(t - self._ignition_t)
        _, p = self._air(self._alt())
        return stage.net_thrust(factor, self._rt, p)

    def _turn_with_planet(self, dt: float) -> None:
        """Rodrigues rotation of the position about the spin axis."""
        kx, ky, kz = self._axis
        x, y, z = self._x, self._y, self._z
        a = self._w * dt
        c, s = math.cos(a), math.sin(a)
        kr = kx * x + ky * y + kz * z
        cx, cy, cz = ky * z - kz * y, kz * x - kx * z, kx * y - ky * x
        self._x = x * c + cx * s + kx * kr * (1.0 - c)
        self._y = y * c + cy * s + ky * kr * (1.0 - c)
        self._z = z * c + cz * s + kz * kr * (1.0 - c)
        w = self._w
        x, y, z = self._x, self._y, self._z
        self._vx, self._vy, self._vz = w * (ky * z - kz * y), w * (kz * x - kx * z), w * (kx * y - ky * x)

    def _liftoff(self, t: float) -> None:
        self._on_pad = False
        self._event("liftoff", t=t, mass_kg=self._mass())

    # ---- events inside a flight segment -----------------------------------------------
    def _flight_events(self, rk4, t0: float, s0: tuple, t1: float, s1: tuple, burning: bool) -> bool:
        """Locate apogee, insertion and ground contact in [t0, t1]. True when
        the vehicle hit the ground (the state is then at contact)."""
        def at(t: float) -> tuple:
            return rk4(t0, s0, t - t0) if t > t0 else s0

        r1 = math.sqrt(s1[0] * s1[0] + s1[1] * s1[1] + s1[2] * s1[2])
        if r1 - self._radius < 0.0:
            tc = _bisect(lambda t: _radius_of(at(t)) - self._radius, t0, t1)
            sc = at(tc)
            self._x, self._y, self._z, self._vx, self._vy, self._vz = sc
            self._consume(t0, tc, burning, False)
            self._t = tc
            self._ground_contact()
            return True
        if _radial_speed(s0) > 0.0 >= _radial_speed(s1):
            ta = _bisect(lambda t: _radial_speed(at(t)), t0, t1)
            sa = at(ta)
            ev = self._event("apogee", t=ta, altitude_m=_radius_of(sa) - self._radius)
            if self._first_apogee is None:
                self._first_apogee = ev
        if burning and not self._inserted and self._gravity:
            floor = self.mission.orbit_min_perigee_m + self._radius
            g1 = orbit.perigee_radius(*s1, self._gm) - floor
            if g1 >= 0.0 and orbit.energy(*s1, self._gm) < 0.0:
                g0 = orbit.perigee_radius(*s0, self._gm) - floor
                ti = t0 if g0 >= 0.0 else _bisect(
                    lambda t: orbit.perigee_radius(*at(t), self._gm) - floor, t0, t1)
                si = at(ti)
                self._inserted = True
                el = orbit.elements(si[:3], si[3:], self._axis, self._gm, self._radius)
                self._event("insertion", t=ti, stage=self._active + 1,
                            perigee_altitude_m=el.perigee_altitude_m,
                            apogee_altitude_m=el.apogee_altitude_m)
        return False

    def _ground_contact(self) -> None:
        ax, ay, az = self._air_velocity()
        speed = math.sqrt(ax * ax + ay * ay + az * az)
        landed = speed <= self.mission.landing_speed_m_s
        self._event("landed" if landed else "crashed", speed_m_s=speed)
        self._finish("landed" if landed else "crashed")

    # ---- after each step ------------------------------------------------------------
    def _after_step(self) -> None:
        """The run's maxima (max q below the standard atmosphere's top, far
        above it), by the compiled step's own code, then the end check."""
        fl = self._flight
        self._load()
        fl.after(fl.c)
        f = fl.c
        mx = self._max
        mx["altitude_m"], mx["speed_m_s"], mx["q_pa"] = f.max_alt, f.max_speed, f.max_q
        self._check_end()

    # ---- the compiled step's state (sim/flight.h) --------------------------------------
    def _load(self) -> None:
        """This simulator's state into its pm_flight (lossless: doubles)."""
        f = self._flight.c
        s = f.s
        s[0], s[1], s[2], s[3], s[4], s[5] = (self._x, self._y, self._z,
                                              self._vx, self._vy, self._vz)
        f.t, f.step_index, f.prop = self._t, self._step_index, self._prop
        mx = self._max
        f.max_alt, f.max_speed, f.max_q = mx["altitude_m"], mx["speed_m_s"], mx["q_pa"]
        f.on_pad, f.finished, f.inserted, f.aborted = (self._on_pad, self._finished,
                                                       self._inserted, self._aborted)
        f.active, f.stage_state = self._active, pointmass.STAGE_STATES[self._stage_state]
        f.t_ign, f.sep_due = self._ignition_t, self._sep_due
        st = self._st
        f.has_st = st is not None
        f.st = st if st is not None else 0.0
        u, p = self._u, self._u_prev
        f.u[0], f.u[1], f.u[2] = u
        f.u_prev[0], f.u_prev[1], f.u_prev[2] = p
        rt = self._rt
        f.rt = rt
        key = (self._active, rt)
        fl = self._flight
        if key != fl.stage_key:
            fl.stage_key = key
            self._load_stage(rt)

    def _load_stage(self, rt: float) -> None:
        """What stays the same while the stage and the throttle do."""
        f, veh, active = self._flight.c, self._veh, self._active
        f.cda = veh.drag_area(active)
        upper = veh.upper_mass(active)
        if active < self._n_stages:
            stage = veh.stages[active]
            f.mass_base, f.mt, f.mf = upper + stage.dry_kg, upper + stage.wet_kg, upper + stage.dry_kg
            f.full_flow, f.full_thrust = stage.mass_flow, stage.thrust_n
            f.kp, f.loss = stage.pressure_terms(rt)
            curve = stage.curve
            f.curve = (self._integrator._null if curve.is_constant
                       else self._integrator._curve(curve).c)
        else:
            f.mass_base = f.mt = f.mf = upper
            f.full_flow = f.full_thrust = f.kp = f.loss = 0.0
            f.curve = self._integrator._null

    def _store(self) -> None:
        """What a compiled step changes, back from pm_flight."""
        f = self._flight.c
        s = f.s
        self._x, self._y, self._z, self._vx, self._vy, self._vz = s[0], s[1], s[2], s[3], s[4], s[5]
        self._t, self._step_index, self._prop = f.t, f.step_index, f.prop
        mx = self._max
        mx["altitude_m"], mx["speed_m_s"], mx["q_pa"] = f.max_alt, f.max_speed, f.max_q

    def fly_law(self, law: Any, n: int) -> LawRun:
        """Up to n whole steps with a compiled law called directly on DATA's
        fields (pointmass.FlightState.fly, sim/flight.c), back here at the
        first step that needs this class: see LawRun. `law` is a pm_law_fn
        (FlightState.law of the in-process firmware's inproc_law_step)."""
        fl = self._flight
        if self._finished:
            return LawRun(pointmass.FLY_FINISHED, 0, 0, None, self._t)
        self._load()
        f = fl.c
        f.bad_attitude = f.not_unit = 0
        reason, flown = fl.fly(law, n)
        self._store()
        u, p = f.u, f.u_prev
        self._u, self._u_prev = (u[0], u[1], u[2]), (p[0], p[1], p[2])
        if f.bad_attitude:
            self._counts["bad_attitude"] += int(f.bad_attitude)
        c = f.ctrl
        ctrl = (c[0], c[1], c[2], c[3], c[4], c[5]) if flown else None
        if reason == pointmass.FLY_END:
            self._check_end()
        return LawRun(reason, flown, int(f.not_unit), ctrl, f.law_t)

    def _in_orbit(self) -> bool:
        if not self._gravity:
            return False
        s = (self._x, self._y, self._z, self._vx, self._vy, self._vz)
        return (orbit.energy(*s, self._gm) < 0.0 and orbit.perigee_radius(*s, self._gm)
                >= self._radius + self.mission.orbit_min_perigee_m)

    def _finish(self, outcome: str) -> None:
        self._finished = True
        self._outcome = outcome

    # ---- helpers ----------------------------------------------------------------

    def _flight_detail(self) -> dict[str, float]:
        s = (self._x, self._y, self._z, self._vx, self._vy, self._vz)
        return {"altitude_m": self._alt(), "speed_m_s": self._speed(),
                "perigee_altitude_m": orbit.perigee_radius(*s, self._gm) - self._radius}

    def _r2(self) -> float:
        return self._x * self._x + self._y * self._y + self._z * self._z

    def _alt(self) -> float:
        return math.sqrt(self._r2()) - self._radius

    def _speed(self) -> float:
        return math.sqrt(self._vx * self._vx + self._vy * self._vy + self._vz * self._vz)

    def _up(self) -> tuple[float, float, float]:
        return _unit((self._x, self._y, self._z)) or (0.0, 0.0, 1.0)

    def _air_velocity(self) -> tuple[float, float, float]:
        kx, ky, kz = self._axis
        x, y, z, w = self._x, self._y, self._z, self._w
        return (self._vx - w * (ky * z - kz * y), self._vy - w * (kz * x - kx * z),
                self._vz - w * (kx * y - ky * x))

    def _thrust_at_pressure(self, p: float) -> float:
        """F: the net thrust now, at ambient pressure p."""
        if not self._burning():
            return 0.0
        stage = self._veh.stages[self._active]
        curve = stage.curve
        factor = curve.factors[0] if curve.is_constant else curve.factor(self._t - self._ignition_t)
        return stage.net_thrust(factor, self._rt, p)

    def _step_mean_factor(self) -> float:
        """The flow factor averaged over the step that ended now, as Moon2.0
        reports F and Te (a linear ramp's F at T is its value at T - dt/2)."""
        curve = self._veh.stages[self._active].curve
        if curve.is_constant:
            return curve.factors[0]
        tau = self._t - self._ignition_t
        span = min(self._dt, tau)
        if not span > 0.0:
            return curve.factor(tau)
        return (curve.integral(tau) - curve.integral(tau - span)) / span

    def _reported_thrust(self, p: float) -> float:
        """DATA's F: the step-mean thrust at ambient pressure p."""
        if not self._burning():
            return 0.0
        return self._veh.stages[self._active].net_thrust(self._step_mean_factor(), self._rt, p)

    def _masses(self) -> tuple[float, float, float]:
        """(M, Mt, Mf), worked out once per change of stage or propellant."""
        key = (self._active, self._prop)
        if key != self._masses_key:
            self._masses_key = key
            self._masses_now = vehicle.masses(self._veh, self._active, self._prop)
        return self._masses_now

    def _mass(self) -> float:
        return self._masses()[0]

    def _te_now(self) -> float:
        if self._active >= self._n_stages:
            return 0.0
        stage = self._veh.stages[self._active]
        if self._stage_state == "ready":
            return stage.mass_flow          # before ignition: the full-thrust flow
        return stage.mass_flow * self._step_mean_factor()

    def _specific_force(self) -> tuple[float, float, float]:
        """Non-gravitational acceleration: on the pad the pad's reaction
        (centripetal less gravity); in flight thrust and drag over mass."""
        x, y, z = self._x, self._y, self._z
        kx, ky, kz = self._axis
        if self._on_pad:
            w2 = self._w * self._w
            kr = kx * x + ky * y + kz * z
            g = -self._gm_dyn / self._r2() ** 1.5
            return (-w2 * (x - kr * kx) - g * x, -w2 * (y - kr * ky) - g * y,
                    -w2 * (z - kr * kz) - g * z)
        m = self._mass()
        rho, p = self._air(self._alt())
        f = self._thrust_at_pressure(p) / m
        ux, uy, uz = self._u
        fx, fy, fz = f * ux, f * uy, f * uz
        cda = self._veh.drag_area(self._active)
        if rho > 0.0 and cda > 0.0:
            wx, wy, wz = self._air_velocity()
            k = -0.5 * rho * cda * math.sqrt(wx * wx + wy * wy + wz * wz) / m
            fx, fy, fz = fx + k * wx, fy + k * wy, fz + k * wz
        return fx, fy, fz

    def _lat_lon(self) -> tuple[float, float]:
        """Geocentric latitude and longitude (deg) under the vehicle."""
        (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = self._fixed_rows
        x, y, z = self._x, self._y, self._z
        fx, fy, fz = a0 * x + a1 * y + a2 * z, b0 * x + b1 * y + b2 * z, c0 * x + c1 * y + c2 * z
        ang = self._w * self._t
        c, s = math.cos(ang), math.sin(ang)
        fx, fy = c * fx + s * fy, -s * fx + c * fy
        return (math.degrees(math.atan2(fz, math.hypot(fx, fy))), math.degrees(math.atan2(fy, fx)))


# ---- small float helpers (faster than numpy on 3-vectors) -------------------------------
def _bisect(g, lo: float, hi: float) -> float:
    """A root of g in [lo, hi] where g(lo) and g(hi) differ in sign (the
    later end is returned, so the event has happened)."""
    glo = g(lo)
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        gm = g(mid)
        if (gm > 0.0) == (glo > 0.0):
            lo, glo = mid, gm
        else:
            hi = mid
    return hi


def _radius_of(s: tuple) -> float:
    return math.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2])


def _radial_speed(s: tuple) -> float:
    return s[0] * s[3] + s[1] * s[4] + s[2] * s[5]


def _unit(v) -> tuple[float, float, float] | None:
    """v normalized; None when it has no direction (zero, NaN, infinite)."""
    x, y, z = v
    n = math.sqrt(x * x + y * y + z * z)
    if not 1e-12 < n < math.inf:
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            return None
        big = max(abs(x), abs(y), abs(z))       # finite but too large to square
        if not big > 1e-12:
            return None
        x, y, z = x / big, y / big, z / big
        n = math.sqrt(x * x + y * y + z * z)
    return x / n, y / n, z / n


def _cross(a, b) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _scale(a, k: float) -> tuple[float, float, float]:
    return (a[0] * k, a[1] * k, a[2] * k)


def fly(mission: Mission, end_time: float | None = None, box=None, stop=None,
        max_steps: int | None = None) -> Simulator:
    """Fly a mission in-process, with no link: `box` maps each DATA to a CTRL
    (default: the Python reference of the firmware's guidance law); `stop`
    (a predicate on the simulator) may end the flight early; `max_steps`
    bounds it further. Returns the simulator, to read its summary or state."""
    from .guidance import Guidance
    sim = Simulator(mission, end_time)
    if box is None:
        box = Guidance(mission.init).command
    limit = max_steps if max_steps is not None else int(1e9)
    for _ in range(limit):
        if sim.finished or (stop is not None and stop(sim)):
            break
        sim.apply(box(sim.data()))
        sim.step()
    return sim

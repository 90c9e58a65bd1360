/* rigidbody.h: the 6-DOF rigid launcher's equations of motion and its RK4
 * step, compiled for the host into build/native/libmoonsim.so beside the
 * point mass (sim/pointmass.h) and called from host/moonloop/sim/launcher.py
 * through host/moonloop/sim/rigidbody.py: the one implementation the rigid
 * launcher flies (docs/physical-loop.md, docs/models.md).
 *
 * The state (host/moonloop/sim/state.py): r[3] and v[3] in the simulator
 * frame, the attitude quaternion q[4] (scalar first, body -> simulator),
 * the body rates w[3] and one propellant mass per stage, RB_STATE_FIXED +
 * n_prop doubles.
 *
 * No state of its own: an rb_body holds what stays constant over one
 * integrated segment (planet, atmosphere, the stack's mass properties as
 * linear functions of the active grain, engine, aerodynamics, nozzles and
 * the command); the host sets it when one of them changes and passes the
 * state. Double precision, no fused multiply-adds (-ffp-contract=off), the
 * sums in the order docs/models.md writes them.
 */
#ifndef RIGIDBODY_H
#define RIGIDBODY_H

#include <stdint.h>

#include "pointmass.h"

#define RB_VERSION 1
#define RB_STATE_FIXED 13      /* r, v, q, w */
#define RB_MAX_PROP 8          /* propellant slots (stages) at most */
#define RB_N_NOZZLES 4

typedef struct {
    /* Planet. */
    double gm;                 /* what the dynamics feel (0 without gravity) */
    double j2;                 /* J2 coefficient, 0: none */
    double radius;             /* planet radius (m) */
    double w_earth;            /* spin rate (rad/s) */
    double axis[3];            /* spin axis (unit) */
    const pm_atmosphere *atmosphere;   /* NULL: vacuum */
    /* Mass properties, linear in the active grain's mass g (kg): mass
     * m0 + g, first moment first + g grain_first, tensor about the body
     * origin about + g grain_about (row-major 3x3). */
    double mass, first[3], about[9], grain_first[3], grain_about[9];
    int32_t n_prop;            /* propellant slots in the state */
    int32_t active;            /* the active stage's slot, -1: none */
    /* Main engine: thrust throttle factor(t - t_ign) thrust_n (1 - kp p) - p
     * throttle engine_exit_area (>= 0) along dir at the exit station, the flow throttle
     * mass_flow factor, while burning and the grain is not empty. */
    int32_t burning;
    double throttle, thrust_n, kp, engine_exit_area, mass_flow, t_ign;
    double exit_station, dir[3];
    const pm_curve *curve;     /* the factor against time since ignition */
    /* Aerodynamics (docs/models.md, effectors/aero.py). */
    double cd, area, cn_alpha, cp_station, cmq, ref_length;
    /* Purge nozzles: each one's force opening (C_F feed A_t - p A_e) along
     * nozzle_dir[k] at nozzle_pos[k] (rows, body axes). */
    int32_t nozzles_on;
    double openings[RB_N_NOZZLES], feed_pa, cf, throat_area, exit_area;
    double nozzle_dir[RB_N_NOZZLES * 3], nozzle_pos[RB_N_NOZZLES * 3];
    /* A constant body torque besides the effectors' (the analytic tests). */
    double torque[3];
} rb_body;

/* What the derivative sums at one (t, y), for the sensors and the tests. */
typedef struct {
    double force[3];           /* every effector, body axes (N) */
    double torque[3];          /* about the centre of mass, body axes (N m) */
    double gravity[3];         /* simulator frame (m/s^2) */
    double mass, com[3], inertia[9];
    double flow;               /* the active stage's propellant flow (kg/s) */
    double density, pressure;
} rb_eval;

#define RB_API __attribute__((visibility("default")))

RB_API int rb_version(void);
/* What changes at every physics step or command: the engine's state and the
 * valves' mean openings over the step (nozzles_on: any of them open). */
RB_API void rb_command(rb_body *b, int32_t burning, double throttle, double t_ign,
                       int32_t nozzles_on, double o0, double o1, double o2, double o3);
/* Every force and torque at (t, y) into out. */
RB_API void rb_evaluate(const rb_body *b, double t, const double *y, rb_eval *out);
/* dy/dt at (t, y) into dy (RB_STATE_FIXED + n_prop doubles). */
RB_API void rb_derivative(const rb_body *b, double t, const double *y, double *dy);
/* One classical RK4 step of h from (t0, y) into out (out may be y), the
 * quaternion renormalised after it. */
RB_API void rb_rk4(const rb_body *b, double t0, const double *y, double h, double *out);
/* `steps` RK4 steps of h from (t0, y) into out (out may be y). */
RB_API void rb_propagate(const rb_body *b, double t0, const double *y, double h, int32_t steps,
                         double *out);

/* A body held turning with the planet since T = 0 (on the pad, on the
 * bench's pivot): from its place r0 and attitude q0 at T = 0, r, v, q and
 * the body rates w at time t into out[13]. */
RB_API void rb_held(const rb_body *b, double t, const double r0[3], const double q0[4],
                    double out[13]);

/* The effectors alone, each into ft[6] = force (body axes), torque about
 * the centre of mass com (effectors/engine.py, aero.py, nozzles.py). */
RB_API void rb_engine_ft(double thrust, const double dir[3], double exit_station,
                         const double com[3], double ft[6]);
RB_API void rb_aero_ft(const rb_body *b, double density, const double air_body[3],
                       const double w[3], const double com[3], double ft[6]);
RB_API void rb_nozzles_ft(const rb_body *b, double pressure, const double com[3], double ft[6]);

#endif

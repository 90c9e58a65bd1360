/* flight.h: the 3-DOF simulator's steady step and its flight loop, compiled
 * with the dynamics (sim/pointmass.c) into build/native/libmoonsim.so.
 *
 * host/moonloop/simulator.py keeps the events (ignition, burnout,
 * separation, lift-off, ground contact, apogee, insertion, the end of the
 * run, every change of command); everything else a step does is here, once:
 *
 *  - pm_flight_step(): one step of TimeStep with no discontinuity and no
 *    event inside it: the segment set up, one RK4 step of the dynamics, the
 *    event checks, the propellant used, the clock, the run's maxima. When
 *    the step is not steady nothing changes and it returns 0: the
 *    simulator then flies that step through its own segments and events.
 *    The simulator calls it for every step (whatever the link), so a step
 *    is the same code over every link.
 *  - pm_flight_fly(): up to n steps of the whole loop with the black box's
 *    law called directly (a function of the in-process firmware library,
 *    hal/inproc/inproc.h inproc_law_step): the DATA fields the law reads,
 *    the law, the attitude command, pm_flight_step(). It returns at the
 *    first step that needs the simulator (a change of St, Nt or Rt, a step
 *    that is not steady, the end of the run) with the reason.
 *
 * The host loads the state into pm_flight before a call and reads it back
 * after (double precision both ways, nothing lost). The arithmetic is the
 * simulator's, operation for operation (docs/models.md).
 */
#ifndef FLIGHT_H
#define FLIGHT_H

#include <stdint.h>

#include "pointmass.h"

#define PM_DATA_FIELDS 21   /* DATA's fields, T first (docs/protocol.md) */

/* stage_state */
enum { PM_READY = 0, PM_BURNING = 1, PM_COASTING = 2, PM_SPENT = 3 };

/* pm_flight_fly's reasons to return */
enum {
    PM_FLY_COUNT = 0,     /* n steps flown */
    PM_FLY_CTRL = 1,      /* the law's CTRL changes St, Nt or Rt: in ctrl, not applied */
    PM_FLY_STEP = 2,      /* the CTRL's attitude is applied; the step is not steady */
    PM_FLY_END = 3,       /* a step ended in a state the end-of-run check must see */
    PM_FLY_LAW = 4,       /* the law refused the fields (not finite): nothing done */
    PM_FLY_FINISHED = 5,  /* the run had finished */
};

/* The law: data[PM_DATA_FIELDS] in, St, Nt, Rt, Ut, Vt, Wt out; 0: refused. */
typedef _Bool (*pm_law_fn)(const double *data, double *ctrl);

typedef struct {
    pm_segment seg;            /* planet and air (fixed), the segment (set per step) */
    const pm_curve *curve;     /* the active stage's thrust curve, NULL: constant */
    /* the mission */
    double dt;                 /* TimeStep */
    double gm;                 /* for the orbit checks (the mission's, with or without gravity) */
    double floor_r;            /* radius + the orbit's least perigee altitude */
    double limit;              /* end of the run (s) */
    double standard_top_m;     /* maximum q is looked for below this */
    int32_t gravity, has_end_time, n_stages;
    /* the stage and the command (the host sets them) */
    int32_t active, stage_state, aborted, on_pad, inserted, finished, has_st;
    double st;                 /* the last St (when has_st) */
    double rt;                 /* throttle */
    double u[3], u_prev[3];    /* thrust direction, and the one before the last CTRL */
    double cda;                /* drag area of the stack */
    double mass_base;          /* M = mass_base + propellant */
    double mt, mf;             /* DATA's Mt, Mf */
    double full_flow;          /* the stage's mass flow at full thrust */
    double full_thrust;        /* the stage's vacuum thrust at factor 1 */
    double kp, loss;           /* pressure terms at this throttle */
    double t_ign, sep_due;
    /* the run */
    double t;
    int64_t step_index;
    double s[6];               /* x, y, z, vx, vy, vz */
    double prop;
    double max_alt, max_speed, max_q;
    /* counts pm_flight_fly adds to */
    int64_t bad_attitude;      /* CTRL vectors that were not a direction */
    int64_t not_unit;          /* CTRL vectors not unit within float32 rounding */
    double ctrl[6];            /* the last CTRL the law gave */
    double law_t;              /* the T of the last DATA the law was given */
} pm_flight;

PM_API int pm_flight_size(void);
/* One steady step (see above): 1 when taken, 0 when the simulator must fly
 * it; *end set to 1 when the end-of-run check has something to do. */
PM_API int32_t pm_flight_step(pm_flight *f, int32_t *end);
/* After a step the simulator flew: the run's maxima; 1 when the
 * end-of-run check has something to do. */
PM_API int32_t pm_flight_after(pm_flight *f);
/* Up to n steps with the law (see above); *flown gets the steps taken
 * (each with its law call), the reason is returned. */
PM_API int32_t pm_flight_fly(pm_flight *f, pm_law_fn law, int64_t n, int64_t *flown);
/* A CTRL's attitude (Ut, Vt, Wt): a unit vector within 1e-4 is flown,
 * renormalised (u_prev gets the last), anything else keeps the last
 * direction and adds to bad_attitude. The simulator's apply() and the loop
 * both use it. */
PM_API void pm_flight_attitude(pm_flight *f, double u, double v, double w);
/* The DATA fields the loop gives the law (the others are 0). */
PM_API uint32_t pm_flight_data_fields(void);
/* DATA's fields of the state now into data[PM_DATA_FIELDS] (those of
 * pm_flight_data_fields()). */
PM_API void pm_flight_data(const pm_flight *f, double *data);

#endif

/* pointmass.h: the 3-DOF point mass's equations of motion and its RK4 step,
 * compiled for the host (build/native/libmoonsim.so, `make inprocess`) and
 * called from host/moonloop/simulator.py through host/moonloop/models/
 * pointmass.py: the one implementation the simulator and the campaigns fly.
 *
 * No firmware, no state of its own: every call gets its segment (what stays
 * constant over one integrated segment: planet, vehicle, command, the
 * atmosphere table and the thrust curve) and the state. The arithmetic is
 * written operation for operation as docs/models.md states the models, in
 * double precision, without contraction into fused multiply-adds.
 */
#ifndef POINTMASS_H
#define POINTMASS_H

#include <stdint.h>

#define PM_API __attribute__((visibility("default")))
#define PM_VERSION 3

/* Density and pressure against geometric altitude: two uniform grids of
 * their logarithms (below and above split_m), interpolated linearly; zero
 * above the last point (models/atmosphere.py, AtmosphereTable). */
typedef struct {
    double split_m, low_step_m, high_step_m;
    const double *low_log_rho, *low_log_p;     /* low_n points */
    const double *high_log_rho, *high_log_p;   /* high_n points */
    int32_t low_n, high_n;
} pm_atmosphere;

/* A piecewise-linear thrust factor against time since ignition, held at the
 * last point (models/vehicle.py, ThrustCurve); cumulative: its integral up
 * to each point. */
typedef struct {
    const double *times, *factors, *cumulative;
    int32_t n;
} pm_curve;

typedef struct {
    double gm;                 /* what the dynamics feel (0 without gravity) */
    double radius;             /* planet radius */
    double w;                  /* spin rate, rad/s */
    double axis[3];            /* spin axis (unit) */
    double j2;                 /* J2 coefficient, 0: none */
    double cda;                /* drag area Cd A of the stack */
    double t0, m0;             /* segment start and the mass then */
    double flow;               /* Rt x full-thrust mass flow, kg/s */
    double thrust;             /* Rt x vacuum thrust at factor 1, N */
    double kp, loss;           /* thrust x factor x (1 - kp p) - p loss */
    double u[3];               /* thrust direction (unit) */
    double t_ign;              /* ignition time of the active stage */
    double top_m;              /* the atmosphere's top */
    int32_t burning;
    int32_t constant;          /* the curve is a constant 1 (fast path) */
    const pm_atmosphere *atmosphere;
    const pm_curve *curve;
} pm_segment;

PM_API int pm_version(void);
/* Sets what changes from one segment to the next, in one call (the host
 * calls it once a segment); curve may be NULL when constant. */
PM_API void pm_segment_set(pm_segment *seg, double cda, double t0, double m0, int32_t burning,
                           double flow, double thrust, double kp, double loss, double ux,
                           double uy, double uz, const pm_curve *curve, double t_ign,
                           int32_t constant);
PM_API double pm_curve_factor(const pm_curve *c, double tau);
PM_API double pm_curve_integral(const pm_curve *c, double tau);
/* (density, pressure) at alt_m into out[0], out[1]. */
PM_API void pm_air(const pm_atmosphere *a, double alt_m, double out[2]);
/* The mass at time t within the segment. */
PM_API double pm_mass_at(const pm_segment *seg, double t);
/* The acceleration at (t, s = x, y, z, vx, vy, vz) into out[3]. */
PM_API void pm_acc(const pm_segment *seg, double t, const double s[6], double out[3]);
/* One classical RK4 step of h seconds from (t0, s) into out[6] (out may be s). */
PM_API void pm_rk4(const pm_segment *seg, double t0, const double s[6], double h, double out[6]);

#endif

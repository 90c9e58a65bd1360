/* flight.c: see flight.h and docs/models.md. */
#include "flight.h"

#include <math.h>
#include <stddef.h>

/* | |u| - 1 | beyond which a CTRL's vector is not a direction
 * (simulator.ATTITUDE_TOLERANCE) and beyond float32 rounding
 * (protocol.UNIT_TOLERANCE). */
#define PM_ATTITUDE_TOLERANCE 1e-4
#define PM_UNIT_TOLERANCE 1e-6
/* A burning step is steady when it uses less than this share of what is
 * left (the simulator locates the burnout exactly in the others). */
#define PM_BURN_MARGIN (1.0 - 1e-9)

/* DATA fields given (all but F and Te, which the loop does not work out) */
#define PM_FIELD(i) ((uint32_t)1u << (i))
#define PM_DATA_GIVEN (((uint32_t)1u << PM_DATA_FIELDS) - 1u - PM_FIELD(4) - PM_FIELD(5))

int pm_flight_size(void)
{
    return (int)sizeof(pm_flight);
}

uint32_t pm_flight_data_fields(void)
{
    return PM_DATA_GIVEN;
}

/* orbit.energy and orbit.perigee_radius, as written there */
static double pm_energy(const double *s, double gm)
{
    const double x = s[0], y = s[1], z = s[2], vx = s[3], vy = s[4], vz = s[5];
    return 0.5 * (vx * vx + vy * vy + vz * vz) - gm / pow(x * x + y * y + z * z, 0.5);
}

static double pm_perigee_radius(const double *s, double gm)
{
    const double x = s[0], y = s[1], z = s[2], vx = s[3], vy = s[4], vz = s[5];
    const double hx = y * vz - z * vy, hy = z * vx - x * vz, hz = x * vy - y * vx;
    const double h2 = hx * hx + hy * hy + hz * hz;
    const double e2 = 1.0 + 2.0 * pm_energy(s, gm) * h2 / (gm * gm);
    const double e = e2 > 0.0 ? pow(e2, 0.5) : 0.0;
    return h2 / (gm * (1.0 + e));
}

static double pm_radial_speed(const double *s)
{
    return s[0] * s[3] + s[1] * s[4] + s[2] * s[5];
}

static int32_t pm_burning(const pm_flight *f)
{
    return f->stage_state == PM_BURNING && f->rt > 0.0 && !f->aborted && f->prop > 0.0;
}

static int32_t pm_end_due(const pm_flight *f)
{
    if (f->finished) {
        return 0;
    }
    const int32_t spent = f->active >= f->n_stages;
    if (!f->has_end_time && spent && f->gravity && pm_energy(f->s, f->gm) < 0.0 &&
        pm_perigee_radius(f->s, f->gm) >= f->floor_r) {
        return 1; /* in orbit */
    }
    if (f->on_pad && spent) {
        return 1;
    }
    return f->t >= f->limit - 1e-9;
}

int32_t pm_flight_after(pm_flight *f)
{
    const double *s = f->s;
    const double x = s[0], y = s[1], z = s[2], vx = s[3], vy = s[4], vz = s[5];
    const double alt = sqrt(x * x + y * y + z * z) - f->seg.radius;
    const double speed = sqrt(vx * vx + vy * vy + vz * vz);
    if (alt > f->max_alt) {
        f->max_alt = alt;
    }
    if (speed > f->max_speed) {
        f->max_speed = speed;
    }
    if (alt < f->standard_top_m) {
        double air[2];
        pm_air(f->seg.atmosphere, alt, air);
        const double w = f->seg.w, kx = f->seg.axis[0], ky = f->seg.axis[1], kz = f->seg.axis[2];
        const double ax = vx - w * (ky * z - kz * y);
        const double ay = vy - w * (kz * x - kx * z);
        const double az = vz - w * (kx * y - ky * x);
        const double q = 0.5 * air[0] * (ax * ax + ay * ay + az * az);
        if (q > f->max_q) {
            f->max_q = q;
        }
    }
    return pm_end_due(f);
}

int32_t pm_flight_step(pm_flight *f, int32_t *end)
{
    *end = 0;
    if (f->finished || f->on_pad) {
        return 0;
    }
    const double target = (double)(f->step_index + 1) * f->dt;
    const double t0 = f->t;
    const double big = target > 1.0 ? target : 1.0;
    if (!(t0 < target - 1e-12 * big)) {
        return 0; /* nothing to integrate (a start between grid points) */
    }
    if (f->stage_state == PM_READY && f->active < f->n_stages && f->rt > 0.0 && !f->aborted) {
        return 0; /* ignition */
    }
    const int32_t burning = pm_burning(f);
    const pm_curve *curve = f->curve;
    double flow = 0.0;
    if (burning) {
        flow = f->rt * f->full_flow;
        if (flow > 0.0) {
            if (curve == NULL) {
                if (t0 + f->prop / flow <= target) {
                    return 0; /* burnout inside */
                }
            } else {
                const double q = pm_curve_integral(curve, target - f->t_ign) -
                                 pm_curve_integral(curve, t0 - f->t_ign);
                if (!(flow * q < f->prop * PM_BURN_MARGIN)) {
                    return 0;
                }
                for (int32_t i = 1; i < curve->n; i++) {
                    const double tb = f->t_ign + curve->times[i];
                    if (t0 + 1e-12 < tb && tb < target) {
                        return 0; /* a thrust-curve point inside */
                    }
                }
            }
        }
    }
    if (f->stage_state == PM_COASTING && f->sep_due <= target + 1e-12) {
        return 0; /* separation */
    }
    const double m0 = f->mass_base + f->prop;
    if (burning) {
        pm_segment_set(&f->seg, f->cda, t0, m0, 1, flow, f->rt * f->full_thrust, f->kp, f->loss,
                       f->u[0], f->u[1], f->u[2], curve, f->t_ign, curve == NULL);
    } else {
        pm_segment_set(&f->seg, f->cda, t0, m0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, NULL, 0.0,
                       1);
    }
    double s1[6];
    pm_rk4(&f->seg, t0, f->s, target - t0, s1);
    const double r1 = sqrt(s1[0] * s1[0] + s1[1] * s1[1] + s1[2] * s1[2]);
    if (!(r1 - f->seg.radius >= 0.0)) {
        return 0; /* ground contact (or no state) */
    }
    if (pm_radial_speed(f->s) > 0.0 && 0.0 >= pm_radial_speed(s1)) {
        return 0; /* apogee */
    }
    if (burning && !f->inserted && f->gravity) {
        if (pm_perigee_radius(s1, f->gm) - f->floor_r >= 0.0 && pm_energy(s1, f->gm) < 0.0) {
            return 0; /* orbit insertion */
        }
    }
    for (int32_t i = 0; i < 6; i++) {
        f->s[i] = s1[i];
    }
    if (burning) {
        const double q = curve == NULL ? target - t0
                                       : pm_curve_integral(curve, target - f->t_ign) -
                                             pm_curve_integral(curve, t0 - f->t_ign);
        const double left = f->prop - f->rt * f->full_flow * q;
        f->prop = left > 0.0 ? left : 0.0;
    }
    f->t = target;
    f->step_index += 1;
    *end = pm_flight_after(f);
    return 1;
}

void pm_flight_data(const pm_flight *f, double *d)
{
    const double *s = f->s;
    const double x = s[0], y = s[1], z = s[2], vx = s[3], vy = s[4], vz = s[5];
    const double r = sqrt(x * x + y * y + z * z);
    const double alt = r - f->seg.radius;
    const double w = f->seg.w, kx = f->seg.axis[0], ky = f->seg.axis[1], kz = f->seg.axis[2];
    const double ax = vx - w * (ky * z - kz * y);
    const double ay = vy - w * (kz * x - kx * z);
    const double az = vz - w * (kx * y - ky * x);
    d[0] = f->t;
    d[1] = f->mass_base + f->prop;
    d[2] = f->mt;
    d[3] = f->mf;
    d[4] = 0.0; /* F and Te: not given (pm_flight_data_fields) */
    d[5] = 0.0;
    d[6] = f->seg.gm / (r * r);
    d[7] = r;
    d[8] = -x;
    d[9] = -y;
    d[10] = -z;
    d[11] = alt;
    d[12] = alt;
    d[13] = sqrt(vx * vx + vy * vy + vz * vz);
    d[14] = vx;
    d[15] = vy;
    d[16] = vz;
    d[17] = sqrt(ax * ax + ay * ay + az * az);
    d[18] = ax;
    d[19] = ay;
    d[20] = az;
}

static double pm_unit_error(double u, double v, double w)
{
    const double err = fabs(sqrt(u * u + v * v + w * w) - 1.0);
    return err == err ? err : (double)INFINITY;
}

/* Does this CTRL leave St, Nt and Rt as they are (no event, no count)?
 * (simulator.MissionCommands._apply_phase, _apply_stage_request,
 * Simulator._apply_throttle) */
static int32_t pm_same_command(const pm_flight *f, const double *c)
{
    const double st = c[0], nt = c[1], rt = c[2];
    if (!(f->has_st && st == f->st)) {
        return 0;
    }
    if (!(fabs(nt) < 1e6)) {
        return 0;
    }
    const int64_t wanted = (int64_t)nearbyint(nt) - 1;
    if (wanted < f->active && f->active < f->n_stages) {
        return 0; /* counted late */
    }
    const int64_t upto = wanted < f->n_stages ? wanted : f->n_stages;
    if (f->active < upto) {
        return 0; /* a jettison */
    }
    if (!(rt == rt)) {
        return 0;
    }
    const double clamped = rt > 1.0 ? 1.0 : (rt < 0.0 ? 0.0 : rt);
    return clamped == f->rt;
}

void pm_flight_attitude(pm_flight *f, double u, double v, double w)
{
    for (int32_t i = 0; i < 3; i++) {
        f->u_prev[i] = f->u[i];
    }
    if (pm_unit_error(u, v, w) > PM_ATTITUDE_TOLERANCE) {
        f->bad_attitude += 1;
        return;
    }
    /* within the tolerance |(u, v, w)| is near 1: a plain normalisation */
    const double n = sqrt(u * u + v * v + w * w);
    f->u[0] = u / n;
    f->u[1] = v / n;
    f->u[2] = w / n;
}

int32_t pm_flight_fly(pm_flight *f, pm_law_fn law, int64_t n, int64_t *flown)
{
    double data[PM_DATA_FIELDS];
    *flown = 0;
    for (int64_t i = 0; i < n; i++) {
        if (f->finished) {
            return PM_FLY_FINISHED;
        }
        pm_flight_data(f, data);
        f->law_t = data[0];
        if (!law(data, f->ctrl)) {
            return PM_FLY_LAW;
        }
        *flown += 1;
        const double *c = f->ctrl;
        if (pm_unit_error(c[3], c[4], c[5]) > PM_UNIT_TOLERANCE) {
            f->not_unit += 1;
        }
        if (!pm_same_command(f, c)) {
            return PM_FLY_CTRL;
        }
        pm_flight_attitude(f, c[3], c[4], c[5]);
        int32_t end = 0;
        if (!pm_flight_step(f, &end)) {
            return PM_FLY_STEP;
        }
        if (end) {
            return PM_FLY_END;
        }
    }
    return PM_FLY_COUNT;
}

/* pointmass.c: see pointmass.h and docs/models.md. */
#include "pointmass.h"

#include <math.h>
#include <stddef.h>

int pm_version(void)
{
    return PM_VERSION;
}

void pm_segment_set(pm_segment *seg, double cda, double t0, double m0, int32_t burning,
                    double flow, double thrust, double kp, double loss, double ux, double uy,
                    double uz, const pm_curve *curve, double t_ign, int32_t constant)
{
    seg->cda = cda;
    seg->t0 = t0;
    seg->m0 = m0;
    seg->burning = burning;
    seg->flow = flow;
    seg->thrust = thrust;
    seg->kp = kp;
    seg->loss = loss;
    seg->u[0] = ux;
    seg->u[1] = uy;
    seg->u[2] = uz;
    seg->curve = curve;
    seg->t_ign = t_ign;
    seg->constant = constant || curve == NULL;
}

/* The index i with times[i] <= tau < times[i + 1] (bisect_right - 1), for
 * times[0] < tau < times[n - 1]. */
static int32_t pm_interval(const double *times, int32_t n, double tau)
{
    int32_t lo = 0, hi = n;
    while (lo < hi) {
        const int32_t mid = lo + (hi - lo) / 2;
        if (tau < times[mid]) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    return lo - 1;
}

double pm_curve_factor(const pm_curve *c, double tau)
{
    const double *t = c->times, *f = c->factors;
    if (tau >= t[c->n - 1]) {
        return f[c->n - 1];
    }
    if (tau <= 0.0) {
        return f[0];
    }
    const int32_t i = pm_interval(t, c->n, tau);
    return f[i] + (f[i + 1] - f[i]) * (tau - t[i]) / (t[i + 1] - t[i]);
}

double pm_curve_integral(const pm_curve *c, double tau)
{
    const double *t = c->times, *f = c->factors, *cum = c->cumulative;
    const int32_t last = c->n - 1;
    if (tau <= 0.0) {
        return 0.0;
    }
    if (tau >= t[last]) {
        return cum[last] + f[last] * (tau - t[last]);
    }
    const int32_t i = pm_interval(t, c->n, tau);
    return cum[i] + 0.5 * (f[i] + pm_curve_factor(c, tau)) * (tau - t[i]);
}

void pm_air(const pm_atmosphere *a, double alt_m, double out[2])
{
    double x;
    const double *lr, *lp;
    if (alt_m < a->split_m) {
        x = alt_m > 0.0 ? alt_m / a->low_step_m : 0.0;
        lr = a->low_log_rho;
        lp = a->low_log_p;
    } else {
        x = (alt_m - a->split_m) / a->high_step_m;
        if (!(x < (double)(a->high_n - 1))) { /* above the table, or NaN */
            out[0] = 0.0;
            out[1] = 0.0;
            return;
        }
        lr = a->high_log_rho;
        lp = a->high_log_p;
    }
    const int32_t i = (int32_t)x;
    const double f = x - (double)i;
    out[0] = exp(lr[i] + f * (lr[i + 1] - lr[i]));
    out[1] = exp(lp[i] + f * (lp[i + 1] - lp[i]));
}

double pm_mass_at(const pm_segment *seg, double t)
{
    if (seg->constant) {
        return seg->m0 - seg->flow * (t - seg->t0);
    }
    return seg->m0 - seg->flow * (pm_curve_integral(seg->curve, t - seg->t_ign) -
                                  pm_curve_integral(seg->curve, seg->t0 - seg->t_ign));
}

void pm_acc(const pm_segment *seg, double t, const double s[6], double out[3])
{
    const double x = s[0], y = s[1], z = s[2], vx = s[3], vy = s[4], vz = s[5];
    const double kx = seg->axis[0], ky = seg->axis[1], kz = seg->axis[2];
    const double r2 = x * x + y * y + z * z;
    const double r = sqrt(r2);
    const double g = -seg->gm / (r2 * r);
    double ax = g * x, ay = g * y, az = g * z;
    if (seg->j2 != 0.0) {
        /* -3/2 J2 GM R^2 / r^5 [(1 - 5 s^2/r^2) r + 2 s axis], s = r . axis */
        const double sa = x * kx + y * ky + z * kz;
        const double k = -1.5 * seg->j2 * seg->gm * seg->radius * seg->radius /
                         (r2 * r2 * pow(r2, 0.5));
        const double radial = k * (1.0 - 5.0 * sa * sa / r2);
        const double along = 2.0 * k * sa;
        ax = ax + (radial * x + along * kx);
        ay = ay + (radial * y + along * ky);
        az = az + (radial * z + along * kz);
    }
    const double alt = r - seg->radius;
    const double m = pm_mass_at(seg, t);
    double p = 0.0;
    if (alt < seg->top_m) {
        double air[2];
        pm_air(seg->atmosphere, alt, air);
        const double rho = air[0];
        p = air[1];
        if (rho > 0.0 && seg->cda > 0.0) {
            const double w = seg->w;
            const double wx = vx - w * (ky * z - kz * y);
            const double wy = vy - w * (kz * x - kx * z);
            const double wz = vz - w * (kx * y - ky * x);
            const double kd = -0.5 * rho * seg->cda * sqrt(wx * wx + wy * wy + wz * wz) / m;
            ax = ax + kd * wx;
            ay = ay + kd * wy;
            az = az + kd * wz;
        }
    }
    if (seg->burning) {
        const double f_now = seg->constant
                                 ? seg->thrust
                                 : seg->thrust * pm_curve_factor(seg->curve, t - seg->t_ign);
        double f = f_now * (1.0 - seg->kp * p) - p * seg->loss;
        if (f > 0.0) {
            f = f / m;
            ax = ax + f * seg->u[0];
            ay = ay + f * seg->u[1];
            az = az + f * seg->u[2];
        }
    }
    out[0] = ax;
    out[1] = ay;
    out[2] = az;
}

/* An RK4 stage's state: the start s moved k seconds at velocity v and
 * acceleration a (q = s + k (v, a)). */
static void pm_stage(const double s[6], double k, const double v[3], const double a[3],
                     double q[6])
{
    for (int i = 0; i < 3; i++) {
        q[i] = s[i] + k * v[i];
        q[3 + i] = s[3 + i] + k * a[i];
    }
}

void pm_rk4(const pm_segment *seg, double t0, const double s[6], double h, double out[6])
{
    const double h2 = 0.5 * h;
    double a1[3], a2[3], a3[3], a4[3], q2[6], q3[6], q4[6];
    pm_acc(seg, t0, s, a1);
    pm_stage(s, h2, s + 3, a1, q2);
    pm_acc(seg, t0 + h2, q2, a2);
    pm_stage(s, h2, q2 + 3, a2, q3);
    pm_acc(seg, t0 + h2, q3, a3);
    pm_stage(s, h, q3 + 3, a3, q4);
    pm_acc(seg, t0 + h, q4, a4);
    const double h6 = h / 6.0;
    for (int i = 0; i < 3; i++) {
        out[i] = s[i] + h6 * (s[3 + i] + 2.0 * q2[3 + i] + 2.0 * q3[3 + i] + q4[3 + i]);
    }
    for (int i = 0; i < 3; i++) {
        out[3 + i] = s[3 + i] + h6 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
    }
}

/* rigidbody.c: see rigidbody.h and docs/models.md, "The rigid launcher". */
#include "rigidbody.h"

#include <math.h>
#include <stddef.h>

int rb_version(void)
{
    return RB_VERSION;
}

void rb_command(rb_body *b, int32_t burning, double throttle, double t_ign, int32_t nozzles_on,
                double o0, double o1, double o2, double o3)
{
    b->burning = burning;
    b->throttle = throttle;
    b->t_ign = t_ign;
    b->nozzles_on = nozzles_on;
    b->openings[0] = o0;
    b->openings[1] = o1;
    b->openings[2] = o2;
    b->openings[3] = o3;
}

static int32_t rb_n_prop(const rb_body *b)
{
    const int32_t n = b->n_prop;
    return n < 0 ? 0 : n > RB_MAX_PROP ? RB_MAX_PROP : n;
}

static void rb_cross(const double a[3], const double c[3], double out[3])
{
    const double x = a[1] * c[2] - a[2] * c[1];
    const double y = a[2] * c[0] - a[0] * c[2];
    const double z = a[0] * c[1] - a[1] * c[0];
    out[0] = x;
    out[1] = y;
    out[2] = z;
}

static void rb_add_ft(double force[3], double torque[3], const double ft[6])
{
    for (int32_t i = 0; i < 3; i++) {
        force[i] = force[i] + ft[i];
        torque[i] = torque[i] + ft[3 + i];
    }
}

/* R (body -> simulator) of a unit quaternion, row-major. */
static void rb_rotation(const double q[4], double m[9])
{
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    m[0] = 1.0 - 2.0 * (y * y + z * z);
    m[1] = 2.0 * (x * y - w * z);
    m[2] = 2.0 * (x * z + w * y);
    m[3] = 2.0 * (x * y + w * z);
    m[4] = 1.0 - 2.0 * (x * x + z * z);
    m[5] = 2.0 * (y * z - w * x);
    m[6] = 2.0 * (x * z - w * y);
    m[7] = 2.0 * (y * z + w * x);
    m[8] = 1.0 - 2.0 * (x * x + y * y);
}

void rb_engine_ft(double thrust, const double dir[3], double exit_station, const double com[3],
                  double ft[6])
{
    for (int32_t i = 0; i < 6; i++) {
        ft[i] = 0.0;
    }
    if (!(thrust > 0.0)) {
        return;
    }
    const double lever[3] = {0.0 - com[0], 0.0 - com[1], exit_station - com[2]};
    ft[0] = thrust * dir[0];
    ft[1] = thrust * dir[1];
    ft[2] = thrust * dir[2];
    rb_cross(lever, ft, ft + 3);
}

void rb_aero_ft(const rb_body *b, double density, const double air_body[3], const double w[3],
                const double com[3], double ft[6])
{
    for (int32_t i = 0; i < 6; i++) {
        ft[i] = 0.0;
    }
    const double vx = air_body[0], vy = air_body[1], vz = air_body[2];
    const double speed = sqrt(vx * vx + vy * vy + vz * vz);
    if (density <= 0.0 || speed < 1e-3 || b->area <= 0.0) {
        return;
    }
    const double qa = 0.5 * density * speed * speed * b->area;
    const double u[3] = {vx / speed, vy / speed, vz / speed};
    const double kd = -qa * b->cd, kn = -qa * b->cn_alpha;
    /* Drag along the flow, the normal force across the body at the
     * centre of pressure (sin alpha along the lateral flow). */
    const double normal[3] = {kn * u[0], kn * u[1], kn * 0.0};
    ft[0] = kd * u[0] + normal[0];
    ft[1] = kd * u[1] + normal[1];
    ft[2] = kd * u[2] + normal[2];
    const double arm[3] = {0.0 - com[0], 0.0 - com[1], b->cp_station - com[2]};
    double moment[3];
    rb_cross(arm, normal, moment);
    const double d = b->ref_length;
    const double kq = qa * d * b->cmq * d / (2.0 * speed);   /* pitch damping */
    ft[3] = moment[0] + kq * w[0];
    ft[4] = moment[1] + kq * w[1];
    ft[5] = moment[2] + kq * 0.0;
}

void rb_nozzles_ft(const rb_body *b, double pressure, const double com[3], double ft[6])
{
    for (int32_t i = 0; i < 6; i++) {
        ft[i] = 0.0;
    }
    double full = b->cf * b->feed_pa * b->throat_area - pressure * b->exit_area;
    full = full > 0.0 ? full : 0.0;
    if (!(full > 0.0)) {
        return;
    }
    for (int32_t k = 0; k < RB_N_NOZZLES; k++) {
        const double opening = b->openings[k];
        if (opening > 0.0) {
            const double *d = b->nozzle_dir + 3 * k, *p = b->nozzle_pos + 3 * k;
            const double lever[3] = {p[0] - com[0], p[1] - com[1], p[2] - com[2]};
            const double s = opening * full;
            double one[6];
            one[0] = s * d[0];
            one[1] = s * d[1];
            one[2] = s * d[2];
            rb_cross(lever, one, one + 3);
            rb_add_ft(ft, ft + 3, one);
        }
    }
}

/* The whole evaluation, with R of y's quaternion into rot. */
static void rb_eval_at(const rb_body *b, double t, const double *y, rb_eval *e, double rot[9])
{
    const double *r = y, *v = y + 3, *w = y + 10;
    rb_rotation(y + 6, rot);
    const int32_t n_prop = rb_n_prop(b);
    const double grain = (b->active >= 0 && b->active < n_prop) ? y[RB_STATE_FIXED + b->active]
                                                                 : 0.0;
    /* Mass properties of this instant (quasi-rigid: docs/models.md). */
    const double g = grain > 0.0 ? grain : 0.0;
    const double m = b->mass + g;
    double c[3];
    for (int32_t i = 0; i < 3; i++) {
        c[i] = (b->first[i] + g * b->grain_first[i]) / m;
    }
    const double cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    for (int32_t i = 0; i < 3; i++) {
        for (int32_t j = 0; j < 3; j++) {
            const double about = b->about[3 * i + j] + g * b->grain_about[3 * i + j];
            e->inertia[3 * i + j] = about - m * ((i == j ? cc : 0.0) - c[i] * c[j]);
        }
        e->com[i] = c[i];
    }
    e->mass = m;
    /* Gravity: GM r / r^3, and J2 about the spin axis. */
    const double r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    const double rn = sqrt(r2);
    const double k = -b->gm / (rn * rn * rn);
    for (int32_t i = 0; i < 3; i++) {
        e->gravity[i] = k * r[i];
    }
    if (b->j2 != 0.0) {
        const double sa = r[0] * b->axis[0] + r[1] * b->axis[1] + r[2] * b->axis[2];
        const double kj = -1.5 * b->j2 * b->gm * b->radius * b->radius / (r2 * r2 * sqrt(r2));
        const double radial = kj * (1.0 - 5.0 * sa * sa / r2);
        const double along = 2.0 * kj * sa;
        for (int32_t i = 0; i < 3; i++) {
            e->gravity[i] = e->gravity[i] + (radial * r[i] + along * b->axis[i]);
        }
    }
    /* The air. */
    double air[2] = {0.0, 0.0};
    if (b->atmosphere != NULL) {
        pm_air(b->atmosphere, rn - b->radius, air);
    }
    e->density = air[0];
    e->pressure = air[1];
    const double p = air[1];
    double force[3] = {0.0, 0.0, 0.0}, torque[3] = {0.0, 0.0, 0.0}, ft[6];
    e->flow = 0.0;
    /* The engine. */
    if (b->burning && grain > 0.0) {
        const double tau = t - b->t_ign;
        double thrust = 0.0;
        if (!(tau < 0.0) && b->throttle > 0.0) {
            const double factor = b->curve != NULL ? pm_curve_factor(b->curve, tau) : 1.0;
            const double f = b->throttle * factor * b->thrust_n * (1.0 - b->kp * p) -
                             p * (b->throttle * b->engine_exit_area);
            thrust = f > 0.0 ? f : 0.0;
            e->flow = b->throttle * b->mass_flow * factor;
        }
        if (thrust > 0.0) {
            rb_engine_ft(thrust, b->dir, b->exit_station, c, ft);
            rb_add_ft(force, torque, ft);
        }
    }
    /* The purge nozzles. */
    if (b->nozzles_on) {
        rb_nozzles_ft(b, p, c, ft);
        rb_add_ft(force, torque, ft);
    }
    /* Aerodynamics in the co-rotating air, in body axes (R^T v_air). */
    if (air[0] > 0.0) {
        const double *ax = b->axis;
        const double wx = b->w_earth;
        const double va[3] = {v[0] - wx * (ax[1] * r[2] - ax[2] * r[1]),
                              v[1] - wx * (ax[2] * r[0] - ax[0] * r[2]),
                              v[2] - wx * (ax[0] * r[1] - ax[1] * r[0])};
        double vb[3];
        for (int32_t i = 0; i < 3; i++) {
            vb[i] = rot[i] * va[0] + rot[3 + i] * va[1] + rot[6 + i] * va[2];
        }
        rb_aero_ft(b, air[0], vb, w, c, ft);
        rb_add_ft(force, torque, ft);
    }
    for (int32_t i = 0; i < 3; i++) {
        e->force[i] = force[i];
        e->torque[i] = torque[i] + b->torque[i];
    }
}

void rb_evaluate(const rb_body *b, double t, const double *y, rb_eval *out)
{
    double rot[9];
    rb_eval_at(b, t, y, out, rot);
}

void rb_derivative(const rb_body *b, double t, const double *y, double *dy)
{
    rb_eval e;
    double rot[9];
    rb_eval_at(b, t, y, &e, rot);
    const double m = e.mass;
    /* Translation: dv/dt = g + R F / m. */
    for (int32_t i = 0; i < 3; i++) {
        dy[i] = y[3 + i];
        const double rf = rot[3 * i] * e.force[0] + rot[3 * i + 1] * e.force[1] +
                          rot[3 * i + 2] * e.force[2];
        dy[3 + i] = e.gravity[i] + rf / m;
    }
    /* dq/dt = q (0, w) / 2. */
    const double qw = y[6], qx = y[7], qy = y[8], qz = y[9];
    const double wx = y[10], wy = y[11], wz = y[12];
    dy[6] = 0.5 * (-qx * wx - qy * wy - qz * wz);
    dy[7] = 0.5 * (qw * wx + qy * wz - qz * wy);
    dy[8] = 0.5 * (qw * wy - qx * wz + qz * wx);
    dy[9] = 0.5 * (qw * wz + qx * wy - qy * wx);
    /* Euler's equations: I dw/dt = tau - w x (I w), by Cramer's rule. */
    const double *in = e.inertia;
    const double a00 = in[0], a01 = in[1], a02 = in[2];
    const double a10 = in[3], a11 = in[4], a12 = in[5];
    const double a20 = in[6], a21 = in[7], a22 = in[8];
    const double hx = a00 * wx + a01 * wy + a02 * wz;
    const double hy = a10 * wx + a11 * wy + a12 * wz;
    const double hz = a20 * wx + a21 * wy + a22 * wz;
    const double b0 = e.torque[0] - (wy * hz - wz * hy);
    const double b1 = e.torque[1] - (wz * hx - wx * hz);
    const double b2 = e.torque[2] - (wx * hy - wy * hx);
    const double c00 = a11 * a22 - a12 * a21, c01 = a02 * a21 - a01 * a22,
                 c02 = a01 * a12 - a02 * a11;
    const double c10 = a12 * a20 - a10 * a22, c11 = a00 * a22 - a02 * a20,
                 c12 = a02 * a10 - a00 * a12;
    const double c20 = a10 * a21 - a11 * a20, c21 = a01 * a20 - a00 * a21,
                 c22 = a00 * a11 - a01 * a10;
    const double det = a00 * c00 + a01 * c10 + a02 * c20;
    dy[10] = (c00 * b0 + c01 * b1 + c02 * b2) / det;
    dy[11] = (c10 * b0 + c11 * b1 + c12 * b2) / det;
    dy[12] = (c20 * b0 + c21 * b1 + c22 * b2) / det;
    /* Propellant: the active grain burns at the engine's flow. */
    const int32_t n_prop = rb_n_prop(b);
    for (int32_t i = 0; i < n_prop; i++) {
        dy[RB_STATE_FIXED + i] = (i == b->active) ? -e.flow : 0.0;
    }
}

void rb_rk4(const rb_body *b, double t0, const double *y, double h, double *out)
{
    const int32_t n = RB_STATE_FIXED + rb_n_prop(b);
    double k1[RB_STATE_FIXED + RB_MAX_PROP], k2[RB_STATE_FIXED + RB_MAX_PROP];
    double k3[RB_STATE_FIXED + RB_MAX_PROP], k4[RB_STATE_FIXED + RB_MAX_PROP];
    double s[RB_STATE_FIXED + RB_MAX_PROP];
    const double h2 = 0.5 * h;
    rb_derivative(b, t0, y, k1);
    for (int32_t i = 0; i < n; i++) {
        s[i] = y[i] + h2 * k1[i];
    }
    rb_derivative(b, t0 + h2, s, k2);
    for (int32_t i = 0; i < n; i++) {
        s[i] = y[i] + h2 * k2[i];
    }
    rb_derivative(b, t0 + h2, s, k3);
    for (int32_t i = 0; i < n; i++) {
        s[i] = y[i] + h * k3[i];
    }
    rb_derivative(b, t0 + h, s, k4);
    const double h6 = h / 6.0;
    for (int32_t i = 0; i < n; i++) {
        out[i] = y[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    /* RK4 keeps |q| = 1 only to its truncation error: renormalise. */
    const double qn = sqrt(out[6] * out[6] + out[7] * out[7] + out[8] * out[8] + out[9] * out[9]);
    for (int32_t i = 6; i < 10; i++) {
        out[i] = out[i] / qn;
    }
}

void rb_propagate(const rb_body *b, double t0, const double *y, double h, int32_t steps,
                  double *out)
{
    const int32_t n = RB_STATE_FIXED + rb_n_prop(b);
    for (int32_t i = 0; i < n; i++) {
        out[i] = y[i];
    }
    for (int32_t i = 0; i < steps; i++) {
        rb_rk4(b, t0 + (double)i * h, out, h, out);
    }
}

void rb_held(const rb_body *b, double t, const double r0[3], const double q0[4], double out[13])
{
    /* The turn by w_earth t about the spin axis, as a quaternion and a matrix. */
    const double half = 0.5 * b->w_earth * t;
    const double s = sin(half);
    const double turn[4] = {cos(half), s * b->axis[0], s * b->axis[1], s * b->axis[2]};
    double m[9];
    rb_rotation(turn, m);
    double *r = out, *v = out + 3, *q = out + 6, *w = out + 10;
    for (int32_t i = 0; i < 3; i++) {
        r[i] = m[3 * i] * r0[0] + m[3 * i + 1] * r0[1] + m[3 * i + 2] * r0[2];
    }
    double spin[3];
    rb_cross(b->axis, r, spin);
    for (int32_t i = 0; i < 3; i++) {
        v[i] = b->w_earth * spin[i];
    }
    /* q = turn q0 (the Hamilton product), then w = R(q)^T (w_earth axis). */
    const double aw = turn[0], ax = turn[1], ay = turn[2], az = turn[3];
    const double bw = q0[0], bx = q0[1], by = q0[2], bz = q0[3];
    q[0] = aw * bw - ax * bx - ay * by - az * bz;
    q[1] = aw * bx + ax * bw + ay * bz - az * by;
    q[2] = aw * by - ax * bz + ay * bw + az * bx;
    q[3] = aw * bz + ax * by - ay * bx + az * bw;
    rb_rotation(q, m);
    const double e[3] = {b->w_earth * b->axis[0], b->w_earth * b->axis[1],
                         b->w_earth * b->axis[2]};
    for (int32_t i = 0; i < 3; i++) {
        w[i] = m[i] * e[0] + m[3 + i] * e[1] + m[6 + i] * e[2];
    }
}

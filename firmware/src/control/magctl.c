/* magctl.c: detumbling laws and the coil mapping (magctl.h). */
#include "control/magctl.h"

#include <math.h>

static bool magctl_field_ok(const vec3 *field, float *b2)
{
    *b2 = vec3_dot(field, field);
    return isfinite(*b2) && *b2 >= MAGCTL_MIN_FIELD_T * MAGCTL_MIN_FIELD_T;
}

static void magctl_zero(vec3 *m)
{
    vec3_set(m, 0.0f, 0.0f, 0.0f);
}

void magctl_cross_product(const vec3 *rate, const vec3 *field, float k, vec3 *m)
{
    float b2;
    if (!magctl_field_ok(field, &b2)) {
        magctl_zero(m);
        return;
    }
    vec3 wxb;
    vec3_cross(rate, field, &wxb);
    vec3_scale(&wxb, k / b2, m);
}

void magctl_bdot(const vec3 *b0, const vec3 *b1, float dt_s, float k, vec3 *m)
{
    float b2;
    if (!magctl_field_ok(b1, &b2) || !(dt_s > 0.0f)) {
        magctl_zero(m);
        return;
    }
    vec3 db;
    vec3_combine(b1, 1.0f, b0, -1.0f, &db);
    vec3_scale(&db, -k / (dt_s * b2), m);
}

void magctl_torque_to_dipole(const vec3 *torque, const vec3 *field, float reg, vec3 *m)
{
    float b2;
    if (!magctl_field_ok(field, &b2)) {
        magctl_zero(m);
        return;
    }
    const float bx = field->c[0], by = field->c[1], bz = field->c[2];
    const float *t = torque->c;
    /* columns: x^ x B = (0, -Bz, By) and z^ x B = (-By, Bx, 0) */
    const float r = reg * b2; /* the normal matrix is of order |B|^2: reg is relative */
    const float aa = by * by + bz * bz + r, cc = bx * bx + by * by + r, ac = -bx * bz;
    const float at = -bz * t[1] + by * t[2], ct = -by * t[0] + bx * t[1];
    const float det = aa * cc - ac * ac;
    if (!(det > 0.0f) || !isfinite(det)) {
        magctl_zero(m);
        return;
    }
    vec3_set(m, (cc * at - ac * ct) / det, 0.0f, (aa * ct - ac * at) / det);
    if (!isfinite(m->c[0]) || !isfinite(m->c[2])) {
        magctl_zero(m);
    }
}

void magctl_coil_duty(const vec3 *m, float m_max, int16_t duty_q15[2])
{
    float d[2] = {m->c[0] / m_max, m->c[2] / m_max};
    if (!isfinite(d[0]) || !isfinite(d[1])) {
        d[0] = d[1] = 0.0f;
    }
    float peak = 1.0f;
    for (uint8_t i = 0; i < 2u; i++) {
        const float a = (float)fabsf(d[i]);
        if (a > peak) {
            peak = a;
        }
    }
    for (uint8_t i = 0; i < 2u; i++) {
        const float q = d[i] / peak * 32767.0f;
        duty_q15[i] = (int16_t)(q + (q < 0.0f ? -0.5f : 0.5f));
    }
}

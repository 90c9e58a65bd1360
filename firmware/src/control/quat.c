#include "control/quat.h"

#include <math.h>
#include <stdint.h>

/* 0: quat_propagate and quat_rotate as full products, and an exact
 * renormalisation (the ATmega168 launcher: less flash, docs/control.md). */
#ifndef QUAT_WITH_FAST_FORMS
#define QUAT_WITH_FAST_FORMS 1
#endif

/* |q|^2 - 1 below which quat_renormalize uses its series (1/256). */
#define QUAT_NEAR_UNIT 0.00390625f

/* The basis products: e_j e_k = +-e_(j xor k) with e_0 = 1, e_1..3 = i, j, k.
 * Bit 4j + k is set where the sign is minus: i i, j j, k k, j i, k j, i k. */
#define QUAT_MINUS_TERMS                                                     \
    ((1u << 5) | (1u << 10) | (1u << 15) | (1u << 9) | (1u << 14) | (1u << 7))

/* out_i = sum over j of +-a_j b_(j xor i): one loop instead of the written-out
 * sixteen products, since every float operation is a call on the AVR. */
void quat_mul(const quat *a, const quat *b, quat *out)
{
    for (uint8_t i = 0; i < 4u; i++) {
        float sum = 0.0f;
        uint16_t minus = QUAT_MINUS_TERMS;
        for (uint8_t j = 0; j < 4u; j++) {
            const uint8_t k = (uint8_t)(j ^ i);
            const float t = a->c[j] * b->c[k];
            sum += ((minus >> k) & 1u) != 0u ? -t : t;
            minus >>= 4;
        }
        out->c[i] = sum;
    }
}

void quat_normalize(quat *q)
{
    float n2 = 0.0f;
    for (int i = 0; i < 4; i++) {
        n2 += q->c[i] * q->c[i];
    }
    if (!(n2 > 1e-12f) || !isfinite(n2)) {
        q->c[0] = 1.0f;
        q->c[1] = q->c[2] = q->c[3] = 0.0f;
        return;
    }
    const float k = 1.0f / (float)sqrtf(n2);
    for (int i = 0; i < 4; i++) {
        q->c[i] *= k;
    }
}

/* Back to unit length when q is within 1/256 of it in |q|^2 (every
 * propagation step below 31 rad/s at 4 ms): 1/sqrt(1 + e) by its series to
 * e^2, 1 - e/2 + 3e^2/8, whose error is below 5/16 |e|^3 = 1.9e-8, under a
 * sixth of float32's step at 1 (1.2e-7), in place of a square root and a
 * division (about 2,000 cycles on the AVR). Farther away: quat_normalize. */
static inline void quat_renormalize_in(quat *q)
{
#if QUAT_WITH_FAST_FORMS
    float n2 = 0.0f;
    for (uint8_t i = 0; i < 4u; i++) {
        n2 += q->c[i] * q->c[i];
    }
    const float e = n2 - 1.0f;
    if (e < QUAT_NEAR_UNIT && e > -QUAT_NEAR_UNIT) {
        const float k = 1.0f + e * (-0.5f + 0.375f * e);
        for (uint8_t i = 0; i < 4u; i++) {
            q->c[i] *= k;
        }
        return;
    }
#endif
    quat_normalize(q); /* also NaN, and anything far from unit */
}

/* The same, for the laws (the ticks' steps keep it inline). */
void quat_renormalize(quat *q)
{
    quat_renormalize_in(q);
}

#if QUAT_WITH_FAST_FORMS
/* (q0 - s qv.v, qv + s q0 v + qv x v), renormalised: for s = 1 that is
 * q (x) (1, v), for s = -1 (1, -v) (x) q, written out without the four
 * products a full quat_mul spends on v's zero scalar part, s folded in as
 * a sign (12 products and 12 sums; the loop and helper calls cost more
 * than the arithmetic they saved in flash). */
static void quat_turn(quat *q, const float rate_rad_s[3], float dt_s, float s)
{
    const float k = 0.5f * dt_s;
    const float v1 = rate_rad_s[0] * k, v2 = rate_rad_s[1] * k, v3 = rate_rad_s[2] * k;
    const float w = q->c[0], x = q->c[1], y = q->c[2], z = q->c[3];
    const float dot = x * v1 + y * v2 + z * v3;
    const float w1 = w * v1, w2 = w * v2, w3 = w * v3;
    const float c1 = y * v3 - z * v2, c2 = z * v1 - x * v3, c3 = x * v2 - y * v1;
    if (s > 0.0f) {
        q->c[0] = w - dot;
        q->c[1] = x + w1 + c1;
        q->c[2] = y + w2 + c2;
        q->c[3] = z + w3 + c3;
    } else {
        q->c[0] = w + dot;
        q->c[1] = x - w1 + c1;
        q->c[2] = y - w2 + c2;
        q->c[3] = z - w3 + c3;
    }
    quat_renormalize_in(q);
}
#else
/* The same as a full product (the ATmega168: less flash): q + q (x) w for
 * s = 1, q + w (x) q for s = -1, w = (0, s rate dt / 2). */
static void quat_turn(quat *q, const float rate_rad_s[3], float dt_s, float s)
{
    const float k = 0.5f * s * dt_s;
    quat w, delta;
    w.c[0] = 0.0f;
    for (uint8_t i = 0; i < 3u; i++) {
        w.c[1 + i] = rate_rad_s[i] * k;
    }
    if (s > 0.0f) {
        quat_mul(q, &w, &delta);
    } else {
        quat_mul(&w, q, &delta);
    }
    for (int i = 0; i < 4; i++) {
        q->c[i] += delta.c[i];
    }
    quat_renormalize_in(q);
}
#endif

void quat_propagate(quat *q, const float rate_rad_s[3], float dt_s)
{
    /* q + q (x) (0, rate) dt / 2, renormalised: the exact rotation's axis,
     * and its angle within (rate dt)^3 / 12 per step (4 mrad at 1 rad/s
     * and 250 Hz: 5e-9 rad a step). */
    quat_turn(q, rate_rad_s, dt_s, 1.0f);
}

void quat_propagate_relative(quat *t, const float rate_rad_s[3], float dt_s)
{
    /* t = q* r, q' = q (1, v) / |.|: t' = (1, -v) t / |.| */
    quat_turn(t, rate_rad_s, dt_s, -1.0f);
}

void quat_rotate(const quat *q, const vec3 *body, vec3 *out)
{
#if QUAT_WITH_FAST_FORMS
    /* q v q* for a unit q = (w, u), written out: v + w t + u x t with
     * t = 2 u x v (the same rotation; 15 products in place of the 32 of two
     * quat_mul, 8 of them on v's zero scalar part and on the scalar part
     * the product throws away). */
    const vec3 u = {{q->c[1], q->c[2], q->c[3]}};
    vec3 t, ut;
    vec3_cross(&u, body, &t);
    for (uint8_t i = 0; i < 3u; i++) {
        t.c[i] += t.c[i];
    }
    vec3_cross(&u, &t, &ut);
    for (uint8_t i = 0; i < 3u; i++) {
        out->c[i] = body->c[i] + q->c[0] * t.c[i] + ut.c[i];
    }
#else
    const quat v = {{0.0f, body->c[0], body->c[1], body->c[2]}};
    const quat conj = {{q->c[0], -q->c[1], -q->c[2], -q->c[3]}};
    quat t, r;
    quat_mul(q, &v, &t);
    quat_mul(&t, &conj, &r);
    for (int i = 0; i < 3; i++) {
        out->c[i] = r.c[1 + i];
    }
#endif
}

void quat_axis_z(const quat *q, vec3 *out)
{
#if QUAT_WITH_FAST_FORMS
    /* the rotation matrix's third column for a unit q: 9 products */
    const float w = q->c[0], x = q->c[1], y = q->c[2], z = q->c[3];
    out->c[0] = 2.0f * (x * z + w * y);
    out->c[1] = 2.0f * (y * z - w * x);
    out->c[2] = 1.0f - 2.0f * (x * x + y * y);
#else
    const vec3 z_body = {{0.0f, 0.0f, 1.0f}};
    quat_rotate(q, &z_body, out);
#endif
}

/* The shortest rotation taking unit a onto unit b: (1 + a.b, a x b),
 * normalised; half-way when they are opposite (a turn about fallback). */
void quat_between(const vec3 *a, const vec3 *b, const vec3 *fallback, quat *out)
{
    vec3 axis;
    vec3_cross(a, b, &axis);
    float w = 1.0f + vec3_dot(a, b);
    if (w < 1e-6f) {
        w = 0.0f;
        axis = *fallback;
    }
    out->c[0] = w;
    for (int i = 0; i < 3; i++) {
        out->c[1 + i] = axis.c[i];
    }
    quat_normalize(out);
}

void quat_rotate_inverse(const quat *q, const vec3 *sim, vec3 *out)
{
    const quat conj = {{q->c[0], -q->c[1], -q->c[2], -q->c[3]}};
    quat_rotate(&conj, sim, out);
}

/* quat.h: attitude quaternions in float32, q = (w, x, y, z), scalar first,
 * rotating body vectors into the simulator frame: v_sim = q v_body q*
 * (docs/physical-loop.md). */
#ifndef QUAT_H
#define QUAT_H

#include "control/vec3.h"

typedef struct {
    float c[4]; /* w, x, y, z */
} quat;

/* out = a (x) b, the rotation b then a; out may alias neither input. */
void quat_mul(const quat *a, const quat *b, quat *out);
/* Back to unit length (identity when q has none). */
void quat_normalize(quat *q);
/* Back to unit length from near it: with QUAT_WITH_FAST_FORMS, while
 * |q|^2 = 1 + e with |e| < 1/256, by the series 1 - e/2 + 3e^2/8 (error
 * below 5/16 |e|^3); otherwise (and without the fast forms)
 * quat_normalize. */
void quat_renormalize(quat *q);
/* q advanced by a body rate held for dt_s (first order, renormalised; the
 * exact rotation's axis, its angle within (rate dt)^3 / 12). */
void quat_propagate(quat *q, const float rate_rad_s[3], float dt_s);

/* The same step seen from a fixed attitude r: t = q* (x) r becomes
 * q'* (x) r for the q' that quat_propagate gives q (t' = (1, -rate dt/2)
 * (x) t, renormalised). The launcher steps its pointing error so, in
 * place of the attitude and a product with the reference every tick. */
void quat_propagate_relative(quat *t, const float rate_rad_s[3], float dt_s);
/* A body vector in the simulator frame. */
void quat_rotate(const quat *q, const vec3 *body, vec3 *out);
/* The body z axis in the simulator frame, quat_rotate(q, (0, 0, 1)), for a
 * unit q. */
void quat_axis_z(const quat *q, vec3 *out);

/* A simulator-frame vector in body axes (the inverse rotation). */
void quat_rotate_inverse(const quat *q, const vec3 *sim, vec3 *out);
/* The shortest rotation taking unit vector a onto unit vector b; a half
 * turn about the unit fallback axis when they are opposite. */
void quat_between(const vec3 *a, const vec3 *b, const vec3 *fallback, quat *out);

#endif

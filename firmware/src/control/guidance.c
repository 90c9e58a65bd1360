#include "control/guidance.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

#define GUIDANCE_DEG (3.14159265358979f / 180.0f)
/* Moon2.0's spin-axis tilt (reference: cos e = 0.9175). */
#define GUIDANCE_MOON2_COS_E 0.9175f
/* A position shorter than this is no position. */
#define GUIDANCE_MIN_RADIUS_M 1.0f

void guidance_moon2_spin_axis(vec3 *out)
{
    const float c = GUIDANCE_MOON2_COS_E;
    vec3_set(out, 0.0f, sqrtf(1.0f - c * c), c);
}

guidance_params guidance_params_from_init(float launch_alt_m, float start_alt_m,
                                          float end_alt_m, float start_angle_deg,
                                          float end_angle_deg, float heading_deg)
{
    guidance_params g = {
        .launch_alt_m = launch_alt_m,
        .start_alt_m = start_alt_m,
        .end_alt_m = end_alt_m,
        .start_angle_rad = start_angle_deg * GUIDANCE_DEG,
        .end_angle_rad = end_angle_deg * GUIDANCE_DEG,
        .cos_heading = cosf(heading_deg * GUIDANCE_DEG),
        .sin_heading = sinf(heading_deg * GUIDANCE_DEG),
    };
    guidance_moon2_spin_axis(&g.spin_axis);
    return g;
}

float guidance_pitch_angle(const guidance_params *g, float alt_m)
{
    float x0, x1, y0, y1;
    if (alt_m >= g->end_alt_m) {
        return g->end_angle_rad;
    }
    if (alt_m >= g->start_alt_m) {
        x0 = g->start_alt_m;
        x1 = g->end_alt_m;
        y0 = g->start_angle_rad;
        y1 = g->end_angle_rad;
    } else if (g->launch_alt_m >= g->start_alt_m) {
        return g->start_angle_rad; /* launched above StartAlt: no first segment */
    } else if (alt_m <= g->launch_alt_m) {
        return 0.0f;
    } else {
        x0 = g->launch_alt_m;
        x1 = g->start_alt_m;
        y0 = 0.0f;
        y1 = g->start_angle_rad;
    }
    return y0 + (y1 - y0) * (alt_m - x0) / (x1 - x0);
}

/* Local east: the spin axis crossed with up; at a pole any horizontal (x
 * crossed with up, or y where up lies along x). */
static void local_east(const vec3 *axis, const vec3 *up, vec3 *east)
{
    vec3 from = *axis, cross;
    for (uint8_t k = 0; k < 3u; k++) {
        vec3_cross(&from, up, &cross);
        if (vec3_normalize(&cross, 1e-6f, east)) {
            return;
        }
        vec3_set(&from, k == 0u ? 1.0f : 0.0f, k == 0u ? 0.0f : 1.0f, 0.0f);
    }
}

__attribute__((noinline)) bool guidance_local_axes(const guidance_params *g, const vec3 *to_centre, vec3 *up,
                         vec3 *toward)
{
    vec3 east, north;
    vec3_scale(to_centre, -1.0f, up);
    if (!vec3_normalize(up, GUIDANCE_MIN_RADIUS_M, up)) {
        return false;
    }
    local_east(&g->spin_axis, up, &east);
    vec3_cross(up, &east, &north);
    vec3_combine(&north, g->cos_heading, &east, g->sin_heading, toward);
    return true;
}

#if GUIDANCE_WITH_FAST_DIRECTION
/* True when v is neither infinite nor NaN: a test of its exponent bits,
 * no library compare. */
static bool finite_bits(float v)
{
    uint32_t bits;
    memcpy(&bits, &v, sizeof bits);
    return (bits & 0x7f800000u) != 0x7f800000u;
}

/* The same direction as the construction below (guidance_local_axes, then
 * up and toward combined and normalised), in fewer float operations: about
 * 30 multiplies, two square roots and two divides where that took 46, three
 * and four (docs/protocol.md, "Line rate"). With r = -to_centre, u = r/|r|
 * and e' = axis x u (east, unnormalised):
 *   north = u x e' / |e'|, east = e' / |e'|,
 *   dir = cos(pitch) u + sin(pitch)/|e'| (cos h (u x e') + sin h e').
 * up and toward are orthonormal, so dir is a unit vector to float rounding
 * and is not normalised again. guidance_prepare() works out what depends on
 * the position, finish_direction() the rest. Near a pole (|e'| < 1e-6)
 * east is the general construction's. */
bool guidance_prepare(const guidance_params *g, const vec3 *to_centre, guidance_prepared *prep)
{
    prep->valid = false;
    const float rx = -to_centre->c[0], ry = -to_centre->c[1], rz = -to_centre->c[2];
    const float rr = rx * rx + ry * ry + rz * rz;
    /* |r| >= 1 m and finite (a NaN fails the first test) */
    if (!(rr >= GUIDANCE_MIN_RADIUS_M * GUIDANCE_MIN_RADIUS_M) || !finite_bits(rr)) {
        return false;
    }
    const float inv_r = 1.0f / sqrtf(rr);
    const float ux = rx * inv_r, uy = ry * inv_r, uz = rz * inv_r;
    const float *a = g->spin_axis.c;
    const float ex = a[1] * uz - a[2] * uy;
    const float ey = a[2] * ux - a[0] * uz;
    const float ez = a[0] * uy - a[1] * ux;
    const float ee = ex * ex + ey * ey + ez * ez;
    if (!(ee >= 1e-12f)) {
        return false; /* at a pole: the general construction */
    }
    const float nx = uy * ez - uz * ey;
    const float ny = uz * ex - ux * ez;
    const float nz = ux * ey - uy * ex;
    const float ch = g->cos_heading, sh = g->sin_heading;
    prep->to_centre = *to_centre;
    prep->inv_r = inv_r;
    prep->inv_e = 1.0f / sqrtf(ee);
    vec3_set(&prep->t, ch * nx + sh * ex, ch * ny + sh * ey, ch * nz + sh * ez);
    prep->valid = true;
    return true;
}

/* dir = cos(pitch) u + sin(pitch) inv_e t, from a valid preparation. */
static bool finish_direction(const guidance_params *g, const guidance_prepared *prep,
                             float alt_m, vec3 *out)
{
    const float *c = prep->to_centre.c;
    const float inv_r = prep->inv_r;
    const float ux = -c[0] * inv_r, uy = -c[1] * inv_r, uz = -c[2] * inv_r;
    const float pitch = guidance_pitch_angle(g, alt_m);
    const float cp = cosf(pitch);
    const float sp = sinf(pitch);
    const float k = sp * prep->inv_e;
    const float dx = cp * ux + k * prep->t.c[0];
    const float dy = cp * uy + k * prep->t.c[1];
    const float dz = cp * uz + k * prep->t.c[2];
    if (!finite_bits(dx) || !finite_bits(dy) || !finite_bits(dz)) {
        return false; /* a NaN heading or pitch from the INIT */
    }
    vec3_set(out, dx, dy, dz);
    return true;
}

static bool general_direction(const guidance_params *g, const vec3 *to_centre, float alt_m,
                              vec3 *out);

bool guidance_direction_prepared(const guidance_params *g, const guidance_prepared *prep,
                                 const vec3 *to_centre, float alt_m, vec3 *out)
{
    if (!isfinite(alt_m)) {
        return false;
    }
    guidance_prepared here;
    if (!prep->valid || memcmp(&prep->to_centre, to_centre, sizeof *to_centre) != 0) {
        (void)guidance_prepare(g, to_centre, &here);
        prep = &here;
    }
    if (prep->valid && finish_direction(g, prep, alt_m, out)) {
        return true;
    }
    return general_direction(g, to_centre, alt_m, out);
}
#endif

/* The general construction: local axes, combined, normalised. */
static bool general_direction(const guidance_params *g, const vec3 *to_centre, float alt_m,
                              vec3 *out)
{
    vec3 up, toward, dir;
    if (!guidance_local_axes(g, to_centre, &up, &toward)) {
        return false;
    }
    const float pitch = guidance_pitch_angle(g, alt_m);
    vec3_combine(&up, cosf(pitch), &toward, sinf(pitch), &dir);
    return vec3_normalize(&dir, 0.5f, out);
}

bool guidance_direction(const guidance_params *g, const vec3 *to_centre, float alt_m,
                        vec3 *out)
{
#if GUIDANCE_WITH_FAST_DIRECTION
    const guidance_prepared none = {.valid = false};
    return guidance_direction_prepared(g, &none, to_centre, alt_m, out);
#else
    if (!isfinite(alt_m)) {
        return false;
    }
    return general_direction(g, to_centre, alt_m, out);
#endif
}

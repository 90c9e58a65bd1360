/* guidance.h: the launcher's thrust direction, a pitch program in altitude.
 *
 * The angle from the local vertical is piecewise linear in altitude through
 * (launch altitude, 0), (StartAlt, StartAngle), (EndAlt, EndAngle), held at
 * EndAngle above EndAlt; when the launch altitude is above StartAlt the
 * first segment is skipped. The tilt is towards the launch heading, with
 * north and east at the current position from the planet's spin axis
 * (docs/guidance.md). */
#ifndef GUIDANCE_H
#define GUIDANCE_H

#include <stdbool.h>

#include "control/vec3.h"

typedef struct {
    float launch_alt_m;
    float start_alt_m, end_alt_m;
    float start_angle_rad, end_angle_rad;
    float cos_heading, sin_heading; /* heading clockwise from north, worked out once */
    vec3 spin_axis;          /* unit, simulator frame */
} guidance_params;

/* The Moon2.0 frame's spin axis: (0, sin e, cos e) with cos e = 0.9175. */
void guidance_moon2_spin_axis(vec3 *out);

/* Params from INIT's fields (degrees, metres). */
guidance_params guidance_params_from_init(float launch_alt_m, float start_alt_m,
                                          float end_alt_m, float start_angle_deg,
                                          float end_angle_deg, float heading_deg);

/* Pitch angle from the vertical (radians) at altitude alt_m. */
float guidance_pitch_angle(const guidance_params *g, float alt_m);

/* The local vertical (up, unit) and the horizontal unit vector along the
 * launch heading (toward) at the position whose vector to the planet's
 * centre is to_centre. False when there is no position (NaN, zero). */
bool guidance_local_axes(const guidance_params *g, const vec3 *to_centre, vec3 *up,
                         vec3 *toward);

/* Unit thrust direction for a vehicle whose vector to the planet's centre
 * is to_centre (DATA's eX, eY, eZ) at altitude alt_m. False when the
 * inputs cannot give a direction (NaN, zero position): keep the last one. */
bool guidance_direction(const guidance_params *g, const vec3 *to_centre, float alt_m,
                        vec3 *out);

/* 1: the direction in fewer float operations, and in two parts (the
 * geometry of the position, then the pitch); 0: only the general
 * construction, the smaller image (the 168's). */
#ifndef GUIDANCE_WITH_FAST_DIRECTION
#define GUIDANCE_WITH_FAST_DIRECTION 1
#endif

#if GUIDANCE_WITH_FAST_DIRECTION
/* The part of the direction that depends on the position only, worked out
 * as soon as DATA's eX, eY, eZ are in (docs/protocol.md, "Line rate"). */
typedef struct {
    vec3 to_centre;   /* the position it was prepared for */
    float inv_r;      /* 1 / |to_centre| */
    float inv_e;      /* 1 / |axis x up| */
    vec3 t;           /* cos h (up x e') + sin h e', e' = axis x up */
    bool valid;       /* false: nothing prepared, or a position with no east */
} guidance_prepared;

/* Prepares the position's part; false (and prep->valid false) when the
 * position is not one (NaN, under 1 m) or lies at a pole. */
bool guidance_prepare(const guidance_params *g, const vec3 *to_centre, guidance_prepared *prep);
/* guidance_direction() with the position's part from prep when it was
 * prepared for this very to_centre (bit for bit), else worked out here: the
 * same result either way. */
bool guidance_direction_prepared(const guidance_params *g, const guidance_prepared *prep,
                                 const vec3 *to_centre, float alt_m, vec3 *out);
#endif

#endif

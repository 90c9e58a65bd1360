/* geomag.h: the on-board geomagnetic field model of the satellite law: a
 * tilted dipole with the IGRF-14 degree-1 Gauss coefficients of the epoch,
 * and the Moon2.0 frame's turn into planet-fixed axes (docs/protocol.md,
 * "The simulator frame"), all in float32.
 *
 * Dipole (the n = 1 terms of the IGRF potential,
 * V = a (a/r)^2 (g10 cos th + (g11 cos ph + h11 sin ph) sin th)):
 *     B = (a/r)^3 (3 (g . r^) r^ - g),  g = (g11, h11, g10)
 * in planet-fixed axes (x to latitude 0 longitude 0, z to the north pole),
 * a = 6371.2 km the IGRF reference radius. docs/control.md gives its error
 * against the whole IGRF. */
#ifndef GEOMAG_H
#define GEOMAG_H

#include <stdint.h>

#include "control/vec3.h"

#define GEOMAG_REF_RADIUS_M 6371200.0f
#define GEOMAG_FIRST_YEAR 2000     /* the table's span: dates outside are clamped */
#define GEOMAG_LAST_YEAR 2030
#define GEOMAG_EPOCHS 7u           /* 2000, 2005, ..., 2030 */

/* g = (g11, h11, g10), nT. */
typedef struct {
    vec3 g;
} geomag_dipole;

/* The coefficients at a decimal year (linear between the 5-year epochs, as
 * IGRF is defined; clamped to 2000..2030). */
void geomag_dipole_at(float year, geomag_dipole *out);
/* The dipole field in tesla at planet-fixed position r (m). False (out
 * untouched) when r is not finite or inside 1 km of the centre. */
bool geomag_field_fixed(const geomag_dipole *d, const vec3 *r, vec3 *out);

/* Days from 1970-01-01 to the civil date (proleptic Gregorian). */
int32_t geomag_days_from_civil(int16_t year, uint8_t month, uint8_t day);
/* The decimal year of a date and the seconds since its 00:00 UTC. */
float geomag_decimal_year(int16_t year, uint8_t month, uint8_t day, float seconds);
/* Moon2.0's Greenwich angle (rad, 0..2 pi) at the date and seconds of UT:
 * the Earth's heliocentric ecliptic longitude (Standish's J2000 mean
 * elements, the equation of the centre to e^3) plus 15 deg per hour. */
float geomag_moon2_greenwich(int16_t year, uint8_t month, uint8_t day, float seconds);

/* Simulator frame <-> planet-fixed axes when the Greenwich meridian is at
 * angle theta (rad) from the equinox: out may alias v. */
void geomag_frame_to_fixed(float theta, const vec3 *v, vec3 *out);
void geomag_fixed_to_frame(float theta, const vec3 *v, vec3 *out);

#endif

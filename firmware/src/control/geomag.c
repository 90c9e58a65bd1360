/* geomag.c: the tilted-dipole field model and the Moon2.0 frame (geomag.h). */
#include "control/geomag.h"

#include <math.h>

#include "board.h"

#define GEOMAG_TWO_PI 6.28318530717959f
#define GEOMAG_DEG 0.0174532925199433f
#define GEOMAG_COS_E 0.9175f                  /* Moon2.0's obliquity (docs/protocol.md) */
#define GEOMAG_NT 1.0e-9f
#define GEOMAG_MIN_RADIUS_M 1000.0f

/* IGRF-14, degree 1, nT: g10, g11, h11 at 2000, 2005, ..., 2030, from
 * ppigrf's IGRF14.shc (the IGRF-14 release, doi:10.5281/zenodo.14012302).
 * 2000..2020 are the definitive DGRF values, 2025 the IGRF, and the 2030
 * column is 2025 plus five years of the 2025-30 secular variation (g10
 * +12.6, g11 +10.0, h11 -21.5 nT/yr), as that file writes it. Rounded to
 * whole nT (at most 0.5 nT, 2e-5 of the dipole). In flash on the AVR. */
static const int16_t geomag_table[GEOMAG_EPOCHS][3] BOARD_ROM = {
    {-29619, -1728, 5186},   /* 2000: -29619.4  -1728.2   5186.1 */
    {-29555, -1669, 5078},   /* 2005: -29554.63 -1669.05  5077.99 */
    {-29497, -1586, 4944},   /* 2010: -29496.57 -1586.42  4944.26 */
    {-29441, -1502, 4796},   /* 2015: -29441.46 -1501.77  4795.99 */
    {-29403, -1451, 4653},   /* 2020: -29403.41 -1451.37  4653.35 */
    {-29350, -1410, 4546},   /* 2025: -29350.0  -1410.3   4545.5 */
    {-29287, -1360, 4438},   /* 2030: -29287.0  -1360.3   4438.0 */
};

void geomag_dipole_at(float year, geomag_dipole *out)
{
    float x = (year - (float)GEOMAG_FIRST_YEAR) / 5.0f;
    if (!(x > 0.0f)) {
        x = 0.0f; /* before 2000, and NaN */
    } else if (x > (float)(GEOMAG_EPOCHS - 1u)) {
        x = (float)(GEOMAG_EPOCHS - 1u);
    }
    uint8_t k = (uint8_t)x;
    if (k >= GEOMAG_EPOCHS - 1u) {
        k = GEOMAG_EPOCHS - 2u;
    }
    const float f = x - (float)k;
    /* table order g10, g11, h11; vector order (g11, h11, g10) */
    for (uint8_t i = 0; i < 3u; i++) {
        const uint8_t col = (uint8_t)(i == 2u ? 0u : i + 1u);
        const float a = (float)BOARD_ROM_I16(&geomag_table[k][col]);
        const float b = (float)BOARD_ROM_I16(&geomag_table[k + 1u][col]);
        out->g.c[i] = a + (b - a) * f;
    }
}

bool geomag_field_fixed(const geomag_dipole *d, const vec3 *r, vec3 *out)
{
    vec3 u;
    const float radius = vec3_norm(r);
    if (!isfinite(radius) || !vec3_normalize(r, GEOMAG_MIN_RADIUS_M, &u)) {
        return false;
    }
    const float q = GEOMAG_REF_RADIUS_M / radius;
    const float scale = q * q * q * GEOMAG_NT;
    /* (a/r)^3 (3 (g . u) u - g) */
    vec3_combine(&u, 3.0f * vec3_dot(&d->g, &u) * scale, &d->g, -scale, out);
    return true;
}

int32_t geomag_days_from_civil(int16_t year, uint8_t month, uint8_t day)
{
    /* Eras of 400 years, March-based months (the usual civil-to-days count). */
    int32_t y = (int32_t)year - (month <= 2u ? 1 : 0);
    const int32_t era = (y >= 0 ? y : y - 399) / 400;
    const int32_t yoe = y - era * 400;
    const int32_t m = (int32_t)month;
    const int32_t doy = (153 * (m > 2 ? m - 3 : m + 9) + 2) / 5 + (int32_t)day - 1;
    const int32_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    return era * 146097 + doe - 719468;
}

float geomag_decimal_year(int16_t year, uint8_t month, uint8_t day, float seconds)
{
    const int32_t start = geomag_days_from_civil(year, 1u, 1u);
    const int32_t next = geomag_days_from_civil((int16_t)(year + 1), 1u, 1u);
    const float days = (float)(geomag_days_from_civil(year, month, day) - start) + seconds / 86400.0f;
    return (float)year + days / (float)(next - start);
}

float geomag_moon2_greenwich(int16_t year, uint8_t month, uint8_t day, float seconds)
{
    /* Julian centuries of UTC from J2000.0 (2000-01-01 12:00) */
    const int32_t days = geomag_days_from_civil(year, month, day) - 10957;  /* 2000-01-01 */
    const float T = ((float)days + (seconds - 43200.0f) / 86400.0f) / 36525.0f;
    const float e = 0.01671022f - 3.804e-5f * T;
    /* mean longitude and longitude of perihelion, degrees */
    const float L = 100.46435f + (129597740.63f / 3600.0f) * T;
    const float perihelion = 102.94719f + (1198.28f / 3600.0f) * T;
    float M = (float)fmodf(L - perihelion, 360.0f) * GEOMAG_DEG;
    /* the equation of the centre to e^3 (error about e^4 = 8e-8 rad) */
    const float nu = M + (2.0f * e - 0.25f * e * e * e) * (float)sinf(M) +
                     1.25f * e * e * (float)sinf(2.0f * M) + (13.0f / 12.0f) * e * e * e * (float)sinf(3.0f * M);
    /* the orbit's inclination to the ecliptic is 5e-5 deg: longitude = perihelion + nu */
    float g = perihelion * GEOMAG_DEG + nu + (seconds / 3600.0f) * 15.0f * GEOMAG_DEG;
    g = (float)fmodf(g, GEOMAG_TWO_PI);
    return g < 0.0f ? g + GEOMAG_TWO_PI : g;
}

static float geomag_sin_e(void)
{
    return (float)sqrtf(1.0f - GEOMAG_COS_E * GEOMAG_COS_E);
}

void geomag_frame_to_fixed(float theta, const vec3 *v, vec3 *out)
{
    const float c = GEOMAG_COS_E, s = geomag_sin_e();
    /* ecliptic to equatorial (about X by -e), then the planet's turn theta about its axis */
    const float x = v->c[0], y = c * v->c[1] - s * v->c[2], z = s * v->c[1] + c * v->c[2];
    const float ct = (float)cosf(theta), st = (float)sinf(theta);
    vec3_set(out, ct * x + st * y, -st * x + ct * y, z);
}

void geomag_fixed_to_frame(float theta, const vec3 *v, vec3 *out)
{
    const float c = GEOMAG_COS_E, s = geomag_sin_e();
    const float ct = (float)cosf(theta), st = (float)sinf(theta);
    const float x = ct * v->c[0] - st * v->c[1], y = st * v->c[0] + ct * v->c[1], z = v->c[2];
    vec3_set(out, x, c * y + s * z, -s * y + c * z);
}

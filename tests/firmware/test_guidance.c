/* test_guidance.c: the pitch program against an independent construction.
 *
 * The firmware finds north and east with cross products of the spin axis
 * and the local vertical, in float32. The reference here builds them in
 * double from latitude and longitude in the equatorial frame, then turns
 * them about X into the ecliptic simulator frame (reference:
 * y' = cos e y + sin e z, z' = -sin e y + cos e z). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "control/guidance.h"
#include "control/vec3.h"

#define PI 3.14159265358979323846
#define DEG (PI / 180.0)
#define COS_E 0.9175
#define RADIUS 6378137.0

typedef struct {
    double x, y, z;
} dvec;

static dvec to_ecliptic(dvec q)
{
    const double s = sqrt(1.0 - COS_E * COS_E);
    dvec r = {q.x, COS_E * q.y + s * q.z, -s * q.y + COS_E * q.z};
    return r;
}

/* Up, north and east at planet-fixed latitude lat, angle lon from the
 * equatorial X axis, in the ecliptic frame. */
static void local_axes(double lat, double lon, dvec *up, dvec *north, dvec *east)
{
    dvec u = {cos(lat) * cos(lon), cos(lat) * sin(lon), sin(lat)};
    dvec n = {-sin(lat) * cos(lon), -sin(lat) * sin(lon), cos(lat)};
    dvec e = {-sin(lon), cos(lon), 0.0};
    *up = to_ecliptic(u);
    *north = to_ecliptic(n);
    *east = to_ecliptic(e);
}

static dvec expected_direction(double lat, double lon, double pitch, double heading)
{
    dvec up, north, east;
    local_axes(lat, lon, &up, &north, &east);
    double h[3] = {cos(heading) * north.x + sin(heading) * east.x,
                   cos(heading) * north.y + sin(heading) * east.y,
                   cos(heading) * north.z + sin(heading) * east.z};
    dvec d = {cos(pitch) * up.x + sin(pitch) * h[0], cos(pitch) * up.y + sin(pitch) * h[1],
              cos(pitch) * up.z + sin(pitch) * h[2]};
    return d;
}

static void assert_dir(dvec want, vec3 got, double tol)
{
    double err = fabs(want.x - (double)got.c[0]) + fabs(want.y - (double)got.c[1]) +
                 fabs(want.z - (double)got.c[2]);
    if (err > tol) {
        fail_msg("want (%.9f %.9f %.9f) got (%.9f %.9f %.9f)", want.x, want.y, want.z,
                 (double)got.c[0], (double)got.c[1], (double)got.c[2]);
    }
}

static vec3 to_centre_at(double lat, double lon, double alt)
{
    dvec up, north, east;
    local_axes(lat, lon, &up, &north, &east);
    double r = RADIUS + alt;
    vec3 v = {{(float)(-r * up.x), (float)(-r * up.y), (float)(-r * up.z)}};
    return v;
}

/* The documented DATA at T = 0 gives the documented CTRL vector: the local
 * vertical at the pad. */
static void test_documented_pad_vector(void **state)
{
    (void)state;
    guidance_params g = guidance_params_from_init(0.0f, 15000.0f, 91000.0f, 15.0f, 88.0f, 87.2f);
    vec3 out;
    const vec3 doc_to_centre = {{-968534.704408334f, -6278974.38685793f, -563074.387898972f}};
    assert_true(guidance_direction(&g, &doc_to_centre, 9.31322574615479E-10f, &out));
    dvec doc = {.151852289219914, .984452730767299, 8.82819525355084E-02};
    assert_dir(doc, out, 3e-7);
}

static void test_pitch_program_points(void **state)
{
    (void)state;
    guidance_params g = guidance_params_from_init(100.0f, 15000.0f, 91000.0f, 15.0f, 88.0f, 0.0f);
    const double cases[][2] = {
        {0.0, 0.0},           {100.0, 0.0},          {7550.0, 7.5},
        {15000.0, 15.0},      {53000.0, 51.5},       {91000.0, 88.0},
        {250000.0, 88.0},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        double got = (double)guidance_pitch_angle(&g, (float)cases[i][0]) / DEG;
        if (fabs(got - cases[i][1]) > 1e-4) {
            fail_msg("alt %g: pitch %g deg, want %g", cases[i][0], got, cases[i][1]);
        }
    }
    /* Launched from a balloon above StartAlt: the first segment is skipped. */
    guidance_params b = guidance_params_from_init(20000.0f, 15000.0f, 91000.0f, 15.0f, 88.0f, 0.0f);
    assert_true(fabs((double)guidance_pitch_angle(&b, 20000.0f) / DEG -
                     (15.0 + 73.0 * 5000.0 / 76000.0)) < 1e-4);
    assert_true(fabs((double)guidance_pitch_angle(&b, 10000.0f) / DEG - 15.0) < 1e-4);
}

/* Above StartAlt, at several sites and headings: the tilt and its
 * direction match the latitude/longitude construction. */
static void test_tilt_towards_heading(void **state)
{
    (void)state;
    const double sites[][2] = {{28.2, -16.6}, {0.0, 0.0}, {-45.0, 120.0}, {60.0, 200.0}};
    const double headings[] = {0.0, 87.2, 180.0, 270.0, 333.0};
    for (size_t s = 0; s < 4; s++) {
        for (size_t h = 0; h < 5; h++) {
            guidance_params g = guidance_params_from_init(0.0f, 15000.0f, 91000.0f, 15.0f, 88.0f,
                                                          (float)headings[h]);
            const double alt = 40000.0;
            const double pitch = (15.0 + 73.0 * (alt - 15000.0) / 76000.0) * DEG;
            const double lat = sites[s][0] * DEG, lon = sites[s][1] * DEG;
            vec3 out;
            const vec3 to_centre = to_centre_at(lat, lon, alt);
            assert_true(guidance_direction(&g, &to_centre, (float)alt, &out));
            assert_dir(expected_direction(lat, lon, pitch, headings[h] * DEG), out, 3e-6);
            assert_true(fabs((double)vec3_norm(&out) - 1.0) < 1e-6);
        }
    }
}

/* No position, no direction: the caller repeats its last command. */
static void test_no_direction_without_position(void **state)
{
    (void)state;
    guidance_params g = guidance_params_from_init(0.0f, 15000.0f, 91000.0f, 15.0f, 88.0f, 90.0f);
    vec3 out = {{7.0f, 7.0f, 7.0f}};
    const vec3 zero = {{0.0f, 0.0f, 0.0f}}, nan = {{NAN, 1.0f, 1.0f}},
               far = {{1e6f, 1.0f, 1.0f}}, inf = {{INFINITY, 1.0f, 1.0f}};
    assert_false(guidance_direction(&g, &zero, 100.0f, &out));
    assert_false(guidance_direction(&g, &nan, 100.0f, &out));
    assert_false(guidance_direction(&g, &far, NAN, &out));
    assert_false(guidance_direction(&g, &inf, 100.0f, &out));
    assert_true(out.c[0] == 7.0f && out.c[1] == 7.0f && out.c[2] == 7.0f);
}

/* At a pole east is undefined; the result is still a unit vector. */
static void test_pole_is_still_unit(void **state)
{
    (void)state;
    guidance_params g = guidance_params_from_init(0.0f, 15000.0f, 91000.0f, 15.0f, 88.0f, 45.0f);
    vec3 axis, out;
    guidance_moon2_spin_axis(&axis);
    vec3_scale(&axis, -6.4e6f, &axis);
    assert_true(guidance_direction(&g, &axis, 50000.0f, &out));
    assert_true(fabs((double)vec3_norm(&out) - 1.0) < 1e-6);
}

/* The direction in two parts (guidance_prepare, then
 * guidance_direction_prepared) is the one-part direction bit for bit; a
 * preparation for another position is not used, nor one that failed. */
static void test_prepared_direction_is_the_same(void **state)
{
    (void)state;
    const double sites[][2] = {{28.2, -16.6}, {0.0, 0.0}, {-45.0, 120.0}, {60.0, 200.0}};
    for (size_t s = 0; s < 4; s++) {
        guidance_params g = guidance_params_from_init(0.0f, 15000.0f, 91000.0f, 15.0f, 88.0f,
                                                      87.2f);
        const vec3 here = to_centre_at(sites[s][0] * DEG, sites[s][1] * DEG, 40000.0);
        const vec3 there = to_centre_at(sites[(s + 1u) % 4u][0] * DEG,
                                        sites[(s + 1u) % 4u][1] * DEG, 40000.0);
        vec3 one, two, other;
        assert_true(guidance_direction(&g, &here, 40000.0f, &one));
        guidance_prepared prep;
        assert_true(guidance_prepare(&g, &here, &prep));
        assert_true(guidance_direction_prepared(&g, &prep, &here, 40000.0f, &two));
        assert_memory_equal(one.c, two.c, sizeof one.c);
        /* prepared for here, asked for there: there's own direction */
        assert_true(guidance_direction(&g, &there, 40000.0f, &one));
        assert_true(guidance_direction_prepared(&g, &prep, &there, 40000.0f, &other));
        assert_memory_equal(one.c, other.c, sizeof one.c);
    }
    /* a position with no east (a pole) prepares nothing, and is still answered */
    guidance_params g = guidance_params_from_init(0.0f, 15000.0f, 91000.0f, 15.0f, 88.0f, 45.0f);
    vec3 axis, out;
    guidance_moon2_spin_axis(&axis);
    vec3_scale(&axis, -6.4e6f, &axis);
    guidance_prepared prep;
    assert_false(guidance_prepare(&g, &axis, &prep));
    assert_false(prep.valid);
    assert_true(guidance_direction_prepared(&g, &prep, &axis, 50000.0f, &out));
    assert_true(fabs((double)vec3_norm(&out) - 1.0) < 1e-6);
    const vec3 nan = {{NAN, 1.0f, 1.0f}};
    assert_false(guidance_prepare(&g, &nan, &prep));
    assert_false(guidance_direction_prepared(&g, &prep, &nan, 50000.0f, &out));
}

static void test_normalize(void **state)
{
    (void)state;
    vec3 out;
    const vec3 tiny = {{3e-18f, 4e-18f, 0.0f}}, zero = {{0.0f, 0.0f, 0.0f}},
               short_v = {{0.3f, 0.4f, 0.0f}};
    assert_true(vec3_normalize(&tiny, 0.0f, &out));
    assert_true(fabs((double)out.c[0] - 0.6) < 1e-6 && fabs((double)out.c[1] - 0.8) < 1e-6);
    assert_false(vec3_normalize(&zero, 0.0f, &out));
    assert_false(vec3_normalize(&short_v, 1.0f, &out));
    const vec3 nan = {{NAN, 0.0f, 1.0f}}, inf = {{0.0f, INFINITY, 1.0f}};
    assert_false(vec3_normalize(&nan, 0.0f, &out));
    assert_false(vec3_normalize(&inf, 0.0f, &out));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_documented_pad_vector),
        cmocka_unit_test(test_pitch_program_points),
        cmocka_unit_test(test_tilt_towards_heading),
        cmocka_unit_test(test_no_direction_without_position),
        cmocka_unit_test(test_pole_is_still_unit),
        cmocka_unit_test(test_prepared_direction_is_the_same),
        cmocka_unit_test(test_normalize),
    };
    return cmocka_run_group_tests_name("guidance", tests, NULL, NULL);
}

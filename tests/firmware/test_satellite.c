/* test_satellite.c: the satellite law and its parts against independent
 * truths:
 *  - the dipole field model against ppigrf 2.x's own IGRF-14 evaluation cut
 *    to degree 1, ppigrf.igrf_gc(r_km, colat, lon, date, max_degree=1),
 *    turned from (Br, Btheta, Bphi) into planet-fixed x, y, z (the values
 *    and the call are in the comments);
 *  - the Greenwich angle against the host's moonloop.frames
 *    moon2_greenwich_angle (double precision, Kepler's equation solved by
 *    Newton) and the frame against the recorded Moon2.0 pad position;
 *  - the cross-product law, B-dot, the two-coil least squares and the duty
 *    mapping against values worked by hand;
 *  - the law's magnetometer window, its B-dot command and its start-up
 *    attitude. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <string.h>

#include <cmocka.h>

#include "control/geomag.h"
#include "control/law.h"
#include "control/law_satellite.h"
#include "control/magctl.h"
#include "control/quat.h"
#include "near.h"

#define NT 1e-9
#define PI 3.14159265358979323846

/* ---- the field model --------------------------------------------------- */

static void check_dipole(float year, const float pos_m[3], const double want_nt[3])
{
    geomag_dipole d;
    geomag_dipole_at(year, &d);
    vec3 r, b;
    vec3_set(&r, pos_m[0], pos_m[1], pos_m[2]);
    assert_true(geomag_field_fixed(&d, &r, &b));
    for (int i = 0; i < 3; i++) {
        /* the table's whole-nT rounding (<= 0.5 nT a coefficient) and float32 */
        assert_near(b.c[i], want_nt[i] * NT, 3.0 * NT);
    }
}

/* ppigrf.igrf_gc(6771.2, 60, 30, datetime(2025,1,1), max_degree=1):
 * Br -22932.750, Btheta -21612.055, Bphi -3866.704 nT; at r = 6771.2 km,
 * colatitude 60, longitude 30: x, y, z = (5078400, 2932015.607, 3385600) m,
 * B = (-24624.505, -18681.850, 7250.214) nT. */
static void test_dipole_2025_matches_ppigrf_degree_1(void **state)
{
    (void)state;
    const float pos[3] = {5078400.0f, 2932015.607f, 3385600.0f};
    const double want[3] = {-24624.50543958, -18681.8498337, 7250.21376308};
    check_dipole(2025.0f, pos, want);
}

/* ppigrf.igrf_gc(6621.2, 120, -100, datetime(2007,7,2,12), max_degree=1):
 * Br 19126.453, Btheta -24854.063, Bphi 2203.505 nT (2007.5: halfway
 * between the 2005 and 2010 DGRF). */
static void test_dipole_2007_interpolates_the_dgrf(void **state)
{
    (void)state;
    const float pos[3] = {-995720.7741343f, -5647013.12376352f, -3310600.0f};
    const double want[3] = {-2864.20946183, -28933.22138217, 11961.0240667};
    check_dipole(2007.5f, pos, want);
}

/* ppigrf.igrf_gc(7000, 10, 200, datetime(2028,1,1), max_degree=1):
 * Br -43592.789, Btheta -3662.963, Bphi 3530.886 nT (the 2025-30 secular
 * variation). 2028-01-01 is 2028.0. */
static void test_dipole_2028_follows_the_secular_variation(void **state)
{
    (void)state;
    const float pos[3] = {-1142231.37816574f, -415738.22229719f, 6893654.27108546f};
    const double want[3] = {11710.69406707, 504.85343085, -42294.45003316};
    check_dipole(2028.0f, pos, want);
}

/* At the north pole B = (a/r)^3 2 g10 z^ (g10 < 0: pointing down); on the
 * equator at longitude 0, B_z = -g10 (a/r)^3: the field points north. */
static void test_dipole_poles_and_equator(void **state)
{
    (void)state;
    geomag_dipole d;
    geomag_dipole_at(2025.0f, &d);
    assert_near(d.g.c[2], -29350.0, 1e-3);
    assert_near(d.g.c[0], -1410.0, 1e-3);
    assert_near(d.g.c[1], 4546.0, 1e-3);
    vec3 r, b;
    vec3_set(&r, 0.0f, 0.0f, 6371200.0f);
    assert_true(geomag_field_fixed(&d, &r, &b));
    assert_near(b.c[2], 2.0 * -29350.0 * NT, 0.05 * NT);  /* float32: 1e-7 of 59 uT */
    assert_near(b.c[0], 1410.0 * NT, 0.05 * NT);   /* -g11 */
    assert_near(b.c[1], -4546.0 * NT, 0.05 * NT);  /* -h11 */
    vec3_set(&r, 2.0f * 6371200.0f, 0.0f, 0.0f);   /* (a/r)^3 = 1/8 */
    assert_true(geomag_field_fixed(&d, &r, &b));
    assert_near(b.c[2], 29350.0 / 8.0 * NT, 0.05 * NT);
    assert_near(b.c[0], 2.0 * -1410.0 / 8.0 * NT, 0.05 * NT);
}

static void test_dipole_clamps_dates_and_refuses_no_position(void **state)
{
    (void)state;
    geomag_dipole d;
    geomag_dipole_at(1990.0f, &d);
    assert_near(d.g.c[2], -29619.0, 1e-3);
    geomag_dipole_at(2040.0f, &d);
    assert_near(d.g.c[2], -29287.0, 1e-3);
    geomag_dipole_at(NAN, &d);
    assert_near(d.g.c[2], -29619.0, 1e-3);
    vec3 r, b = {{1.0f, 2.0f, 3.0f}};
    vec3_set(&r, 10.0f, 0.0f, 0.0f);
    assert_false(geomag_field_fixed(&d, &r, &b));
    vec3_set(&r, NAN, 0.0f, 0.0f);
    assert_false(geomag_field_fixed(&d, &r, &b));
    assert_near(b.c[0], 1.0, 0.0);
}

static void test_calendar(void **state)
{
    (void)state;
    assert_int_equal(geomag_days_from_civil(1970, 1, 1), 0);
    assert_int_equal(geomag_days_from_civil(2000, 1, 1), 10957);
    assert_int_equal(geomag_days_from_civil(2000, 3, 1), 11017);  /* 2000 is a leap year */
    assert_int_equal(geomag_days_from_civil(2007, 6, 26), 13690);
    /* 2007-07-02 12:00: day 182.5 of 365 */
    assert_near(geomag_decimal_year(2007, 7, 2, 43200.0f), 2007.5, 1e-4);
    assert_near(geomag_decimal_year(2028, 1, 1, 0.0f), 2028.0, 1e-6);
}

/* moonloop.frames.moon2_greenwich_angle: 2007-06-26 12:09:00 ->
 * 1.6873525797419173 rad; 2025-03-20 00:00:00 -> 3.1291082659022136;
 * 2030-12-31 23:59:59 -> 1.743863502251724. */
static void test_greenwich_angle_matches_the_host(void **state)
{
    (void)state;
    assert_near(geomag_moon2_greenwich(2007, 6, 26, 12 * 3600 + 9 * 60), 1.6873525797419173, 2e-4);
    assert_near(geomag_moon2_greenwich(2025, 3, 20, 0.0f), 3.1291082659022136, 2e-4);
    assert_near(geomag_moon2_greenwich(2030, 12, 31, 86399.0f), 1.743863502251724, 2e-4);
}

/* The documented DATA at T = 0 (docs/protocol.md): the vehicle at 28.2 N,
 * 16.6 W. Its position turned into planet-fixed axes with the Greenwich
 * angle of the documented INIT (2007-06-26 12:09:00) is
 * R (cos 28.2 cos -16.6, cos 28.2 sin -16.6, sin 28.2). */
static void test_frame_puts_the_documented_pad_at_its_latitude_and_longitude(void **state)
{
    (void)state;
    const float theta = geomag_moon2_greenwich(2007, 6, 26, 12 * 3600 + 9 * 60);
    vec3 r, fixed;
    vec3_set(&r, 968534.704408334f, 6278974.38685793f, 563074.387898972f);
    geomag_frame_to_fixed(theta, &r, &fixed);
    const double lat = 28.2 * PI / 180.0, lon = -16.6 * PI / 180.0;
    assert_near((double)fixed.c[0] / 6378137.0, cos(lat) * cos(lon), 2e-4);
    assert_near((double)fixed.c[1] / 6378137.0, cos(lat) * sin(lon), 2e-4);
    assert_near((double)fixed.c[2] / 6378137.0, sin(lat), 2e-4);
    vec3 back;
    geomag_fixed_to_frame(theta, &fixed, &back);
    for (int i = 0; i < 3; i++) {
        assert_near(back.c[i], r.c[i], 2.0);
    }
    /* the spin axis (0, sin e, cos e) is the planet's z at any angle */
    vec3 axis;
    vec3_set(&axis, 0.0f, sqrtf(1.0f - 0.9175f * 0.9175f), 0.9175f);
    geomag_frame_to_fixed(1.234f, &axis, &fixed);
    assert_near(fixed.c[2], 1.0, 1e-6);
    /* the equinox at theta = 90 deg is the planet's -y */
    vec3_set(&axis, 1.0f, 0.0f, 0.0f);
    geomag_frame_to_fixed((float)(PI / 2.0), &axis, &fixed);
    assert_near(fixed.c[1], -1.0, 1e-6);
}

/* ---- the laws and the coils ---------------------------------------------- */

/* w = (0.1, 0, 0) rad/s, B = (0, 20, 0) uT, k = 1e-6: w x B = (0, 0, 2e-6),
 * / |B|^2 = 4e-10 -> m = (0, 0, 5e-3) A m^2; its torque m x B =
 * (-1e-7, 0, 0) N m = -k w: the rate across B decays at k / I. */
static void test_cross_product_law(void **state)
{
    (void)state;
    vec3 w, b, m, torque;
    vec3_set(&w, 0.1f, 0.0f, 0.0f);
    vec3_set(&b, 0.0f, 2e-5f, 0.0f);
    magctl_cross_product(&w, &b, 1e-6f, &m);
    assert_near(m.c[0], 0.0, 1e-12);
    assert_near(m.c[1], 0.0, 1e-12);
    assert_near(m.c[2], 5e-3, 1e-8);
    vec3_cross(&m, &b, &torque);
    assert_near(torque.c[0], -1e-7, 1e-12);
    /* a rate along B gets no torque */
    vec3_set(&w, 0.0f, 0.3f, 0.0f);
    magctl_cross_product(&w, &b, 1e-6f, &m);
    assert_near(vec3_norm(&m), 0.0, 1e-12);
    /* no field, nothing */
    vec3_set(&b, 0.0f, 1e-7f, 0.0f);
    magctl_cross_product(&w, &b, 1e-6f, &m);
    assert_near(vec3_norm(&m), 0.0, 0.0);
}

/* b0 = (0, 20, 0) uT, b1 = (0, 20, -2) uT a second later (the body turning
 * at 0.1 rad/s about x: dB/dt = -w x B = (0, 0, -2e-6) T/s), k = 1e-6:
 * m = -k (b1 - b0) / (1 s |b1|^2) = 1e-6 * 2e-6 / 4.04e-10 = 4.9505e-3 along
 * z, the cross-product law's 5e-3 within the 1 % that |b1| differs. */
static void test_bdot_law(void **state)
{
    (void)state;
    vec3 b0, b1, m;
    vec3_set(&b0, 0.0f, 2e-5f, 0.0f);
    vec3_set(&b1, 0.0f, 2e-5f, -2e-6f);
    magctl_bdot(&b0, &b1, 1.0f, 1e-6f, &m);
    assert_near(m.c[2], 1e-6 * 2e-6 / 4.04e-10, 1e-8);
    assert_near(m.c[0], 0.0, 1e-12);
    assert_near(m.c[1], 0.0, 1e-12);
    magctl_bdot(&b0, &b1, 0.0f, 1e-6f, &m);
    assert_near(vec3_norm(&m), 0.0, 0.0);
}

/* B along +Y (20 uT): x^ x B = (0, 0, B), z^ x B = (-B, 0, 0), so a wanted
 * torque (tx, 0, tz) needs m_x = tz / B, m_z = -tx / B; with the relative
 * regularisation r the normal equations are (B^2 + r B^2) m = B t: each
 * divided by (1 + r). */
static void test_two_coil_least_squares_field_along_y(void **state)
{
    (void)state;
    vec3 t, b, m, got;
    vec3_set(&b, 0.0f, 2e-5f, 0.0f);
    vec3_set(&t, 1e-8f, 0.0f, -3e-8f);
    magctl_torque_to_dipole(&t, &b, 0.0f, &m);
    assert_near(m.c[0], -3e-8 / 2e-5, 1e-9);
    assert_near(m.c[1], 0.0, 0.0);
    assert_near(m.c[2], -1e-8 / 2e-5, 1e-9);
    vec3_cross(&m, &b, &got);   /* the torque it makes is the one wanted */
    assert_near(got.c[0], 1e-8, 1e-13);
    assert_near(got.c[2], -3e-8, 1e-13);
    magctl_torque_to_dipole(&t, &b, 0.05f, &m);
    assert_near(m.c[0], -3e-8 / 2e-5 / 1.05, 1e-9);
    assert_near(m.c[2], -1e-8 / 2e-5 / 1.05, 1e-9);
}

/* B along +X: the X coil makes nothing (m x B = 0 for m along B), the Z
 * coil only torque about Y (z^ x B = (0, B, 0)); a torque along B (x) is
 * out of reach whatever the coils do. m_z = ty B / (B^2 (1 + r)), m_x = 0
 * (its row is r B^2 m_x = 0). */
static void test_two_coil_least_squares_field_along_x(void **state)
{
    (void)state;
    vec3 t, b, m;
    vec3_set(&b, 3e-5f, 0.0f, 0.0f);
    vec3_set(&t, 5e-8f, 2e-8f, 7e-8f);
    magctl_torque_to_dipole(&t, &b, 0.05f, &m);
    assert_near(m.c[0], 0.0, 1e-9);
    assert_near(m.c[2], 2e-8 / 3e-5 / 1.05, 1e-7);
    /* unregularised the system is singular there: nothing, not a blow-up */
    magctl_torque_to_dipole(&t, &b, 0.0f, &m);
    assert_near(vec3_norm(&m), 0.0, 0.0);
}

/* m = (0.01, 5, -0.03) A m^2 at 0.02 A m^2 full scale: X 0.5, Z -1.5, so
 * both are scaled by 1 / 1.5: X 0.3333 -> 10922, Z -1 -> -32767; Y (no
 * coil) dropped. Within range nothing is scaled: (0.005, 0, 0.01) ->
 * 0.25, 0.5 -> 8192 (8191.75 rounded), 16384 (16383.5 rounded away). */
static void test_coil_duty_mapping(void **state)
{
    (void)state;
    vec3 m;
    int16_t d[2];
    vec3_set(&m, 0.01f, 5.0f, -0.03f);
    magctl_coil_duty(&m, 0.02f, d);
    assert_int_equal(d[0], 10922);
    assert_int_equal(d[1], -32767);
    vec3_set(&m, 0.005f, 0.0f, 0.01f);
    magctl_coil_duty(&m, 0.02f, d);
    assert_int_equal(d[0], 8192);
    assert_int_equal(d[1], 16384);
    vec3_set(&m, NAN, 0.0f, 0.01f);
    magctl_coil_duty(&m, 0.02f, d);
    assert_int_equal(d[0], 0);
    assert_int_equal(d[1], 0);
}

/* ---- the law ------------------------------------------------------------ */

static proto_init init_of(void)
{
    proto_init in;
    memset(&in, 0, sizeof in);
    in.year = 2025;
    in.month = 1;
    in.day = 1;
    in.stages = 2;
    return in;
}

/* A circular orbit 400 km up: the vehicle on the frame's +X, moving +Y. */
static void data_of(float *f, float t)
{
    for (int i = 0; i < PROTO_DATA_FIELDS; i++) {
        f[i] = 0.0f;
    }
    f[PROTO_DATA_T] = t;
    f[PROTO_DATA_EX] = -6778137.0f;
    f[PROTO_DATA_EVRY] = 7668.0f;
}

static law_imu_sample imu_of(float wx, float wy, float wz)
{
    law_imu_sample imu;
    memset(&imu, 0, sizeof imu);
    imu.rate_rad_s[0] = wx;
    imu.rate_rad_s[1] = wy;
    imu.rate_rad_s[2] = wz;
    imu.valid = true;
    return imu;
}

static void start(void)
{
    law_reset();
    const proto_init in = init_of();
    law_on_init(&in);
    float f[PROTO_DATA_FIELDS];
    data_of(f, 0.0f);
    law_ctrl c;
    law_compute(f, &c);
    law_accept(f, &c);
}

static law_actuators tick(const law_imu_sample *imu)
{
    law_tick(imu, SAT_TICK_S);
    law_actuators a;
    law_outputs(&a);
    return a;
}

/* The start-up attitude is the orbit frame: the camera axis +Y on nadir
 * (the DATA's own vector to the centre), so CTRL's Ut, Vt, Wt is it; St 6
 * (Satellite), Nt the INIT's stages, Rt 0. */
static void test_ctrl_carries_the_camera_axis_from_the_orbit_frame(void **state)
{
    (void)state;
    law_reset();
    const proto_init in = init_of();
    law_on_init(&in);
    float f[PROTO_DATA_FIELDS];
    data_of(f, 0.0f);
    law_ctrl c;
    law_compute(f, &c);
    assert_int_equal(c.st, 6);
    assert_int_equal(c.nt, 2);
    assert_near(c.rt, 0.0, 0.0);
    assert_false(c.held);
    assert_near(c.dir[0], -1.0, 1e-6);
    assert_near(c.dir[1], 0.0, 1e-6);
    assert_near(c.dir[2], 0.0, 1e-6);
    law_accept(f, &c);
    /* a turn about body z moves the camera axis y off nadir by the angle
     * turned, whatever the sense */
    law_imu_sample imu = imu_of(0.0f, 0.0f, 0.1f);
    for (int i = 0; i < 10; i++) {
        (void)tick(&imu);
    }
    law_compute(f, &c);
    /* 1 s at 0.1 rad/s: the camera axis 0.1 rad from nadir */
    assert_near(acos(-c.dir[0]), 0.1, 2e-4);
    /* a DATA without a position is held */
    f[PROTO_DATA_EX] = NAN;
    law_reset();
    law_on_init(&in);
    law_compute(f, &c);
    assert_true(c.held);
}

/* The window: the first tick after INIT turns the coils off and the next
 * reads the magnetometer; then every 10 ticks (1 s), the coils off at tick
 * 8 of the cycle, the read at tick 9. */
static void test_magnetometer_window(void **state)
{
    (void)state;
    start();
    law_imu_sample imu = imu_of(0.2f, 0.0f, 0.0f);
    law_mag_sample mag = {{0.0f, 2e-5f, 0.0f}, true};
    assert_false(law_mag_due());
    law_actuators a = tick(&imu);
    assert_int_equal(a.coil_q15[0], 0);
    assert_int_equal(a.coil_q15[1], 0);
    int due_at[8];
    int dues = 0;
    for (int t = 1; t < 61; t++) {
        const bool due = law_mag_due();
        if (due) {
            assert_true(dues < 8);
            due_at[dues++] = t;
            law_mag(&mag);
            mag.field_T[2] -= 4e-6f; /* turning: dB/dt = -w x B */
        }
        a = tick(&imu);
        if (t % 10 == 0 && t > 1) {
            /* tick 8 of the cycle (t = 10, 20, ...): the window opens */
            assert_int_equal(a.coil_q15[0], 0);
            assert_int_equal(a.coil_q15[1], 0);
        }
    }
    assert_int_equal(dues, 6);
    for (int i = 0; i < dues; i++) {
        assert_int_equal(due_at[i], 1 + 10 * i);
    }
}

/* B-dot through the law: samples 1 s apart, b0 = (0, 20, 0) uT, b1 = (0,
 * 20, -2) uT; k = I / 20 s = 1.773e-5 / 20 = 8.865e-7: m_z = k 2e-6 /
 * 4.04e-10 = 4.3886e-3 A m^2, duty 0.21943 of 0.02 A m^2 -> 7190 on the Z
 * coil (channel 1), X (channel 0) nothing. It holds over the cycle. */
static void test_bdot_command_reaches_the_z_coil(void **state)
{
    (void)state;
    start();
    law_imu_sample imu = imu_of(0.1f, 0.0f, 0.0f); /* above 1 deg/s: detumbling */
    (void)tick(&imu);                               /* the window */
    law_mag_sample mag = {{0.0f, 2e-5f, 0.0f}, true};
    assert_true(law_mag_due());
    law_mag(&mag);
    law_actuators a = tick(&imu);
    assert_int_equal(a.coil_q15[1], 0); /* one sample: no rate of change yet */
    for (int i = 0; i < 9; i++) {
        assert_false(law_mag_due());
        a = tick(&imu);
    }
    assert_true(law_mag_due());
    mag.field_T[2] = -2e-6f;
    law_mag(&mag);
    a = tick(&imu);
    assert_int_equal(a.coil_q15[0], 0);
    assert_int_equal(a.coil_q15[1], 7190);
    for (int i = 0; i < 8; i++) { /* ticks 0..7 of the cycle */
        a = tick(&imu);
        assert_int_equal(a.coil_q15[1], 7190);
    }
    a = tick(&imu); /* tick 8: the window */
    assert_int_equal(a.coil_q15[1], 0);
    assert_int_equal(law_satellite_mode(), SAT_MODE_DETUMBLE);
}

/* No magnetometer (the first read fails): no window again, the model's
 * field instead, and the coils on every tick. The model field through the
 * start-up attitude, worked by hand: the orbit frame of data_of() has
 * y_b = nadir = -X, z_b = the velocity = +Y, x_b = y_b x z_b = -Z (frame
 * axes), so B_body = (-B_z, -B_x, B_y) of the frame's field; the law's
 * dipole is then k (w x B_body) / |B|^2, k = I / 20 s, as duty of 0.02 A m^2
 * (the estimate has turned 0.02 rad about x in the two ticks, which
 * turns B_body back by as much). */
static void test_without_a_magnetometer_the_model_drives_every_tick(void **state)
{
    (void)state;
    start();
    law_imu_sample imu = imu_of(0.1f, 0.0f, 0.0f);
    (void)tick(&imu);
    const law_mag_sample none = {{0.0f, 0.0f, 0.0f}, false};
    assert_true(law_mag_due());
    law_mag(&none);
    law_actuators a = tick(&imu);

    const proto_init in = init_of();
    const float theta = geomag_moon2_greenwich((int16_t)in.year, in.month, in.day, 0.0f);
    geomag_dipole d;
    geomag_dipole_at(2025.0f, &d);
    vec3 r, fixed, bf, bframe;
    vec3_set(&r, 6778137.0f, 0.0f, 0.0f);
    geomag_frame_to_fixed(theta, &r, &fixed);
    assert_true(geomag_field_fixed(&d, &fixed, &bf));
    geomag_fixed_to_frame(theta, &bf, &bframe);
    const double bx = -(double)bframe.c[2], by0 = -(double)bframe.c[0], bz0 = (double)bframe.c[1];
    /* the body has turned th = 0.02 rad about x: a fixed vector seen from
     * it turns by -th, y' = cos th y + sin th z */
    const double th = 0.02, by = cos(th) * by0 + sin(th) * bz0;
    const double bz = -sin(th) * by0 + cos(th) * bz0;
    const double b2 = bx * bx + by * by + bz * bz, k = 1.773e-5 / 20.0, w = 0.1;
    /* w x B with w = (w, 0, 0): (0, -w bz, w by); only its X and Z reach coils */
    const double mz = k * w * by / b2;
    assert_near(a.coil_q15[0], 0.0, 1.0);
    assert_near(a.coil_q15[1] / 32767.0, mz / 0.02, 0.002 * fabs(mz / 0.02) + 2.0 / 32767.0);
    assert_true(fabs(mz / 0.02) > 0.02); /* a real command, not a rounding */
    for (int t = 0; t < 40; t++) {
        assert_false(law_mag_due());
        a = tick(&imu);
        assert_true(a.coil_q15[0] != 0 || a.coil_q15[1] != 0);
    }
}

/* Without a magnetometer the model's field is trusted only while the
 * gyro-only attitude can be within 60 deg: the bound grows at a residual
 * bias of 0.1 deg/s per axis (0.1 sqrt 3 = 0.17321 deg/s = 3.0230e-3 rad/s
 * as a norm) plus 2 % per axis of the rate (0.02 sqrt 3 = 0.034641) times
 * |w|. At |w| = 0.1 rad/s that is 6.4871e-3 rad/s: 60 deg (1.0472 rad) in
 * 161.43 s, tick 1614.3. The coils drive before and stay off after. */
static void test_without_a_magnetometer_the_model_is_trusted_for_a_bounded_time(void **state)
{
    (void)state;
    start();
    law_imu_sample imu = imu_of(0.1f, 0.0f, 0.0f);
    const law_mag_sample none = {{0.0f, 0.0f, 0.0f}, false};
    int driven = 0;
    for (int n = 1; n <= 2000; n++) {
        if (law_mag_due()) {
            law_mag(&none);
        }
        const law_actuators a = tick(&imu);
        const bool on = a.coil_q15[0] != 0 || a.coil_q15[1] != 0;
        if (n >= 1500 && n <= 1610) {
            driven += on ? 1 : 0;
        } else if (n >= 1618) {
            assert_false(on);
        }
    }
    assert_true(driven > 100);
    assert_int_equal(law_satellite_mode(), SAT_MODE_DETUMBLE);
}

/* An IMU read that failed: coils off at once. */
static void test_a_failed_imu_read_turns_the_coils_off(void **state)
{
    (void)state;
    start();
    law_imu_sample imu = imu_of(0.1f, 0.0f, 0.0f);
    (void)tick(&imu);
    law_mag_sample mag = {{0.0f, 2e-5f, 0.0f}, true};
    law_mag(&mag);
    law_actuators a = tick(&imu);
    for (int i = 0; i < 9; i++) {
        a = tick(&imu);
    }
    mag.field_T[2] = -2e-6f;
    law_mag(&mag);
    a = tick(&imu);
    assert_int_equal(a.coil_q15[1], 7190);
    imu.valid = false;
    a = tick(&imu);
    assert_int_equal(a.coil_q15[0], 0);
    assert_int_equal(a.coil_q15[1], 0);
}

/* The modes: below 1 deg/s rate hold; within 0.2 deg/s of the orbit's rate
 * for 300 ticks (30 s) pointing; above 3 deg/s detumbling again. */
static void test_modes(void **state)
{
    (void)state;
    start();
    law_imu_sample imu = imu_of(0.1f, 0.0f, 0.0f);
    (void)tick(&imu);
    assert_int_equal(law_satellite_mode(), SAT_MODE_DETUMBLE);
    /* the orbit's rate, 7668 / 6778137 = 1.1313e-3 rad/s about the frame's
     * +Z, which is the body's -X in the orbit frame (X = Y x Z = nadir x
     * velocity) */
    imu = imu_of(-1.1313e-3f, 0.0f, 0.0f);
    (void)tick(&imu);
    assert_int_equal(law_satellite_mode(), SAT_MODE_HOLD);
    for (int i = 0; i < 299; i++) { /* the tick that entered rate hold does not count */
        (void)tick(&imu);
    }
    assert_int_equal(law_satellite_mode(), SAT_MODE_HOLD);
    (void)tick(&imu);
    assert_int_equal(law_satellite_mode(), SAT_MODE_POINT);
    imu = imu_of(0.06f, 0.0f, 0.0f);
    (void)tick(&imu);
    assert_int_equal(law_satellite_mode(), SAT_MODE_DETUMBLE);
}

/* Hostile inputs (NaN, infinities, 1e38, zeros) in every field the law
 * reads, in the rates and in the magnetometer: nothing traps under the
 * sanitizers, CTRL's vector is a unit vector or held, the coils stay in
 * range. */
static void test_hostile_inputs_stay_bounded(void **state)
{
    (void)state;
    const float bad[] = {NAN, INFINITY, -INFINITY, 1e38f, -1e38f, 0.0f, 1e-38f};
    const int fields[] = {PROTO_DATA_T, PROTO_DATA_EX, PROTO_DATA_EY, PROTO_DATA_EZ,
                          PROTO_DATA_EVRX, PROTO_DATA_EVRY, PROTO_DATA_EVRZ};
    for (size_t fi = 0; fi < sizeof fields / sizeof fields[0]; fi++) {
        for (size_t bi = 0; bi < sizeof bad / sizeof bad[0]; bi++) {
            start();
            float f[PROTO_DATA_FIELDS];
            data_of(f, 1e4f);
            f[fields[fi]] = bad[bi];
            law_ctrl c;
            law_compute(f, &c);
            law_accept(f, &c);
            if (!c.held) {
                const double x = (double)c.dir[0], y = (double)c.dir[1], z = (double)c.dir[2];
                const double n = x * x + y * y + z * z;
                assert_near(n, 1.0, 1e-5);
            }
            law_imu_sample imu = imu_of(bad[bi], 0.1f, -bad[bi]);
            law_mag_sample mag = {{bad[bi], 2e-5f, -bad[bi]}, true};
            for (int t = 0; t < 25; t++) {
                if (law_mag_due()) {
                    law_mag(&mag);
                }
                law_actuators a = tick(&imu);
                assert_true(a.coil_q15[0] >= -32767 && a.coil_q15[0] <= 32767);
                assert_true(a.coil_q15[1] >= -32767 && a.coil_q15[1] <= 32767);
            }
            imu = imu_of(0.1f, 0.0f, 0.0f); /* and it recovers once the inputs are sane */
            data_of(f, 2e4f);
            law_compute(f, &c);
            law_accept(f, &c);
            law_actuators a = tick(&imu);
            assert_true(a.coil_q15[0] >= -32767 && a.coil_q15[0] <= 32767);
        }
    }
}

/* The seam's constants: a 100 ms tick; the DATA fields it reads. */
static void test_seam(void **state)
{
    (void)state;
    assert_int_equal(law_tick_period_us(), 100000u);
    assert_int_equal(law_last_data_field(), PROTO_DATA_EVRZ);
    assert_true(law_data_fields() & PROTO_FIELD(PROTO_DATA_EX));
    assert_true(law_data_fields() & PROTO_FIELD(PROTO_DATA_EVRZ));
    assert_false(law_data_fields() & PROTO_FIELD(PROTO_DATA_M));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_dipole_2025_matches_ppigrf_degree_1),
        cmocka_unit_test(test_dipole_2007_interpolates_the_dgrf),
        cmocka_unit_test(test_dipole_2028_follows_the_secular_variation),
        cmocka_unit_test(test_dipole_poles_and_equator),
        cmocka_unit_test(test_dipole_clamps_dates_and_refuses_no_position),
        cmocka_unit_test(test_calendar),
        cmocka_unit_test(test_greenwich_angle_matches_the_host),
        cmocka_unit_test(test_frame_puts_the_documented_pad_at_its_latitude_and_longitude),
        cmocka_unit_test(test_cross_product_law),
        cmocka_unit_test(test_bdot_law),
        cmocka_unit_test(test_two_coil_least_squares_field_along_y),
        cmocka_unit_test(test_two_coil_least_squares_field_along_x),
        cmocka_unit_test(test_coil_duty_mapping),
        cmocka_unit_test(test_ctrl_carries_the_camera_axis_from_the_orbit_frame),
        cmocka_unit_test(test_magnetometer_window),
        cmocka_unit_test(test_bdot_command_reaches_the_z_coil),
        cmocka_unit_test(test_without_a_magnetometer_the_model_drives_every_tick),
        cmocka_unit_test(test_without_a_magnetometer_the_model_is_trusted_for_a_bounded_time),
        cmocka_unit_test(test_a_failed_imu_read_turns_the_coils_off),
        cmocka_unit_test(test_modes),
        cmocka_unit_test(test_hostile_inputs_stay_bounded),
        cmocka_unit_test(test_seam),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

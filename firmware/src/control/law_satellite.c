/* law_satellite.c: the femto-satellite's attitude law (APP=satellite):
 * three gyros in, two coil pairs (body X and Z) out, and an optional
 * magnetometer (docs/control.md, "The satellite law").
 *
 * DATA: the position and velocity (and T, which the shell converts for
 * this application) give the on-board field model (a tilted IGRF-14
 * dipole, control/geomag.c), the nadir and the orbit's rate. The first DATA
 * after INIT also gives the starting attitude: the orbit frame, +Y to
 * nadir, +Z along the velocity (the launcher's flight direction).
 * Inner loop (10 Hz): the gyros propagate the attitude quaternion; the
 * field in body axes is the model turned by the estimate, or, with a
 * magnetometer, the last sample taken with the coils off, carried along by
 * the gyros. Modes: detumbling (the cross-product law on the model field,
 * or B-dot on the measured one), rate hold, pointing +Y at nadir. CTRL's
 * Ut, Vt, Wt carry the estimated camera axis (+Y) in the simulator frame. */
#include "control/law.h"

#include <math.h>
#include <string.h>

#include "control/geomag.h"
#include "control/law_satellite.h"
#include "control/magctl.h"
#include "control/quat.h"

#define SAT_EARTH_RATE_RAD_S 7.292115840742e-5f   /* docs/protocol.md */
#define SAT_SECONDS_PER_YEAR 31557600.0f           /* 365.25 days */
#define SAT_MIN_RADIUS_M 1000.0f
#define SAT_MAG_MISSES_MAX 5u                      /* failed reads before the model takes over */

enum { SAT_MAG_UNKNOWN = 0, SAT_MAG_PRESENT, SAT_MAG_ABSENT };

static struct {
    uint8_t stages;
    float greenwich0;          /* rad, at T = 0 (INIT's date and time) */
    float year0;               /* decimal year at T = 0 */
    bool have_attitude;
    quat attitude;             /* body to simulator frame */
    float drift_rad;           /* bound on the attitude's error since start-up */
    bool have_orbit;           /* the last DATA gave a position and velocity */
    vec3 field_frame;          /* model field, T, simulator frame */
    vec3 nadir_frame;          /* unit */
    vec3 orbit_rate_frame;     /* the orbit frame's rate, rad/s */
    uint8_t mode;
    uint16_t steady_ticks;
    uint8_t phase;             /* tick in the magnetometer cycle */
    uint8_t mag_state;
    uint8_t mag_misses;
    bool have_sample;          /* field_body holds a measurement */
    bool have_previous;        /* previous_sample is the one a cycle before */
    vec3 field_body;           /* the measured field, carried along by the gyros */
    vec3 previous_sample;
    vec3 bdot_dipole;          /* B-dot's command, held over a cycle */
    int16_t coil_q15[BOARD_COIL_COUNT];
} s_sat;

uint8_t law_last_data_field(void)
{
    return PROTO_DATA_EVRZ; /* position and inertial velocity */
}

uint32_t law_data_fields(void)
{
    return PROTO_FIELD(PROTO_DATA_EX) | PROTO_FIELD(PROTO_DATA_EY) | PROTO_FIELD(PROTO_DATA_EZ) |
           PROTO_FIELD(PROTO_DATA_EVRX) | PROTO_FIELD(PROTO_DATA_EVRY) |
           PROTO_FIELD(PROTO_DATA_EVRZ);
}

uint32_t law_tick_period_us(void)
{
    return SAT_TICK_US;
}

void law_reset(void)
{
    memset(&s_sat, 0, sizeof s_sat);
    s_sat.stages = 1u;
    s_sat.attitude.c[0] = 1.0f;
    s_sat.year0 = 2025.0f;
    s_sat.phase = SAT_OFF_TICK; /* the first tick opens a window: is there a magnetometer? */
}

LAW_NOINLINE void law_on_init(const proto_init *in)
{
    law_reset();
    s_sat.stages = in->stages;
    const float seconds = (float)in->hour * 3600.0f + (float)in->minute * 60.0f + (float)in->second;
    const int16_t year = (int16_t)in->year;
    s_sat.greenwich0 = geomag_moon2_greenwich(year, in->month, in->day, seconds);
    s_sat.year0 = geomag_decimal_year(year, in->month, in->day, seconds);
}

/* Position (from the vehicle's vector to the centre) and velocity; false
 * when they are not usable. */
static bool sat_orbit(const float *f, vec3 *nadir, vec3 *r, vec3 *v)
{
    const vec3 to_centre = {{f[PROTO_DATA_EX], f[PROTO_DATA_EY], f[PROTO_DATA_EZ]}};
    vec3_set(v, f[PROTO_DATA_EVRX], f[PROTO_DATA_EVRY], f[PROTO_DATA_EVRZ]);
    vec3_scale(&to_centre, -1.0f, r);
    return vec3_normalize(&to_centre, SAT_MIN_RADIUS_M, nadir) && isfinite(vec3_dot(v, v));
}

/* The orbit frame's attitude: +Y to nadir, +Z along the velocity's part
 * across it, +X = Y x Z. False without a usable position and velocity. */
LAW_NOINLINE static bool sat_orbit_attitude(const float *f, quat *out)
{
    const vec3 axis_x = {{1.0f, 0.0f, 0.0f}}, axis_y = {{0.0f, 1.0f, 0.0f}},
               axis_z = {{0.0f, 0.0f, 1.0f}};
    vec3 nadir, r, v, along, z;
    if (!sat_orbit(f, &nadir, &r, &v)) {
        return false;
    }
    vec3_combine(&v, 1.0f, &nadir, -vec3_dot(&v, &nadir), &along);
    if (!vec3_normalize(&along, 1e-3f, &along)) {
        return false;
    }
    quat tilt, turn;
    quat_between(&axis_y, &nadir, &axis_x, &tilt);
    quat_rotate(&tilt, &axis_z, &z);
    quat_between(&z, &along, &nadir, &turn);
    quat_mul(&turn, &tilt, out);
    return true;
}

LAW_NOINLINE void law_compute(const float *f, law_ctrl *out)
{
    out->st = 6;                 /* Satellite */
    out->nt = s_sat.stages;
    out->rt = 0.0f;
    quat estimate = s_sat.attitude;
    bool known = s_sat.have_attitude || sat_orbit_attitude(f, &estimate);
    const vec3 y_body = {{0.0f, 1.0f, 0.0f}};
    vec3 y;
    quat_rotate(&estimate, &y_body, &y);
    out->held = !known || !vec3_normalize(&y, 0.5f, &y);
    if (out->held) {
        vec3_set(&y, 0.0f, 1.0f, 0.0f);
    }
    memcpy(out->dir, y.c, sizeof out->dir);
}

LAW_NOINLINE void law_accept(const float *f, const law_ctrl *ctrl)
{
    (void)ctrl;
    vec3 nadir, r, v, fixed, field;
    if (!s_sat.have_attitude) {
        s_sat.have_attitude = sat_orbit_attitude(f, &s_sat.attitude);
    }
    const float t = f[PROTO_DATA_T];
    s_sat.have_orbit = false;
    if (!isfinite(t) || !sat_orbit(f, &nadir, &r, &v)) {
        return; /* keep the last field; the gyros carry on */
    }
    const float theta = s_sat.greenwich0 + SAT_EARTH_RATE_RAD_S * t;
    geomag_dipole dipole;
    geomag_dipole_at(s_sat.year0 + t / SAT_SECONDS_PER_YEAR, &dipole);
    geomag_frame_to_fixed(theta, &r, &fixed);
    if (!geomag_field_fixed(&dipole, &fixed, &field)) {
        return;
    }
    geomag_fixed_to_frame(theta, &field, &s_sat.field_frame);
    s_sat.nadir_frame = nadir;
    /* the orbit frame turns at r x v / |r|^2 */
    vec3_cross(&r, &v, &s_sat.orbit_rate_frame);
    vec3_scale(&s_sat.orbit_rate_frame, 1.0f / vec3_dot(&r, &r), &s_sat.orbit_rate_frame);
    s_sat.have_orbit = true;
}

bool law_mag_due(void)
{
    return s_sat.mag_state != SAT_MAG_ABSENT && s_sat.phase == SAT_OFF_TICK + 1u;
}

LAW_NOINLINE void law_mag(const law_mag_sample *mag)
{
    vec3 b;
    memcpy(b.c, mag->field_T, sizeof b.c);
    if (!mag->valid || !isfinite(vec3_dot(&b, &b))) {
        s_sat.have_previous = false;
        if (s_sat.mag_state == SAT_MAG_UNKNOWN || ++s_sat.mag_misses >= SAT_MAG_MISSES_MAX) {
            s_sat.mag_state = SAT_MAG_ABSENT; /* the model's field from now on */
            s_sat.have_sample = false;
        }
        vec3_set(&s_sat.bdot_dipole, 0.0f, 0.0f, 0.0f);
        return;
    }
    s_sat.mag_state = SAT_MAG_PRESENT;
    s_sat.mag_misses = 0;
    if (s_sat.have_previous) {
        magctl_bdot(&s_sat.previous_sample, &b, SAT_CYCLE_S,
                    SAT_INERTIA_KG_M2 / SAT_DETUMBLE_TAU_S, &s_sat.bdot_dipole);
    } else {
        vec3_set(&s_sat.bdot_dipole, 0.0f, 0.0f, 0.0f);
    }
    s_sat.previous_sample = b;
    s_sat.have_previous = true;
    s_sat.field_body = b;
    s_sat.have_sample = true;
}

static void sat_coils_off(void)
{
    s_sat.coil_q15[0] = 0;
    s_sat.coil_q15[1] = 0;
}

/* The field in body axes now: the measured one, or the model's through the
 * estimate. False when there is neither. */
static bool sat_field_body(vec3 *b)
{
    if (s_sat.mag_state == SAT_MAG_PRESENT) {
        *b = s_sat.field_body;
        return s_sat.have_sample;
    }
    if (!s_sat.have_attitude || !s_sat.have_orbit || !(s_sat.drift_rad < SAT_DRIFT_MAX_RAD)) {
        return false; /* no field the law can trust: the coils off */
    }
    quat_rotate_inverse(&s_sat.attitude, &s_sat.field_frame, b);
    return true;
}

/* The wanted torque (N m) in rate hold and pointing. */
static void sat_torque(const vec3 *rate, vec3 *torque)
{
    vec3 ref, drate;
    quat_rotate_inverse(&s_sat.attitude, &s_sat.orbit_rate_frame, &ref);
    vec3_combine(rate, 1.0f, &ref, -1.0f, &drate);
    if (s_sat.mode == SAT_MODE_HOLD) {
        vec3_scale(&drate, -SAT_INERTIA_KG_M2 * SAT_HOLD_KD, torque);
        return;
    }
    /* e = y x n: the turn that takes the camera axis onto nadir (|e| is the
     * sine of the angle; past 90 deg it is held at full length) */
    vec3 n, e;
    quat_rotate_inverse(&s_sat.attitude, &s_sat.nadir_frame, &n);
    vec3_set(&e, n.c[2], 0.0f, -n.c[0]);
    if (n.c[1] < 0.0f) {
        (void)vec3_normalize(&e, 1e-6f, &e);
    }
    vec3_combine(&e, SAT_INERTIA_KG_M2 * SAT_POINT_KP, &drate, -SAT_INERTIA_KG_M2 * SAT_POINT_KD,
                 torque);
}

static void sat_update_mode(const vec3 *rate)
{
    const float w = vec3_norm(rate);
    if (s_sat.mode == SAT_MODE_DETUMBLE) {
        if (w < SAT_DETUMBLED_RAD_S) {
            s_sat.mode = SAT_MODE_HOLD;
            s_sat.steady_ticks = 0;
        }
        return;
    }
    if (w > SAT_TUMBLING_RAD_S || !s_sat.have_attitude || !s_sat.have_orbit) {
        s_sat.mode = SAT_MODE_DETUMBLE;
        return;
    }
    if (s_sat.mode == SAT_MODE_HOLD) {
        vec3 ref, drate;
        quat_rotate_inverse(&s_sat.attitude, &s_sat.orbit_rate_frame, &ref);
        vec3_combine(rate, 1.0f, &ref, -1.0f, &drate);
        s_sat.steady_ticks = vec3_norm(&drate) < SAT_STEADY_RAD_S ? s_sat.steady_ticks + 1u : 0u;
        if (s_sat.steady_ticks >= SAT_STEADY_TICKS) {
            s_sat.mode = SAT_MODE_POINT;
        }
    }
}

LAW_NOINLINE void law_tick(const law_imu_sample *imu, float dt_s)
{
    const uint8_t phase = s_sat.phase;
    s_sat.phase = (uint8_t)(phase + 1u >= SAT_CYCLE_TICKS ? 0u : phase + 1u);
    if (!imu->valid) {
        sat_coils_off(); /* no rates: no torque the law cannot see */
        return;
    }
    vec3 rate, b, m;
    memcpy(rate.c, imu->rate_rad_s, sizeof rate.c);
    if (s_sat.have_attitude) {
        quat_propagate(&s_sat.attitude, imu->rate_rad_s, dt_s);
        if (s_sat.drift_rad < SAT_DRIFT_MAX_RAD) {
            s_sat.drift_rad += (SAT_DRIFT_BIAS_RAD_S + SAT_DRIFT_SCALE * vec3_norm(&rate)) * dt_s;
        }
    }
    if (s_sat.have_sample) {
        /* an inertially fixed vector seen from the body: dB/dt = -w x B */
        vec3 wxb;
        vec3_cross(&rate, &s_sat.field_body, &wxb);
        vec3_combine(&s_sat.field_body, 1.0f, &wxb, -dt_s, &s_sat.field_body);
    }
    sat_update_mode(&rate);
    const bool field = sat_field_body(&b);
    if (s_sat.mode == SAT_MODE_DETUMBLE) {
        if (s_sat.mag_state == SAT_MAG_PRESENT) {
            m = s_sat.bdot_dipole;
        } else if (field) {
            magctl_cross_product(&rate, &b, SAT_INERTIA_KG_M2 / SAT_DETUMBLE_TAU_S, &m);
        } else {
            vec3_set(&m, 0.0f, 0.0f, 0.0f);
        }
    } else {
        vec3 torque;
        sat_torque(&rate, &torque);
        if (field) {
            magctl_torque_to_dipole(&torque, &b, SAT_COIL_REG, &m);
        } else {
            vec3_set(&m, 0.0f, 0.0f, 0.0f);
        }
    }
    magctl_coil_duty(&m, SAT_COIL_DIPOLE_A_M2, s_sat.coil_q15);
    if (s_sat.mag_state != SAT_MAG_ABSENT && phase == SAT_OFF_TICK) {
        sat_coils_off(); /* the magnetometer's window: read at the next tick */
    }
}

uint8_t law_satellite_mode(void)
{
    return s_sat.mode;
}

void law_outputs(law_actuators *out)
{
    for (uint8_t k = 0; k < BOARD_SERVO_COUNT; k++) {
        out->valve_us[k] = BOARD_SERVO_NEUTRAL_US;
    }
    memcpy(out->coil_q15, s_sat.coil_q15, sizeof out->coil_q15);
}

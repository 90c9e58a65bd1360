/* law_launcher.c: the launcher law (APP=launcher): the box flies its own
 * attitude with the four purge valves (docs/control.md).
 *
 * DATA: St, Nt, Rt as the guidance computes them; the pitch program gives
 * the reference attitude; CTRL's Ut, Vt, Wt carry the estimated z_b.
 * Inner loop (250 Hz on the HAL's tick): on the pad the gyro bias is
 * calibrated and the attitude is the local vertical and the launch heading;
 * from lift-off (the accelerometer leaves 1 g) the gyros propagate the
 * attitude quaternion, its pointing error against the reference drives
 * one PID per lateral axis (roll: its rate alone), a Schmitt trigger with a
 * minimum on-time makes each axis on-off, and the mixer opens the valves.
 * During burns each DATA's velocity change also aids the estimate's thrust
 * axis (LAUNCHER_WITH_AIDING). */
#include "control/law.h"

#include <math.h>
#include <string.h>

#include "app/mission.h"
#include "control/guidance.h"
#include "control/imu.h"
#include "control/law_launcher.h"
#include "control/mixer.h"
#include "control/modulator.h"
#include "control/pid.h"
#include "control/quat.h"

#if LAUNCHER_WITH_FAST_ACCEPT && !(LAUNCHER_WITH_FAST_TICK && GUIDANCE_WITH_FAST_DIRECTION)
#error "LAUNCHER_WITH_FAST_ACCEPT needs LAUNCHER_WITH_FAST_TICK and GUIDANCE_WITH_FAST_DIRECTION"
#endif
#if LAUNCHER_WITH_PREPARE && !LAUNCHER_WITH_FAST_ACCEPT
#error "LAUNCHER_WITH_PREPARE needs LAUNCHER_WITH_FAST_ACCEPT"
#endif
#define LAUNCHER_NEAR_UNIT 0.00390625f /* 1/256: the series renormalisations' reach */

static struct {
    guidance_params guidance;
    mission_state mission;
#if LAUNCHER_WITH_FAST_TICK
    /* The estimate q (body to simulator frame) is kept as the pointing
     * error's quaternion relative = q* (x) reference, which the ticks step
     * (quat_propagate_relative) and read the error from without a product;
     * each DATA turns it back into q = reference (x) relative* and out
     * again (docs/control.md, "What the inner loop costs"). */
    quat relative;
#else
    quat attitude;            /* the estimate, body to simulator frame */
#endif
    quat reference;           /* an attitude whose z_b is the pitch program's (launcher_reference) */
    imu_cal cal;
    pid_axis pid[LAUNCHER_WITH_FAST_TICK ? 2 : 3]; /* roll's: pid_rate_step, no integral */
    modulator mod[3];
    mixer mix;
    uint16_t valve_us[BOARD_SERVO_COUNT];
    uint8_t unsteady_ticks;   /* consecutive ticks away from 1 g */
    bool flying;
#if LAUNCHER_WITH_AIDING
    vec3 aid_v;               /* the last DATA's velocity and time */
    float aid_t;
#endif
#if LAUNCHER_WITH_FAST_ACCEPT
    float cos_end, sin_end;   /* the pitch program's last angle's, from the INIT */
#endif
} s_law;

#if LAUNCHER_WITH_PREPARE
/* law_accept's DATA-only part, from law_prepare (LAUNCHER_WITH_PREPARE). */
static struct {
    guidance_prepared prep;   /* its to_centre and alt: the inputs it was worked out for */
    float alt;
    quat ref, pad;
    bool ready;               /* worked out, not yet used by a law_accept */
    bool prep_ok, ref_ok;     /* guidance_prepare's and the reference's results */
    bool pad_ok;              /* pad worked out (on the pad, from a valid prep) */
} s_pre;
#endif

uint8_t law_last_data_field(void)
{
    return PROTO_DATA_EA; /* position (eX..eZ) and altitude: the pitch program */
}

uint32_t law_data_fields(void)
{
    /* the masses (mission) and the pitch program's position and altitude */
    return PROTO_FIELD(PROTO_DATA_M) | PROTO_FIELD(PROTO_DATA_MT) | PROTO_FIELD(PROTO_DATA_MF) |
           PROTO_FIELD(PROTO_DATA_EX) | PROTO_FIELD(PROTO_DATA_EY) | PROTO_FIELD(PROTO_DATA_EZ) |
           PROTO_FIELD(PROTO_DATA_EA)
#if LAUNCHER_WITH_AIDING
           /* the thrust axis from the trajectory (law_accept) */
           | PROTO_FIELD(PROTO_DATA_T) | PROTO_FIELD(PROTO_DATA_EG) |
           PROTO_FIELD(PROTO_DATA_EVRX) | PROTO_FIELD(PROTO_DATA_EVRY) |
           PROTO_FIELD(PROTO_DATA_EVRZ)
#endif
        ;
}

uint32_t law_tick_period_us(void)
{
    return LAUNCHER_TICK_US;
}

static void launcher_close_valves(void)
{
    for (uint8_t k = 0; k < BOARD_SERVO_COUNT; k++) {
        s_law.valve_us[k] = BOARD_SERVO_MIN_US;
    }
}

void law_reset(void)
{
    memset(&s_law, 0, sizeof s_law);
#if LAUNCHER_WITH_PREPARE
    s_pre.ready = false; /* the guidance parameters change with an INIT */
#endif
    mission_reset(&s_law.mission);
    s_law.guidance = guidance_params_from_init(0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f);
#if LAUNCHER_WITH_FAST_TICK
    s_law.relative.c[0] = 1.0f;
#else
    s_law.attitude.c[0] = 1.0f;
#endif
    s_law.reference.c[0] = 1.0f;
    launcher_close_valves();
}

LAW_NOINLINE void law_on_init(const proto_init *in)
{
    law_reset();
    s_law.guidance = guidance_params_from_init(
        in->f[PROTO_INIT_ALT], in->f[PROTO_INIT_START_ALT], in->f[PROTO_INIT_END_ALT],
        in->f[PROTO_INIT_START_ANGLE], in->f[PROTO_INIT_END_ANGLE], in->f[PROTO_INIT_HEADING]);
    mission_init(&s_law.mission, in);
#if LAUNCHER_WITH_FAST_ACCEPT
    s_law.cos_end = cosf(s_law.guidance.end_angle_rad);
    s_law.sin_end = sinf(s_law.guidance.end_angle_rad);
#endif
}

/* The local vertical (up) and the launch heading (toward) at this DATA's
 * position. False without a position. */
static bool launcher_local(const float *f, vec3 *up, vec3 *toward)
{
    const vec3 to_centre = {{f[PROTO_DATA_EX], f[PROTO_DATA_EY], f[PROTO_DATA_EZ]}};
    return guidance_local_axes(&s_law.guidance, &to_centre, up, toward);
}

/* The pad attitude: z_b up, x_b along the heading (docs/physical-loop.md):
 * the shortest turn of z_b onto up, then the turn about up that brings x_b
 * onto the heading. False without a position. */
static bool launcher_pad_attitude(const float *f, quat *out)
{
    const vec3 axis_x = {{1.0f, 0.0f, 0.0f}}, axis_z = {{0.0f, 0.0f, 1.0f}};
    vec3 up, toward, x;
    if (!launcher_local(f, &up, &toward)) {
        return false;
    }
    quat tilt, turn;
    quat_between(&axis_z, &up, &axis_x, &tilt);
    quat_rotate(&tilt, &axis_x, &x);
    quat_between(&x, &toward, &up, &turn);
    quat_mul(&turn, &tilt, out);
    return true;
}

/* The shortest turn from the simulator's z onto the unit vector dir, not
 * yet normalised: quat_between(z, dir, x) written out, as z x dir =
 * (-dir_y, dir_x, 0) and z . dir = dir_z give it; a half turn about x when
 * dir is opposite z. */
static inline void launcher_turn_from_z(const vec3 *dir, quat *out)
{
    out->c[0] = 1.0f + dir->c[2];
    out->c[1] = -dir->c[1];
    out->c[2] = dir->c[0];
    out->c[3] = 0.0f;
    if (out->c[0] < 1e-6f) {
        out->c[0] = 0.0f;
        out->c[1] = 1.0f;
        out->c[2] = 0.0f;
    }
}

#if LAUNCHER_WITH_FAST_ACCEPT
/* The reference: launcher_reference_prepared below. */
#elif LAUNCHER_WITH_FAST_TICK
/* The reference: z_b where guidance_direction() points the thrust, the
 * pitch program's angle from the local vertical toward the heading, by
 * the shortest turn from the simulator's z. Only its z_b counts (the
 * pointing error has no roll part), so this turn gives the error that the
 * pad attitude pitched about +y_b gives, without that attitude's two turns,
 * rotation and products (docs/control.md). False without a position or
 * altitude. */
static bool launcher_reference(const float *f, quat *out)
{
    vec3 up, toward, dir;
    const float alt = f[PROTO_DATA_EA];
    if (!isfinite(alt) || !launcher_local(f, &up, &toward)) {
        return false;
    }
    const float pitch = guidance_pitch_angle(&s_law.guidance, alt);
    vec3_combine(&up, cosf(pitch), &toward, sinf(pitch), &dir);
    launcher_turn_from_z(&dir, out);
    quat_normalize(out);
    return true;
}
#else
/* The reference: the pad attitude at this position pitched by the
 * program's angle about +y_b, so z_b points where guidance_direction()
 * points the thrust. False without a position or altitude. */
static bool launcher_reference(const float *f, quat *out)
{
    quat pad;
    const float alt = f[PROTO_DATA_EA];
    if (!isfinite(alt) || !launcher_pad_attitude(f, &pad)) {
        return false;
    }
    const float half = 0.5f * guidance_pitch_angle(&s_law.guidance, alt);
    const quat pitch = {{(float)cosf(half), 0.0f, (float)sinf(half), 0.0f}};
    quat_mul(&pad, &pitch, out);
    return true;
}
#endif

#if LAUNCHER_WITH_FAST_TICK && !LAUNCHER_WITH_FAST_ACCEPT
/* q* */
static void launcher_conj(const quat *q, quat *out)
{
    *out = *q;
    for (uint8_t i = 1; i < 4; i++) {
        out->c[i] = -out->c[i];
    }
}
#endif

#if LAUNCHER_WITH_FAST_TICK
#if LAUNCHER_WITH_FAST_ACCEPT
/* The reference's z component is 0 (launcher_reference: the shortest turn
 * from the simulator's z), so its products are written out without the
 * four terms on it: 12 products in place of quat_mul's 16. */

/* The estimate: reference (x) relative* (= q, since relative = q* (x)
 * reference). */
static void launcher_estimate(quat *out)
{
    const float aw = s_law.reference.c[0], ax = s_law.reference.c[1], ay = s_law.reference.c[2];
    const float bw = s_law.relative.c[0], bx = s_law.relative.c[1], by = s_law.relative.c[2],
                bz = s_law.relative.c[3];
    out->c[0] = aw * bw + ax * bx + ay * by;
    out->c[1] = ax * bw - aw * bx - ay * bz;
    out->c[2] = ay * bw - aw * by + ax * bz;
    out->c[3] = ay * bx - aw * bz - ax * by;
}

/* A new estimate q (with the reference as it now is): relative = q* (x)
 * reference. */
static void launcher_set_estimate(const quat *q)
{
    const float rw = s_law.reference.c[0], rx = s_law.reference.c[1], ry = s_law.reference.c[2];
    const float qw = q->c[0], qx = q->c[1], qy = q->c[2], qz = q->c[3];
    quat *t = &s_law.relative;
    t->c[0] = qw * rw + qx * rx + qy * ry;
    t->c[1] = qw * rx - qx * rw + qz * ry;
    t->c[2] = qw * ry - qy * rw - qz * rx;
    t->c[3] = qy * rx - qx * ry - qz * rw;
}
#else
/* The estimate: reference (x) relative* (= q, since relative = q* (x)
 * reference). */
static void launcher_estimate(quat *out)
{
    quat conj;
    launcher_conj(&s_law.relative, &conj);
    quat_mul(&s_law.reference, &conj, out);
}

/* A new estimate q (with the reference as it now is): relative = q* (x)
 * reference. */
static void launcher_set_estimate(const quat *q)
{
    quat conj;
    launcher_conj(q, &conj);
    quat_mul(&conj, &s_law.reference, &s_law.relative);
}
#endif
#else
static void launcher_estimate(quat *out)
{
    *out = s_law.attitude;
}
#endif

/* The pointing error in body axes: the turn that takes the estimate's z_b
 * onto the reference's, z_b x r with r the reference's z_b in the
 * estimate's body axes, sin(angle) times the axis (radians for small
 * angles; past 90 deg its length falls again, but KP sin(angle) stays a
 * full command, above 1, up to 173 deg). It has no
 * roll part: the roll angle is not held (docs/control.md), and a pointing
 * error taken from the whole rotation would turn with half the roll
 * between the two, firing the wrong nozzles once the roll has drifted. */
static void launcher_error(float error[3])
{
    /* t = estimate* x reference (kept: relative); r = t z_b t*, whose x
     * and y are 2 (xz + wy) and 2 (yz - wx) (written out: no rotation
     * call, no vectors on the 168's tight stack) */
#if LAUNCHER_WITH_FAST_TICK
    const quat *t = &s_law.relative;
#else
    quat conj = s_law.attitude, product;
    for (uint8_t i = 1; i < 4; i++) {
        conj.c[i] = -conj.c[i];
    }
    quat_mul(&conj, &s_law.reference, &product);
    const quat *t = &product;
#endif
    const float w = t->c[0], x = t->c[1], y = t->c[2], z = t->c[3];
    error[0] = 2.0f * (w * x - y * z);
    error[1] = 2.0f * (x * z + w * y);
    error[2] = 0.0f;
}

LAW_NOINLINE void law_compute(const float *f, law_ctrl *out)
{
    const mission_command cmd = mission_command_for(&s_law.mission, f[PROTO_DATA_M],
                                                    f[PROTO_DATA_MT], f[PROTO_DATA_MF]);
    out->st = cmd.st;
    out->nt = cmd.nt;
    out->rt = cmd.rt;
    vec3 z;
#if LAUNCHER_WITH_FAST_ACCEPT
    /* on the pad the pad attitude's z_b, which is up: -to_centre / |r|
     * (the attitude's turns are not needed for it) */
    const vec3 to_centre = {{f[PROTO_DATA_EX], f[PROTO_DATA_EY], f[PROTO_DATA_EZ]}};
    if (s_law.flying || !vec3_normalize(&to_centre, 1.0f, &z)) {
        quat estimate;
        launcher_estimate(&estimate);
        quat_axis_z(&estimate, &z);
    } else {
        vec3_scale(&z, -1.0f, &z);
    }
#else
    quat estimate;
    launcher_estimate(&estimate);
    if (!s_law.flying) {
        (void)launcher_pad_attitude(f, &estimate); /* on the pad: this DATA's vertical */
    }
    quat_axis_z(&estimate, &z);
#endif
#if LAUNCHER_WITH_FAST_ACCEPT
    /* z_b of a unit quaternion: |z|^2 = 1 + e, e a few float steps; the
     * series 1 - e/2 + 3e^2/8 (error below 5/16 |e|^3) while |e| < 1/256,
     * else (and for NaN) vec3_normalize */
    const float e = vec3_dot(&z, &z) - 1.0f;
    if (e < LAUNCHER_NEAR_UNIT && e > -LAUNCHER_NEAR_UNIT) {
        vec3_scale(&z, 1.0f + e * (-0.5f + 0.375f * e), &z);
        out->held = false;
    } else {
        out->held = !vec3_normalize(&z, 0.5f, &z);
    }
#else
    out->held = !vec3_normalize(&z, 0.5f, &z);
#endif
    if (out->held) {
        vec3_set(&z, 0.0f, 0.0f, 1.0f);
    }
    memcpy(out->dir, z.c, sizeof out->dir);
}

#if LAUNCHER_WITH_AIDING && !LAUNCHER_WITH_FAST_ACCEPT
/* The thrust axis from DATA (docs/control.md, "Aiding"): while the engine
 * burns, the specific force the trajectory shows, the velocity's change
 * since the last DATA less gravity, lies along z_b (the engine's axis; drag
 * and the nozzles are small beside the thrust). The estimate is turned, in
 * the simulator frame, a fraction LAUNCHER_AID_GAIN of the way from its z_b
 * onto that direction: the gyros' drift in pitch and yaw is taken out in
 * every burn. Roll is not seen so, and in a coast nothing is corrected. */
LAW_NOINLINE static void launcher_aid(const float *f, quat *attitude)
{
    const vec3 v = {{f[PROTO_DATA_EVRX], f[PROTO_DATA_EVRY], f[PROTO_DATA_EVRZ]}};
    const vec3 to_centre = {{f[PROTO_DATA_EX], f[PROTO_DATA_EY], f[PROTO_DATA_EZ]}};
    const float dt = f[PROTO_DATA_T] - s_law.aid_t;
    vec3 accel, down;
    for (uint8_t i = 0; i < 3; i++) {
        accel.c[i] = v.c[i] - s_law.aid_v.c[i]; /* what v 1 + aid_v (-1) gives, bit for bit */
    }
    s_law.aid_v = v;
    s_law.aid_t = f[PROTO_DATA_T];
    if (!s_law.flying || !(dt > 0.0f && dt < LAUNCHER_AID_MAX_DT_S) ||
        !vec3_normalize(&to_centre, 1.0f, &down)) {
        return;
    }
    /* specific force = dv/dt - g down; its direction only */
    vec3_combine(&accel, 1.0f / dt, &down, -f[PROTO_DATA_EG], &accel);
    if (!vec3_normalize(&accel, LAUNCHER_AID_MIN_FORCE, &accel)) {
        return; /* coasting (or no numbers): nothing to see */
    }
    vec3 z, axis;
    quat_axis_z(attitude, &z);
    vec3_cross(&z, &accel, &axis); /* sin(angle) about the turn's axis */
    quat turn = {{1.0f, 0.0f, 0.0f, 0.0f}};
    for (uint8_t i = 0; i < 3; i++) {
        turn.c[1 + i] = (0.5f * LAUNCHER_AID_GAIN) * axis.c[i];
    }
    const quat q = *attitude;
    quat_mul(&turn, &q, attitude);
    quat_normalize(attitude);
}
#endif

#if LAUNCHER_WITH_FAST_ACCEPT
#if LAUNCHER_WITH_AIDING
/* launcher_aid below, given 1/|r| (0 without a position): the specific
 * force's direction is that of dv - g dt down (dt > 0), so there is no
 * division by dt (its length is held against LAUNCHER_AID_MIN_FORCE dt,
 * squared), its 1/|.| enters the turn's axis directly, and the turn
 * (1, v) (x) q is written out without (1, v)'s zero products and
 * renormalised by quat_renormalize's series (|turn|^2 - 1 is at most
 * (GAIN/2)^2 = 0.0025). */
LAW_NOINLINE static void launcher_aid_fast(const float *f, float inv_r, quat *attitude)
{
    const vec3 v = {{f[PROTO_DATA_EVRX], f[PROTO_DATA_EVRY], f[PROTO_DATA_EVRZ]}};
    const float dt = f[PROTO_DATA_T] - s_law.aid_t;
    vec3 a;
    for (uint8_t i = 0; i < 3; i++) {
        a.c[i] = v.c[i] - s_law.aid_v.c[i];
    }
    s_law.aid_v = v;
    s_law.aid_t = f[PROTO_DATA_T];
    if (!s_law.flying || !(dt > 0.0f && dt < LAUNCHER_AID_MAX_DT_S) || !(inv_r > 0.0f)) {
        return;
    }
    /* dv - g dt down, down = to_centre / |r| */
    const float gdt = f[PROTO_DATA_EG] * dt * inv_r;
    a.c[0] -= gdt * f[PROTO_DATA_EX];
    a.c[1] -= gdt * f[PROTO_DATA_EY];
    a.c[2] -= gdt * f[PROTO_DATA_EZ];
    const float n2 = vec3_dot(&a, &a), lim = LAUNCHER_AID_MIN_FORCE * dt;
    if (!(n2 >= lim * lim) || !isfinite(n2)) {
        return; /* coasting (or no numbers): nothing to see */
    }
    vec3 z, axis;
    quat_axis_z(attitude, &z);
    vec3_cross(&z, &a, &axis);
    vec3_scale(&axis, (0.5f * LAUNCHER_AID_GAIN) / sqrtf(n2), &axis);
    const float w = attitude->c[0], x = attitude->c[1], y = attitude->c[2], zz = attitude->c[3];
    const float v1 = axis.c[0], v2 = axis.c[1], v3 = axis.c[2];
    attitude->c[0] = w - (v1 * x + v2 * y + v3 * zz);
    attitude->c[1] = x + v1 * w + v2 * zz - v3 * y;
    attitude->c[2] = y + v2 * w + v3 * x - v1 * zz;
    attitude->c[3] = zz + v3 * w + v1 * y - v2 * x;
    quat_renormalize(attitude);
}
#endif

/* launcher_reference's turn from a prepared position (guidance_prepare):
 * dir from guidance_direction_prepared (about 30 products, no second
 * normalisation; the general construction near a pole). */
static bool launcher_reference_prepared(const float *f, const guidance_prepared *prep,
                                        const vec3 *to_centre, quat *out)
{
    vec3 dir;
    const float alt = f[PROTO_DATA_EA];
    bool done = false;
    if (prep->valid && isfinite(alt)) {
        /* guidance's finish_direction, dir = cos(pitch) up + sin(pitch)
         * inv_e t, with the sines of the program's two constant angles
         * taken without a call (0 below the launch altitude, the last
         * angle above EndAlt: the same bits as cosf and sinf give) */
        const float pitch = guidance_pitch_angle(&s_law.guidance, alt);
        float cp = 1.0f, sp = 0.0f;
        if (pitch == s_law.guidance.end_angle_rad) {
            cp = s_law.cos_end;
            sp = s_law.sin_end;
        } else if (pitch != 0.0f) {
            cp = cosf(pitch);
            sp = sinf(pitch);
        }
        const float ku = -cp * prep->inv_r, kt = sp * prep->inv_e;
        for (uint8_t i = 0; i < 3u; i++) {
            dir.c[i] = ku * to_centre->c[i] + kt * prep->t.c[i];
        }
        done = isfinite(dir.c[0]) && isfinite(dir.c[1]) && isfinite(dir.c[2]);
    }
    if (!done && !guidance_direction_prepared(&s_law.guidance, prep, to_centre, alt, &dir)) {
        return false; /* near a pole: the general construction; or no position */
    }
    launcher_turn_from_z(&dir, out);
    /* quat_normalize without the zero z */
    const float n2 = out->c[0] * out->c[0] + out->c[1] * out->c[1] + out->c[2] * out->c[2];
    if (!(n2 > 1e-12f) || !isfinite(n2)) {
        quat_normalize(out); /* the identity */
        return true;
    }
    const float k = 1.0f / sqrtf(n2);
    for (uint8_t i = 0; i < 3u; i++) {
        out->c[i] *= k;
    }
    return true;
}

/* The pad attitude (z_b up, x_b along the heading) from a valid prepared
 * position: the rotation whose columns are toward = t inv_e, up x toward
 * and up = -to_centre inv_r (the axes guidance_local_axes gives), turned
 * into a quaternion by the largest of its four diagonal forms (one square
 * root, one division), in place of two shortest turns, a rotation and a
 * product (the same rotation to float rounding; q or -q, which every use
 * of it takes alike). */
static void launcher_pad_prepared(const guidance_prepared *prep, const vec3 *to_centre,
                                  quat *out)
{
    vec3 up, toward, y;
    vec3_scale(to_centre, -prep->inv_r, &up);
    vec3_scale(&prep->t, prep->inv_e, &toward);
    vec3_cross(&up, &toward, &y);
    /* m[i][j]: component i of column j */
    const float m00 = toward.c[0], m10 = toward.c[1], m20 = toward.c[2];
    const float m01 = y.c[0], m11 = y.c[1], m21 = y.c[2];
    const float m02 = up.c[0], m12 = up.c[1], m22 = up.c[2];
    const float tr = m00 + m11 + m22;
    float big, a, b, c;
    uint8_t k;
    if (tr >= m00 && tr >= m11 && tr >= m22) {
        k = 0u; /* w largest */
        big = 1.0f + tr;
        a = m21 - m12;
        b = m02 - m20;
        c = m10 - m01;
    } else if (m00 >= m11 && m00 >= m22) {
        k = 1u;
        big = 1.0f + m00 - m11 - m22;
        a = m21 - m12;
        b = m01 + m10;
        c = m02 + m20;
    } else if (m11 >= m22) {
        k = 2u;
        big = 1.0f + m11 - m00 - m22;
        a = m02 - m20;
        b = m01 + m10;
        c = m12 + m21;
    } else {
        k = 3u;
        big = 1.0f + m22 - m00 - m11;
        a = m10 - m01;
        b = m02 + m20;
        c = m12 + m21;
    }
    /* component k = sqrt(big) / 2, the others (a, b, c) / (2 sqrt(big)) */
    const float r = sqrtf(big), h = 0.5f / r;
    const float rest[3] = {a * h, b * h, c * h};
    uint8_t j = 0u;
    for (uint8_t i = 0; i < 4u; i++) {
        out->c[i] = i == k ? 0.5f * r : rest[j++];
    }
    quat_renormalize(out);
}

#if LAUNCHER_WITH_PREPARE
uint8_t law_prepare_field(void)
{
    return PROTO_DATA_EA; /* eX, eY, eZ and eA are in */
}

/* law_accept's part that depends on the position and the altitude alone,
 * exactly as law_accept would work it out (on the pad and flying alike). */
LAW_NOINLINE void law_prepare(const float *f)
{
    const vec3 to_centre = {{f[PROTO_DATA_EX], f[PROTO_DATA_EY], f[PROTO_DATA_EZ]}};
    s_pre.prep_ok = guidance_prepare(&s_law.guidance, &to_centre, &s_pre.prep);
    s_pre.prep.to_centre = to_centre; /* the key, whatever guidance_prepare left there */
    s_pre.alt = f[PROTO_DATA_EA];
    /* the pad attitude on the pad only: the law never leaves the air again
     * before an INIT (law_reset) */
    s_pre.pad_ok = !s_law.flying && s_pre.prep.valid;
    if (s_pre.pad_ok) {
        launcher_pad_prepared(&s_pre.prep, &to_centre, &s_pre.pad);
    }
    s_pre.ref_ok = launcher_reference_prepared(f, &s_pre.prep, &to_centre, &s_pre.ref);
    s_pre.ready = true;
}

/* True (once) when law_prepare worked on this very position and altitude. */
static bool launcher_prepared_for(const float *f)
{
    const bool ready = s_pre.ready;
    s_pre.ready = false;
    return ready && memcmp(&s_pre.prep.to_centre.c[0], &f[PROTO_DATA_EX], 3u * sizeof(float)) == 0 &&
           memcmp(&s_pre.alt, &f[PROTO_DATA_EA], sizeof(float)) == 0;
}
#endif

LAW_NOINLINE void law_accept(const float *f, const law_ctrl *ctrl)
{
    const mission_command cmd = {.st = ctrl->st, .nt = ctrl->nt, .rt = ctrl->rt};
    mission_accept(&s_law.mission, cmd);
    quat attitude;
    if (s_law.flying) { /* on the pad: the pad attitude below */
        launcher_estimate(&attitude);
    }
    const vec3 to_centre = {{f[PROTO_DATA_EX], f[PROTO_DATA_EY], f[PROTO_DATA_EZ]}};
#if LAUNCHER_WITH_PREPARE
    /* the position's part worked out early (law_prepare), or here */
    const bool early = launcher_prepared_for(f);
    if (!early) {
        s_pre.prep_ok = guidance_prepare(&s_law.guidance, &to_centre, &s_pre.prep);
    }
    const guidance_prepared *p = &s_pre.prep;
    const bool prep_ok = s_pre.prep_ok;
#else
    guidance_prepared prep;
    const guidance_prepared *p = &prep;
    const bool prep_ok = guidance_prepare(&s_law.guidance, &to_centre, &prep);
#endif
#if LAUNCHER_WITH_AIDING
    float inv_r = 0.0f;
    if (prep_ok) {
        inv_r = p->inv_r;
    } else {
        const float n = vec3_norm(&to_centre); /* at a pole, or no position */
        if (isfinite(n) && n >= 1.0f) {
            inv_r = 1.0f / n;
        }
    }
    launcher_aid_fast(f, inv_r, &attitude);
#else
    (void)prep_ok;
#endif
    if (!s_law.flying) {
        if (p->valid) {
#if LAUNCHER_WITH_PREPARE
            if (early && s_pre.pad_ok) {
                attitude = s_pre.pad;
            } else {
                launcher_pad_prepared(p, &to_centre, &attitude);
            }
#else
            launcher_pad_prepared(p, &to_centre, &attitude);
#endif
        } else if (!launcher_pad_attitude(f, &attitude)) {
            launcher_estimate(&attitude); /* no position: the last */
        }
    }
#if LAUNCHER_WITH_PREPARE
    if (early ? s_pre.ref_ok : launcher_reference_prepared(f, p, &to_centre, &s_pre.ref)) {
        s_law.reference = s_pre.ref; /* else keep the last */
    }
#else
    quat ref;
    if (launcher_reference_prepared(f, p, &to_centre, &ref)) { /* else keep the last */
        s_law.reference = ref;
    }
#endif
    launcher_set_estimate(&attitude);
}
#else
LAW_NOINLINE void law_accept(const float *f, const law_ctrl *ctrl)
{
    const mission_command cmd = {.st = ctrl->st, .nt = ctrl->nt, .rt = ctrl->rt};
    mission_accept(&s_law.mission, cmd);
#if LAUNCHER_WITH_FAST_TICK
    quat estimate;
    quat *attitude = &estimate;
    launcher_estimate(attitude);
#else
    quat *attitude = &s_law.attitude;
#endif
#if LAUNCHER_WITH_AIDING
    launcher_aid(f, attitude);
#endif
    if (!s_law.flying) {
        (void)launcher_pad_attitude(f, attitude);
    }
    quat ref;
    if (launcher_reference(f, &ref)) { /* else keep the last */
        s_law.reference = ref;
    }
#if LAUNCHER_WITH_FAST_TICK
    launcher_set_estimate(attitude);
#endif
}
#endif

/* Lift-off: the specific force leaves 1 g for LAUNCHER_LIFTOFF_TICKS ticks
 * in a row (ignition pushes it up, a balloon's release drops it to 0). */
static bool launcher_lifted_off(const law_imu_sample *imu)
{
    /* |a|^2 against the band's squares: no square root */
    const float lo = LAUNCHER_G0 - LAUNCHER_STILL_BAND, hi = LAUNCHER_G0 + LAUNCHER_STILL_BAND;
    float a2 = 0.0f;
    for (uint8_t i = 0; i < 3; i++) {
        a2 += imu->accel_m_s2[i] * imu->accel_m_s2[i];
    }
    if (a2 < lo * lo || a2 > hi * hi) {
        s_law.unsteady_ticks++;
    } else {
        s_law.unsteady_ticks = 0;
    }
    return s_law.unsteady_ticks >= LAUNCHER_LIFTOFF_TICKS;
}

LAW_NOINLINE static void launcher_fly(const float rate[3], float dt_s)
{
#if LAUNCHER_WITH_FAST_TICK
    quat_propagate_relative(&s_law.relative, rate, dt_s);
#else
    quat_propagate(&s_law.attitude, rate, dt_s);
#endif
    float error[3];
    launcher_error(error);
    /* Built in code, not tables: a const table costs RAM on the AVR. Roll
     * uses the same gains on its scaled rate (its error is 0: the roll
     * angle is not held). */
    pid_gains gains = {LAUNCHER_KP, LAUNCHER_KI, LAUNCHER_KD, LAUNCHER_I_LIMIT, 1.0f};
    if (s_law.mission.last.nt > 1u) { /* the upper stage alone: other authority */
        gains.kp = LAUNCHER_KP_UPPER;
        gains.kd = LAUNCHER_KD_UPPER;
    }
    const modulator_params mod = {LAUNCHER_MOD_ON, LAUNCHER_MOD_OFF, LAUNCHER_MIN_ON_TICKS};
    int8_t axis[3];
    for (uint8_t i = 0; i < 3; i++) {
#if LAUNCHER_WITH_FAST_TICK
        /* roll: its error is 0, so only its scaled rate counts */
        const float u = i == 2u ? pid_rate_step(&gains, LAUNCHER_ROLL_SCALE * rate[i])
                                : pid_step(&s_law.pid[i], &gains, error[i], rate[i], dt_s);
#else
        const float k = i == 2u ? LAUNCHER_ROLL_SCALE : 1.0f;
        const float u = pid_step(&s_law.pid[i], &gains, k * error[i], k * rate[i], dt_s);
#endif
        axis[i] = modulator_step(&s_law.mod[i], &mod, u);
    }
    const mixer_params mix = {LAUNCHER_PULSE_SINGLE_US, LAUNCHER_PULSE_PAIR_US,
                              LAUNCHER_PULSE_ROLL_US, LAUNCHER_ROLL_ALTERNATE_TICKS};
    mixer_step(&s_law.mix, &mix, axis, s_law.valve_us);
}

LAW_NOINLINE void law_tick(const law_imu_sample *imu, float dt_s)
{
    if (!imu->valid) {
        launcher_close_valves(); /* no sensors: no thrust we cannot see */
        return;
    }
    if (!s_law.flying) {
        if (!launcher_lifted_off(imu)) {
            if (s_law.unsteady_ticks == 0u) {
                imu_cal_add(&s_law.cal, imu->rate_rad_s); /* only still samples */
            }
            return;
        }
        imu_cal_freeze(&s_law.cal);
        s_law.flying = true;
    }
    float rate[3];
    imu_cal_apply(&s_law.cal, imu->rate_rad_s, rate);
    launcher_fly(rate, dt_s);
}

void law_outputs(law_actuators *out)
{
    memcpy(out->valve_us, s_law.valve_us, sizeof out->valve_us);
    for (uint8_t i = 0; i < BOARD_COIL_COUNT; i++) {
        out->coil_q15[i] = 0;
    }
}

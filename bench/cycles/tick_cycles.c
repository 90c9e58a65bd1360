/* tick_cycles: a bench program for the simavr board, not the firmware.
 *
 * The launcher law's inner-loop tick and its parts, each bracketed between
 * two bytes written to UDR0 ('S' before, NUL after) with interrupts off, as
 * bench/cycles/parse_cycles.c does: the board stamps both writes, so the
 * caller reads the work's cycles as tx_last - tx_first, less the bracket
 * around no work (bench/bench_tick.py). Built with the launcher's own flags
 * for the ATmega328P (APP=launcher).
 *
 * Blocks (first byte the mode, then text, up to a NUL; 1 Mbaud, polled):
 *   I  parse an INIT untimed, law_on_init
 *   D  parse a DATA untimed (kept for C and A)
 *   C  time law_compute on the kept DATA
 *   A  time law_accept on the kept DATA (with the reply law_compute gave)
 *   R  time law_prepare on the kept DATA (law_accept's position part: the
 *      next A uses it)
 *   P  feed 10 still pad samples untimed, then the lift-off ones until flying
 *   T  time one flying law_tick; the second byte (0..255) picks the sample
 *   0  the bracket around no work
 * Parts, on the law's own types and parameters (the second byte picks the
 * sample as for T):
 *   g  the gyro driver's conversion of three axes (itg3200_rate_rad_s)
 *   a  the accelerometer's (lis331hh_accel_m_s2, +-6 g)
 *   b  imu_cal_apply
 *   q  quat_propagate (the attitude's step: product, renormalisation)
 *   Q  quat_propagate_relative (the pointing error's step, as the law takes it)
 *   m  one quat_mul (the pointing error's product before)
 *   n  quat_normalize
 *   p  two pid_step (pitch and yaw)
 *   r  pid_rate_step (roll)
 *   o  three modulator_step
 *   x  mixer_step
 * The pieces of law_compute and law_accept (once per DATA; on the kept
 * DATA's position where they take one):
 *   l  guidance_local_axes (up and the heading: two normalisations, crosses)
 *   i  guidance_pitch_angle
 *   s  cosf and sinf of a pitch angle
 *   v  vec3_normalize (sqrt, one divide)
 *   z  quat_axis_z
 */
#include <avr/io.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "control/guidance.h"
#include "control/imu.h"
#include "control/law.h"
#include "control/law_launcher.h"
#include "control/mixer.h"
#include "control/modulator.h"
#include "control/pid.h"
#include "control/quat.h"
#include "drivers/itg3200.h"
#include "drivers/lis331hh.h"
#include "proto/proto.h"

#include "bench_uart.h"

#define TICK_BUF 600u
#define TICK_DT_S ((float)LAUNCHER_TICK_US * 1e-6f)

static uint8_t s_buf[TICK_BUF];
static proto_parser s_parser;
static float s_data[PROTO_DATA_FIELDS];
static law_ctrl s_ctrl;
static volatile float s_sink;
static volatile int8_t s_sink8;

static void uart_put(uint8_t byte)
{
    /* nothing of the work moves across the bracket: its outputs are
     * static, and this clobbers memory */
    __asm__ __volatile__("" ::: "memory");
    bench_uart_put(byte);
}

static uint16_t uart_block(void)
{
    return bench_uart_block(s_buf, TICK_BUF);
}

static void feed_all(const uint8_t *text, uint16_t n)
{
    proto_init_parser(&s_parser);
    proto_set_data_fields(&s_parser, law_data_fields());
    for (uint16_t i = 0; i < n; i++) {
        (void)proto_feed(&s_parser, text[i]);
    }
    (void)proto_feed(&s_parser, 0u);
}

/* A flying sample: rates up to about 0.3 rad/s, thrust along z_b. */
static void sample(uint8_t pick, law_imu_sample *imu)
{
    const float k = (float)((int16_t)pick - 128) * (1.0f / 400.0f);
    imu->rate_rad_s[0] = 0.05f + k;
    imu->rate_rad_s[1] = 0.02f - 0.5f * k;
    imu->rate_rad_s[2] = 0.25f * k;
    imu->accel_m_s2[0] = 0.1f * k;
    imu->accel_m_s2[1] = -0.05f;
    imu->accel_m_s2[2] = 16.3f;
    imu->valid = true;
}

static void time_parts(uint8_t mode, uint8_t pick)
{
    law_imu_sample imu;
    sample(pick, &imu);
    const int16_t raw = (int16_t)((int16_t)pick * 37 - 4000);
    static imu_cal cal;
    static quat q = {{0.9f, 0.1f, -0.3f, 0.2f}};
    static pid_axis pid[2];
    static modulator mod[3];
    static mixer mix;
    const pid_gains gains = {LAUNCHER_KP, LAUNCHER_KI, LAUNCHER_KD, LAUNCHER_I_LIMIT, 1.0f};
    const modulator_params mp = {LAUNCHER_MOD_ON, LAUNCHER_MOD_OFF, LAUNCHER_MIN_ON_TICKS};
    const mixer_params xp = {LAUNCHER_PULSE_SINGLE_US, LAUNCHER_PULSE_PAIR_US,
                             LAUNCHER_PULSE_ROLL_US, LAUNCHER_ROLL_ALTERNATE_TICKS};
    static float out[3];
    static quat r;
    static int8_t axis[3];
    axis[0] = (int8_t)((pick % 3u) - 1u);
    axis[1] = (int8_t)(((pick / 3u) % 3u) - 1u);
    axis[2] = (int8_t)(((pick / 9u) % 3u) - 1u);
    static uint16_t pulses[BOARD_SERVO_COUNT];
    cal.frozen = true;
    switch (mode) {
    case 'g':
        uart_put('S');
        for (uint8_t i = 0; i < 3u; i++) {
            out[i] = itg3200_rate_rad_s((int16_t)(raw + (int16_t)i));
        }
        uart_put(0);
        break;
    case 'a':
        uart_put('S');
        for (uint8_t i = 0; i < 3u; i++) {
            out[i] = lis331hh_accel_m_s2((int16_t)(raw + (int16_t)i), LIS331HH_FS_6G);
        }
        uart_put(0);
        break;
    case 'b':
        uart_put('S');
        imu_cal_apply(&cal, imu.rate_rad_s, out);
        uart_put(0);
        break;
    case 'q':
        uart_put('S');
        quat_propagate(&q, imu.rate_rad_s, TICK_DT_S);
        uart_put(0);
        break;
    case 'Q':
        uart_put('S');
        quat_propagate_relative(&q, imu.rate_rad_s, TICK_DT_S);
        uart_put(0);
        break;
    case 'r':
        uart_put('S');
        out[0] = pid_rate_step(&gains, LAUNCHER_ROLL_SCALE * imu.rate_rad_s[2]);
        uart_put(0);
        out[1] = out[2] = 0.0f;
        break;
    case 'm':
        uart_put('S');
        quat_mul(&q, &q, &r);
        uart_put(0);
        s_sink = r.c[0];
        break;
    case 'n':
        r = q;
        r.c[0] += 1e-4f;
        uart_put('S');
        quat_normalize(&r);
        uart_put(0);
        s_sink = r.c[0];
        break;
    case 'p':
        uart_put('S');
        for (uint8_t i = 0; i < 2u; i++) {
            out[i] = pid_step(&pid[i], &gains, 0.01f * imu.rate_rad_s[i], imu.rate_rad_s[i],
                              TICK_DT_S);
        }
        uart_put(0);
        out[2] = 0.0f;
        break;
    case 'o':
        for (uint8_t i = 0; i < 3u; i++) {
            out[i] = 4.0f * imu.rate_rad_s[i];
        }
        uart_put('S');
        for (uint8_t i = 0; i < 3u; i++) {
            axis[i] = modulator_step(&mod[i], &mp, out[i]);
        }
        uart_put(0);
        s_sink8 = axis[0];
        break;
    case 'l': {
        static guidance_params g;
        static vec3 up, toward;
        g = guidance_params_from_init(0.0f, 1000.0f, 100000.0f, 0.0f, 80.0f, 90.0f);
        const vec3 to_centre = {{s_data[PROTO_DATA_EX], s_data[PROTO_DATA_EY],
                                 s_data[PROTO_DATA_EZ]}};
        uart_put('S');
        (void)guidance_local_axes(&g, &to_centre, &up, &toward);
        uart_put(0);
        s_sink = up.c[0] + toward.c[0];
        break;
    }
    case 'i': {
        static guidance_params g;
        g = guidance_params_from_init(0.0f, 1000.0f, 100000.0f, 0.0f, 80.0f, 90.0f);
        const float alt = 500.0f * (float)pick;
        uart_put('S');
        out[0] = guidance_pitch_angle(&g, alt);
        uart_put(0);
        break;
    }
    case 's': {
        const float pitch = (float)pick * (1.4f / 256.0f);
        uart_put('S');
        out[0] = cosf(pitch);
        out[1] = sinf(pitch);
        uart_put(0);
        break;
    }
    case 'v': {
        static vec3 v, n;
        vec3_set(&v, imu.accel_m_s2[0], imu.accel_m_s2[1] + 1.0f, imu.accel_m_s2[2]);
        uart_put('S');
        (void)vec3_normalize(&v, 0.5f, &n);
        uart_put(0);
        s_sink = n.c[0];
        break;
    }
    case 'z': {
        static vec3 z;
        uart_put('S');
        quat_axis_z(&q, &z);
        uart_put(0);
        s_sink = z.c[0];
        break;
    }
    case 'x':
        uart_put('S');
        mixer_step(&mix, &xp, axis, pulses);
        uart_put(0);
        s_sink8 = (int8_t)pulses[0];
        break;
    default:
        uart_put('?');
        uart_put(0);
        return;
    }
    s_sink = out[0] + out[1] + out[2];
}

static void measure(uint8_t mode, const uint8_t *text, uint16_t n)
{
    law_imu_sample imu;
    switch (mode) {
    case 'I':
        feed_all(text, n);
        law_reset();
        law_on_init(&s_parser.msg.init);
        uart_put('S');
        uart_put(0);
        break;
    case 'D':
        feed_all(text, n);
        memcpy(s_data, s_parser.msg.data.f, sizeof s_data);
        uart_put('S');
        uart_put(0);
        break;
    case 'C':
        uart_put('S');
        law_compute(s_data, &s_ctrl);
        uart_put(0);
        break;
    case 'A':
        uart_put('S');
        law_accept(s_data, &s_ctrl);
        uart_put(0);
        break;
    case 'R':
        uart_put('S');
        law_prepare(s_data);
        uart_put(0);
        break;
    case 'P':
        memset(&imu, 0, sizeof imu);
        imu.accel_m_s2[2] = LAUNCHER_G0;
        imu.valid = true;
        for (uint8_t i = 0; i < 10u; i++) {
            law_tick(&imu, TICK_DT_S);
        }
        sample(128u, &imu);
        for (uint8_t i = 0; i < LAUNCHER_LIFTOFF_TICKS; i++) {
            law_tick(&imu, TICK_DT_S);
        }
        uart_put('S');
        uart_put(0);
        break;
    case 'T':
        sample(n > 0u ? text[0] : 128u, &imu);
        uart_put('S');
        law_tick(&imu, TICK_DT_S);
        uart_put(0);
        break;
    case '0':
        uart_put('S');
        uart_put(0);
        break;
    default:
        time_parts(mode, n > 0u ? text[0] : 128u);
        break;
    }
}

int main(void)
{
    bench_uart_init();
    law_reset();
    for (;;) {
        const uint16_t n = uart_block();
        if (n > 0u) {
            measure(s_buf[0], s_buf + 1, (uint16_t)(n - 1u));
        }
    }
}

/* test_launcher.c: the launcher law on the host (control/law_launcher.c):
 * the pad, the gyro bias, lift-off, and the valves the law opens for a
 * rate, worked out by hand from its parameters (law_launcher.h):
 * PID u = KP e - KD w + integral, roll with every gain times 0.5 on its
 * rate alone (the roll angle is not held), the
 * Schmitt trigger on at |u| > 0.25, and the mixer's nozzles (0: -y, 1: +x,
 * 2: +y, 3: -x; even nozzles roll +z, odd ones -z). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "control/guidance.h"
#include "control/law.h"
#include "control/law_launcher.h"
#include "near.h"

/* The reference's documented launch: position and INIT (moon2-protocol). */
static const double pos[3] = {-968534.704408334, -6278974.38685793, -563074.387898972};
static const float bias[3] = {0.01f, -0.02f, 0.005f};

static float data[PROTO_DATA_FIELDS];

static int setup(void **state)
{
    (void)state;
    proto_init in;
    memset(&in, 0, sizeof in);
    in.f[PROTO_INIT_ALT] = 0.0f;
    in.f[PROTO_INIT_HEADING] = 87.2f;
    in.f[PROTO_INIT_START_ANGLE] = 15.0f;
    in.f[PROTO_INIT_END_ANGLE] = 88.0f;
    in.f[PROTO_INIT_START_ALT] = 15000.0f;
    in.f[PROTO_INIT_END_ALT] = 91000.0f;
    in.f[PROTO_INIT_TOTAL_MASS] = 34.7f;
    in.stages = 2;
    in.stage[0].mass = 31.212f;
    in.stage[1].mass = 3.468f;
    in.payload_mass = 0.02f;
    law_reset();
    law_on_init(&in);
    memset(data, 0, sizeof data);
    data[PROTO_DATA_M] = 34.7f;
    data[PROTO_DATA_MT] = 34.7f;
    data[PROTO_DATA_MF] = 6.6092f;
    for (int i = 0; i < 3; i++) {
        data[PROTO_DATA_EX + i] = (float)pos[i];
    }
    data[PROTO_DATA_EA] = 0.0f;
    return 0;
}

static law_ctrl data_step(void)
{
    law_ctrl c;
    law_compute(data, &c);
    law_accept(data, &c);
    return c;
}

static void tick(float wx, float wy, float wz, float az)
{
    law_imu_sample imu = {{bias[0] + wx, bias[1] + wy, bias[2] + wz}, {0.0f, 0.0f, az}, true};
    law_tick(&imu, LAUNCHER_TICK_US * 1e-6f);
}

static void assert_valves(uint16_t a, uint16_t b, uint16_t c, uint16_t d)
{
    law_actuators out;
    law_outputs(&out);
    const uint16_t want[4] = {a, b, c, d};
    for (int k = 0; k < 4; k++) {
        if (out.valve_us[k] != want[k]) {
            print_error("valve %d = %u us, want %u\n", k, out.valve_us[k], want[k]);
            fail();
        }
    }
}

/* The pad, then ignition: 5 ticks at 16.3 m/s^2 (the documented stage 1
 * thrust over the mass) lift off on the fifth. */
static void pad_then_liftoff(void)
{
    (void)data_step();
    for (int i = 0; i < 200; i++) {
        tick(0.0f, 0.0f, 0.0f, 9.80665f);
    }
    for (int i = 0; i < (int)LAUNCHER_LIFTOFF_TICKS; i++) {
        tick(0.0f, 0.0f, 0.0f, 16.3f);
    }
}

static void test_declares_its_field_and_rate(void **state)
{
    (void)state;
    assert_int_equal(law_last_data_field(), PROTO_DATA_EA);
    assert_int_equal(law_tick_period_us(), 4000u); /* 250 Hz */
}

static void test_pad_estimate_is_the_local_vertical_and_valves_stay_closed(void **state)
{
    (void)state;
    const law_ctrl c = data_step();
    const double r = sqrt(pos[0] * pos[0] + pos[1] * pos[1] + pos[2] * pos[2]);
    for (int i = 0; i < 3; i++) {
        assert_near(c.dir[i], -pos[i] / r, 1e-6);
    }
    assert_int_equal(c.st, 2);
    assert_int_equal(c.nt, 1);
    assert_near(c.rt, 1.0, 0.0);
    for (int i = 0; i < 100; i++) {
        tick(0.3f, -0.2f, 0.1f, 9.80665f); /* still: rates are only learnt */
    }
    assert_valves(1000, 1000, 1000, 1000);
}

static void test_calibrated_rate_after_liftoff_opens_the_nozzle_by_hand(void **state)
{
    (void)state;
    pad_then_liftoff();
    /* flying, the bias removed: zero rate, zero error, all closed */
    assert_valves(1000, 1000, 1000, 1000);
    /* +0.1 rad/s about y_b for one 4 ms tick: e_y = -0.0004 rad,
     * u_y = 8 (-0.0004) - 4 (0.1) = -0.4032 < -0.25: -y torque, nozzle 0 */
    tick(0.0f, 0.1f, 0.0f, 16.3f);
    assert_valves(2000, 1000, 1000, 1000);
    /* then roll at +0.2 rad/s: u_z = 0.5 (8 e_z - 4 (0.2)) = -0.4 - ...:
     * -z, the odd pair's first nozzle (1); nozzle 0 stays on for its
     * minimum on-time */
    tick(0.0f, 0.0f, 0.2f, 16.3f);
    assert_valves(2000, 2000, 1000, 1000);
}

static void test_pitch_program_reference_fires_the_pitching_nozzle(void **state)
{
    (void)state;
    pad_then_liftoff();
    /* at 15 km the program wants 15 deg towards x_b (about +y_b): the error
     * e_y = sin(15 deg) = 0.259, u = 8 e_y = 2.07 > 0.25: +y, nozzle 2 */
    data[PROTO_DATA_EA] = 15000.0f;
    (void)data_step();
    tick(0.0f, 0.0f, 0.0f, 16.3f);
    assert_valves(1000, 1000, 2000, 1000);
}

static void test_estimate_follows_the_gyros(void **state)
{
    (void)state;
    pad_then_liftoff();
    /* 0.1 rad/s about y_b for 1 s: z_b turns 0.1 rad towards x_b, which
     * is the heading: z = cos(0.1) up + sin(0.1) toward */
    for (int i = 0; i < 250; i++) {
        tick(0.0f, 0.1f, 0.0f, 16.3f);
    }
    const law_ctrl c = data_step();
    guidance_params g = guidance_params_from_init(0.0f, 15000.0f, 91000.0f, 15.0f, 88.0f, 87.2f);
    const vec3 to_centre = {{(float)pos[0], (float)pos[1], (float)pos[2]}};
    vec3 up, toward;
    assert_true(guidance_local_axes(&g, &to_centre, &up, &toward));
    for (int i = 0; i < 3; i++) {
        assert_near(c.dir[i], cos(0.1) * (double)up.c[i] + sin(0.1) * (double)toward.c[i], 2e-5);
    }
}

/* The roll angle is not held (LAUNCHER_ROLL_ERROR_SCALE 0): 1 s at
 * 0.1 rad/s about z_b leaves the estimate rolled 0.1 rad off the reference,
 * u_z = 0.5 (8 (0 x -0.1) - 4 (0.1)) = -0.2 while it turns and 0 after: no
 * valve opens (holding the roll, 0.5 (8 (-0.1)) = -0.4 would open one). */
static void test_a_roll_angle_alone_opens_no_valve(void **state)
{
    (void)state;
    pad_then_liftoff();
    for (int i = 0; i < 250; i++) {
        tick(0.0f, 0.0f, 0.1f, 16.3f);
        assert_valves(1000, 1000, 1000, 1000);
    }
    tick(0.0f, 0.0f, 0.0f, 16.3f);
    assert_valves(1000, 1000, 1000, 1000);
}

#if LAUNCHER_WITH_AIDING
/* z_b tilted 0.1 rad towards the heading by the gyros (as in
 * test_estimate_follows_the_gyros), then the next DATA, 0.05 s on. */
static void tilt_then_data(const float v_next[3])
{
    pad_then_liftoff();
    for (int i = 0; i < 250; i++) {
        tick(0.0f, 0.1f, 0.0f, 16.3f);
    }
    data[PROTO_DATA_T] = 0.05f;
    data[PROTO_DATA_EG] = 9.8f;
    for (int i = 0; i < 3; i++) {
        data[PROTO_DATA_EVRX + i] = v_next[i];
    }
    (void)data_step();
    data[PROTO_DATA_T] = 0.1f;
}

static void assert_tilt(const law_ctrl *c, double angle)
{
    guidance_params g = guidance_params_from_init(0.0f, 15000.0f, 91000.0f, 15.0f, 88.0f, 87.2f);
    const vec3 to_centre = {{(float)pos[0], (float)pos[1], (float)pos[2]}};
    vec3 up, toward;
    assert_true(guidance_local_axes(&g, &to_centre, &up, &toward));
    for (int i = 0; i < 3; i++) {
        assert_near(c->dir[i], cos(angle) * (double)up.c[i] + sin(angle) * (double)toward.c[i], 2e-5);
    }
}

/* A steady velocity under 9.8 m/s^2 of gravity: the specific force is
 * 9.8 m/s^2 straight up (a thrust along the vertical), so the estimate's
 * z_b turns 10 % of the way onto it: a turn of 2 atan(0.05 sin 0.1) about
 * the axis z x up, from 0.1 rad to 0.1 - 0.0099833 = 0.0900167 rad. */
static void test_a_burn_seen_in_data_turns_the_estimate_onto_the_thrust(void **state)
{
    (void)state;
    const float still[3] = {0.0f, 0.0f, 0.0f};
    tilt_then_data(still);
    const law_ctrl c = data_step();
    assert_tilt(&c, 0.1 - 2.0 * atan(0.05 * sin(0.1)));
}

/* Free fall (the velocity changes by g dt towards the centre): no specific
 * force, nothing to see, the estimate stays 0.1 rad off the vertical. */
static void test_a_coast_seen_in_data_leaves_the_estimate(void **state)
{
    (void)state;
    const double r = sqrt(pos[0] * pos[0] + pos[1] * pos[1] + pos[2] * pos[2]);
    float fall[3];
    for (int i = 0; i < 3; i++) {
        fall[i] = (float)(9.8 * 0.05 * pos[i] / r);
    }
    tilt_then_data(fall);
    const law_ctrl c = data_step();
    assert_tilt(&c, 0.1);
}
#endif

static void test_samples_before_liftoff_while_unsteady_are_not_bias(void **state)
{
    (void)state;
    /* Ignition with a 0.1 rad/s pitch rate: the four unsteady ticks before
     * lift-off must not enter the bias, so 250 flying ticks at 0.1 rad/s
     * (the fifth unsteady one is the first) turn z_b by exactly 0.1 rad. */
    (void)data_step();
    for (int i = 0; i < 200; i++) {
        tick(0.0f, 0.0f, 0.0f, 9.80665f);
    }
    for (int i = 0; i < 254; i++) {
        tick(0.0f, 0.1f, 0.0f, 16.3f);
    }
    const law_ctrl c = data_step();
    guidance_params g = guidance_params_from_init(0.0f, 15000.0f, 91000.0f, 15.0f, 88.0f, 87.2f);
    const vec3 to_centre = {{(float)pos[0], (float)pos[1], (float)pos[2]}};
    vec3 up, toward;
    assert_true(guidance_local_axes(&g, &to_centre, &up, &toward));
    for (int i = 0; i < 3; i++) {
        assert_near(c.dir[i], cos(0.1) * (double)up.c[i] + sin(0.1) * (double)toward.c[i], 2e-5);
    }
}

static void test_a_short_jolt_is_not_a_liftoff(void **state)
{
    (void)state;
    (void)data_step();
    for (int i = 0; i < (int)LAUNCHER_LIFTOFF_TICKS - 1; i++) {
        tick(0.0f, 0.0f, 0.0f, 16.3f);
    }
    tick(0.0f, 0.0f, 0.0f, 9.80665f);
    /* still on the pad: a rate is learnt as bias, and no valve opens */
    for (int i = 0; i < 20; i++) {
        tick(0.0f, 0.5f, 0.0f, 9.80665f);
    }
    assert_valves(1000, 1000, 1000, 1000);
}

static void test_a_balloon_drop_is_a_liftoff(void **state)
{
    (void)state;
    (void)data_step();
    for (int i = 0; i < 100; i++) {
        tick(0.0f, 0.0f, 0.0f, 9.80665f);
    }
    for (int i = 0; i < (int)LAUNCHER_LIFTOFF_TICKS; i++) {
        tick(0.0f, 0.0f, 0.0f, 0.0f); /* free fall */
    }
    tick(0.1f, 0.0f, 0.0f, 0.0f);
    /* +x rate: u_x = 8 (-0.0004) - 0.4 < -0.25: -x torque, nozzle 3 */
    assert_valves(1000, 1000, 1000, 2000);
}

static void test_lost_imu_closes_the_valves(void **state)
{
    (void)state;
    pad_then_liftoff();
    tick(0.0f, 0.1f, 0.0f, 16.3f);
    assert_valves(2000, 1000, 1000, 1000);
    law_imu_sample bad = {{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}, false};
    law_tick(&bad, 0.004f);
    assert_valves(1000, 1000, 1000, 1000);
}

#if LAUNCHER_WITH_PREPARE
/* One flight's worth of law outputs: the reply of each DATA and the valves
 * after the ticks that follow it. */
typedef struct {
    law_ctrl ctrl[40];
    law_actuators act[40];
} flight_record;

/* prepare: 0 law_accept alone, 1 law_prepare on the block first, 2
 * law_prepare on another position first (a block dropped after it). */
static void fly_and_record(int prepare, flight_record *rec)
{
    setup(NULL);
    data[PROTO_DATA_EG] = 9.8f;
    for (int k = 0; k < 40; k++) {
        if (k == 3) {
            pad_then_liftoff(); /* three DATA on the pad, the rest flying */
        }
        /* climbing through the pitch-over (15 to 91 km), the position and
         * velocity moving, every other DATA a burn seen in the velocity */
        const float t = 0.05f * (float)(k + 1);
        data[PROTO_DATA_T] = t;
        data[PROTO_DATA_EA] = 14000.0f + 2500.0f * (float)k;
        for (int i = 0; i < 3; i++) {
            data[PROTO_DATA_EX + i] = (float)(pos[i] * (1.0 + 1e-4 * (double)k));
            data[PROTO_DATA_EVRX + i] = (k % 2 ? 30.0f : 0.0f) * t * (float)(i + 1);
        }
        law_ctrl c;
        law_compute(data, &c);
        if (prepare == 1) {
            law_prepare(data);
        } else if (prepare == 2) {
            float other[PROTO_DATA_FIELDS];
            memcpy(other, data, sizeof other);
            other[PROTO_DATA_EX] = data[PROTO_DATA_EY]; /* a quarter of the way round */
            other[PROTO_DATA_EY] = -data[PROTO_DATA_EX];
            other[PROTO_DATA_EA] += 30000.0f;
            law_prepare(other);
        }
        law_accept(data, &c);
        rec->ctrl[k] = c;
        for (int i = 0; i < 12; i++) {
            tick(0.02f * (float)(k % 3), -0.05f, 0.01f, 16.3f);
        }
        law_outputs(&rec->act[k]);
    }
}

/* law_accept's position part worked out early (law_prepare) gives the very
 * same flight, bit for bit, as law_accept working it out itself; worked out
 * for another position it is not used. */
static void test_an_early_prepare_flies_the_same_bits(void **state)
{
    (void)state;
    static flight_record alone, early, stale;
    fly_and_record(0, &alone);
    fly_and_record(1, &early);
    fly_and_record(2, &stale);
    assert_int_equal(law_prepare_field(), PROTO_DATA_EA);
    for (int k = 0; k < 40; k++) {
        assert_memory_equal(alone.ctrl[k].dir, early.ctrl[k].dir, sizeof alone.ctrl[k].dir);
        assert_memory_equal(alone.ctrl[k].dir, stale.ctrl[k].dir, sizeof alone.ctrl[k].dir);
        assert_memory_equal(&alone.act[k], &early.act[k], sizeof alone.act[k]);
        assert_memory_equal(&alone.act[k], &stale.act[k], sizeof alone.act[k]);
    }
    /* the flight did something worth comparing: the reply moved and the
     * valves opened */
    assert_true(alone.ctrl[0].dir[0] != alone.ctrl[39].dir[0]);
    int opened = 0;
    for (int k = 0; k < 40; k++) {
        for (int v = 0; v < BOARD_SERVO_COUNT; v++) {
            opened += alone.act[k].valve_us[v] > BOARD_SERVO_MIN_US;
        }
    }
    assert_true(opened > 0);
}
#endif

int main(void)
{
#define T(name) cmocka_unit_test_setup(name, setup)
    const struct CMUnitTest tests[] = {
        T(test_declares_its_field_and_rate),
        T(test_pad_estimate_is_the_local_vertical_and_valves_stay_closed),
        T(test_calibrated_rate_after_liftoff_opens_the_nozzle_by_hand),
        T(test_pitch_program_reference_fires_the_pitching_nozzle),
        T(test_estimate_follows_the_gyros),
        T(test_samples_before_liftoff_while_unsteady_are_not_bias),
        T(test_a_short_jolt_is_not_a_liftoff),
        T(test_a_balloon_drop_is_a_liftoff),
        T(test_lost_imu_closes_the_valves),
        T(test_a_roll_angle_alone_opens_no_valve),
#if LAUNCHER_WITH_AIDING
        T(test_a_burn_seen_in_data_turns_the_estimate_onto_the_thrust),
        T(test_a_coast_seen_in_data_leaves_the_estimate),
#endif
#if LAUNCHER_WITH_PREPARE
        T(test_an_early_prepare_flies_the_same_bits),
#endif
    };
#undef T
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* test_inproc.c: the in-process HAL (hal/inproc/, the shared library's
 * entry points, inproc.h) with the guidance application over it, under
 * ASan and UBSan: the documented INIT and DATA answered as on the pipes,
 * the bounds of both queues (what does not fit is refused and counted,
 * never written past), the plant mode's clock and actuators, the claim;
 * the law's call without the text (inproc_law_step): its field texts
 * against printf's %.15g and its reply numbers against strtod, the library's
 * own second implementations. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "board.h"
#include "documented_blocks.h"
#include "hal/inproc/inproc.h"
#include "proto/proto.h"

static uint8_t s_out[INPROC_OUT_MAX + 64];

static uint32_t send_text(const char *text)
{
    uint8_t wire[600];
    const size_t n = strlen(text);
    assert_true(n + 1 < sizeof wire);
    memcpy(wire, text, n);
    wire[n] = '\n';
    return inproc_exchange(wire, (uint32_t)(n + 1), s_out, sizeof s_out);
}

static void test_documented_blocks_are_answered(void **state)
{
    (void)state;
    inproc_start('\n', false, false);
    assert_int_equal(send_text(k_init_doc), 0);          /* INIT has no reply */
    uint32_t n = send_text(k_data_doc);
    assert_true(n > 20);
    assert_memory_equal(s_out, "CTRL,0,", 7);             /* Tt is DATA's T, verbatim */
    assert_int_equal(s_out[n - 1], '\n');
    assert_int_equal(memchr(s_out, '\n', n), &s_out[n - 1]); /* one block */
    n = send_text("DIAG");
    assert_true(n > 7);
    assert_memory_equal(s_out, "DIAG,2,", 7);
    /* blocks_ok 3 (INIT, DATA, this DIAG); ... inits 1 is near the end */
    assert_memory_equal(s_out + 7, "3,", 2);
}

static void test_the_input_queue_refuses_what_does_not_fit(void **state)
{
    (void)state;
    static uint8_t big[INPROC_IN_MAX + 1000];
    memset(big, ' ', sizeof big);                          /* separators: no reply */
    inproc_start('\n', false, false);
    assert_int_equal(inproc_write(big, sizeof big), INPROC_IN_MAX);
    assert_int_equal(inproc_write(big, 1), 0);
    inproc_counters c;
    inproc_get_counters(&c);
    assert_int_equal(c.in_dropped, 1000 + 1);
    inproc_run();                                          /* served: room again */
    assert_int_equal(inproc_write(big, 10), 10);
    assert_int_equal(inproc_write(NULL, 5), 0);
    assert_int_equal(inproc_read(NULL, 5), 0);
}

static void test_the_output_queue_counts_what_the_host_did_not_read(void **state)
{
    (void)state;
    inproc_start('\n', true, false);                       /* CTRLs padded to 512 bytes */
    const uint8_t *d = (const uint8_t *)k_data_doc;
    for (int i = 0; i < 20; i++) {                         /* 20 x 512 > 8192: nothing read */
        assert_int_equal(inproc_write(d, sizeof k_data_doc - 1), sizeof k_data_doc - 1);
        assert_int_equal(inproc_write((const uint8_t *)"\n", 1), 1);
        inproc_run();
    }
    inproc_counters c;
    inproc_get_counters(&c);
    assert_true(c.tx_overruns >= 20 * 512 - INPROC_OUT_MAX);
    assert_int_equal(inproc_read(s_out, sizeof s_out), INPROC_OUT_MAX);
    assert_int_equal(inproc_read(s_out, sizeof s_out), 0);
}

static void test_plant_mode_moves_the_clock_only_on_ticks(void **state)
{
    (void)state;
    inproc_sample sample = {{0.1f, -0.2f, 0.3f}, {0.0f, 0.0f, 9.81f}, 25.0f};
    inproc_act act;
    memset(&act, 0xAB, sizeof act);
    inproc_start('\n', false, false);
    assert_false(inproc_tick(1000, &sample, &act));       /* not in plant mode */
    inproc_start('\n', false, true);
    assert_false(inproc_tick(1000, NULL, &act));
    assert_true(inproc_tick(1000, &sample, &act));
    assert_int_equal(act.t_us, 1000);
    for (int i = 0; i < 4; i++) {
        assert_int_equal(act.servo_us[i], BOARD_SERVO_NEUTRAL_US); /* the guidance drives none */
    }
    assert_int_equal(act.coil_q15[0], 0);
    assert_true(inproc_tick(500, &sample, &act));         /* back in time: the clock stays */
    assert_int_equal(act.t_us, 1000);
    /* Bytes queued before a tick are served by it: the DATA's CTRL is there. */
    const uint8_t *d = (const uint8_t *)k_data_doc;
    assert_int_equal(inproc_write(d, sizeof k_data_doc - 1), sizeof k_data_doc - 1);
    assert_int_equal(inproc_write((const uint8_t *)"\n", 1), 1);
    assert_int_equal(inproc_read(s_out, sizeof s_out), 0);
    assert_true(inproc_tick(2000, &sample, &act));
    const uint32_t n = inproc_read(s_out, sizeof s_out);
    assert_true(n > 7);
    assert_memory_equal(s_out, "CTRL,0,", 7);
}

static void test_a_copy_is_claimed_once(void **state)
{
    (void)state;
    assert_int_equal(inproc_version(), INPROC_VERSION);
    assert_string_equal(inproc_app(), "guidance");
    assert_true(inproc_claim());
    assert_false(inproc_claim());
    inproc_start('\n', false, false);                      /* a restart keeps the claim */
    assert_false(inproc_claim());
}


/* xorshift64*: a reproducible stream of bit patterns */
static uint64_t s_rng = 0x9E3779B97F4A7C15u;
static uint64_t next_bits(void)
{
    s_rng ^= s_rng >> 12;
    s_rng ^= s_rng << 25;
    s_rng ^= s_rng >> 27;
    return s_rng * 2685821657736338717u;
}

static void check_field_text(double x)
{
    char got[64], want[64];
    assert_true(inproc_field_format(x, got, sizeof got));
    if (x == 0.0) {
        strcpy(want, "0");
    } else {
        (void)snprintf(want, sizeof want, "%.15g", x);
    }
    if (strcmp(got, want) != 0) {
        fprintf(stderr, "x = %a: got %s, want %s\n", x, got, want);
    }
    assert_string_equal(got, want);
}

static void test_law_fields_are_written_as_printf_writes_them(void **state)
{
    (void)state;
    static const double edges[] = {1e-5, -1e-5, 9.99999999999999e-6, 1e-4, 0.0001234567890123456,
                                   0.5, 1.0, 9.999999999999995, 9.9999999999999947,
                                   999999999999999.4, 999999999999999.5, 1e15, 6378137.0,
                                   6378137.000000001, 250683.60647666268, 34.7, 0.02, -0.0,
                                   2.5e-300, 1.7e308, 123456789012345.67};
    for (size_t i = 0; i < sizeof edges / sizeof edges[0]; i++) {
        check_field_text(edges[i]);
    }
    for (uint32_t i = 0; i < 200000u; i++) {
        /* values of every size the fast path takes and beyond: a mantissa of
         * random bits scaled across 10^-7 .. 10^16 */
        const double mantissa = (double)(next_bits() >> 11) / 9007199254740992.0;
        const int p = (int)(next_bits() % 24u) - 7;
        double x = mantissa * pow(10.0, p);
        if (next_bits() & 1u) {
            x = -x;
        }
        check_field_text(x);
        uint64_t bits = next_bits(); /* and raw bit patterns (any exponent) */
        double y;
        memcpy(&y, &bits, sizeof y);
        if (y == y && y - y == 0.0) {
            check_field_text(y);
        }
    }
    char text[64];
    assert_false(inproc_field_format(NAN, text, sizeof text));
    assert_false(inproc_field_format(INFINITY, text, sizeof text));
    assert_false(inproc_field_format(1.0, text, 8));
}

static void test_reply_numbers_are_read_as_strtod_reads_them(void **state)
{
    (void)state;
    char text[PROTO_FLOAT_TEXT_MAX];
    for (uint32_t i = 0; i < 400000u; i++) {
        uint32_t bits = (uint32_t)next_bits();
        float v;
        memcpy(&v, &bits, sizeof v);
        if (i % 2u == 0u) {
            v = (float)((double)(int32_t)bits / 2147483648.0); /* directions: -1 .. 1 */
        }
        proto_format_float(text, v);
        const double want = strtod(text, NULL);
        const double got = inproc_reply_number(v);
        assert_memory_equal(&got, &want, sizeof got);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_documented_blocks_are_answered),
        cmocka_unit_test(test_the_input_queue_refuses_what_does_not_fit),
        cmocka_unit_test(test_the_output_queue_counts_what_the_host_did_not_read),
        cmocka_unit_test(test_plant_mode_moves_the_clock_only_on_ticks),
        cmocka_unit_test(test_a_copy_is_claimed_once),
        cmocka_unit_test(test_law_fields_are_written_as_printf_writes_them),
        cmocka_unit_test(test_reply_numbers_are_read_as_strtod_reads_them),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

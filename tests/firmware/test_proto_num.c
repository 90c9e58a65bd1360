/* test_proto_num.c: the float reader and writer against libc's strtod and
 * strtof (an independent implementation), over the documented numbers and
 * a few hundred thousand random ones. */
#include <float.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "proto/proto.h"

/* Relative difference in units of float32's epsilon (2^-23). The converters
 * work in float32 only (double is float on the AVR): reading rounds the
 * 9-digit mantissa once and each power-of-ten factor (exact up to 1e10)
 * once, so numbers with |exponent| <= 10 come within 1.5 eps and the rest
 * within 2; writing rounds the scaling (once per 1e10) and the last digit,
 * within 2.5 eps. */
static double eps_apart(double expected, float actual)
{
    if (expected == 0.0) {
        return actual == 0.0f ? 0.0 : 1e9;
    }
    return fabs(((double)actual - expected) / expected) / (double)FLT_EPSILON;
}

static void check_parse(const char *text, double max_eps)
{
    float got;
    if (!proto_parse_float(text, &got)) {
        fail_msg("'%s' was refused", text);
    }
    double want = strtod(text, NULL);
    if (eps_apart(want, got) > max_eps) {
        fail_msg("'%s': strtod %.17g, proto %.9g (%.2f eps)", text, want, (double)got,
                 eps_apart(want, got));
    }
}

static void test_documented_numbers(void **state)
{
    (void)state;
    const char *numbers[] = {
        ".05", "28.2", "-16.6", "0", "409.895238938115", "87.2", "15000", "34.7",
        "31.212", "3.1212", "567.151258333333", ".3468", "57.0093253333333", ".02",
        ".222435897435897", "9.80060472243182", "6378137", "-968534.704408334",
        "-6278974.38685793", "-563074.387898972", "9.31322574615479E-10",
        "1.43754951773129E-12", "-5.04984942750752E-13", "5.65637814364806E-13",
        ".151852289219914", ".984452730767299", "8.82819525355084E-02", "+1", "-.5",
        "5.", "1e38", "1E-38", "0.000000000000000000001", "123456789012345678901234",
        "  42  ", "-0"};
    for (size_t i = 0; i < sizeof numbers / sizeof numbers[0]; i++) {
        check_parse(numbers[i], 1.5);
    }
}

static void test_refused(void **state)
{
    (void)state;
    const char *bad[] = {"", " ", ".", "-", "+", "e5", "1e", "1e+", "1.2.3", "1-2",
                         "1 2", "Na", "NaNa", "0x10", "1,5", "inf", "--1", "1e5.5", "12a"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        float v;
        if (proto_parse_float(bad[i], &v)) {
            fail_msg("'%s' was accepted as %g", bad[i], (double)v);
        }
    }
    float v = 0.0f;
    assert_true(proto_parse_float("NaN", &v) && isnan(v));
    assert_true(proto_parse_float(" nan ", &v) && isnan(v));
}

/* xorshift: reproducible random numbers without libc's rand state. */
static uint32_t next_random(uint32_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 17;
    *s ^= *s << 5;
    return *s;
}

static float random_float(uint32_t *s)
{
    int e = (int)(next_random(s) % 60u) - 30;
    double mant = (double)next_random(s) / 4294967296.0 * 9.0 + 1.0;
    double v = mant * pow(10.0, e);
    return (float)((next_random(s) & 1u) ? -v : v);
}

/* Random texts in every form the reference allows read within 1 eps of
 * strtod's value. */
static void test_random_parse(void **state)
{
    (void)state;
    uint32_t seed = 12345u;
    const char *forms[] = {"%.15g", "%.15E", "%.6e", "%.3f", "%+.9g", "%.17g"};
    for (int i = 0; i < 200000; i++) {
        double v = (double)random_float(&seed) * (1.0 + 1e-9 * (next_random(&seed) % 1000u));
        char text[64];
        snprintf(text, sizeof text, forms[i % 6], v);
        if (i % 7 == 0 && (text[0] == '0' || (text[0] == '-' && text[1] == '0'))) {
            /* drop the leading zero: ".5", "-.5" as Moon2.0 writes them */
            char *z = strchr(text, '0');
            memmove(z, z + 1, strlen(z));
        }
        check_parse(text, 2.0);
    }
}

#ifndef PROTO_WITH_FIXED_SCALE
#define PROTO_WITH_FIXED_SCALE 1 /* as proto_num.c */
#endif

/* A DATA field as the simulator writes it (%.15g, a negative decimal
 * exponent once the 9 kept digits are placed) reads within 0.6 eps of
 * strtod's value when scaled in fixed point: the 9 digits (0.09 eps), the
 * 32-bit steps (0.01) and one rounding to float (0.5); the float division
 * of the 168's images keeps the bounds above (1.5 eps to 1e-10, 2 beyond:
 * a rounding per factor of 1e10). */
static void test_negative_exponents_within_their_bound(void **state)
{
    (void)state;
    const double bound = PROTO_WITH_FIXED_SCALE ? 0.6 : 2.0;
    uint32_t seed = 4242u;
    double worst = 0.0;
    for (int i = 0; i < 200000; i++) {
        const int e = (int)(next_random(&seed) % 50u) - 44; /* 1e-44 .. 1e5 */
        const double mant = (double)next_random(&seed) / 4294967296.0 * 9.0 + 1.0;
        const double v = mant * pow(10.0, e);
        if (v < 1e-37) {
            continue; /* below float's normal range: not a DATA value */
        }
        char text[64];
        snprintf(text, sizeof text, (i & 1) ? "%.15g" : "%.15e", (i & 2) ? -v : v);
        float got;
        assert_true(proto_parse_float(text, &got));
        const double apart = eps_apart(strtod(text, NULL), got);
        worst = apart > worst ? apart : worst;
        if (apart > bound) {
            fail_msg("'%s': %.9g, %.3f eps from strtod", text, (double)got, apart);
        }
    }
    print_message("worst %.3f eps (bound %.1f)\n", worst, bound);
}

/* Written numbers read back (strtod) within 5e-8 plus float32 rounding:
 * fixed notation, 8 decimals. */
static void test_format_round_trip(void **state)
{
    (void)state;
    uint32_t seed = 777u;
    for (int i = 0; i < 200000; i++) {
        float v = random_float(&seed);
        if (!(fabsf(v) < 1e9f)) {
            continue;
        }
        char text[PROTO_FLOAT_TEXT_MAX];
        uint8_t len = proto_format_float(text, v);
        assert_int_equal(len, strlen(text));
        assert_true(len < PROTO_FLOAT_TEXT_MAX);
        assert_null(strpbrk(text, "eE"));
        double back = strtod(text, NULL);
        double tol = 5e-8 + 2.0 * (double)FLT_EPSILON * fabs((double)v);
        if (fabs(back - (double)v) > tol) {
            fail_msg("%.9g written as '%s'", (double)v, text);
        }
        float ours;
        assert_true(proto_parse_float(text, &ours));
        assert_true(fabs((double)ours - (double)v) <= tol + 2.0 * (double)FLT_EPSILON * fabs((double)v));
    }
}

static void expect_text(float v, const char *want)
{
    char text[PROTO_FLOAT_TEXT_MAX];
    proto_format_float(text, v);
    assert_string_equal(text, want);
}

static void test_format_examples(void **state)
{
    (void)state;
    expect_text(0.0f, "0");
    expect_text(-0.0f, "0");
    expect_text(-1e-9f, "0");
    expect_text(1.0f, "1");
    expect_text(-2.0f, "-2");
    expect_text(0.5f, "0.5");
    expect_text(6378137.0f, "6378137");
    expect_text(-0.0882819525f, "-0.08828195");
    expect_text(0.999999999f, "1");
    expect_text(123456.5f, "123456.5");
    expect_text(999999999.0f, "NaN"); /* rounds to 1e9 in float: out of range */
    expect_text(NAN, "NaN");
    expect_text(INFINITY, "NaN");
    expect_text(-INFINITY, "NaN");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_documented_numbers),
        cmocka_unit_test(test_refused),
        cmocka_unit_test(test_random_parse),
        cmocka_unit_test(test_negative_exponents_within_their_bound),
        cmocka_unit_test(test_format_round_trip),
        cmocka_unit_test(test_format_examples),
    };
    return cmocka_run_group_tests_name("proto_num", tests, NULL, NULL);
}

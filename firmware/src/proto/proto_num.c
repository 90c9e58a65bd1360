/* proto_num.c: number text <-> float, in float arithmetic only, so that the
 * AVR (where double is float) and the native build compute the same bits. */
#include "proto/proto_num.h"

#include <math.h>
#include <string.h>

/* 10^0 .. 10^10 are exact in binary32 (5^10 < 2^24). On the AVR with the
 * line-rate code the table stays in flash (44 B of RAM the guidance's
 * prepared law needs: docs/protocol.md, "Line rate"). */
#ifndef PROTO_WITH_FAST_FIELDS
#define PROTO_WITH_FAST_FIELDS 1 /* as proto.c */
#endif
#if defined(__AVR__)
#include <avr/pgmspace.h>
#endif
#if defined(__AVR__) && PROTO_WITH_FAST_FIELDS
static const float k_pow10[11] PROGMEM = {
    1e0f, 1e1f, 1e2f, 1e3f, 1e4f, 1e5f, 1e6f, 1e7f, 1e8f, 1e9f, 1e10f,
};
#define NUM_POW10(k) pgm_read_float(&k_pow10[(k)])
#else
static const float k_pow10[11] = {
    1e0f, 1e1f, 1e2f, 1e3f, 1e4f, 1e5f, 1e6f, 1e7f, 1e8f, 1e9f, 1e10f,
};
#define NUM_POW10(k) k_pow10[(k)]
#endif

void proto_num_reset(proto_num *n)
{
    n->mantissa = 0;
    n->exp10 = 0;
    n->exp_value = 0;
    n->flags = 0;
    n->stage = NS_LEAD;
}

static bool num_is_complete_stage(uint8_t stage)
{
    return stage == NS_INT || stage == NS_FRAC || stage == NS_EXP_DIGITS ||
           stage == NS_NAN;
}

__attribute__((noinline)) static void num_add_digit(proto_num *n, uint8_t digit, bool fraction)
{
    proto_num_add_digit(n, digit, fraction);
}

static uint8_t num_after_space(const proto_num *n)
{
    if (n->stage == NS_LEAD || n->stage == NS_TRAIL) {
        return n->stage;
    }
    if (num_is_complete_stage(n->stage) && (n->flags & NUM_F_DIGITS || n->stage == NS_NAN)) {
        return NS_TRAIL;
    }
    return NS_BAD;
}

bool proto_num_feed(proto_num *n, uint8_t c)
{
    const bool digit = c >= '0' && c <= '9';
    if (c == ' ' || c == '\t') {
        n->stage = num_after_space(n);
        return n->stage != NS_BAD;
    }
    n->flags |= NUM_F_CHARS;
    switch (n->stage) {
    case NS_LEAD:
        if (c == '+' || c == '-') {
            if (c == '-') {
                n->flags |= NUM_F_NEG;
            }
            n->stage = NS_SIGNED;
            return true;
        }
        if (c == 'N' || c == 'n') {
            n->stage = NS_NAN_N;
            return true;
        }
        /* fall through */
    case NS_SIGNED:
    case NS_INT:
        if (digit) {
            num_add_digit(n, (uint8_t)(c - '0'), false);
            n->stage = NS_INT;
        } else if (c == '.') {
            n->stage = NS_FRAC;
        } else if ((c == 'e' || c == 'E') && (n->flags & NUM_F_DIGITS)) {
            n->stage = NS_EXP;
        } else {
            n->stage = NS_BAD;
        }
        break;
    case NS_FRAC:
        if (digit) {
            num_add_digit(n, (uint8_t)(c - '0'), true);
        } else if ((c == 'e' || c == 'E') && (n->flags & NUM_F_DIGITS)) {
            n->stage = NS_EXP;
        } else {
            n->stage = NS_BAD;
        }
        break;
    case NS_EXP:
        if (c == '+' || c == '-') {
            if (c == '-') {
                n->flags |= NUM_F_EXP_NEG;
            }
            n->stage = NS_EXP_SIGNED;
            break;
        }
        /* fall through */
    case NS_EXP_SIGNED:
    case NS_EXP_DIGITS:
        if (digit) {
            n->flags |= NUM_F_EXP_DIGITS;
            if (n->exp_value < NUM_EXP_LIMIT) {
                n->exp_value = (int16_t)(n->exp_value * 10 + (c - '0'));
            }
            n->stage = NS_EXP_DIGITS;
        } else {
            n->stage = NS_BAD;
        }
        break;
    case NS_NAN_N:
        n->stage = (c == 'a' || c == 'A') ? NS_NAN_NA : NS_BAD;
        break;
    case NS_NAN_NA:
        n->stage = (c == 'N' || c == 'n') ? NS_NAN : NS_BAD;
        break;
    default: /* NS_NAN, NS_TRAIL, NS_BAD: nothing may follow */
        n->stage = NS_BAD;
        break;
    }
    return n->stage != NS_BAD;
}

bool proto_num_is_empty(const proto_num *n)
{
    return !(n->flags & NUM_F_CHARS);
}

/* 1: a number with a negative decimal exponent is scaled in 32-bit fixed
 * point (num_scale_down: four 16 x 16 multiplies and one rounding to
 * float, about 300 cycles on the AVR, within 0.6 eps); 0: by a float
 * division per factor of 10^10 (about 550 cycles, within 1.1 eps), the
 * smaller code the ATmega168 images keep. */
#ifndef PROTO_WITH_FIXED_SCALE
#define PROTO_WITH_FIXED_SCALE 1
#endif

#if PROTO_WITH_FIXED_SCALE
/* 10^-k for k = 1..10 as a 32-bit fraction with its top bit set:
 * 10^-k = k_tenth_frac[k-1] * 2^-(32 + k_tenth_shift[k-1]), rounded to
 * nearest (at most 0.9 units of 2^-32 relative). */
#if defined(__AVR__)
static const uint32_t k_tenth_frac[10] PROGMEM = {
#else
static const uint32_t k_tenth_frac[10] = {
#endif
    0xCCCCCCCDu, 0xA3D70A3Du, 0x83126E98u, 0xD1B71759u, 0xA7C5AC47u,
    0x8637BD06u, 0xD6BF94D6u, 0xABCC7712u, 0x89705F41u, 0xDBE6FECFu,
};
#if defined(__AVR__)
static const uint8_t k_tenth_shift[10] PROGMEM = {3, 6, 9, 13, 16, 19, 23, 26, 29, 33};
#define NUM_TENTH_FRAC(k) pgm_read_dword(&k_tenth_frac[(k)])
#define NUM_TENTH_SHIFT(k) pgm_read_byte(&k_tenth_shift[(k)])
#else
static const uint8_t k_tenth_shift[10] = {3, 6, 9, 13, 16, 19, 23, 26, 29, 33};
#define NUM_TENTH_FRAC(k) k_tenth_frac[(k)]
#define NUM_TENTH_SHIFT(k) k_tenth_shift[(k)]
#endif

static inline uint32_t num_mul_16(uint16_t a, uint16_t b)
{
    return (uint32_t)a * b;
}

/* The top 32 bits of a * b, truncated: four 16 x 16 -> 32 multiplies (the
 * AVR's MUL, through libgcc's __umulhisi3), where a 64-bit product would
 * be a long library call. On the AVR the halves come from a union: from
 * shifts avr-gcc 5 no longer sees them as 16-bit and calls the 32 x 32
 * multiply. */
static uint32_t num_mul_high(uint32_t a, uint32_t b)
{
#if defined(__AVR__) /* little-endian: h[1] is the high half */
    const union { uint32_t w; uint16_t h[2]; } ua = {a}, ub = {b};
    const uint16_t a1 = ua.h[1], a0 = ua.h[0], b1 = ub.h[1], b0 = ub.h[0];
#else
    const uint16_t a1 = (uint16_t)(a >> 16), a0 = (uint16_t)a;
    const uint16_t b1 = (uint16_t)(b >> 16), b0 = (uint16_t)b;
#endif
    const uint32_t high = num_mul_16(a1, b1);
    const uint32_t cross1 = num_mul_16(a1, b0);
    const uint32_t cross0 = num_mul_16(a0, b1);
    const uint32_t low = num_mul_16(a0, b0);
    const uint32_t middle = (low >> 16) + (uint16_t)cross1 + (uint16_t)cross0;
    return high + (cross1 >> 16) + (cross0 >> 16) + (middle >> 16);
}

/* mantissa * 10^-k (mantissa > 0, k > 0): the mantissa normalised to bit
 * 31, times 10^-min(k, 10) per step in fixed point (each step truncates at
 * most 2^-31 relative), then one rounding to float and an exact power of
 * two. A 9-digit mantissa, the table and the steps stay within 0.1 eps of
 * the exact value before that rounding's 0.5 eps. */
static float num_scale_down(uint32_t mantissa, int16_t k)
{
    int16_t shift = 0; /* value = mantissa * 2^-shift */
    while (k > 0) {
        while (mantissa < 0x01000000u) {
            mantissa <<= 8;
            shift += 8;
        }
        while (mantissa < 0x80000000u) {
            mantissa <<= 1;
            shift++;
        }
        const uint8_t step = k > 10 ? 10u : (uint8_t)k;
        mantissa = num_mul_high(mantissa, NUM_TENTH_FRAC(step - 1u));
        shift = (int16_t)(shift + NUM_TENTH_SHIFT(step - 1u));
        k = (int16_t)(k - step);
        if (shift > 200) {
            return 0.0f; /* far below float's range */
        }
    }
    return ldexpf((float)mantissa, -shift);
}
#endif

/* mantissa * 10^exp in float, one rounding per factor of 10^10. */
static float num_scale(float value, int16_t exp)
{
    while (exp > 10) {
        value *= NUM_POW10(10);
        exp -= 10;
        if (isinf(value)) {
            return value;
        }
    }
    while (exp < -10) {
        value /= NUM_POW10(10);
        exp += 10;
        if (value == 0.0f) {
            return value;
        }
    }
    return exp >= 0 ? value * NUM_POW10(exp) : value / NUM_POW10(-exp);
}

/* The stage a complete number ended in (NS_BAD if it is not complete). */
static uint8_t num_final_stage(const proto_num *n)
{
    uint8_t stage = n->stage;
    if (stage == NS_TRAIL) {
        stage = (n->flags & NUM_F_DIGITS) ? NS_INT : NS_NAN;
    }
    if (stage == NS_NAN) {
        return stage;
    }
    if (!num_is_complete_stage(stage) || !(n->flags & NUM_F_DIGITS)) {
        return NS_BAD;
    }
    if (stage == NS_EXP_DIGITS && !(n->flags & NUM_F_EXP_DIGITS)) {
        return NS_BAD;
    }
    return stage;
}

bool proto_num_complete(const proto_num *n)
{
    return num_final_stage(n) != NS_BAD;
}

float proto_num_value(uint32_t mantissa, int16_t exp10, int16_t exp_value, uint8_t flags)
{
    int16_t exp = (flags & NUM_F_EXP_NEG) ? (int16_t)-exp_value : exp_value;
    exp = (int16_t)(exp + exp10);
    float value;
    if (mantissa == 0) {
        value = 0.0f;
#if PROTO_WITH_FIXED_SCALE
    } else if (exp < 0) {
        value = num_scale_down(mantissa, (int16_t)-exp);
#endif
    } else if (exp == 0) {
        value = (float)mantissa; /* times 10^0: the same bits, no multiply */
    } else {
        value = num_scale((float)mantissa, exp);
    }
    return (flags & NUM_F_NEG) ? -value : value;
}

bool proto_num_finish(const proto_num *n, float *out)
{
    const uint8_t stage = num_final_stage(n);
    if (stage == NS_BAD) {
        return false;
    }
    if (stage == NS_NAN) {
        *out = NAN;
        return true;
    }
    *out = proto_num_value(n->mantissa, n->exp10, n->exp_value, n->flags);
    return true;
}

bool proto_parse_float(const char *text, float *out)
{
    proto_num n;
    proto_num_reset(&n);
    for (uint16_t i = 0; text[i] != '\0' && i < PROTO_BLOCK_MAX; i++) {
        if (!proto_num_feed(&n, (uint8_t)text[i])) {
            return false;
        }
    }
    return proto_num_finish(&n, out);
}

/* ---- formatting ------------------------------------------------------- */

/* 1: digits by 8- and 16-bit multiplies (fmt_fraction, fmt_small), about
 * 2,800 cycles less a CTRL; 0: by subtracting 32-bit powers of ten
 * (fmt_uint), about 300 B less flash. The same text either way. */
#ifndef PROTO_WITH_FAST_FORMAT
#define PROTO_WITH_FAST_FORMAT 1
#endif

#define FMT_DECIMALS 8u
#define FMT_SCALE 100000000u   /* 10^FMT_DECIMALS */
#define FMT_LIMIT 1e9f

/* Decimal digits of value, at least min_digits (zero-padded). By subtracting
 * powers of ten: a 32-bit division is a ~600-cycle library call on the AVR,
 * and this runs for every number of every reply. */
static uint8_t fmt_uint(char *out, uint32_t value, uint8_t min_digits)
{
    uint32_t power[10];
    uint8_t count = 1;
    power[0] = 1u;
    while (count < 10u && (count < min_digits || power[count - 1u] * 10u <= value)) {
        power[count] = (power[count - 1u] << 3) + (power[count - 1u] << 1);
        count++;
    }
    for (uint8_t i = 0; i < count; i++) {
        const uint32_t p = power[count - 1u - i];
        char digit = '0';
        while (value >= p && digit < '9') {
            value -= p;
            digit++;
        }
        out[i] = digit;
    }
    return count;
}

/* Two decimal digits of v < 100: v / 10 as (v * 103) >> 10, exact below
 * 179 (an 8 x 8 multiply on the AVR). */
static void fmt_2(char *out, uint8_t v)
{
    const uint8_t tens = (uint8_t)(((uint16_t)v * 103u) >> 10);
    out[0] = (char)('0' + tens);
    out[1] = (char)('0' + (uint8_t)(v - (uint8_t)(tens * 10u)));
}

/* Four decimal digits of v < 10000, zero-padded: v / 100 as
 * (v * 5243) >> 19, exact below 43699 (a 16 x 16 multiply). */
static void fmt_4(char *out, uint16_t v)
{
    const uint8_t hundreds = (uint8_t)(((uint32_t)v * 5243u) >> 19);
    fmt_2(out, hundreds);
    fmt_2(out + 2, (uint8_t)(v - (uint16_t)hundreds * 100u));
}

/* The eight decimals of a fraction below 10^8, zero-padded, as two groups
 * of four. The quotient by 10^4 is estimated from the top 16 bits,
 * (fraction >> 11) * 13421 >> 16: never above it (13421 / 2^27 < 10^-4)
 * and at most 0.73 below, so one correction makes it exact. A 16 x 16
 * multiply where fmt_uint subtracts 32-bit powers; the same digits. */
static void fmt_fraction(char *out, uint32_t fraction)
{
    uint16_t high = (uint16_t)(((uint32_t)(uint16_t)(fraction >> 11) * 13421u) >> 16);
    uint32_t low = fraction - (uint32_t)high * 10000u;
    if (low >= 10000u) {
        high++;
        low -= 10000u;
    }
    fmt_4(out, high);
    fmt_4(out + 4, (uint16_t)low);
}

/* A whole part below 10^4 without leading zeros (at least one digit). */
static uint8_t fmt_small(char *out, uint16_t value)
{
    char digits[4];
    fmt_4(digits, value);
    uint8_t skip = 0;
    while (skip < 3u && digits[skip] == '0') {
        skip++;
    }
    const uint8_t count = (uint8_t)(4u - skip);
    memcpy(out, digits + skip, count);
    return count;
}

uint8_t proto_format_float(char *out, float v)
{
#if PROTO_WITH_FAST_FORMAT
    /* The tests on the value's bits, not by float compares (about 60 cycles
     * each on the AVR): |v| against FMT_LIMIT (positive floats order as
     * their bits, NaN and infinities above), the sign, whether v < 1, and
     * CTRL's throttle, 0 or 1 (and -0: "0"), in a few cycles. */
    uint32_t bits;
    memcpy(&bits, &v, sizeof bits);
    const uint32_t magnitude = bits & 0x7fffffffu;
    if (magnitude == 0u || magnitude == 0x3f800000u) {
        const uint8_t neg = (uint8_t)(magnitude != 0u && (bits >> 31) != 0u);
        out[0] = '-';
        out[neg] = magnitude == 0u ? '0' : '1';
        out[neg + 1u] = '\0';
        return (uint8_t)(neg + 1u);
    }
    if (magnitude >= 0x4e6e6b28u) { /* the bits of 1e9f */
        memcpy(out, "NaN", 4);
        return 3;
    }
    uint8_t len = 0;
    if ((bits >> 31) != 0u) {
        out[len++] = '-';
        bits = magnitude;
        memcpy(&v, &bits, sizeof v);
    }
    /* The integer part and the fraction are exact in float; only scaling
     * the fraction rounds (by at most 4 in the eighth decimal). Below 1
     * (exponent bits under 127) the integer part is 0 without converting. */
    uint32_t whole = magnitude < 0x3f800000u ? 0u : (uint32_t)v;
#else
    if (!(v > -FMT_LIMIT && v < FMT_LIMIT)) {
        memcpy(out, "NaN", 4);
        return 3;
    }
    uint8_t len = 0;
    if (v < 0.0f) {
        out[len++] = '-';
        v = -v;
    }
    /* The integer part and the fraction are exact in float; only scaling
     * the fraction rounds (by at most 4 in the eighth decimal). */
    uint32_t whole = (uint32_t)v;
#endif
    /* below 1 (a direction's components) v is its own fraction: two float
     * operations fewer, the same bits */
    const float scaled =
        (PROTO_WITH_FAST_FORMAT && whole == 0u ? v : v - (float)whole) * (float)FMT_SCALE;
    uint32_t fraction = (uint32_t)scaled;
    if (scaled - (float)fraction >= 0.5f) { /* exact: no "+ 0.5f" rounding */
        fraction++;
    }
    if (fraction >= FMT_SCALE) {
        fraction -= FMT_SCALE;
        whole++;
    }
    if (whole == 0 && fraction == 0) {
        len = 0; /* no "-0" */
    }
    if (PROTO_WITH_FAST_FORMAT && whole < 10000u) {
        len = (uint8_t)(len + fmt_small(out + len, (uint16_t)whole));
    } else {
        len = (uint8_t)(len + fmt_uint(out + len, whole, 1));
    }
    if (fraction != 0) {
        out[len++] = '.';
        uint8_t digits = FMT_DECIMALS;
        if (PROTO_WITH_FAST_FORMAT) {
            fmt_fraction(out + len, fraction);
        } else {
            digits = fmt_uint(out + len, fraction, FMT_DECIMALS);
        }
        while (out[len + digits - 1] == '0') {
            digits--; /* trailing zeros say nothing */
        }
        len = (uint8_t)(len + digits);
    }
    out[len] = '\0';
    return len;
}

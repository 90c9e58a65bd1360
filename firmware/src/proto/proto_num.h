/* proto_num.h: the streaming number converter inside the parser. */
#ifndef PROTO_NUM_H
#define PROTO_NUM_H

#include <stdbool.h>
#include <stdint.h>

#include "proto/proto.h"

/* Mantissa digits kept: 9 fit a uint32 and exceed float32's precision. */
#define NUM_MANTISSA_LIMIT 100000000u
#define NUM_EXP_LIMIT 999

enum {
    NUM_F_NEG = 0x01,
    NUM_F_DIGITS = 0x02,     /* at least one mantissa digit */
    NUM_F_EXP_NEG = 0x04,
    NUM_F_EXP_DIGITS = 0x08,
    NUM_F_CHARS = 0x10,      /* anything other than spaces seen */
};

enum {
    NS_LEAD = 0,   /* spaces before the number */
    NS_SIGNED,     /* after + or - */
    NS_INT,        /* integer digits */
    NS_FRAC,       /* after the dot */
    NS_EXP,        /* after e/E */
    NS_EXP_SIGNED, /* after the exponent's sign */
    NS_EXP_DIGITS,
    NS_NAN_N,      /* "N" */
    NS_NAN_NA,     /* "Na" */
    NS_NAN,        /* "NaN" */
    NS_TRAIL,      /* spaces after a complete number */
    NS_BAD,
};

/* Appends a mantissa digit (inline: it is most of the bytes of a DATA). */
static inline void proto_num_add_digit(proto_num *n, uint8_t digit, bool fraction)
{
    n->flags |= NUM_F_DIGITS | NUM_F_CHARS;
    if (n->mantissa < NUM_MANTISSA_LIMIT) {
        /* times ten by shifts: a 32-bit multiply is a library call on the AVR */
        n->mantissa = (n->mantissa << 3) + (n->mantissa << 1) + digit;
        if (fraction) {
            n->exp10--;
        }
    } else if (!fraction) {
        n->exp10++; /* a dropped integer digit still scales the value */
    }
}

/* The digit fast path's accumulation, once the number's grammar has put it
 * in the integer or fraction digits (flags already say "digits seen"). */
static inline void proto_num_take_digit(proto_num *n, uint8_t digit, bool fraction)
{
    if (n->mantissa < NUM_MANTISSA_LIMIT) {
        n->mantissa = (n->mantissa << 3) + (n->mantissa << 1) + digit;
        if (fraction) {
            n->exp10--;
        }
    } else if (!fraction) {
        n->exp10++;
    }
}

void proto_num_reset(proto_num *n);
/* Takes one character of a field; false once the text cannot be a number. */
bool proto_num_feed(proto_num *n, uint8_t c);
/* The value of a complete number (NaN for "NaN"); false if incomplete. */
bool proto_num_finish(const proto_num *n, float *out);
/* The value of a complete number that is not NaN, from its parts (what
 * proto_num_finish returns for it): for a caller that kept them in
 * registers. */
float proto_num_value(uint32_t mantissa, int16_t exp10, int16_t exp_value, uint8_t flags);
/* Whether proto_num_finish would succeed, without converting. */
bool proto_num_complete(const proto_num *n);
/* True while only spaces (or nothing) have been fed. */
bool proto_num_is_empty(const proto_num *n);

#endif

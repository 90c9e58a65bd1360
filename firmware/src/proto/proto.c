/* proto.c: the Moon2.0 block parser, one byte at a time (see proto.h). */
#include "proto/proto.h"

#include <stddef.h>
#include <string.h>

#include "proto/proto_num.h"

enum { ST_SEEK = 0, ST_FIELD };

/* Block kinds a build can leave out to make room (docs/control.md): a
 * header it does not know is skipped like any other text. CTRL is read
 * only from another black box; DIAG and ACTS only matter to a shell that
 * answers them. */
#ifndef PROTO_WITH_CTRL
#define PROTO_WITH_CTRL 1
#endif
#ifndef PROTO_WITH_DIAG
#define PROTO_WITH_DIAG 1
#endif
#ifndef PROTO_WITH_ACTS
#define PROTO_WITH_ACTS 1
#endif
/* 0: every byte through the number grammar, as fast as the line needs at
 * 115200 baud but not at 500000 (docs/control.md); the same blocks parse. */
#ifndef PROTO_WITH_FAST_PATH
#define PROTO_WITH_FAST_PATH 1
#endif
/* 1: the fast path also takes a number's sign, its exponent and the comma
 * after it in a DATA (what 500000 baud needs, docs/protocol.md "Line
 * rate"); 0: those through the grammar, about 550 B less flash. */
#ifndef PROTO_WITH_FAST_FIELDS
#define PROTO_WITH_FAST_FIELDS 1
#endif

/* How proto_feed takes a digit without the number grammar: most bytes of a
 * DATA are digits after a number's first one, and the grammar would only
 * append them. */
enum {
    FAST_OFF = 0,   /* through the grammar */
    FAST_LEAD,      /* a number field's start: spaces, then its first digit */
    FAST_CHECK,     /* a field that is checked, not converted: nothing to keep */
    FAST_INT,       /* integer digits into the mantissa */
    FAST_FRAC,      /* fraction digits into the mantissa */
    FAST_SIGNED,    /* after a leading sign: the first digit */
    FAST_EXP,       /* after e or E: the exponent's sign and digits */
};

/* INIT layout: 15 fixed fields before the stages, 4 per stage, payload. */
#define INIT_FIELD_DATE PROTO_INIT_DATE
#define INIT_FIELD_TIME PROTO_INIT_TIME
#define INIT_FIELD_STAGES PROTO_INIT_STAGES
#define INIT_FIXED_FIELDS PROTO_INIT_FIXED_FIELDS
#define INIT_FIELDS_PER_STAGE PROTO_INIT_FIELDS_PER_STAGE
#define INIT_MAX_FIELDS (INIT_FIXED_FIELDS + INIT_FIELDS_PER_STAGE * PROTO_MAX_STAGES + 1u)

#define HEADER(a, b, c, d) \
    (((uint32_t)(a) << 24) | ((uint32_t)(b) << 16) | ((uint32_t)(c) << 8) | (uint32_t)(d))

static inline bool is_terminator(uint8_t c)
{
    return c == '\0' || c == ';' || c == '\r' || c == '\n';
}

static proto_block header_block(uint32_t window)
{
    switch (window) {
    case HEADER('I', 'N', 'I', 'T'): return PROTO_BLOCK_INIT;
    case HEADER('D', 'A', 'T', 'A'): return PROTO_BLOCK_DATA;
#if PROTO_WITH_CTRL
    case HEADER('C', 'T', 'R', 'L'): return PROTO_BLOCK_CTRL;
#endif
#if PROTO_WITH_DIAG
    case HEADER('D', 'I', 'A', 'G'): return PROTO_BLOCK_DIAG;
#endif
#if PROTO_WITH_ACTS
    case HEADER('A', 'C', 'T', 'S'): return PROTO_BLOCK_ACTS;
#endif
    default: return PROTO_BLOCK_NONE;
    }
}

void proto_init_parser(proto_parser *p)
{
    memset(p, 0, sizeof *p);
    p->state = ST_SEEK;
    p->data_fields = PROTO_DATA_ALL;
#if PROTO_WITH_QUIET
    p->quiet_first = 0xFFu;
    p->quiet_last = 0u;
#endif
}

void proto_set_data_fields(proto_parser *p, uint32_t mask)
{
    p->data_fields = mask;
}

/* ---- field bookkeeping -------------------------------------------------- */

/* How many fields the current block must have; INIT's depends on Stages. */
static uint8_t expected_fields(const proto_parser *p)
{
    switch (p->block) {
    case PROTO_BLOCK_DATA: return PROTO_DATA_FIELDS;
#if PROTO_WITH_CTRL
    case PROTO_BLOCK_CTRL: return PROTO_CTRL_FIELDS;
#endif
#if PROTO_WITH_ACTS
    case PROTO_BLOCK_ACTS: return PROTO_ACTS_FIELDS;
#endif
    case PROTO_BLOCK_INIT:
        if (p->field > INIT_FIELD_STAGES) {
            return (uint8_t)(INIT_FIXED_FIELDS + INIT_FIELDS_PER_STAGE * p->msg.init.stages + 1u);
        }
        return (uint8_t)INIT_MAX_FIELDS;
    default: return 0;
    }
}

static float *init_field(proto_init *in, uint8_t field)
{
    if (field < INIT_FIXED_FIELDS) {
        return &in->f[field];
    }
    uint8_t k = (uint8_t)(field - INIT_FIXED_FIELDS);
    uint8_t stage = (uint8_t)(k / INIT_FIELDS_PER_STAGE);
    if (stage >= in->stages) {
        return &in->payload_mass;
    }
    return &in->stage[stage].v[k % INIT_FIELDS_PER_STAGE];
}

static bool is_clock_field(const proto_parser *p)
{
    return p->block == PROTO_BLOCK_INIT &&
           (p->field == INIT_FIELD_DATE || p->field == INIT_FIELD_TIME);
}

static bool is_stamp_field(const proto_parser *p)
{
    return p->field == 0 &&
           (p->block == PROTO_BLOCK_DATA || (PROTO_WITH_CTRL && p->block == PROTO_BLOCK_CTRL));
}

/* A DATA field outside the law's mask is checked, not converted. */
static bool converts_field(const proto_parser *p)
{
    return p->convert;
}

/* After a byte through the grammar: may the next digits take the fast path? */
static void update_fast(proto_parser *p)
{
    const uint8_t stage = p->num.stage;
    p->fast = FAST_OFF;
    if (!PROTO_WITH_FAST_PATH || !p->plain_number || !(p->num.flags & NUM_F_DIGITS)) {
        return;
    }
    if (PROTO_WITH_FAST_FIELDS &&
        (stage == NS_EXP || stage == NS_EXP_SIGNED || stage == NS_EXP_DIGITS)) {
        p->fast = FAST_EXP;
        return;
    }
    if (stage != NS_INT && stage != NS_FRAC) {
        return;
    }
    if (!converts_field(p)) {
        p->fast = FAST_CHECK;
    } else {
        p->fast = stage == NS_FRAC ? FAST_FRAC : FAST_INT;
    }
}

static void start_field(proto_parser *p)
{
    /* The mask's bits are used up one per field: no variable shift. */
    p->convert = p->block != PROTO_BLOCK_DATA || (p->fields_left & 1u) != 0u;
    p->fields_left >>= 1;
    proto_num_reset(&p->num);
    p->plain_number = !is_clock_field(p) && !is_stamp_field(p);
    p->fast = PROTO_WITH_FAST_PATH && p->plain_number ? FAST_LEAD : FAST_OFF;
    p->clock[0] = p->clock[1] = p->clock[2] = 0;
    p->clock_group = 0;
}

/* Date "YYYY-MM-DD" or time "HH:MM:SS": three digit groups. Uses num.flags
 * bit 0 for "a digit in this group", bit 1 for "group closed by spaces". */
static bool feed_clock(proto_parser *p, uint8_t c)
{
    const uint8_t sep = p->field == INIT_FIELD_DATE ? '-' : ':';
    if (c == ' ' || c == '\t') {
        if (p->num.flags & 1u) {
            p->num.flags |= 2u;
        }
        return true;
    }
    if (p->num.flags & 2u) {
        return false;
    }
    if (c >= '0' && c <= '9') {
        if (p->clock[p->clock_group] > 999u) {
            return false;
        }
        p->clock[p->clock_group] = (uint16_t)(p->clock[p->clock_group] * 10u + (c - '0'));
        p->num.flags |= 1u;
        return true;
    }
    if (c == sep && (p->num.flags & 1u) && p->clock_group < 2u) {
        p->clock_group++;
        p->num.flags = 0;
        return true;
    }
    return false;
}

static bool finish_clock(proto_parser *p)
{
    if (p->clock_group != 2u || !(p->num.flags & 1u)) {
        return false;
    }
    proto_init *in = &p->msg.init;
    if (p->field == INIT_FIELD_DATE) {
        if (p->clock[1] < 1u || p->clock[1] > 12u || p->clock[2] < 1u || p->clock[2] > 31u) {
            return false;
        }
        in->year = p->clock[0];
        in->month = (uint8_t)p->clock[1];
        in->day = (uint8_t)p->clock[2];
    } else {
        if (p->clock[0] > 23u || p->clock[1] > 59u || p->clock[2] > 60u) {
            return false;
        }
        in->hour = (uint8_t)p->clock[0];
        in->minute = (uint8_t)p->clock[1];
        in->second = (uint8_t)p->clock[2];
    }
    return true;
}

/* The time stamp is kept as text: spaces around it are not part of it. */
static bool feed_stamp(proto_parser *p, uint8_t c)
{
    if (c == ' ' || c == '\t') {
        return true;
    }
    const bool data = !PROTO_WITH_CTRL || p->block == PROTO_BLOCK_DATA;
    char *tt = data ? p->msg.data.tt : p->msg.ctrl.tt;
    uint8_t *len = data ? &p->msg.data.tt_len : &p->msg.ctrl.tt_len;
    if (*len >= PROTO_TT_MAX) {
        p->error = PROTO_ERR_TT_LONG;
        return false;
    }
    tt[(*len)++] = (char)c;
    tt[*len] = '\0';
    return true;
}

static bool store_number(proto_parser *p, float value)
{
    switch (p->block) {
    case PROTO_BLOCK_DATA:
        p->msg.data.f[p->field] = value;
        return true;
#if PROTO_WITH_CTRL
    case PROTO_BLOCK_CTRL: {
        float *dst[PROTO_CTRL_FIELDS - 1] = {&p->msg.ctrl.st, &p->msg.ctrl.nt, &p->msg.ctrl.rt,
                                             &p->msg.ctrl.u, &p->msg.ctrl.v, &p->msg.ctrl.w};
        if (p->field > 0) {
            *dst[p->field - 1] = value;
        }
        return true;
    }
#endif
#if PROTO_WITH_ACTS
    case PROTO_BLOCK_ACTS:
        p->msg.acts[p->field] = value;
        return true;
#endif
    case PROTO_BLOCK_INIT:
        if (p->field == INIT_FIELD_STAGES) {
            if (!(value >= 1.0f && value <= (float)PROTO_MAX_STAGES) ||
                value != (float)(uint8_t)value) {
                p->error = PROTO_ERR_STAGES;
                return false;
            }
            p->msg.init.stages = (uint8_t)value;
            return true;
        }
        *init_field(&p->msg.init, p->field) = value;
        return true;
    default:
        return false;
    }
}

/* Ends the field being read; false (with p->error set) if it is bad. */
static bool finish_field(proto_parser *p)
{
    if (p->field >= expected_fields(p)) {
        p->error = PROTO_ERR_FIELD_COUNT;
        return false;
    }
    if (is_clock_field(p)) {
        if (!finish_clock(p)) {
            p->error = PROTO_ERR_BAD_NUMBER;
            return false;
        }
        return true;
    }
    if (!converts_field(p)) {
        if (!proto_num_complete(&p->num)) {
            p->error = PROTO_ERR_BAD_NUMBER;
            return false;
        }
        return true;
    }
    float value;
    if (!proto_num_finish(&p->num, &value)) {
        p->error = PROTO_ERR_BAD_NUMBER;
        return false;
    }
    return store_number(p, value);
}

/* ---- block bookkeeping -------------------------------------------------- */

static void start_block(proto_parser *p, proto_block block)
{
    p->state = ST_FIELD;
    p->block = block;
    p->field = 0;
    p->fields_left = p->data_fields;
    p->length = 5; /* "XXXX," */
    p->error = PROTO_ERR_NONE;
    if (block == PROTO_BLOCK_DATA) {
        p->msg.data.tt_len = 0;
        p->msg.data.tt[0] = '\0';
    } else if (PROTO_WITH_CTRL && block == PROTO_BLOCK_CTRL) {
        p->msg.ctrl.tt_len = 0;
        p->msg.ctrl.tt[0] = '\0';
    } else if (block == PROTO_BLOCK_INIT) {
        p->msg.init.stages = 0;
    }
    start_field(p);
}

static proto_event drop_block(proto_parser *p, proto_error why)
{
    p->error = why;
    if (why < PROTO_ERR_COUNT) {
        p->counters.dropped[why]++;
    }
    p->state = ST_SEEK;
    p->fast = FAST_OFF;
    p->window = 0;
    return PROTO_EV_DROPPED;
}

#if PROTO_WITH_SKIP
void proto_skip_block(proto_parser *p)
{
    if (p->state != ST_FIELD) {
        return;
    }
    p->counters.blocks_skipped++;
    p->state = ST_SEEK;
    p->fast = FAST_OFF;
    p->window = 0;
}
#endif

static proto_event accept_block(proto_parser *p)
{
    p->counters.blocks_ok++;
    p->state = ST_SEEK;
    p->fast = FAST_OFF;
    p->window = 0;
    return PROTO_EV_BLOCK;
}

static proto_event end_block(proto_parser *p)
{
    /* A block with no fields: "DIAG," then the terminator. */
    if (PROTO_WITH_DIAG && p->block == PROTO_BLOCK_DIAG && p->field == 0 &&
        proto_num_is_empty(&p->num)) {
        return accept_block(p);
    }
    if (!finish_field(p)) {
        return drop_block(p, p->error);
    }
    p->field_done = p->field;
    if ((uint8_t)(p->field + 1u) != expected_fields(p)) {
        return drop_block(p, PROTO_ERR_FIELD_COUNT);
    }
    return accept_block(p);
}

static proto_event seek(proto_parser *p, uint8_t c)
{
    if (c == ',' || is_terminator(c)) {
        proto_block block = header_block(p->window);
        p->window = 0;
        if (PROTO_WITH_DIAG && block == PROTO_BLOCK_DIAG && is_terminator(c)) {
            p->block = block;
            return accept_block(p);
        }
        if (block != PROTO_BLOCK_NONE && c == ',') {
            if (p->counters.bytes_skipped >= 4u) {
                p->counters.bytes_skipped -= 4u; /* the header was not skipped */
            }
            start_block(p, block);
            return PROTO_EV_NONE;
        }
        p->counters.bytes_skipped++;
        return PROTO_EV_NONE;
    }
    p->window = (p->window << 8) | c;
    p->counters.bytes_skipped++;
    return PROTO_EV_NONE;
}

static proto_event field_byte(proto_parser *p, uint8_t c)
{
    if (is_terminator(c)) {
        return end_block(p);
    }
    if (++p->length >= PROTO_BLOCK_MAX) {
        return drop_block(p, PROTO_ERR_TOO_LONG);
    }
    if (c == ',') {
        if (!finish_field(p)) {
            return drop_block(p, p->error);
        }
        p->field_done = p->field++;
        start_field(p);
        return PROTO_EV_FIELD;
    }
    bool ok;
    if (is_clock_field(p)) {
        ok = feed_clock(p, c);
    } else {
        ok = proto_num_feed(&p->num, c);
        if (ok && is_stamp_field(p)) {
            ok = feed_stamp(p, c);
            if (!ok) {
                return drop_block(p, PROTO_ERR_TT_LONG);
            }
        }
    }
    if (!ok) {
        drop_block(p, PROTO_ERR_BAD_NUMBER);
        seek(p, c); /* the offending byte may begin the next header */
        return PROTO_EV_DROPPED;
    }
    update_fast(p);
    return PROTO_EV_NONE;
}

/* The comma after a complete number of a DATA (digits, and the exponent's
 * digits if it has an exponent), as field_byte() would take it: the number
 * checked or converted and stored, the next field started. Twenty of them
 * end a DATA's fields: through field_byte() each took about 500 cycles
 * (finish_field and start_field, their register saves and dispatch on the
 * block kind). PROTO_EV_COUNT: not the case, use the grammar. */
static proto_event fast_comma(proto_parser *p)
{
    if (p->block != PROTO_BLOCK_DATA || p->field >= PROTO_DATA_FIELDS) {
        return PROTO_EV_COUNT;
    }
    p->length++;
    if (p->convert) {
        float value;
        (void)proto_num_finish(&p->num, &value); /* complete: the caller checked */
        p->msg.data.f[p->field] = value;
    }
    p->field_done = p->field++;
    /* start_field() for a DATA field after T: a plain number */
    p->convert = (p->fields_left & 1u) != 0u;
    p->fields_left >>= 1;
    proto_num_reset(&p->num);
    p->plain_number = true;
    p->fast = FAST_LEAD;
    return PROTO_EV_FIELD;
}

/* The bytes most of a DATA is made of, each as the grammar would take it:
 * spaces before a number, its sign, its first digit, more digits, its dot,
 * its exponent (e, sign, digits). PROTO_EV_COUNT: not one of them (the
 * comma after it among them), use the grammar. */
static proto_event feed_fast(proto_parser *p, uint8_t byte)
{
    const uint8_t fast = p->fast;
    const uint8_t digit = (uint8_t)(byte - '0');
    if (digit < 10u) {
        p->length++;
        if (fast == FAST_LEAD || (PROTO_WITH_FAST_FIELDS && fast == FAST_SIGNED)) {
            p->num.stage = NS_INT;
            p->num.flags |= NUM_F_DIGITS | NUM_F_CHARS;
            p->num.mantissa = digit;
            p->fast = converts_field(p) ? FAST_INT : FAST_CHECK;
        } else if (PROTO_WITH_FAST_FIELDS && fast == FAST_EXP) {
            p->num.flags |= NUM_F_EXP_DIGITS;
            if (p->num.exp_value < NUM_EXP_LIMIT) {
                p->num.exp_value = (int16_t)(p->num.exp_value * 10 + digit);
            }
            p->num.stage = NS_EXP_DIGITS;
        } else if (fast != FAST_CHECK) {
            proto_num_take_digit(&p->num, digit, fast == FAST_FRAC);
        }
        return PROTO_EV_NONE;
    }
    const bool sign = byte == '-' || byte == '+';
    if (fast == FAST_LEAD) {
        if (byte == ' ') {
            p->length++;
            return PROTO_EV_NONE;
        }
        if (!PROTO_WITH_FAST_FIELDS || !sign) {
            return PROTO_EV_COUNT;
        }
        p->length++;
        p->num.flags |= byte == '-' ? NUM_F_CHARS | NUM_F_NEG : NUM_F_CHARS;
        p->num.stage = NS_SIGNED;
        p->fast = FAST_SIGNED;
        return PROTO_EV_NONE;
    }
    if (PROTO_WITH_FAST_FIELDS && fast == FAST_SIGNED) {
        return PROTO_EV_COUNT; /* ".5" after a sign: the grammar */
    }
    if (PROTO_WITH_FAST_FIELDS && fast == FAST_EXP) {
        if (byte == ',' && p->num.stage == NS_EXP_DIGITS) {
            return fast_comma(p);
        }
        if (!sign || p->num.stage != NS_EXP) {
            return PROTO_EV_COUNT;
        }
        p->length++;
        if (byte == '-') {
            p->num.flags |= NUM_F_EXP_NEG;
        }
        p->num.stage = NS_EXP_SIGNED;
        return PROTO_EV_NONE;
    }
    if (PROTO_WITH_FAST_FIELDS && byte == ',') {
        return fast_comma(p);
    }
    /* FAST_INT, FAST_FRAC, FAST_CHECK: digits seen, in NS_INT or NS_FRAC */
    if (byte == '.' && p->num.stage == NS_INT) {
        p->length++;
        p->num.stage = NS_FRAC;
        if (fast == FAST_INT) {
            p->fast = FAST_FRAC;
        }
        return PROTO_EV_NONE;
    }
    if (PROTO_WITH_FAST_FIELDS && (byte == 'e' || byte == 'E')) {
        p->length++;
        p->num.stage = NS_EXP;
        p->fast = FAST_EXP;
        return PROTO_EV_NONE;
    }
    return PROTO_EV_COUNT;
}

proto_event proto_feed(proto_parser *p, uint8_t byte)
{
    if (PROTO_WITH_FAST_PATH && p->fast != FAST_OFF && p->length < PROTO_BLOCK_MAX - 1u) {
        const proto_event ev = feed_fast(p, byte);
        if (ev != PROTO_EV_COUNT) {
            return ev;
        }
    }
    if (p->state == ST_FIELD) {
        return field_byte(p, byte);
    }
    return seek(p, byte);
}

#if !PROTO_WITH_FAST_FIELDS
/* Digits from bytes[i] on, as feed_fast() would take them one by one in a
 * checked, integer or fraction field; returns the index of the first byte
 * it did not take. Bounded by n and by the block's length limit (each byte
 * of the fast path needs length < PROTO_BLOCK_MAX - 1 before it). */
static uint8_t digit_run(proto_parser *p, const uint8_t *bytes, uint8_t i, uint8_t n)
{
    const uint16_t room = (uint16_t)(PROTO_BLOCK_MAX - 1u - p->length);
    const uint8_t end = (uint16_t)(n - i) > room ? (uint8_t)(i + room) : n;
    const uint8_t start = i;
    const uint8_t fast = p->fast;
    if (fast == FAST_CHECK) {
        while (i < end && (uint8_t)(bytes[i] - '0') < 10u) {
            i++;
        }
    } else {
        /* FAST_INT or FAST_FRAC: proto_num_take_digit on locals */
        uint32_t mantissa = p->num.mantissa;
        int16_t exp10 = p->num.exp10;
        const bool fraction = fast == FAST_FRAC;
        uint8_t digit;
        while (i < end && (digit = (uint8_t)(bytes[i] - '0')) < 10u) {
            if (mantissa < NUM_MANTISSA_LIMIT) {
                mantissa = (mantissa << 3) + (mantissa << 1) + digit; /* no library multiply */
                if (fraction) {
                    exp10--;
                }
            } else if (!fraction) {
                exp10++;
            }
            i++;
        }
        p->num.mantissa = mantissa;
        p->num.exp10 = exp10;
    }
    p->length = (uint16_t)(p->length + (uint8_t)(i - start));
    return i;
}

#endif

#if PROTO_WITH_FAST_FIELDS
/* Number fields from bytes[i] on, as feed_fast() would take them byte by
 * byte: the spaces before a number, its sign, its digits (into the
 * mantissa when the field is converted), its dot, its exponent, the comma
 * after it, and on into the next field while the fields are quiet. The
 * number's state stays in registers, and each part of the grammar has a
 * loop of its own, so that a byte costs what its part needs (a checked
 * digit about 10 cycles on the AVR) and a comma only the field
 * bookkeeping. The run stops at the first byte feed_fast() would not take
 * without an event (the comma after a loud field's number, or anything for
 * the grammar). Bounded by n and by the block's length limit (each byte of
 * the fast path needs length < PROTO_BLOCK_MAX - 1 before it), as
 * digit_run(). */
__attribute__((noinline)) static uint8_t field_run(proto_parser *p, const uint8_t *bytes,
                                                  uint8_t i, uint8_t n, proto_event *event)
{
    const uint16_t room = (uint16_t)(PROTO_BLOCK_MAX - 1u - p->length);
    const uint8_t end = (uint16_t)(n - i) > room ? (uint8_t)(i + room) : n;
    const uint8_t *q = bytes + i;
    const uint8_t *const stop = bytes + end;
    bool convert = p->convert;
    uint8_t fast = p->fast;
    uint8_t stage = p->num.stage;
    uint8_t flags = p->num.flags;
    int16_t exp_value = p->num.exp_value;
    uint32_t mantissa = p->num.mantissa;
    int16_t exp10 = p->num.exp10;
    uint8_t c;
    uint8_t digit;
    *event = PROTO_EV_NONE;
    switch (fast) {
    case FAST_LEAD: goto lead;
    case FAST_SIGNED: goto first_digit;
    case FAST_CHECK: goto checked;
    case FAST_INT: goto integer;
    case FAST_FRAC: goto fraction;
    case FAST_EXP: goto exponent;
    default: goto out;
    }

lead: /* FAST_LEAD: spaces, then a sign or the first digit */
    while (q < stop && *q == ' ') {
        q++;
    }
    if (q >= stop) {
        goto out;
    }
    c = *q;
    if (c == '-' || c == '+') {
        flags |= c == '-' ? NUM_F_CHARS | NUM_F_NEG : NUM_F_CHARS;
        stage = NS_SIGNED;
        fast = FAST_SIGNED;
        q++;
    }
first_digit: /* FAST_LEAD or FAST_SIGNED: the number's first digit */
    if (q >= stop || (digit = (uint8_t)(*q - '0')) >= 10u) {
        goto out;
    }
    q++;
    stage = NS_INT;
    flags |= NUM_F_DIGITS | NUM_F_CHARS;
    mantissa = digit;
    if (convert) {
        fast = FAST_INT;
        goto integer;
    }
    fast = FAST_CHECK;

checked: /* FAST_CHECK: digits seen, in NS_INT or NS_FRAC; nothing kept */
    while (q < stop && (uint8_t)(*q - '0') < 10u) {
        q++;
    }
    goto after_digits;

integer: /* FAST_INT: integer digits into the mantissa (no library multiply) */
    while (q < stop && (digit = (uint8_t)(*q - '0')) < 10u) {
        if (mantissa < NUM_MANTISSA_LIMIT) {
            mantissa = (mantissa << 3) + (mantissa << 1) + digit;
        } else {
            exp10++; /* a dropped integer digit still scales the value */
        }
        q++;
    }
    goto after_digits;

fraction: /* FAST_FRAC: fraction digits into the mantissa */
    while (q < stop && (digit = (uint8_t)(*q - '0')) < 10u) {
        if (mantissa < NUM_MANTISSA_LIMIT) {
            mantissa = (mantissa << 3) + (mantissa << 1) + digit;
            exp10--;
        }
        q++;
    }

after_digits: /* the byte after digits: the comma, the dot, the exponent */
    if (q >= stop) {
        goto out;
    }
    c = *q;
    if (c == ',') {
        goto comma;
    }
    if (c == '.' && stage == NS_INT) {
        stage = NS_FRAC;
        q++;
        if (fast == FAST_CHECK) {
            goto checked;
        }
        fast = FAST_FRAC;
        goto fraction;
    }
    if (c != 'e' && c != 'E') {
        goto out;
    }
    stage = NS_EXP;
    fast = FAST_EXP;
    q++;

exponent: /* FAST_EXP: the exponent's sign and digits */
    while (q < stop) {
        c = *q;
        digit = (uint8_t)(c - '0');
        if (digit < 10u) {
            flags |= NUM_F_EXP_DIGITS;
            if (exp_value < NUM_EXP_LIMIT) {
                exp_value = (int16_t)(exp_value * 10 + digit);
            }
            stage = NS_EXP_DIGITS;
        } else if ((c == '-' || c == '+') && stage == NS_EXP) {
            if (c == '-') {
                flags |= NUM_F_EXP_NEG;
            }
            stage = NS_EXP_SIGNED;
        } else if (c == ',' && stage == NS_EXP_DIGITS) {
            goto comma;
        } else {
            goto out;
        }
        q++;
    }
    goto out;

comma: /* the end of a complete number of a DATA, as fast_comma() takes it */
    if (p->block != PROTO_BLOCK_DATA || p->field >= PROTO_DATA_FIELDS) {
        goto out;
    }
    {
        const uint8_t done = p->field;
        if (convert) {
            /* complete and not NaN: what proto_num_finish gives for it */
            p->msg.data.f[done] = proto_num_value(mantissa, exp10, exp_value, flags);
        }
        p->field_done = done;
        p->field = (uint8_t)(done + 1u);
        /* the next field started in registers, as start_field() would */
        const uint32_t left = p->fields_left;
        convert = (left & 1u) != 0u;
        p->fields_left = left >> 1;
        fast = FAST_LEAD;
        stage = NS_LEAD;
        flags = 0;
        exp_value = 0;
        mantissa = 0;
        exp10 = 0;
        q++;
#if PROTO_WITH_QUIET
        if (done >= p->quiet_first && done <= p->quiet_last) {
            goto lead; /* a quiet field: on into the next one */
        }
#endif
        *event = PROTO_EV_FIELD;
    }

out:
    p->fast = fast;
    p->convert = convert;
    p->num.stage = stage;
    p->num.flags = flags;
    p->num.exp_value = exp_value;
    p->num.mantissa = mantissa;
    p->num.exp10 = exp10;
    const uint8_t last = (uint8_t)(q - bytes);
    p->length = (uint16_t)(p->length + (uint8_t)(last - i));
    return last;
}

#endif

#if PROTO_WITH_FAST_FIELDS
/* A DATA's time stamp from bytes[i] on, as field_byte() takes it byte by
 * byte (proto_num_feed, then feed_stamp): the spaces before it, its digits
 * (into the mantissa, as the grammar keeps them) and its dot, each copied
 * to msg.data.tt. Anything else (its comma among them, a sign, an
 * exponent, a stamp too long) is left to the grammar. Through field_byte()
 * a stamp's byte took about 280 cycles. */
static uint8_t stamp_run(proto_parser *p, const uint8_t *bytes, uint8_t i, uint8_t n)
{
    const uint16_t room = (uint16_t)(PROTO_BLOCK_MAX - 1u - p->length);
    const uint8_t end = (uint16_t)(n - i) > room ? (uint8_t)(i + room) : n;
    const uint8_t start = i;
    proto_num *num = &p->num;
    char *tt = p->msg.data.tt;
    uint8_t len = p->msg.data.tt_len;
    for (; i < end; i++) {
        const uint8_t c = bytes[i];
        const uint8_t digit = (uint8_t)(c - '0');
        if (digit < 10u && num->stage <= NS_FRAC && len < PROTO_TT_MAX) {
            num->flags |= NUM_F_CHARS;
            proto_num_add_digit(num, digit, num->stage == NS_FRAC);
            if (num->stage != NS_FRAC) {
                num->stage = NS_INT;
            }
        } else if (c == '.' && num->stage <= NS_INT && len < PROTO_TT_MAX) {
            num->flags |= NUM_F_CHARS;
            num->stage = NS_FRAC;
        } else if (c == ' ' && num->stage == NS_LEAD) {
            continue; /* not part of the stamp */
        } else {
            break;
        }
        tt[len++] = (char)c;
    }
    tt[len] = '\0';
    p->msg.data.tt_len = len;
    p->length = (uint16_t)(p->length + (uint8_t)(i - start));
    return i;
}
#endif

/* Text between blocks from bytes[i] on, as seek() would take it byte by
 * byte, up to the next comma or terminator (which seek() must see): only
 * the last four bytes stay in the window. Returns the index it stopped at.
 * A block skipped or lost costs a few cycles a byte here. */
static uint8_t seek_run(proto_parser *p, const uint8_t *bytes, uint8_t i, uint8_t n)
{
    uint8_t j = i;
    while (j < n && bytes[j] != ',' && !is_terminator(bytes[j])) {
        j++;
    }
    uint8_t k = (uint8_t)(j - i) > 4u ? (uint8_t)(j - 4u) : i;
    uint32_t window = p->window;
    for (; k < j; k++) {
        window = (window << 8) | bytes[k];
    }
    p->window = window;
    p->counters.bytes_skipped = (uint16_t)(p->counters.bytes_skipped + (uint8_t)(j - i));
    return j;
}

uint8_t proto_feed_run(proto_parser *p, const uint8_t *bytes, uint8_t n, proto_event *event)
{
    uint8_t i = 0;
    while (i < n) {
        if (p->state == ST_SEEK) {
            i = seek_run(p, bytes, i, n);
            if (i >= n) {
                break;
            }
        }
        const uint8_t fast = p->fast;
#if PROTO_WITH_FAST_FIELDS
        if (fast == FAST_OFF && p->state == ST_FIELD && p->field == 0u &&
            p->block == PROTO_BLOCK_DATA && p->length < PROTO_BLOCK_MAX - 1u) {
            i = stamp_run(p, bytes, i, n);
            if (i >= n) {
                break;
            }
        }
        /* not for a terminator: it ends the block at once (proto_feed), and
         * at the line rate the reply waits for it */
        if (PROTO_WITH_FAST_PATH && fast != FAST_OFF && p->length < PROTO_BLOCK_MAX - 1u &&
            !is_terminator(bytes[i])) {
            proto_event ev;
            i = field_run(p, bytes, i, n, &ev);
            if (ev != PROTO_EV_NONE) {
                *event = ev;
                return i;
            }
            if (i >= n) {
                break;
            }
        }
#else
        if (PROTO_WITH_FAST_PATH &&
            (fast == FAST_CHECK || fast == FAST_INT || fast == FAST_FRAC) &&
            p->length < PROTO_BLOCK_MAX - 1u) {
            i = digit_run(p, bytes, i, n);
            if (i >= n) {
                break;
            }
        }
#endif
        const proto_event ev = proto_feed(p, bytes[i++]);
#if PROTO_WITH_QUIET
        if (ev == PROTO_EV_FIELD && p->block == PROTO_BLOCK_DATA &&
            p->field_done >= p->quiet_first && p->field_done <= p->quiet_last) {
            continue; /* a quiet field */
        }
#endif
        if (ev != PROTO_EV_NONE) {
            *event = ev;
            return i;
        }
    }
    *event = PROTO_EV_NONE;
    return i;
}

/* ---- writing -------------------------------------------------------------- */

static bool put_text(proto_sink sink, void *ctx, const char *s, uint16_t *count)
{
    for (; *s != '\0'; s++) {
        if (!sink(ctx, (uint8_t)*s)) {
            return false;
        }
        (*count)++;
    }
    return true;
}

static bool put_float(proto_sink sink, void *ctx, float v, uint16_t *count)
{
    char text[PROTO_FLOAT_TEXT_MAX];
    proto_format_float(text, v);
    return put_text(sink, ctx, ",", count) && put_text(sink, ctx, text, count);
}

static bool put_padding(proto_sink sink, void *ctx, uint16_t count, bool pad_to_512)
{
    for (; pad_to_512 && count < PROTO_BLOCK_MAX; count++) {
        if (!sink(ctx, 'A')) {
            return false;
        }
    }
    return true;
}

/* ",N" or ",-N" for a whole number: no float arithmetic. */
static bool put_whole(proto_sink sink, void *ctx, uint16_t magnitude, bool negative,
                      uint16_t *count)
{
    char text[8];
    uint8_t i = sizeof text - 1;
    text[i] = '\0';
    do {
        text[--i] = (char)('0' + magnitude % 10u);
        magnitude /= 10u;
    } while (magnitude != 0 && i > 2);
    if (negative) {
        text[--i] = '-';
    }
    text[--i] = ',';
    return put_text(sink, ctx, text + i, count);
}

static bool put_count(proto_sink sink, void *ctx, uint16_t n, uint16_t *count)
{
    return put_whole(sink, ctx, n, false, count);
}

/* St is negative once landed or crashed. */
static bool put_int(proto_sink sink, void *ctx, int16_t n, uint16_t *count)
{
    return put_whole(sink, ctx, (uint16_t)(n < 0 ? -n : n), n < 0, count);
}

bool proto_write_ctrl(proto_sink sink, void *ctx, const char *tt,
                      int8_t st, uint8_t nt, float rt,
                      float u, float v, float w, uint8_t terminator,
                      bool pad_to_512)
{
    uint16_t count = 0;
    bool ok = put_text(sink, ctx, "CTRL,", &count) && put_text(sink, ctx, tt, &count) &&
              put_int(sink, ctx, st, &count) && put_int(sink, ctx, nt, &count) &&
              put_float(sink, ctx, rt, &count) &&
              put_float(sink, ctx, u, &count) && put_float(sink, ctx, v, &count) &&
              put_float(sink, ctx, w, &count) && sink(ctx, terminator);
    return ok && put_padding(sink, ctx, (uint16_t)(count + 1u), pad_to_512);
}

bool proto_write_fields(proto_sink sink, void *ctx, const char *header,
                        const uint16_t *counts, uint8_t count_counts,
                        const float *values, uint8_t count_values, uint8_t terminator)
{
    uint16_t count = 0;
    bool ok = put_text(sink, ctx, header, &count);
    for (uint8_t i = 0; ok && i < count_counts; i++) {
        ok = put_count(sink, ctx, counts[i], &count);
    }
    for (uint8_t i = 0; ok && i < count_values; i++) {
        ok = put_float(sink, ctx, values[i], &count);
    }
    return ok && sink(ctx, terminator);
}

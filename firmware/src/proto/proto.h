/* proto.h: the Moon2.0 black-box protocol, a byte at a time.
 *
 * proto_feed() takes one received byte and returns an event. Each field is
 * converted as its bytes arrive; no block is ever buffered. Framing
 * (docs/protocol.md): a block starts at a header "INIT," "DATA," "CTRL,"
 * (and the diagnostic extensions "DIAG" and "ACTS,"); it ends at NUL, ';',
 * CR or LF; anything after a terminator that is not a header is skipped
 * (padding, the LF of CRLF, noise). A block over PROTO_BLOCK_MAX bytes, with
 * a bad number or with the wrong field count is dropped and counted, and the
 * parser resynchronizes on the next header.
 */
#ifndef PROTO_H
#define PROTO_H

#include <stdbool.h>
#include <stdint.h>

#define PROTO_BLOCK_MAX 512u
#ifndef PROTO_MAX_STAGES
#define PROTO_MAX_STAGES 4u
#endif
#define PROTO_TT_MAX 24u            /* characters of the DATA time stamp kept */
/* 0: no proto_skip_block (and no blocks_skipped counter): the parser's state
 * as before it, byte for byte (the images without the line-rate code). */
#ifndef PROTO_WITH_SKIP
#define PROTO_WITH_SKIP 1
#endif

/* 0: no quiet fields (proto_set_quiet_fields does nothing): the parser's
 * state as before them, byte for byte (the images without the line-rate
 * code, which feed bytes one at a time anyway). */
#ifndef PROTO_WITH_QUIET
#define PROTO_WITH_QUIET 1
#endif

/* Field indices of DATA (after the header; 0 = T). */
enum {
    PROTO_DATA_T = 0, PROTO_DATA_M, PROTO_DATA_MT, PROTO_DATA_MF, PROTO_DATA_F,
    PROTO_DATA_TE, PROTO_DATA_EG, PROTO_DATA_EH, PROTO_DATA_EX, PROTO_DATA_EY,
    PROTO_DATA_EZ, PROTO_DATA_EA, PROTO_DATA_ER, PROTO_DATA_EVR,
    PROTO_DATA_EVRX, PROTO_DATA_EVRY, PROTO_DATA_EVRZ, PROTO_DATA_EVA,
    PROTO_DATA_EVAX, PROTO_DATA_EVAY, PROTO_DATA_EVAZ,
    PROTO_DATA_FIELDS
};

/* CTRL fields: Tt, St, Nt, Rt, Ut, Vt, Wt. */
#define PROTO_CTRL_FIELDS 7u
/* ACTS extension: four valve pulses (us) and two coil duties (-1..1). */
#define PROTO_ACTS_FIELDS 6u

typedef enum {
    PROTO_BLOCK_NONE = 0,
    PROTO_BLOCK_INIT,
    PROTO_BLOCK_DATA,
    PROTO_BLOCK_CTRL,
    PROTO_BLOCK_DIAG,
    PROTO_BLOCK_ACTS,
} proto_block;

typedef enum {
    PROTO_EV_NONE = 0,   /* nothing complete yet */
    PROTO_EV_FIELD,      /* field p->field_done (0-based) of p->block just ended */
    PROTO_EV_BLOCK,      /* a well-formed block of type p->block just ended */
    PROTO_EV_DROPPED,    /* a block was dropped; p->error says why */
    PROTO_EV_COUNT       /* (internal: not an event) */
} proto_event;

typedef enum {
    PROTO_ERR_NONE = 0,
    PROTO_ERR_TOO_LONG,      /* no terminator within PROTO_BLOCK_MAX bytes */
    PROTO_ERR_BAD_NUMBER,    /* a field that is not a number */
    PROTO_ERR_FIELD_COUNT,   /* too few or too many fields */
    PROTO_ERR_STAGES,        /* INIT Stages out of 1..PROTO_MAX_STAGES */
    PROTO_ERR_TT_LONG,       /* DATA time stamp longer than PROTO_TT_MAX */
    PROTO_ERR_COUNT
} proto_error;

/* INIT field indices (after the header; 0 = TimeStep). */
enum {
    PROTO_INIT_TIME_STEP = 0, PROTO_INIT_DATE, PROTO_INIT_TIME, PROTO_INIT_LAT,
    PROTO_INIT_LON, PROTO_INIT_ALT, PROTO_INIT_SPEED, PROTO_INIT_HEADING,
    PROTO_INIT_START_ANGLE, PROTO_INIT_END_ANGLE, PROTO_INIT_START_ALT,
    PROTO_INIT_END_ALT, PROTO_INIT_ABORT, PROTO_INIT_TOTAL_MASS, PROTO_INIT_STAGES,
    PROTO_INIT_FIXED_FIELDS /* then 4 per stage, then PayloadMass */
};
#define PROTO_INIT_FIELDS_PER_STAGE 4u

typedef union {
    struct {
        float mass, dry, thrust, delay;
    };
    float v[PROTO_INIT_FIELDS_PER_STAGE];
} proto_stage;

typedef struct {
    /* By PROTO_INIT_*; Date, Time and Stages are kept below instead. */
    float f[PROTO_INIT_FIXED_FIELDS];
    uint16_t year;
    uint8_t month, day, hour, minute, second;
    uint8_t stages;
    proto_stage stage[PROTO_MAX_STAGES];
    float payload_mass;
} proto_init;

typedef struct {
    char tt[PROTO_TT_MAX + 1];  /* T exactly as received, NUL-terminated */
    uint8_t tt_len;
    float f[PROTO_DATA_FIELDS]; /* every field as float (f[0] is T) */
} proto_data;

typedef struct {
    char tt[PROTO_TT_MAX + 1];
    uint8_t tt_len;
    float st, nt, rt, u, v, w;
} proto_ctrl;

typedef struct {
    uint16_t blocks_ok;
    uint16_t dropped[PROTO_ERR_COUNT];  /* by reason; [0] unused */
    uint16_t bytes_skipped;             /* outside any block */
#if PROTO_WITH_SKIP
    uint16_t blocks_skipped;            /* by proto_skip_block (not in DIAG) */
#endif
} proto_counters;

/* Number being converted: a few bytes of state, no text kept. */
typedef struct {
    uint32_t mantissa;
    int16_t exp10;      /* decimal exponent from the dot and skipped digits */
    int16_t exp_value;
    uint8_t flags;
    uint8_t stage;      /* where in the number grammar we are */
} proto_num;

typedef struct {
    uint8_t state;
    uint8_t fast;           /* how the next digit is taken without the grammar */
    uint32_t window;        /* the last four bytes seen between blocks */
    proto_block block;      /* the block being read, or just completed */
    uint8_t field;          /* index of the field being read */
    uint8_t field_done;     /* index of the field that just ended */
    bool plain_number;      /* the field is a number, neither stamp nor date */
    uint16_t length;        /* bytes in the current block */
    uint32_t data_fields;   /* DATA fields converted to float (PROTO_FIELD bits) */
#if PROTO_WITH_QUIET
    uint8_t quiet_first, quiet_last; /* DATA fields whose end proto_feed_run does not report */
#endif
    uint32_t fields_left;   /* data_fields of this block, from the current field on */
    bool convert;           /* the current field is converted */
    proto_num num;
    uint16_t clock[3];      /* INIT Date / Time groups being read */
    uint8_t clock_group;
    proto_error error;      /* why the last block was dropped */
    /* The block's values, one kind at a time (RAM is 2 KiB): valid after
     * PROTO_EV_BLOCK of that kind, DATA fields as their PROTO_EV_FIELD
     * comes; the next block overwrites them, so keep what you need. */
    union {
        proto_init init;
        proto_data data;
        proto_ctrl ctrl;
        float acts[PROTO_ACTS_FIELDS];
    } msg;
    proto_counters counters;
} proto_parser;

/* Resets everything, and converts every DATA field again. */
void proto_init_parser(proto_parser *p);
proto_event proto_feed(proto_parser *p, uint8_t byte);
/* proto_feed() over bytes[0..n-1], stopping after the first byte that gives
 * an event (in *event; PROTO_EV_NONE when all n gave none). Returns how
 * many bytes it took. The same events and state as proto_feed() byte by
 * byte; runs of digits are taken in a loop that keeps the number in
 * registers (at 1000000 baud there are about 100 cycles a byte left). */
uint8_t proto_feed_run(proto_parser *p, const uint8_t *bytes, uint8_t n, proto_event *event);

/* Which DATA fields are converted to float, one bit per PROTO_DATA_* index.
 * A field outside the mask is still checked as a number (a bad one drops the
 * block, as before) but is not converted: its msg.data.f entry is left as it
 * was. Converting costs a float multiply or divide per field, so a law that
 * reads few fields should name them. T is kept as text in msg.data.tt
 * whatever the mask. The mask stays for every following DATA block. */
#define PROTO_FIELD(index) ((uint32_t)1u << (index))
#define PROTO_DATA_ALL (PROTO_FIELD(PROTO_DATA_FIELDS) - 1u)
void proto_set_data_fields(proto_parser *p, uint32_t mask);
/* DATA fields quiet_first..quiet_last (PROTO_DATA_* indices) end without a
 * PROTO_EV_FIELD from proto_feed_run(): it goes on into the next field in
 * the same run (proto_feed() still reports every field). For a shell that
 * acts on a few fields only: each event returned costs it about 150 cycles.
 * proto_init_parser() sets none (first > last). */
static inline void proto_set_quiet_fields(proto_parser *p, uint8_t first, uint8_t last)
{
#if PROTO_WITH_QUIET
    p->quiet_first = first;
    p->quiet_last = last;
#else
    (void)p;
    (void)first;
    (void)last;
#endif
}
/* Gives up the block being read (counted in blocks_skipped, not as an
 * error): its remaining bytes are skipped like any text between blocks and
 * the parser resynchronises at the next header. For a shell that is too far
 * behind the line to answer the block: skipping costs a fraction of parsing.
 * Nothing happens between blocks. */
#if PROTO_WITH_SKIP
void proto_skip_block(proto_parser *p);
#endif

/* Writing. A sink takes one byte; false means it had no room (the writer
 * stops and returns false). */
typedef bool (*proto_sink)(void *ctx, uint8_t byte);

/* Terminators the CTRL writer can end a block with (build-time default
 * PROTO_TERMINATOR, NUL as the reference says). */
#ifndef PROTO_TERMINATOR
#define PROTO_TERMINATOR '\0'
#endif

/* "CTRL,Tt,St,Nt,Rt,Ut,Vt,Wt" then terminator; when pad_to_512, 'A' bytes
 * up to 512 after it as the thesis' first firmware did. Tt is written
 * verbatim; floats in plain notation with at most 8 decimals. */
bool proto_write_ctrl(proto_sink sink, void *ctx, const char *tt,
                      int8_t st, uint8_t nt, float rt,
                      float u, float v, float w, uint8_t terminator,
                      bool pad_to_512);

/* "HEADER,n0,n1,...,v0,v1,..." then terminator: whole numbers first, then
 * floats (the DIAG and ACTS replies). */
bool proto_write_fields(proto_sink sink, void *ctx, const char *header,
                        const uint16_t *counts, uint8_t count_counts,
                        const float *values, uint8_t count_values, uint8_t terminator);

/* Number text helpers (proto_num.c). */
/* Formats v in plain decimal notation with at most 8 decimals, trailing
 * zeros dropped ("0.15185229", "-2", "6378137"), into out (at least
 * PROTO_FLOAT_TEXT_MAX bytes); returns the length. Absolute error at most
 * 5e-8 plus float32 rounding. NaN, infinities and |v| >= 1e9 (which the board
 * never sends) give "NaN". */
#define PROTO_FLOAT_TEXT_MAX 20u
uint8_t proto_format_float(char *out, float v);
/* Parses a whole number text as proto_feed would (for tests and tools).
 * Returns false if it is not a number. */
bool proto_parse_float(const char *text, float *out);

#endif

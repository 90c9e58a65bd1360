/* test_proto_fast.c: the digit fast path (proto.c, feed_fast and
 * fast_comma) against the number grammar it shortcuts. The same bytes go to
 * a parser with the fast path and to one without (proto_slow.c); after
 * every byte both must return the same event with the same block, field,
 * error and counters, and the same values (bit for bit) for every field
 * either converted. The inputs are DATA blocks like the transcript's, cut,
 * mutated with the characters numbers are made of, and with random masks.
 * A third parser takes them through proto_feed_run in pieces of random
 * length and must end each piece as proto_feed would stand at that byte. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "documented_blocks.h"
#include "proto/proto.h"

void slow_init_parser(proto_parser *p);
void slow_set_data_fields(proto_parser *p, uint32_t mask);
proto_event slow_feed(proto_parser *p, uint8_t byte);

static uint32_t next_random(uint32_t *state)
{
    *state = *state * 1664525u + 1013904223u;
    return *state >> 8;
}

static const char k_data_samples[][400] = {
    "DATA, 0.05, 34.7, 34.7, 6.6092, 0, 0.222435897435897, 9.80060472243181, 6378137, "
    "-968514.516163983, -6278977.62682277, -563072.983375879, 4.65661287307739e-09, "
    "4.65661287307739e-09, 409.895238938115, -403.765015776623, 64.7986214309234, "
    "-28.0901690932862, 1.2511030331984e-07, -1.19111405183503e-07, 1.52229802097281e-08, "
    "3.5118684849067e-08",
    "DATA,1.5,34.7,34.7,6.6092,0,.2224,9.8006,6378137,-968534.7,-6278974.4,-563074.4,1e-9,"
    "1E+9,409.9,-403.8,+64.8,-28.1,0,0,NaN,0",
    "DATA,  12.25 ,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19,20",
    /* time stamps the stamp run leaves to the grammar, or ends early */
    "DATA,123456789012345678901234,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19,20",
    "DATA,1234567890123456789012345,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19,20",
    "DATA,-0.5,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19,20",
    "DATA,.25,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19,20",
    "DATA,2.5e1,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19,20",
    "DATA,1.2.3,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19,20",
    "DATA,12 3,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19,20",
    "DATA,1234567890.0987654321,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19,20",
};

static void expect_same(const proto_parser *fast, const proto_parser *slow, proto_event ef,
                        proto_event es, size_t at)
{
    if (ef != es) {
        fail_msg("byte %zu: event %d with the fast path, %d without", at, ef, es);
    }
    assert_int_equal(fast->state, slow->state);
    assert_int_equal(fast->block, slow->block);
    assert_int_equal(fast->field, slow->field);
    assert_int_equal(fast->length, slow->length);
    assert_int_equal(fast->error, slow->error);
    assert_memory_equal(&fast->counters, &slow->counters, sizeof fast->counters);
    if (ef == PROTO_EV_FIELD || ef == PROTO_EV_BLOCK) {
        assert_int_equal(fast->field_done, slow->field_done);
    }
    if (fast->block == PROTO_BLOCK_DATA && (ef == PROTO_EV_FIELD || ef == PROTO_EV_BLOCK)) {
        const uint8_t f = fast->field_done;
        if (f < PROTO_DATA_FIELDS && (fast->data_fields >> f) & 1u) {
            /* bit for bit: NaN is a value like any other here */
            assert_memory_equal(&fast->msg.data.f[f], &slow->msg.data.f[f], sizeof(float));
        }
        if (ef == PROTO_EV_BLOCK) {
            assert_string_equal(fast->msg.data.tt, slow->msg.data.tt);
            assert_memory_equal(fast->msg.data.f, slow->msg.data.f, sizeof fast->msg.data.f);
        }
    }
}

/* proto_feed_run's parser against proto_feed's, at the byte where a run
 * ended. */
static void expect_same_run(const proto_parser *run, const proto_parser *fast, size_t at)
{
    if (run->state != fast->state || run->fast != fast->fast || run->length != fast->length ||
        run->window != fast->window ||
        run->field != fast->field || run->num.mantissa != fast->num.mantissa ||
        run->num.exp10 != fast->num.exp10 || run->num.flags != fast->num.flags ||
        run->num.stage != fast->num.stage) {
        fail_msg("byte %zu: proto_feed_run left another state than proto_feed", at);
    }
    assert_memory_equal(&run->counters, &fast->counters, sizeof run->counters);
    assert_memory_equal(run->msg.data.f, fast->msg.data.f, sizeof run->msg.data.f);
    if (run->block == PROTO_BLOCK_DATA) {
        /* the time stamp's text so far, as the grammar copies it */
        assert_int_equal(run->msg.data.tt_len, fast->msg.data.tt_len);
        assert_memory_equal(run->msg.data.tt, fast->msg.data.tt, run->msg.data.tt_len + 1u);
    }
}

static uint32_t s_chunk_seed = 99u;

/* The next run of proto_feed_run from text[i] on, of a random length up to
 * max_chunk: it takes at least one byte, and stops early only at an event.
 * Returns the index just past what it took. */
static size_t next_run(proto_parser *run, const uint8_t *text, size_t i, size_t len,
                       unsigned max_chunk, proto_event *event)
{
    size_t chunk = 1u + next_random(&s_chunk_seed) % max_chunk;
    if (chunk > len - i) {
        chunk = len - i;
    }
    const uint8_t used = proto_feed_run(run, text + i, (uint8_t)chunk, event);
    assert_true(used >= 1u && used <= chunk);
    assert_true(*event != PROTO_EV_NONE || used == chunk);
    return i + used;
}

static void run_both(const uint8_t *text, size_t len, uint32_t mask)
{
    proto_parser fast, slow, run;
    proto_init_parser(&fast);
    slow_init_parser(&slow);
    proto_init_parser(&run);
    proto_set_data_fields(&fast, mask);
    slow_set_data_fields(&slow, mask);
    proto_set_data_fields(&run, mask);
    size_t run_end = 0;          /* the run covers bytes up to run_end - 1 */
    proto_event run_event = PROTO_EV_NONE;
    for (size_t i = 0; i < len; i++) {
        if (i == run_end) {
            run_end = next_run(&run, text, i, len, 40u, &run_event);
        }
        const proto_event ef = proto_feed(&fast, text[i]);
        const proto_event es = slow_feed(&slow, text[i]);
        expect_same(&fast, &slow, ef, es, i);
        if (i + 1u == run_end) {
            if (ef != run_event) {
                fail_msg("byte %zu: proto_feed_run ended on event %d, proto_feed gave %d", i,
                         run_event, ef);
            }
            expect_same_run(&run, &fast, i);
        } else if (ef != PROTO_EV_NONE) {
            fail_msg("byte %zu: event %d inside a run of proto_feed_run", i, ef);
        }
    }
}

/* The samples as they are, with every mask of one field and all of them. */
static void test_samples_agree(void **state)
{
    (void)state;
    for (size_t s = 0; s < sizeof k_data_samples / sizeof k_data_samples[0]; s++) {
        uint8_t text[512];
        const size_t n = strlen(k_data_samples[s]);
        memcpy(text, k_data_samples[s], n);
        text[n] = '\0';
        for (uint8_t f = 0; f <= PROTO_DATA_FIELDS; f++) {
            run_both(text, n + 1u, f < PROTO_DATA_FIELDS ? PROTO_FIELD(f) : PROTO_DATA_ALL);
        }
    }
    run_both((const uint8_t *)k_data_doc, sizeof k_data_doc, PROTO_DATA_ALL);
}

/* A block that reaches PROTO_BLOCK_MAX inside a run of digits, in a
 * checked field, a converted integer and a converted fraction: dropped as
 * too long at the same byte, then the next block read. */
static void test_too_long_inside_a_digit_run_agrees(void **state)
{
    (void)state;
    static const char *const k_prefix[] = {"DATA,1,", "DATA,1,", "DATA,1,2."};
    static const uint32_t k_mask[] = {0u, PROTO_DATA_ALL, PROTO_DATA_ALL};
    for (size_t c = 0; c < 3; c++) {
        for (size_t shift = 0; shift < 45; shift++) {
            uint8_t text[1200];
            size_t len = 0;
            for (size_t i = 0; i < shift; i++) {
                text[len++] = ' ';
            }
            const size_t n = strlen(k_prefix[c]);
            memcpy(text + len, k_prefix[c], n);
            len += n;
            while (len < 700) {
                text[len] = (uint8_t)('0' + len % 10u);
                len++;
            }
            text[len++] = '\n';
            const size_t doc = strlen(k_data_samples[1]);
            memcpy(text + len, k_data_samples[1], doc);
            len += doc;
            text[len++] = '\0';
            run_both(text, len, k_mask[c]);
        }
    }
}

/* One to three samples in a row, each mutated: characters replaced,
 * inserted or deleted among those numbers, separators and terminators are
 * made of, each block ended by a nul or a newline; returns the length. */
static size_t mutated_blocks(uint32_t *seed, uint8_t *text, size_t cap)
{
    static const char k_alphabet[] = "0123456789.eE+-, \t;\nNaD";
    size_t len = 0;
    const int blocks = 1 + (int)(next_random(seed) % 3u);
    for (int b = 0; b < blocks; b++) {
        const char *src = k_data_samples[next_random(seed) %
                                         (sizeof k_data_samples / sizeof k_data_samples[0])];
        const size_t n = strlen(src);
        for (size_t i = 0; i < n && len < cap - 4; i++) {
            const uint32_t r = next_random(seed) % 400u;
            const uint8_t other = (uint8_t)k_alphabet[next_random(seed) % (sizeof k_alphabet - 1)];
            if (r == 0) {
                continue; /* deleted */
            }
            if (r == 1) {
                text[len++] = other; /* inserted */
            }
            text[len++] = r == 2 ? other : (uint8_t)src[i];
        }
        text[len++] = (next_random(seed) & 1u) ? '\0' : '\n';
    }
    return len;
}

/* Mutated: characters replaced, inserted or deleted among those numbers,
 * separators and terminators are made of, several blocks in a row. */
static void test_mutations_agree(void **state)
{
    (void)state;
    uint32_t seed = 2026u;
    for (int round = 0; round < 20000; round++) {
        uint8_t text[1600];
        const size_t len = mutated_blocks(&seed, text, sizeof text);
        const uint32_t mask = (next_random(&seed) & 1u) ? PROTO_DATA_ALL
                                                        : (next_random(&seed) & PROTO_DATA_ALL);
        run_both(text, len, mask);
    }
}

/* proto_feed_run with quiet fields (proto_set_quiet_fields) against
 * proto_feed: the same events but the FIELD events of the quiet DATA
 * fields, and at the byte where a run ended the same state. */
static void run_quiet(const uint8_t *text, size_t len, uint32_t mask, uint8_t first,
                      uint8_t last)
{
    proto_parser fast, run;
    proto_init_parser(&fast);
    proto_init_parser(&run);
    proto_set_data_fields(&fast, mask);
    proto_set_data_fields(&run, mask);
    proto_set_quiet_fields(&run, first, last);
    size_t run_end = 0;
    proto_event run_event = PROTO_EV_NONE;
    for (size_t i = 0; i < len; i++) {
        if (i == run_end) {
            run_end = next_run(&run, text, i, len, 64u, &run_event);
        }
        proto_event ef = proto_feed(&fast, text[i]);
        if (ef == PROTO_EV_FIELD && fast.block == PROTO_BLOCK_DATA && fast.field_done >= first &&
            fast.field_done <= last) {
            ef = PROTO_EV_NONE; /* quiet: proto_feed_run goes on */
        }
        if (i + 1u == run_end) {
            if (ef != run_event) {
                fail_msg("byte %zu: quiet proto_feed_run ended on event %d, proto_feed gave %d",
                         i, run_event, ef);
            }
            expect_same_run(&run, &fast, i);
            if (ef == PROTO_EV_FIELD || ef == PROTO_EV_BLOCK) {
                assert_int_equal(run.field_done, fast.field_done);
            }
        } else if (ef != PROTO_EV_NONE) {
            fail_msg("byte %zu: event %d inside a quiet run of proto_feed_run", i, ef);
        }
    }
}

/* The samples and mutations of them, with quiet ranges: none, the shell's
 * (1 to eA - 1), every field, and random ones. */
static void test_quiet_fields_agree(void **state)
{
    (void)state;
    static const uint8_t k_ranges[][2] = {{0xFFu, 0u}, {1u, PROTO_DATA_EA - 1u}, {0u, 0xFFu}};
    uint32_t seed = 77u;
    for (size_t s = 0; s < sizeof k_data_samples / sizeof k_data_samples[0]; s++) {
        for (size_t r = 0; r < 3; r++) {
            run_quiet((const uint8_t *)k_data_samples[s], strlen(k_data_samples[s]) + 1u,
                      PROTO_FIELD(PROTO_DATA_M) | PROTO_FIELD(PROTO_DATA_EA), k_ranges[r][0],
                      k_ranges[r][1]);
        }
    }
    for (int round = 0; round < 20000; round++) {
        uint8_t text[1600];
        const size_t len = mutated_blocks(&seed, text, sizeof text);
        const uint32_t mask = (next_random(&seed) & 1u) ? PROTO_DATA_ALL
                                                        : (next_random(&seed) & PROTO_DATA_ALL);
        const size_t pick = next_random(&seed) % 4u;
        uint8_t first = (uint8_t)(next_random(&seed) % 24u), last = (uint8_t)(next_random(&seed) % 24u);
        if (pick < 3u) {
            first = k_ranges[pick][0];
            last = k_ranges[pick][1];
        }
        run_quiet(text, len, mask, first, last);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_samples_agree),
        cmocka_unit_test(test_too_long_inside_a_digit_run_agrees),
        cmocka_unit_test(test_mutations_agree),
        cmocka_unit_test(test_quiet_fields_agree),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

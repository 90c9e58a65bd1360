/* test_proto_fast.c: the digit fast path (proto.c, feed_fast and
 * fast_comma) against the number grammar it shortcuts. The same bytes go to
 * a parser with the fast path and to one without (proto_slow.c); after
 * every byte both must return the same event with the same block, field,
 * error and counters, and the same values (bit for bit) for every field
 * either converted. The inputs are DATA blocks like the transcript's, cut,
 * mutated with the characters numbers are made of, and with random masks. */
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

static void run_both(const uint8_t *text, size_t len, uint32_t mask)
{
    proto_parser fast, slow;
    proto_init_parser(&fast);
    slow_init_parser(&slow);
    proto_set_data_fields(&fast, mask);
    slow_set_data_fields(&slow, mask);
    for (size_t i = 0; i < len; i++) {
        const proto_event ef = proto_feed(&fast, text[i]);
        const proto_event es = slow_feed(&slow, text[i]);
        expect_same(&fast, &slow, ef, es, i);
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

/* Mutated: characters replaced, inserted or deleted among those numbers,
 * separators and terminators are made of, several blocks in a row. */
static void test_mutations_agree(void **state)
{
    (void)state;
    static const char k_alphabet[] = "0123456789.eE+-, \t;\nNaD";
    uint32_t seed = 2026u;
    for (int round = 0; round < 20000; round++) {
        uint8_t text[1600];
        size_t len = 0;
        const int blocks = 1 + (int)(next_random(&seed) % 3u);
        for (int b = 0; b < blocks; b++) {
            const char *src = k_data_samples[next_random(&seed) %
                                             (sizeof k_data_samples / sizeof k_data_samples[0])];
            const size_t n = strlen(src);
            for (size_t i = 0; i < n && len < sizeof text - 4; i++) {
                const uint32_t r = next_random(&seed) % 400u;
                const uint8_t other = (uint8_t)k_alphabet[next_random(&seed) % (sizeof k_alphabet - 1)];
                if (r == 0) {
                    continue; /* deleted */
                }
                if (r == 1) {
                    text[len++] = other; /* inserted */
                }
                text[len++] = r == 2 ? other : (uint8_t)src[i];
            }
            text[len++] = (next_random(&seed) & 1u) ? '\0' : '\n';
        }
        const uint32_t mask = (next_random(&seed) & 1u) ? PROTO_DATA_ALL
                                                        : (next_random(&seed) & PROTO_DATA_ALL);
        run_both(text, len, mask);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_samples_agree),
        cmocka_unit_test(test_mutations_agree),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

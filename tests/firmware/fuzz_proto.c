/* fuzz_proto.c: libFuzzer target for the protocol parser (ASan + UBSan).
 *
 * Any bytes at all, then a newline and a well-formed DATA block: the parser
 * must never crash or read past its buffers, must keep its counters and
 * state within bounds, and must answer the good block after any garbage
 * (resynchronization). */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "proto/proto.h"

void slow_init_parser(proto_parser *p);
proto_event slow_feed(proto_parser *p, uint8_t byte);

static const char k_good[] =
    "\nDATA,42.5,34.7,34.7,6.6092,0,.2224,9.8006,6378137,-968534.7,-6278974.4,"
    "-563074.4,1e-9,1e-9,409.9,-403.8,64.8,-28.1,0,0,0,0;";

static void check_state(const proto_parser *p)
{
    /* msg is a union: the stamp length means something only in a DATA. */
    if ((p->block == PROTO_BLOCK_DATA && p->msg.data.tt_len > PROTO_TT_MAX) ||
        p->length > PROTO_BLOCK_MAX || p->error >= PROTO_ERR_COUNT) {
        abort();
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    proto_parser p, slow;
    proto_init_parser(&p);
    slow_init_parser(&slow);
    for (size_t i = 0; i < size; i++) {
        proto_event ev = proto_feed(&p, data[i]);
        if (ev != slow_feed(&slow, data[i]) || p.error != slow.error || p.field != slow.field) {
            abort(); /* the fast path took a byte otherwise than the grammar */
        }
        if (ev == PROTO_EV_BLOCK && p.block == PROTO_BLOCK_INIT &&
            (p.msg.init.stages < 1 || p.msg.init.stages > PROTO_MAX_STAGES)) {
            abort();
        }
        check_state(&p);
    }
    int answered = 0;
    for (size_t i = 0; i < sizeof k_good - 1; i++) {
        if (proto_feed(&p, (uint8_t)k_good[i]) == PROTO_EV_BLOCK && p.block == PROTO_BLOCK_DATA) {
            answered = strcmp(p.msg.data.tt, "42.5") == 0;
        }
    }
    if (!answered) {
        abort(); /* lost synchronization */
    }
    /* The writer never overflows a line buffer either. */
    char text[PROTO_FLOAT_TEXT_MAX];
    float v;
    memcpy(&v, data, size >= sizeof v ? sizeof v : 0);
    if (size >= sizeof v && proto_format_float(text, v) >= PROTO_FLOAT_TEXT_MAX) {
        abort();
    }
    return 0;
}

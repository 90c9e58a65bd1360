/* uart_rx_cases.h: the UART RX interrupt's per-byte decision (hal/uart_rx.h)
 * against the ATmega328P datasheet's UCSR0A semantics, and what the real
 * parser makes of the ring it fills. Included by test_uart_rx.c (8N1) and
 * test_uart_rx_8e1.c (BOARD_UART_PARITY_EVEN=1). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "documented_blocks.h"
#include "hal/uart_rx.h"
#include "proto/proto.h"

typedef struct {
    uart_rx_ring rx;
    hal_uart_counters counters;
} rx_fixture;

static void rx_reset(rx_fixture *f)
{
    memset(f, 0, sizeof *f);
}

static void rx_byte(rx_fixture *f, uint8_t status, uint8_t byte)
{
    uart_rx_take(&f->rx, &f->counters, status, byte);
}

/* The main loop's side: hal_uart_read without the barriers. */
static int rx_read(rx_fixture *f)
{
    if (f->rx.tail == f->rx.head) {
        return -1;
    }
    uint8_t byte = f->rx.storage[f->rx.tail];
    f->rx.tail = (uint8_t)((f->rx.tail + 1u) & UART_RX_MASK);
    return byte;
}

typedef struct {
    int data_blocks, dropped;
} parse_tally;

/* Drains the ring into a parser, as the main loop does. */
static void rx_parse(rx_fixture *f, proto_parser *p, parse_tally *t)
{
    for (int byte = rx_read(f); byte >= 0; byte = rx_read(f)) {
        proto_event ev = proto_feed(p, (uint8_t)byte);
        if (ev == PROTO_EV_BLOCK && p->block == PROTO_BLOCK_DATA) {
            t->data_blocks++;
        } else if (ev == PROTO_EV_DROPPED) {
            t->dropped++;
        }
    }
}

/* Sends text then terminator through the ISR, each byte clean except the
 * one at `flagged` (index into text; strlen = the terminator), which gets
 * the status `flag`; the main loop drains the ring into the parser after
 * each byte, as it keeps up with the line. */
static void rx_block(rx_fixture *f, proto_parser *p, parse_tally *t, const char *text,
                     size_t flagged, uint8_t flag)
{
    size_t n = strlen(text);
    for (size_t i = 0; i <= n; i++) {
        uint8_t byte = i < n ? (uint8_t)text[i] : (uint8_t)'\0';
        rx_byte(f, i == flagged ? flag : 0u, byte);
        rx_parse(f, p, t);
    }
}

static void test_good_bytes_arrive_in_order(void **state)
{
    (void)state;
    rx_fixture f;
    rx_reset(&f);
    const char *text = "DATA,1,2";
    for (const char *c = text; *c; c++) {
        rx_byte(&f, 0u, (uint8_t)*c);
    }
    for (const char *c = text; *c; c++) {
        assert_int_equal(rx_read(&f), (uint8_t)*c);
    }
    assert_int_equal(rx_read(&f), -1);
    assert_int_equal(f.counters.rx_errors, 0);
    assert_int_equal(f.counters.rx_overruns, 0);
}

/* FE0: the stop bit was low, the byte is garbage: counted and dropped. */
static void test_framing_error_drops_the_byte(void **state)
{
    (void)state;
    rx_fixture f;
    rx_reset(&f);
    rx_byte(&f, 0u, 'A');
    rx_byte(&f, UART_RX_FE, 'B');
    rx_byte(&f, 0u, 'C');
    assert_int_equal(rx_read(&f), 'A');
    assert_int_equal(rx_read(&f), 'C');
    assert_int_equal(rx_read(&f), -1);
    assert_int_equal(f.counters.rx_errors, 1);
}

/* DOR0: a byte before this one was lost in the UART (ATmega328P datasheet,
 * "Receiver Error Flags": frames lost between the frame last read and this
 * one): the block is not whole, so HAL_UART_LOST, which no field accepts,
 * comes in this byte's place and the parser drops the block. */
static void test_data_overrun_marks_the_block_lost(void **state)
{
    (void)state;
    rx_fixture f;
    rx_reset(&f);
    rx_byte(&f, 0, '1');
    rx_byte(&f, UART_RX_DOR, '3');
    rx_byte(&f, 0, '4');
    assert_int_equal(rx_read(&f), '1');
    assert_int_equal(rx_read(&f), HAL_UART_LOST);
    assert_int_equal(rx_read(&f), '4');
    assert_int_equal(f.counters.rx_errors, 1);
    assert_int_equal(f.counters.rx_overruns, 0);
}

/* A full ring loses the byte and the rest of its block; the terminator's
 * place goes to HAL_UART_LOST and the next block arrives whole. */
static void test_full_ring_drops_to_the_terminator(void **state)
{
    (void)state;
    rx_fixture f;
    rx_reset(&f);
    for (unsigned i = 0; i < BOARD_UART_RX_RING - 1u; i++) {
        rx_byte(&f, 0u, '1');
    }
    rx_byte(&f, 0u, '2'); /* no room: lost */
    assert_int_equal(f.counters.rx_overruns, 1);
    for (unsigned i = 0; i < BOARD_UART_RX_RING - 1u; i++) {
        assert_int_equal(rx_read(&f), '1');
    }
    rx_byte(&f, 0u, '3');  /* same block: dropped */
    rx_byte(&f, 0u, '\0'); /* its end */
    rx_byte(&f, 0u, 'D');
    assert_int_equal(rx_read(&f), HAL_UART_LOST);
    assert_int_equal(rx_read(&f), 'D');
    assert_int_equal(rx_read(&f), -1);
    assert_int_equal(f.counters.rx_overruns, 2);
}

/* The terminator itself finds the ring still full: it is lost with its
 * block, and the next block is not; the parser drops the lost block at the
 * next header (a letter where a number should be) and reads that block. */
static void test_terminator_into_a_full_ring_keeps_the_next_block(void **state)
{
    (void)state;
    rx_fixture f;
    rx_reset(&f);
    static const char k_head[] = "DATA, 0.05, 34.7, 34.7";
    const size_t head = sizeof k_head - 1u;
    for (size_t i = 0; i < head; i++) {
        rx_byte(&f, 0u, (uint8_t)k_head[i]);
    }
    for (size_t i = head; i < BOARD_UART_RX_RING - 1u; i++) {
        rx_byte(&f, 0u, '1'); /* the same number grows until the ring is full */
    }
    rx_byte(&f, 0u, '2');  /* no room: lost */
    rx_byte(&f, 0u, '\0'); /* its terminator, still no room: lost too */
    assert_int_equal(f.counters.rx_overruns, 2);
    proto_parser p;
    proto_init_parser(&p);
    parse_tally t = { 0, 0 };
    rx_parse(&f, &p, &t); /* the lost block, drained: nothing ends it yet */
    assert_int_equal(t.data_blocks, 0);
    rx_block(&f, &p, &t, k_data_doc, SIZE_MAX, 0u); /* the next DATA, whole */
    assert_int_equal(t.data_blocks, 1);
    assert_int_equal(t.dropped, 1);
    assert_int_equal(f.counters.rx_overruns, 2);
}

static void test_counters_saturate(void **state)
{
    (void)state;
    rx_fixture f;
    rx_reset(&f);
    f.counters.rx_errors = UINT16_MAX - 1u;
    rx_byte(&f, UART_RX_FE, 'x');
    rx_byte(&f, UART_RX_FE, 'x');
    assert_int_equal(f.counters.rx_errors, UINT16_MAX);
}

/* The documented DATA is answered once; the parser sees it whole. */
static void test_clean_data_is_parsed(void **state)
{
    (void)state;
    rx_fixture f;
    rx_reset(&f);
    proto_parser p;
    proto_init_parser(&p);
    parse_tally t = { 0, 0 };
    rx_block(&f, &p, &t, k_data_doc, SIZE_MAX, 0u);
    assert_int_equal(t.data_blocks, 1);
    assert_int_equal(t.dropped, 0);
}

#if BOARD_UART_PARITY_EVEN
/* UPE0 on any one byte of a DATA (header, digit, comma, terminator): the
 * block is not delivered, the error is counted once, nothing is counted as
 * an overrun, and the next DATA is parsed. */
static void test_parity_error_drops_the_block_only(void **state)
{
    (void)state;
    const size_t n = strlen(k_data_doc);
    for (size_t at = 0; at <= n; at++) {
        rx_fixture f;
        rx_reset(&f);
        proto_parser p;
        proto_init_parser(&p);
        parse_tally t = { 0, 0 };
        rx_block(&f, &p, &t, k_data_doc, at, UART_RX_UPE);
        rx_block(&f, &p, &t, k_data_doc, SIZE_MAX, 0u);
        assert_int_equal(t.data_blocks, 1); /* the second one */
        assert_int_equal(f.counters.rx_errors, 1);
        assert_int_equal(f.counters.rx_overruns, 0);
        assert_int_equal(p.counters.blocks_ok, 1);
    }
}

/* The flagged byte itself never reaches the parser as data. */
static void test_parity_error_byte_becomes_the_lost_marker(void **state)
{
    (void)state;
    rx_fixture f;
    rx_reset(&f);
    rx_byte(&f, 0u, '1');
    rx_byte(&f, UART_RX_UPE, '7');
    rx_byte(&f, 0u, '2');
    assert_int_equal(rx_read(&f), '1');
    assert_int_equal(rx_read(&f), HAL_UART_LOST);
    assert_int_equal(rx_read(&f), '2');
    assert_int_equal(f.counters.rx_errors, 1);
}

/* Parity and framing together: the framing error wins, the byte is gone. */
static void test_parity_with_framing_error_drops_the_byte(void **state)
{
    (void)state;
    rx_fixture f;
    rx_reset(&f);
    rx_byte(&f, UART_RX_UPE | UART_RX_FE, '7');
    assert_int_equal(rx_read(&f), -1);
    assert_int_equal(f.counters.rx_errors, 1);
}
#else
/* 8N1: the chip never sets UPE0 with parity off (UPM0 = 0); the firmware
 * ignores the bit rather than dropping good data on a stray flag. */
static void test_no_parity_ignores_upe(void **state)
{
    (void)state;
    rx_fixture f;
    rx_reset(&f);
    rx_byte(&f, UART_RX_UPE, '7');
    assert_int_equal(rx_read(&f), '7');
    assert_int_equal(f.counters.rx_errors, 0);
}
#endif

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_good_bytes_arrive_in_order),
        cmocka_unit_test(test_framing_error_drops_the_byte),
        cmocka_unit_test(test_data_overrun_marks_the_block_lost),
        cmocka_unit_test(test_full_ring_drops_to_the_terminator),
        cmocka_unit_test(test_terminator_into_a_full_ring_keeps_the_next_block),
        cmocka_unit_test(test_counters_saturate),
        cmocka_unit_test(test_clean_data_is_parsed),
#if BOARD_UART_PARITY_EVEN
        cmocka_unit_test(test_parity_error_drops_the_block_only),
        cmocka_unit_test(test_parity_error_byte_becomes_the_lost_marker),
        cmocka_unit_test(test_parity_with_framing_error_drops_the_byte),
#else
        cmocka_unit_test(test_no_parity_ignores_upe),
#endif
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

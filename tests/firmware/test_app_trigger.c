/* test_app_trigger.c: the shell (app/app.c) with a fake law
 * (fake_law.c): the early reply goes when the DATA field the law declares
 * has arrived, whichever it is, and the inner loop runs the HAL's ticks. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "app/app.h"
#include "documented_blocks.h"
#include "fake_law.h"
#include "mock_hal.h"
#include "near.h"
#include "proto/proto.h"

static void start(uint8_t last_field, uint32_t period_us)
{
    mock_hal_reset();
    mock_hal_twi_absent(true);
    fake_law_configure(last_field, period_us);
    app_set_terminator('\0');
    app_set_padding(false);
    app_init();
}

static void feed_and_run(const char *bytes, size_t n)
{
    mock_hal_uart_feed(bytes, n);
    for (int i = 0; i < 1000 && mock_hal_uart_input_left() > 0; i++) {
        app_poll();
    }
}

/* Length of the documented DATA up to and including the comma that ends
 * field `field` (0 = T). */
static size_t prefix_through(uint8_t field)
{
    const char *p = k_data_doc + 5; /* after "DATA," */
    for (uint8_t f = 0; f <= field; f++) {
        p = strchr(p, ',');
        assert_non_null(p);
        p++;
    }
    return (size_t)(p - k_data_doc);
}

static void check_trigger(uint8_t field)
{
    start(field, 0);
    const size_t before = prefix_through((uint8_t)(field - 1u));
    const size_t through = prefix_through(field);
    feed_and_run(k_data_doc, before);
    assert_int_equal(fake_law.computes, 0);
    feed_and_run(k_data_doc + before, through - before);
    assert_int_equal(fake_law.computes, 1);
    /* staged, not sent: the block has not ended */
    assert_true(hal_uart_tx_free() < 127u);
    assert_int_equal(mock_hal_uart_output_len(), 0);
    const size_t len = strlen(k_data_doc);
    feed_and_run(k_data_doc + through, len - through);
    feed_and_run("", 1); /* the NUL terminator */
    assert_int_equal(fake_law.computes, 1);
    assert_int_equal(fake_law.accepts, 1);
    assert_memory_equal(mock_hal_uart_output(), "CTRL,0,2,1,1,0,0,1", 19);
}

static void test_reply_staged_at_the_declared_field_ex(void **state)
{
    (void)state;
    check_trigger(PROTO_DATA_EX);
    assert_near(fake_law.seen_ex, -968534.704408334, 0.1);
}

static void test_reply_staged_at_the_declared_field_ea(void **state)
{
    (void)state;
    check_trigger(PROTO_DATA_EA);
    assert_near(fake_law.seen_ea, 9.31322574615479E-10, 1e-15);
}

static void test_reply_staged_at_the_declared_field_m(void **state)
{
    (void)state;
    check_trigger(PROTO_DATA_M);
}

/* The ring could wait for the law but not for the CTRL as well at the
 * declared field: the law is worked out there, the CTRL staged at the next
 * field, and the terminator only commits it. */
static void test_reply_in_two_parts_when_the_ring_is_busy(void **state)
{
    (void)state;
    start(PROTO_DATA_EA, 0);
    mock_hal_uart_can_wait_script("y" "yn" "y"); /* at T: not behind */
    const size_t through = prefix_through(PROTO_DATA_EA);
    const size_t next = prefix_through(PROTO_DATA_ER);
    feed_and_run(k_data_doc, through);
    assert_int_equal(fake_law.computes, 1);
    assert_int_equal(hal_uart_tx_free(), 127u); /* the law only: nothing staged */
    feed_and_run(k_data_doc + through, next - through);
    assert_true(hal_uart_tx_free() < 127u);     /* staged at the next field */
    assert_int_equal(mock_hal_uart_output_len(), 0);
    assert_int_equal(mock_hal_uart_can_wait_calls(), 4u);
    const size_t len = strlen(k_data_doc);
    feed_and_run(k_data_doc + next, len - next);
    assert_int_equal(mock_hal_uart_can_wait_calls(), 4u); /* nothing left to do early */
    feed_and_run("", 1);
    assert_int_equal(fake_law.computes, 1);
    assert_int_equal(fake_law.accepts, 1);
    assert_memory_equal(mock_hal_uart_output(), "CTRL,0,2,1,1,0,0,1", 19);
}

/* The ring could not wait at any field: all of the reply at the terminator,
 * the same CTRL. */
static void test_reply_at_the_terminator_when_the_ring_never_can_wait(void **state)
{
    (void)state;
    start(PROTO_DATA_EA, 0);
    mock_hal_uart_can_wait_script("y" "nnnnnnnnnnnnnnnnnnnn"); /* at T: not behind */
    const size_t len = strlen(k_data_doc);
    feed_and_run(k_data_doc, len);
    assert_int_equal(fake_law.computes, 0);
    assert_int_equal(hal_uart_tx_free(), 127u);
    assert_int_equal(mock_hal_uart_can_wait_calls(), 1u + PROTO_DATA_FIELDS - 1u - PROTO_DATA_EA);
    feed_and_run("", 1);
    assert_int_equal(fake_law.computes, 1);
    assert_int_equal(fake_law.accepts, 1);
    assert_memory_equal(mock_hal_uart_output(), "CTRL,0,2,1,1,0,0,1", 19);
}

/* Far behind the line when a DATA's time stamp ends: that block is skipped
 * (no law, no CTRL, counted), the next one is answered. */
static void test_block_skipped_when_far_behind(void **state)
{
    (void)state;
    start(PROTO_DATA_EA, 0);
    mock_hal_uart_can_wait_script("n");
    const size_t len = strlen(k_data_doc);
    feed_and_run(k_data_doc, len);
    feed_and_run("", 1);
    assert_int_equal(fake_law.computes, 0);
    assert_int_equal(fake_law.accepts, 0);
    assert_int_equal(mock_hal_uart_output_len(), 0);
    assert_int_equal(mock_hal_uart_can_wait_calls(), 1u); /* nothing asked after the skip */
    feed_and_run(k_data_doc, len);
    feed_and_run("", 1);
    assert_int_equal(fake_law.computes, 1);
    assert_int_equal(fake_law.accepts, 1);
    assert_memory_equal(mock_hal_uart_output(), "CTRL,0,2,1,1,0,0,1", 19);
}

static void test_ticks_run_the_inner_loop_and_drive_the_valves(void **state)
{
    (void)state;
    start(PROTO_DATA_EA, 4000);
    assert_int_equal(mock_hal_tick_period(), 4000u);
    const unsigned done = mock_hal_tick_done_calls();
    mock_hal_tick_add(3);
    app_poll();
    assert_int_equal(fake_law.ticks, 3);
    assert_near(fake_law.last_dt_s, 0.004, 1e-9);
    assert_true(mock_hal_tick_done_calls() > done);
    assert_int_equal(mock_hal_servo_us[0], 1234);
    assert_int_equal(mock_hal_servo_us[3], 1234);
}

static void test_no_tick_law_stops_the_timer(void **state)
{
    (void)state;
    start(PROTO_DATA_EA, 0);
    assert_int_equal(mock_hal_tick_period(), 0u);
    app_poll();
    assert_int_equal(fake_law.ticks, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_reply_staged_at_the_declared_field_ex),
        cmocka_unit_test(test_reply_staged_at_the_declared_field_ea),
        cmocka_unit_test(test_reply_staged_at_the_declared_field_m),
        cmocka_unit_test(test_reply_in_two_parts_when_the_ring_is_busy),
        cmocka_unit_test(test_reply_at_the_terminator_when_the_ring_never_can_wait),
        cmocka_unit_test(test_block_skipped_when_far_behind),
        cmocka_unit_test(test_ticks_run_the_inner_loop_and_drive_the_valves),
        cmocka_unit_test(test_no_tick_law_stops_the_timer),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

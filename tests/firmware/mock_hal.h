/* mock_hal.h: cmocka mocks of the whole of hal.h, for driver and app tests.
 *
 * Link tests/firmware/mock_hal.c instead of a HAL. Call mock_hal_reset() in
 * each test's setup: it clears every buffer, counter and switch below.
 *
 * TWI (strict by default)
 *   Each hal_twi_read_registers() / hal_twi_write_register() call checks its
 *   arguments with check_expected() (parameters named address, reg, len for
 *   reads; address, reg, value for writes) and takes its result with mock().
 *   Queue them with the helpers, in the order the code must make them:
 *     mock_hal_expect_twi_read(0x69, 0x1B, bytes, 8);     answers HAL_OK + bytes
 *     mock_hal_expect_twi_read_fail(0x69, 0x1B, 8, HAL_ERR_TIMEOUT);
 *     mock_hal_expect_twi_write(0x69, 0x3E, 0x01, HAL_OK);
 *   The read helper copies the bytes (up to 32), so a temporary is fine; the
 *   mock copies them into the caller's buffer only on HAL_OK. An unexpected
 *   call, or an expected one never made, fails the test (cmocka).
 *   A NULL dev or buf, or len outside 1..32, returns HAL_ERR_ARG without
 *   consuming an expectation, as the real HALs do.
 *   mock_hal_twi_absent(true): no device on the bus; every TWI call returns
 *   HAL_ERR_NACK_ADDR with no expectation needed (for tests that do not care
 *   about the sensors). mock_hal_twi_calls() counts calls either way.
 *
 * UART
 *   mock_hal_uart_feed(bytes, n) appends to the input hal_uart_read() takes
 *   from (-1 when it is used up). Staged bytes (hal_uart_stage) reach the
 *   output only on hal_uart_commit(); hal_uart_discard() forgets them.
 *   mock_hal_uart_output() / _output_len() show everything committed since
 *   the last reset (NUL-terminated for convenience; the length counts
 *   embedded NULs, e.g. a NUL block terminator). The TX "ring" sends a
 *   commit at once, so hal_uart_tx_free() = capacity - staged; the capacity
 *   is 127 (the AVR's 128-byte ring) unless set with
 *   mock_hal_uart_set_tx_capacity(). A stage past it returns false and
 *   counts a tx_overrun. mock_hal_uart_set_counters() sets the rx counters
 *   hal_uart_get_counters() reports (tx_overruns is the mock's own count).
 *   mock_hal_uart_reset() clears input, output, staging and counters only.
 *
 * Actuators: mock_hal_servo_us[ch] and mock_hal_coil_duty[ch] hold the last
 *   value written, exactly as passed (no clamping); the *_writes counters
 *   count calls; a write to a channel out of range is ignored and counted
 *   in mock_hal_bad_channel_writes.
 *
 * Time: hal_micros() returns the set time, then advances it by the step
 *   (0 by default: time stands still unless the test moves it).
 * Tick: hal_tick_start() keeps the period (mock_hal_tick_period());
 *   hal_tick_take() returns the ticks added with mock_hal_tick_add() and
 *   clears them; hal_tick_done() counts its calls.
 * Board: hal_board_flags() returns the value set (0 by default).
 *   hal_init(), hal_idle() and hal_watchdog_kick() only count their calls
 *   (hal_idle also keeps its last argument).
 */
#ifndef MOCK_HAL_H
#define MOCK_HAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "board.h"
#include "hal/hal.h"

#define MOCK_HAL_TWI_MAX_LEN 32u
#define MOCK_HAL_UART_IN_MAX 8192u
#define MOCK_HAL_UART_OUT_MAX 8192u

void mock_hal_reset(void);

/* TWI */
void mock_hal_expect_twi_read(uint8_t address, uint8_t reg, const uint8_t *data, uint8_t len);
void mock_hal_expect_twi_read_fail(uint8_t address, uint8_t reg, uint8_t len, hal_status status);
void mock_hal_expect_twi_write(uint8_t address, uint8_t reg, uint8_t value, hal_status status);
void mock_hal_twi_absent(bool absent);
unsigned mock_hal_twi_calls(void);

/* Tick */
void mock_hal_tick_add(uint8_t n);
uint32_t mock_hal_tick_period(void);
unsigned mock_hal_tick_done_calls(void);

/* UART */
void mock_hal_uart_feed(const char *bytes, size_t n);
const char *mock_hal_uart_output(void);
size_t mock_hal_uart_output_len(void);
size_t mock_hal_uart_input_left(void);
void mock_hal_uart_reset(void);
void mock_hal_uart_set_tx_capacity(uint16_t capacity);
/* hal_uart_rx_can_wait answers the script's characters in turn ('y' true,
 * 'n' false), then true once it is used up (NULL: always true, the reset
 * state); the string must outlive its use. */
void mock_hal_uart_can_wait_script(const char *answers);
unsigned mock_hal_uart_can_wait_calls(void);
void mock_hal_uart_set_counters(const hal_uart_counters *counters);

/* Actuators */
extern uint16_t mock_hal_servo_us[BOARD_SERVO_COUNT];
extern int16_t mock_hal_coil_duty[BOARD_COIL_COUNT];
extern unsigned mock_hal_servo_writes;
extern unsigned mock_hal_coil_writes;
extern unsigned mock_hal_bad_channel_writes;

/* Time, board, calls */
void mock_hal_set_micros(uint32_t now_us);
void mock_hal_set_micros_step(uint32_t step_us);
void mock_hal_set_board_flags(uint8_t flags);
unsigned mock_hal_init_calls(void);
unsigned mock_hal_idle_calls(void);
uint32_t mock_hal_idle_last_timeout(void);
unsigned mock_hal_watchdog_kicks(void);

#endif

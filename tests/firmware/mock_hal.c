/* mock_hal.c: cmocka mocks of hal.h (see mock_hal.h for how to use them). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <string.h>

#include <cmocka.h>

#include "mock_hal.h"

/* ---- state ----------------------------------------------------------------- */
#define MOCK_HAL_TWI_SLOTS 256u

static struct {
    bool twi_absent;
    unsigned twi_calls;
    /* Read answers are copied here and handed to the mock by slot number. */
    uint8_t twi_slot[MOCK_HAL_TWI_SLOTS][MOCK_HAL_TWI_MAX_LEN];
    unsigned twi_next_slot;

    char uart_in[MOCK_HAL_UART_IN_MAX];
    size_t uart_in_len, uart_in_pos;
    char uart_out[MOCK_HAL_UART_OUT_MAX + 1u];
    size_t uart_out_len;
    uint8_t uart_staged[256];
    uint16_t uart_staged_len;
    uint16_t uart_tx_capacity;
    hal_uart_counters uart_counters;
    const char *can_wait_script;    /* 'y'/'n' per hal_uart_rx_can_wait call */
    unsigned can_wait_calls;

    uint32_t micros_now, micros_step;
    uint8_t board_flags;
    unsigned init_calls, idle_calls, watchdog_kicks;
    uint32_t idle_last_timeout;
} mock;

uint16_t mock_hal_servo_us[BOARD_SERVO_COUNT];
int16_t mock_hal_coil_duty[BOARD_COIL_COUNT];
unsigned mock_hal_servo_writes;
unsigned mock_hal_coil_writes;
unsigned mock_hal_bad_channel_writes;

#define MOCK_HAL_TX_CAPACITY_DEFAULT 127u

static struct {
    uint32_t period_us;
    uint8_t pending;
    unsigned done_calls;
} mock_tick;

void mock_hal_reset(void)
{
    memset(&mock_tick, 0, sizeof mock_tick);
    memset(&mock, 0, sizeof mock);
    mock.uart_tx_capacity = MOCK_HAL_TX_CAPACITY_DEFAULT;
    memset(mock_hal_servo_us, 0, sizeof mock_hal_servo_us);
    memset(mock_hal_coil_duty, 0, sizeof mock_hal_coil_duty);
    mock_hal_servo_writes = 0;
    mock_hal_coil_writes = 0;
    mock_hal_bad_channel_writes = 0;
}

/* ---- start-up, time, sleep ---------------------------------------------- */
void hal_init(void)
{
    mock.init_calls++;
}

uint32_t hal_micros(void)
{
    uint32_t now = mock.micros_now;
    mock.micros_now += mock.micros_step;
    return now;
}

void hal_watchdog_kick(void)
{
    mock.watchdog_kicks++;
}

void hal_idle(uint32_t timeout_us)
{
    mock.idle_calls++;
    mock.idle_last_timeout = timeout_us;
}

void hal_tick_start(uint32_t period_us)
{
    mock_tick.period_us = period_us;
    mock_tick.pending = 0;
}

uint8_t hal_tick_take(void)
{
    uint8_t n = mock_tick.pending;
    mock_tick.pending = 0;
    return n;
}

void hal_tick_done(void)
{
    mock_tick.done_calls++;
}

void mock_hal_tick_add(uint8_t n) { mock_tick.pending = (uint8_t)(mock_tick.pending + n); }
uint32_t mock_hal_tick_period(void) { return mock_tick.period_us; }
unsigned mock_hal_tick_done_calls(void) { return mock_tick.done_calls; }

void mock_hal_set_micros(uint32_t now_us) { mock.micros_now = now_us; }
void mock_hal_set_micros_step(uint32_t step_us) { mock.micros_step = step_us; }
void mock_hal_set_board_flags(uint8_t flags) { mock.board_flags = flags; }
unsigned mock_hal_init_calls(void) { return mock.init_calls; }
unsigned mock_hal_idle_calls(void) { return mock.idle_calls; }
uint32_t mock_hal_idle_last_timeout(void) { return mock.idle_last_timeout; }
unsigned mock_hal_watchdog_kicks(void) { return mock.watchdog_kicks; }

uint8_t hal_board_flags(void)
{
    return mock.board_flags;
}

/* ---- UART ------------------------------------------------------------------ */
void mock_hal_uart_feed(const char *bytes, size_t n)
{
    assert_true(mock.uart_in_len + n <= sizeof mock.uart_in);
    memcpy(&mock.uart_in[mock.uart_in_len], bytes, n);
    mock.uart_in_len += n;
}

const char *mock_hal_uart_output(void)
{
    mock.uart_out[mock.uart_out_len] = '\0';
    return mock.uart_out;
}

size_t mock_hal_uart_output_len(void) { return mock.uart_out_len; }
size_t mock_hal_uart_input_left(void) { return mock.uart_in_len - mock.uart_in_pos; }

void mock_hal_uart_reset(void)
{
    mock.uart_in_len = 0;
    mock.uart_in_pos = 0;
    mock.uart_out_len = 0;
    mock.uart_staged_len = 0;
    memset(&mock.uart_counters, 0, sizeof mock.uart_counters);
}

void mock_hal_uart_set_tx_capacity(uint16_t capacity)
{
    assert_true(capacity <= sizeof mock.uart_staged);
    mock.uart_tx_capacity = capacity;
}

void mock_hal_uart_set_counters(const hal_uart_counters *counters)
{
    uint16_t tx = mock.uart_counters.tx_overruns;
    mock.uart_counters = *counters;
    mock.uart_counters.tx_overruns = tx;
}

int16_t hal_uart_read(void)
{
    if (mock.uart_in_pos >= mock.uart_in_len) {
        return -1;
    }
    return (uint8_t)mock.uart_in[mock.uart_in_pos++];
}

/* Runs of at most 7 bytes: the shell must cope with short pieces. */
uint8_t hal_uart_rx_peek(const uint8_t **bytes)
{
    const size_t left = mock.uart_in_len - mock.uart_in_pos;
    *bytes = (const uint8_t *)&mock.uart_in[mock.uart_in_pos];
    return (uint8_t)(left < 7u ? left : 7u);
}

void hal_uart_rx_take(uint8_t n)
{
    assert_true(mock.uart_in_pos + n <= mock.uart_in_len);
    mock.uart_in_pos += n;
}

bool hal_uart_stage(uint8_t byte)
{
    if (mock.uart_staged_len >= mock.uart_tx_capacity) {
        if (mock.uart_counters.tx_overruns < UINT16_MAX) {
            mock.uart_counters.tx_overruns++;
        }
        return false;
    }
    mock.uart_staged[mock.uart_staged_len++] = byte;
    return true;
}

void hal_uart_commit(void)
{
    /* The output buffer is the test's view of the wire; outgrowing it is a
     * test that sends far more than it inspects. */
    assert_true(mock.uart_out_len + mock.uart_staged_len <= MOCK_HAL_UART_OUT_MAX);
    memcpy(&mock.uart_out[mock.uart_out_len], mock.uart_staged, mock.uart_staged_len);
    mock.uart_out_len += mock.uart_staged_len;
    mock.uart_staged_len = 0;
}

void hal_uart_discard(void)
{
    mock.uart_staged_len = 0;
}

bool hal_uart_rx_can_wait(uint16_t cycles)
{
    (void)cycles;
    mock.can_wait_calls++;
    if (mock.can_wait_script != NULL && *mock.can_wait_script != '\0') {
        return *mock.can_wait_script++ == 'y';
    }
    return true;
}

void mock_hal_uart_can_wait_script(const char *answers)
{
    mock.can_wait_script = answers;
    mock.can_wait_calls = 0;
}

unsigned mock_hal_uart_can_wait_calls(void)
{
    return mock.can_wait_calls;
}

uint16_t hal_uart_tx_free(void)
{
    return (uint16_t)(mock.uart_tx_capacity - mock.uart_staged_len);
}

void hal_uart_get_counters(hal_uart_counters *out)
{
    if (out != NULL) {
        *out = mock.uart_counters;
    }
}

/* ---- TWI ------------------------------------------------------------------- */
void mock_hal_twi_absent(bool absent) { mock.twi_absent = absent; }
unsigned mock_hal_twi_calls(void) { return mock.twi_calls; }

void mock_hal_expect_twi_read(uint8_t address, uint8_t reg, const uint8_t *data, uint8_t len)
{
    assert_true(len >= 1u && len <= MOCK_HAL_TWI_MAX_LEN);
    unsigned slot = mock.twi_next_slot++ % MOCK_HAL_TWI_SLOTS;
    memcpy(mock.twi_slot[slot], data, len);
    expect_value(hal_twi_read_registers, address, address);
    expect_value(hal_twi_read_registers, reg, reg);
    expect_value(hal_twi_read_registers, len, len);
    will_return(hal_twi_read_registers, HAL_OK);
    will_return(hal_twi_read_registers, slot);
}

void mock_hal_expect_twi_read_fail(uint8_t address, uint8_t reg, uint8_t len, hal_status status)
{
    assert_int_not_equal(status, HAL_OK);
    expect_value(hal_twi_read_registers, address, address);
    expect_value(hal_twi_read_registers, reg, reg);
    expect_value(hal_twi_read_registers, len, len);
    will_return(hal_twi_read_registers, status);
}

void mock_hal_expect_twi_write(uint8_t address, uint8_t reg, uint8_t value, hal_status status)
{
    expect_value(hal_twi_write_register, address, address);
    expect_value(hal_twi_write_register, reg, reg);
    expect_value(hal_twi_write_register, value, value);
    will_return(hal_twi_write_register, status);
}

hal_status hal_twi_read_registers(const hal_twi_dev *dev, uint8_t reg,
                                  uint8_t *buf, uint8_t len)
{
    mock.twi_calls++;
    if (dev == NULL || buf == NULL || len == 0u || len > MOCK_HAL_TWI_MAX_LEN) {
        return HAL_ERR_ARG;
    }
    if (mock.twi_absent) {
        return HAL_ERR_NACK_ADDR;
    }
    uint8_t address = dev->address;
    check_expected(address);
    check_expected(reg);
    check_expected(len);
    hal_status status = mock_type(hal_status);
    if (status == HAL_OK) {
        unsigned slot = mock_type(unsigned);
        memcpy(buf, mock.twi_slot[slot], len);
    }
    return status;
}

hal_status hal_twi_write_register(const hal_twi_dev *dev, uint8_t reg,
                                  uint8_t value)
{
    mock.twi_calls++;
    if (dev == NULL) {
        return HAL_ERR_ARG;
    }
    if (mock.twi_absent) {
        return HAL_ERR_NACK_ADDR;
    }
    uint8_t address = dev->address;
    check_expected(address);
    check_expected(reg);
    check_expected(value);
    return mock_type(hal_status);
}

/* ---- actuators ------------------------------------------------------------- */
void hal_servo_write_us(uint8_t ch, uint16_t pulse_us)
{
    mock_hal_servo_writes++;
    if (ch >= BOARD_SERVO_COUNT) {
        mock_hal_bad_channel_writes++;
        return;
    }
    mock_hal_servo_us[ch] = pulse_us;
}

void hal_coil_write(uint8_t ch, int16_t duty_q15)
{
    mock_hal_coil_writes++;
    if (ch >= BOARD_COIL_COUNT) {
        mock_hal_bad_channel_writes++;
        return;
    }
    mock_hal_coil_duty[ch] = duty_q15;
}

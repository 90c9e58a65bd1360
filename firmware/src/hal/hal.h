/* hal.h: the only door to the hardware.
 *
 * Two implementations: hal/avr/ (registers and ISRs, ATmega328P/168) and
 * hal/posix/ (the native SIL build). Unit tests replace pieces with cmocka
 * mocks through link seams. Nothing outside hal/ includes <avr/io.h>.
 */
#ifndef HAL_H
#define HAL_H

#include <stdbool.h>
#include <stdint.h>

typedef enum {
    HAL_OK = 0,
    HAL_ERR_ARG,        /* bad length, channel or pointer */
    HAL_ERR_NACK_ADDR,  /* no device acknowledged the address */
    HAL_ERR_NACK_DATA,  /* the device refused a byte */
    HAL_ERR_TIMEOUT,    /* the transaction did not end in time; bus recovered */
    HAL_ERR_BUS,        /* arbitration lost or an unexpected bus state */
    HAL_ERR_DEVICE,     /* a device answered, but WHO_AM_I says it is not the part expected */
} hal_status;

/* ---- start-up ----------------------------------------------------------- */
/* Clocks, pins, UART, TWI, timers, interrupts on. */
void hal_init(void);

/* ---- time base, watchdog, sleep ----------------------------------------- */
uint32_t hal_micros(void);       /* microseconds since boot, wraps at 2^32 */
void hal_watchdog_kick(void);    /* the watchdog resets a board that stops calling this */
/* Sleep until the next interrupt (AVR idle mode). The POSIX HAL waits for
 * input instead, at most timeout_us. */
void hal_idle(uint32_t timeout_us);

/* ---- inner-loop timer ------------------------------------------------------ */
/* A periodic tick for a control law's inner loop, independent of the
 * protocol: every period_us the HAL counts one tick (AVR: Timer0 compare
 * interrupt; the native build: the wall clock, or the virtual clock that
 * TICK lines move). 0 stops it. The main loop runs the ticks counted:
 * hal_tick_take() returns how many are due (and forgets them, at most 255),
 * and hal_tick_done() says the loop has run them, so the native virtual
 * clock reports the actuators then (the AVR HAL does nothing). */
void hal_tick_start(uint32_t period_us);
uint8_t hal_tick_take(void);
void hal_tick_done(void);

/* ---- UART0 --------------------------------------------------------------- */
/* Next received byte (0..255), or -1 when the RX ring is empty. When the
 * ring was full and a byte was lost (the main loop fell behind the line),
 * the rest of that block up to its terminator is not delivered either and
 * HAL_UART_LOST takes the terminator's place: no block accepts it, so the
 * parser drops the block and resynchronises at the next header. In an 8E1
 * build a byte received with a parity error is delivered as HAL_UART_LOST
 * too, so its block is dropped the same way. */
#define HAL_UART_LOST 0xFFu
int16_t hal_uart_read(void);
/* The received bytes in one piece: *bytes points at the oldest, the count
 * (0 when none) runs up to the newest or the ring's end, whichever is
 * first. They stay in the ring until hal_uart_rx_take(n) hands the first n
 * back (n at most the count). The same bytes hal_uart_read() would give, a
 * run at a time: the parser then takes digits without a call per byte. */
uint8_t hal_uart_rx_peek(const uint8_t **bytes);
void hal_uart_rx_take(uint8_t n);
/* Whether the main loop may be busy for `cycles` CPU cycles without the RX
 * ring overflowing: the bytes the line brings meanwhile (less the RX
 * interrupt's own share of the CPU) fit beside those already waiting. */
bool hal_uart_rx_can_wait(uint16_t cycles);
/* Staged writes: bytes staged are not sent until hal_uart_commit(), and
 * hal_uart_discard() forgets them. A reply can be built while its request
 * is still arriving and sent in O(1) when the request turns out valid.
 * Returns false (and counts a TX overrun) when the ring has no room. */
bool hal_uart_stage(uint8_t byte);
void hal_uart_commit(void);
void hal_uart_discard(void);
/* Free room in the TX ring, staged bytes counted as used. */
uint16_t hal_uart_tx_free(void);

typedef struct {
    uint16_t rx_overruns;  /* bytes lost because the RX ring was full */
    uint16_t rx_errors;    /* framing / data-overrun / parity (8E1) errors flagged by the UART */
    uint16_t tx_overruns;  /* bytes refused because the TX ring was full */
} hal_uart_counters;
void hal_uart_get_counters(hal_uart_counters *out);

/* ---- TWI (I2C) master, in the shape of ArduPilot's AP_HAL::Device -------- */
typedef struct {
    uint8_t address; /* 7-bit */
} hal_twi_dev;

/* Both calls block until the transaction ends, at most BOARD_TWI_TIMEOUT_US
 * (then the bus is recovered and HAL_ERR_TIMEOUT returned); call them from
 * the main loop, not from an ISR. On an error the buffer's content is
 * unspecified. A missing device gives HAL_ERR_NACK_ADDR at once. */
/* Write reg, repeated START, read len bytes (1..32). */
hal_status hal_twi_read_registers(const hal_twi_dev *dev, uint8_t reg,
                                  uint8_t *buf, uint8_t len);
hal_status hal_twi_write_register(const hal_twi_dev *dev, uint8_t reg,
                                  uint8_t value);

/* ---- actuators ----------------------------------------------------------- */
/* Valve servo ch (0..3): pulse width in microseconds, clamped to the
 * BOARD_SERVO_MIN_US..MAX_US range. */
void hal_servo_write_us(uint8_t ch, uint16_t pulse_us);
/* Coil pair ch (0 = X, 1 = Z): signed duty in 1/32767 units, -32767..32767;
 * the sign drives the H-bridge direction pin. */
void hal_coil_write(uint8_t ch, int16_t duty_q15);

/* ---- board status --------------------------------------------------------- */
/* HAL_FLAG_SENSORS_PLACEHOLDER: the native build has no sensor source, so
 * the sensors read zeros (reported in DIAG). The AVR HAL returns 0. */
#define HAL_FLAG_SENSORS_PLACEHOLDER 0x01u
uint8_t hal_board_flags(void);

#endif

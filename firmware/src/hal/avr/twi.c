/* twi.c: interrupt-driven TWI (I2C) master.
 *
 * One state machine in the TWI ISR runs either transaction:
 *   read:  START, SLA+W, reg, repeated START, SLA+R, len bytes (ACK all but
 *          the last, NACK the last), STOP
 *   write: START, SLA+W, reg, value, STOP
 * The caller starts it and waits, bounded by BOARD_TWI_TIMEOUT_US measured
 * with hal_micros. On a time-out or a bus error the TWI is disabled, the bus
 * is cleared (SCL pulsed while a slave holds SDA low, then a STOP) and the
 * TWI is enabled again. Status codes are the ATmega328P datasheet's (TWI
 * "Status Codes for Master Transmitter/Receiver Mode" tables), and two that
 * simavr 1.6 gives instead after SLA+W: 0x28 for 0x18 and 0x30 for 0x20.
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <util/atomic.h>
#include <util/delay.h>

#include "hal/avr/hal_avr.h"
#include "hal/hal.h"

/* SCL = F_CPU / (16 + 2 TWBR 4^TWPS), prescaler 1. */
#define TWI_TWBR ((F_CPU / BOARD_TWI_HZ - 16UL) / 2UL)
#if F_CPU / BOARD_TWI_HZ < 16UL || TWI_TWBR > 255UL
#error "BOARD_TWI_HZ cannot be reached with TWBR at this F_CPU"
#endif

/* Status codes (TWSR & 0xF8). */
#define TWI_ST_START 0x08u
#define TWI_ST_REP_START 0x10u
#define TWI_ST_SLAW_ACK 0x18u
#define TWI_ST_SLAW_NACK 0x20u
#define TWI_ST_DATA_ACK 0x28u
#define TWI_ST_DATA_NACK 0x30u
#define TWI_ST_ARB_LOST 0x38u
#define TWI_ST_SLAR_ACK 0x40u
#define TWI_ST_SLAR_NACK 0x48u
#define TWI_ST_RX_ACK 0x50u
#define TWI_ST_RX_NACK 0x58u
#define TWI_ST_BUS_ERROR 0x00u

#define TWI_GO (_BV(TWINT) | _BV(TWEN) | _BV(TWIE))
#define TWI_GO_ACK (TWI_GO | _BV(TWEA))
#define TWI_GO_START (TWI_GO | _BV(TWSTA))
#define TWI_GO_STOP (_BV(TWINT) | _BV(TWEN) | _BV(TWSTO))
#define TWI_RELEASE (_BV(TWINT) | _BV(TWEN))

#define TWI_SDA _BV(BOARD_TWI_SDA_PORTC_BIT)
#define TWI_SCL _BV(BOARD_TWI_SCL_PORTC_BIT)
#define TWI_MAX_LEN 32u

typedef enum {
    TWI_IDLE = 0,
    TWI_START_SENT,
    TWI_SLAW_SENT,
    TWI_REG_SENT,
    TWI_VALUE_SENT,
    TWI_RESTART_SENT,
    TWI_SLAR_SENT,
    TWI_RECEIVING,
} twi_phase;

static volatile struct {
    uint8_t phase;
    uint8_t sla;        /* 7-bit address << 1 */
    uint8_t reg;
    uint8_t value;
    bool reading;
    uint8_t *buf;
    uint8_t len;
    uint8_t index;
    bool done;
    hal_status result;
} twi;

static void twi_hw_init(void)
{
    /* Internal pull-ups as a weak default; the board has its own. */
    DDRC &= (uint8_t)~(TWI_SDA | TWI_SCL);
    PORTC |= TWI_SDA | TWI_SCL;
    TWSR = 0;                    /* prescaler 1 */
    TWBR = (uint8_t)TWI_TWBR;
    TWCR = _BV(TWEN);
}

void hal_avr_twi_init(void)
{
    twi.phase = TWI_IDLE;
    twi.done = true;
    twi_hw_init();
}

/* ---- the ISR state machine ------------------------------------------------ */
static void twi_finish(hal_status result, uint8_t twcr)
{
    TWCR = twcr; /* TWIE off: no more interrupts for this transaction */
    twi.result = result;
    twi.phase = TWI_IDLE;
    twi.done = true;
}

static void twi_send(uint8_t byte, twi_phase next)
{
    TWDR = byte;
    twi.phase = next;
    TWCR = TWI_GO;
}

/* After SLA+R ACK or a received byte: ACK unless the next is the last. */
static void twi_receive_next(void)
{
    TWCR = (uint8_t)(twi.index + 1u < twi.len ? TWI_GO_ACK : TWI_GO);
}

static void twi_step(uint8_t status)
{
    switch (twi.phase) {
    case TWI_START_SENT:
        if (status == TWI_ST_START || status == TWI_ST_REP_START) {
            twi_send(twi.sla, TWI_SLAW_SENT);
            return;
        }
        break;
    case TWI_SLAW_SENT:
        if (status == TWI_ST_SLAW_ACK || status == TWI_ST_DATA_ACK) {
            twi_send(twi.reg, TWI_REG_SENT);
            return;
        }
        if (status == TWI_ST_SLAW_NACK || status == TWI_ST_DATA_NACK) {
            twi_finish(HAL_ERR_NACK_ADDR, TWI_GO_STOP);
            return;
        }
        break;
    case TWI_REG_SENT:
        if (status == TWI_ST_DATA_ACK) {
            if (twi.reading) {
                twi.phase = TWI_RESTART_SENT;
                TWCR = TWI_GO_START;
            } else {
                twi_send(twi.value, TWI_VALUE_SENT);
            }
            return;
        }
        if (status == TWI_ST_DATA_NACK) {
            twi_finish(HAL_ERR_NACK_DATA, TWI_GO_STOP);
            return;
        }
        break;
    case TWI_VALUE_SENT:
        if (status == TWI_ST_DATA_ACK) {
            twi_finish(HAL_OK, TWI_GO_STOP);
            return;
        }
        if (status == TWI_ST_DATA_NACK) {
            twi_finish(HAL_ERR_NACK_DATA, TWI_GO_STOP);
            return;
        }
        break;
    case TWI_RESTART_SENT:
        if (status == TWI_ST_REP_START || status == TWI_ST_START) {
            twi_send((uint8_t)(twi.sla | 1u), TWI_SLAR_SENT);
            return;
        }
        break;
    case TWI_SLAR_SENT:
        if (status == TWI_ST_SLAR_ACK) {
            twi.phase = TWI_RECEIVING;
            twi_receive_next();
            return;
        }
        if (status == TWI_ST_SLAR_NACK) {
            twi_finish(HAL_ERR_NACK_ADDR, TWI_GO_STOP);
            return;
        }
        break;
    case TWI_RECEIVING:
        if (status == TWI_ST_RX_ACK || status == TWI_ST_RX_NACK) {
            twi.buf[twi.index] = TWDR;
            twi.index++;
            if (status == TWI_ST_RX_NACK || twi.index >= twi.len) {
                twi_finish(HAL_OK, TWI_GO_STOP);
            } else {
                twi_receive_next();
            }
            return;
        }
        break;
    default:
        break;
    }
    if (status == TWI_ST_ARB_LOST) {
        /* Another master won: release the bus without a STOP. */
        twi_finish(HAL_ERR_BUS, TWI_RELEASE);
    } else {
        /* Bus error (0x00: recovered by STOP) or a code that does not fit
         * the phase: end the transaction with a STOP. */
        twi_finish(HAL_ERR_BUS, TWI_GO_STOP);
    }
}

ISR(TWI_vect)
{
    twi_step((uint8_t)(TWSR & 0xF8u));
}

/* ---- bus recovery --------------------------------------------------------- */
/* Open-drain by hand: a line is driven low (DDR 1, PORT 0) or released to
 * the pull-ups (DDR 0, PORT 1), never driven high. */
static void twi_line_low(uint8_t line)
{
    PORTC &= (uint8_t)~line;
    DDRC |= line;
}

static void twi_line_release(uint8_t line)
{
    DDRC &= (uint8_t)~line;
    PORTC |= line;
}

/* A slave stuck mid-byte holds SDA low: up to 9 clocks let it finish the
 * byte and see a NACK, then a STOP resets every slave's state machine
 * (UM10204 I2C specification, 3.1.16 "Bus clear"). 5 us half periods:
 * 100 kHz, within every part's timing. */
static void twi_bus_clear(void)
{
    twi_line_release(TWI_SDA);
    twi_line_release(TWI_SCL);
    _delay_us(5);
    for (uint8_t i = 0; i < 9u && !(PINC & TWI_SDA); i++) {
        twi_line_low(TWI_SCL);
        _delay_us(5);
        twi_line_release(TWI_SCL);
        _delay_us(5);
    }
    twi_line_low(TWI_SCL);
    twi_line_low(TWI_SDA);
    _delay_us(5);
    twi_line_release(TWI_SCL);
    _delay_us(5);
    twi_line_release(TWI_SDA); /* SDA rises while SCL is high: STOP */
    _delay_us(5);
}

static void twi_recover(void)
{
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        TWCR = 0; /* TWI off: the ISR cannot touch the caller's buffer now */
        twi.phase = TWI_IDLE;
        twi.done = true;
    }
    twi_bus_clear();
    twi_hw_init();
}

/* ---- the caller's side ---------------------------------------------------- */
static bool twi_expired(uint32_t start)
{
    return (uint32_t)(hal_micros() - start) > BOARD_TWI_TIMEOUT_US;
}

static hal_status twi_run(uint8_t address, uint8_t reg, bool reading,
                          uint8_t *buf, uint8_t len, uint8_t value)
{
    uint32_t start = hal_micros();
    /* The previous STOP may still be on the wire (TWSTO clears itself). */
    while (TWCR & _BV(TWSTO)) {
        if (twi_expired(start)) {
            twi_recover();
            return HAL_ERR_TIMEOUT;
        }
    }
    twi.sla = (uint8_t)(address << 1);
    twi.reg = reg;
    twi.reading = reading;
    twi.buf = buf;
    twi.len = len;
    twi.value = value;
    twi.index = 0;
    twi.result = HAL_ERR_BUS;
    twi.done = false;
    twi.phase = TWI_START_SENT;
    HAL_AVR_BARRIER();
    TWCR = TWI_GO_START;
    while (!twi.done) {
        if (twi_expired(start)) {
            twi_recover();
            return HAL_ERR_TIMEOUT;
        }
        /* Idle sleep until the next interrupt instead of spinning: the TWI
         * interrupt of each byte wakes it, and so does every other one
         * (UART bytes, the Timer0 tick, Timer1's servo edges and overflow),
         * so a time-out is seen at the first interrupt after it expires
         * (docs/hardware.md, "TWI master"). done is tested with interrupts
         * off and sei takes effect after the next instruction, so an ISR
         * that sets it cannot slip in before the sleep. */
        cli();
        if (!twi.done) {
            sei();
            sleep_cpu();
        }
        sei();
    }
    HAL_AVR_BARRIER(); /* the ISR has written buf */
    hal_status result = twi.result;
    if (result == HAL_ERR_BUS) {
        twi_recover();
    }
    return result;
}

hal_status hal_twi_read_registers(const hal_twi_dev *dev, uint8_t reg,
                                  uint8_t *buf, uint8_t len)
{
    if (dev == 0 || buf == 0 || len == 0u || len > TWI_MAX_LEN || dev->address > 0x7Fu) {
        return HAL_ERR_ARG;
    }
    return twi_run(dev->address, reg, true, buf, len, 0);
}

hal_status hal_twi_write_register(const hal_twi_dev *dev, uint8_t reg,
                                  uint8_t value)
{
    if (dev == 0 || dev->address > 0x7Fu) {
        return HAL_ERR_ARG;
    }
    return twi_run(dev->address, reg, false, 0, 0, value);
}

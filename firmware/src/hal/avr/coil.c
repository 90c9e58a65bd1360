/* coil.c: the two magnetorquer coil pairs on Timer2.
 *
 * Phase-correct PWM (WGM2 = 1, TOP = 0xFF), clk/8: F_CPU / (8 * 510) =
 * 3.92 kHz at 16 MHz, inaudible to the coils' mechanics and slow enough for
 * a small H-bridge. Non-inverting outputs OC2A (coil X) and OC2B (coil Z);
 * in this mode the duty is exactly OCR2x / 255. The direction pins carry
 * the sign (low: positive). Zero duty disconnects the output compare and
 * drives the pin low, so the bridge is fully off; with both coils off the
 * timer's clock stops too (no switching at all, and simavr 1.6, which steps
 * a phase-correct timer tick by tick, runs the firmware six times faster).
 */
#include <avr/io.h>
#include <util/atomic.h>

#include "hal/avr/hal_avr.h"
#include "hal/hal.h"

#define COIL_X_PWM _BV(BOARD_COIL_X_PWM_PORTB_BIT)
#define COIL_X_DIR _BV(BOARD_COIL_X_DIR_PORTD_BIT)
#define COIL_Z_PWM _BV(BOARD_COIL_Z_PWM_PORTD_BIT)
#define COIL_Z_DIR _BV(BOARD_COIL_Z_DIR_PORTD_BIT)

void hal_avr_coil_init(void)
{
    PORTB &= (uint8_t)~COIL_X_PWM;
    PORTD &= (uint8_t)~(COIL_Z_PWM | COIL_X_DIR | COIL_Z_DIR);
    DDRB |= COIL_X_PWM;
    DDRD |= COIL_Z_PWM | COIL_X_DIR | COIL_Z_DIR;
    OCR2A = 0;
    OCR2B = 0;
    TCCR2A = _BV(WGM20);   /* phase correct, TOP 0xFF, outputs disconnected */
    TCCR2B = 0;            /* stopped until a coil is driven */
}

/* clk/8 while either output is connected; stopped (and at BOTTOM) when
 * neither is. Called with interrupts off. */
static void coil_clock_update(void)
{
    if (TCCR2A & (_BV(COM2A1) | _BV(COM2B1))) {
        TCCR2B = (uint8_t)BOARD_COIL_TIMER2_CS; /* clk/8 (CS21) unless the board says otherwise */
    } else {
        TCCR2B = 0;
        TCNT2 = 0;
    }
}

/* |duty| in 1/32767 units to 0..255, rounded to nearest. */
static uint8_t coil_ocr(int16_t duty_q15)
{
    int32_t magnitude = duty_q15 < 0 ? -(int32_t)duty_q15 : (int32_t)duty_q15;
    if (magnitude > 32767) {
        magnitude = 32767; /* -32768 */
    }
    return (uint8_t)((magnitude * 255L + 16383L) / 32767L);
}

/* One channel's registers, given as constants by the caller so that the
 * compiler folds them (a table of register pointers would cost RAM). */
static inline __attribute__((always_inline)) void
coil_apply(volatile uint8_t *ocr_reg, uint8_t com_bit,
           volatile uint8_t *pwm_port, uint8_t pwm_mask,
           uint8_t dir_mask, uint8_t ocr, bool negative)
{
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        if (negative) {
            PORTD |= dir_mask;
        } else {
            PORTD &= (uint8_t)~dir_mask;
        }
        *ocr_reg = ocr;
        if (ocr == 0u) {
            TCCR2A &= (uint8_t)~com_bit;
            *pwm_port &= (uint8_t)~pwm_mask;
        } else {
            TCCR2A |= com_bit;
        }
        coil_clock_update();
    }
}

void hal_coil_write(uint8_t ch, int16_t duty_q15)
{
    uint8_t ocr = coil_ocr(duty_q15);
    bool negative = duty_q15 < 0 && ocr != 0u;
    if (ch == 0u) {
        coil_apply(&OCR2A, _BV(COM2A1), &PORTB, COIL_X_PWM, COIL_X_DIR, ocr, negative);
    } else if (ch == 1u) {
        coil_apply(&OCR2B, _BV(COM2B1), &PORTD, COIL_Z_PWM, COIL_Z_DIR, ocr, negative);
    }
}

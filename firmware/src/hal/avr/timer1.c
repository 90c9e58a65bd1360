/* timer1.c: Timer1 as the time base and the valve-servo sequencer.
 *
 * Normal mode (WGM1 = 0, TOP = 0xFFFF), clk/8: 0.5 us ticks at 16 MHz
 * (1 us at 8 MHz). The overflow ISR counts wraps; hal_micros combines the
 * count with TCNT1. OCR1A's compare ISR drives the four servo pins one
 * after another: at each compare it ends the pulse in progress, starts the
 * next channel's and moves OCR1A on by that pulse width; after channel 3 it
 * waits for the end of the frame. No OC1x pin output and no TOP register is
 * involved, so none of simavr 1.6's Timer1 PWM traps apply
 * (docs/hardware.md). A write goes to the channel's pending width, and the
 * ISR takes it when that channel's next pulse starts, so a pulse in
 * progress never changes and a new width shows within one frame (0 to
 * 20 ms, 10 ms on average): taking the whole set at the frame's gap, as
 * this sequencer once did, added another 12 to 16 ms plus the channel's
 * place in the frame, about 27 ms on average, and that lag alone made the
 * valve limit cycle of the 6-DOF ascent half again as large under simavr
 * as in SIL (docs/physical-loop.md, "Results").
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "hal/avr/hal_avr.h"
#include "hal/hal.h"

/* Plain integer expressions, so that #if can check them. */
#define T1_TICKS_PER_US_PP (F_CPU / 8000000UL)
#define T1_FRAME_TICKS (BOARD_SERVO_PERIOD_US * T1_TICKS_PER_US_PP)
#define T1_MAX_PULSE_TICKS (BOARD_SERVO_MAX_US * T1_TICKS_PER_US_PP)
#if T1_FRAME_TICKS > 0xFFFFUL
#error "BOARD_SERVO_PERIOD_US does not fit one Timer1 wrap"
#endif
#if T1_FRAME_TICKS < BOARD_SERVO_COUNT * T1_MAX_PULSE_TICKS + 1000UL
#error "BOARD_SERVO_PERIOD_US too short for four maximum pulses one after another"
#endif

static const uint8_t servo_bits[BOARD_SERVO_COUNT] = BOARD_SERVO_PORTB_BITS;

static volatile uint32_t t1_overflows;
/* Pending pulse widths in ticks (main loop writes, the ISR reads each one
 * as its channel's pulse starts). */
static volatile uint16_t servo_pending[BOARD_SERVO_COUNT];
/* ISR-only state. */
static uint8_t servo_mask[BOARD_SERVO_COUNT]; /* PORTB mask of each channel */
static uint8_t servo_all;                     /* all four */
static uint8_t servo_slot;          /* pulse that starts at the next compare; COUNT: the gap */
static uint8_t servo_next_portb;    /* servo bits to show at the next compare */
static uint16_t servo_frame_start;  /* OCR1A value of the next frame start */

static uint16_t servo_ticks(uint16_t pulse_us)
{
    if (pulse_us < BOARD_SERVO_MIN_US) {
        pulse_us = BOARD_SERVO_MIN_US;
    } else if (pulse_us > BOARD_SERVO_MAX_US) {
        pulse_us = BOARD_SERVO_MAX_US;
    }
    return (uint16_t)(pulse_us * HAL_AVR_T1_TICKS_PER_US);
}

void hal_avr_timer1_init(void)
{
    servo_all = 0;
    for (uint8_t ch = 0; ch < BOARD_SERVO_COUNT; ch++) {
        servo_mask[ch] = (uint8_t)(1u << servo_bits[ch]);
        servo_all |= servo_mask[ch];
        servo_pending[ch] = servo_ticks(BOARD_SERVO_NEUTRAL_US);
    }
    PORTB &= (uint8_t)~servo_all;
    DDRB |= servo_all;

    t1_overflows = 0;
    servo_slot = 0;
    servo_next_portb = servo_mask[0];
    servo_frame_start = 100u;       /* first frame 50 us after start-up */
    TCCR1A = 0;                     /* normal mode, OC1A/OC1B disconnected */
    TCCR1B = 0;
    TCNT1 = 0;
    OCR1A = servo_frame_start;
    TIFR1 = _BV(OCF1A) | _BV(TOV1);
    TIMSK1 = _BV(OCIE1A) | _BV(TOIE1);
    TCCR1B = _BV(CS11);             /* clk/8: the clock starts last */
}

ISR(TIMER1_OVF_vect)
{
    t1_overflows++;
}

/* Every edge is made by the first statement, a value computed by the
 * previous compare: each edge then lags its compare by the same number of
 * cycles, and the pulse widths are exact (the end of one pulse and the
 * start of the next are the same PORTB write). */
ISR(TIMER1_COMPA_vect)
{
    PORTB = (uint8_t)((PORTB & (uint8_t)~servo_all) | servo_next_portb);
    uint16_t now = OCR1A;
    if (servo_slot < BOARD_SERVO_COUNT) {
        /* This channel's pulse has begun: its width is the latest written,
         * fixed until the pulse ends (an ISR reads it whole). */
        OCR1A = (uint16_t)(now + servo_pending[servo_slot]);
        servo_slot++;
    } else {
        /* The gap has begun: schedule the next frame. */
        servo_frame_start = (uint16_t)(servo_frame_start + (uint16_t)T1_FRAME_TICKS);
        OCR1A = servo_frame_start;
        servo_slot = 0;
    }
    servo_next_portb = servo_slot < BOARD_SERVO_COUNT ? servo_mask[servo_slot] : 0u;
}

uint32_t hal_micros(void)
{
    uint16_t tcnt;
    uint32_t wraps;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        tcnt = TCNT1;
        wraps = t1_overflows;
        /* An overflow not yet serviced: TOV1 set and TCNT1 already wrapped
         * (a small count). Works with interrupts off too, for up to one wrap
         * (32.8 ms), which covers every bounded wait in the HAL. */
        if ((TIFR1 & _BV(TOV1)) && tcnt < 0x8000u) {
            wraps++;
        }
    }
    return wraps * (65536UL / HAL_AVR_T1_TICKS_PER_US) +
           (uint32_t)(tcnt / HAL_AVR_T1_TICKS_PER_US);
}

void hal_servo_write_us(uint8_t ch, uint16_t pulse_us)
{
    if (ch >= BOARD_SERVO_COUNT) {
        return;
    }
    uint16_t ticks = servo_ticks(pulse_us);
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        servo_pending[ch] = ticks;
    }
}

/* timer0.c: Timer0 as the inner-loop tick (CTC mode, OCR0A compare ISR).
 *
 * The ISR only counts; the main loop takes the count and runs the law's
 * inner loop (the TWI reads must not run in an interrupt). The prescaler is
 * the smallest of clk/64, /256, /1024 that fits the period in 8 bits:
 * 4 ms (250 Hz) is clk/256 with OCR0A = 249 at 16 MHz, exact.
 *
 * With HAL_TICK_WITH_POSTSCALER (the satellite's 100 ms tick, longer than
 * the 16.384 ms Timer0 reaches at 16 MHz), the ISR counts a tick every
 * t0_post compare matches: the period is split into the fewest equal,
 * exact hardware periods (100 ms = 25 x 4 ms). Off by default: the other
 * applications' images do not change.
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "hal/avr/hal_avr.h"
#include "hal/hal.h"

#ifndef HAL_TICK_WITH_POSTSCALER
#define HAL_TICK_WITH_POSTSCALER 0
#endif

static volatile uint8_t t0_pending;
#if HAL_TICK_WITH_POSTSCALER
static uint8_t t0_post = 1u;       /* compare matches per tick */
static volatile uint8_t t0_count;  /* matches since the last tick */
#endif

ISR(TIMER0_COMPA_vect)
{
#if HAL_TICK_WITH_POSTSCALER
    if (++t0_count < t0_post) {
        return;
    }
    t0_count = 0;
#endif
    if (t0_pending != UINT8_MAX) {
        t0_pending++;
    }
}

void hal_tick_start(uint32_t period_us)
{
    static const struct {
        uint16_t divider;
        uint8_t cs;
    } prescalers[] = {
        {64u, _BV(CS01) | _BV(CS00)}, {256u, _BV(CS02)}, {1024u, _BV(CS02) | _BV(CS00)}};
    TCCR0B = 0; /* stopped while it is set up */
    TIMSK0 &= (uint8_t)~_BV(OCIE0A);
    if (period_us == 0u) {
        return;
    }
#if HAL_TICK_WITH_POSTSCALER
    /* the fewest matches per tick that make an exact hardware period */
    for (uint16_t post = 1u; post <= 255u; post++) {
#else
    {
        const uint16_t post = 1u;
#endif
    for (uint8_t i = 0; i < sizeof prescalers / sizeof prescalers[0]; i++) {
        const uint32_t total = (F_CPU / 1000000UL) * period_us / prescalers[i].divider;
        const uint32_t counts = total / post;
        if (HAL_TICK_WITH_POSTSCALER && (total % post != 0u ||
                                         (F_CPU / 1000000UL) * period_us % prescalers[i].divider != 0u)) {
            continue; /* not exact with this split */
        }
        if (counts >= 1u && counts <= 256u) {
            ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
                t0_pending = 0;
#if HAL_TICK_WITH_POSTSCALER
                t0_post = (uint8_t)post;
                t0_count = 0;
#endif
            }
            TCCR0A = _BV(WGM01); /* CTC, TOP = OCR0A, no pin output */
            OCR0A = (uint8_t)(counts - 1u);
            TCNT0 = 0;
            TIFR0 = _BV(OCF0A);
            TIMSK0 |= _BV(OCIE0A);
            TCCR0B = prescalers[i].cs;
            return;
        }
    }
    }
    /* A period over 16.384 ms (at 16 MHz) does not fit: no tick. */
}

uint8_t hal_tick_take(void)
{
    uint8_t n;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        n = t0_pending;
        t0_pending = 0;
    }
    return n;
}

void hal_tick_done(void)
{
}

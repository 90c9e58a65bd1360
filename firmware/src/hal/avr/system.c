/* system.c: start-up, watchdog, idle sleep and board flags (AVR). */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <avr/wdt.h>

#include "hal/avr/hal_avr.h"
#include "hal/hal.h"

#if BOARD_WATCHDOG_MS == 15
#define SYSTEM_WDTO WDTO_15MS
#elif BOARD_WATCHDOG_MS == 30
#define SYSTEM_WDTO WDTO_30MS
#elif BOARD_WATCHDOG_MS == 60
#define SYSTEM_WDTO WDTO_60MS
#elif BOARD_WATCHDOG_MS == 120
#define SYSTEM_WDTO WDTO_120MS
#elif BOARD_WATCHDOG_MS == 250
#define SYSTEM_WDTO WDTO_250MS
#elif BOARD_WATCHDOG_MS == 500
#define SYSTEM_WDTO WDTO_500MS
#elif BOARD_WATCHDOG_MS == 1000
#define SYSTEM_WDTO WDTO_1S
#elif BOARD_WATCHDOG_MS == 2000
#define SYSTEM_WDTO WDTO_2S
#else
#error "BOARD_WATCHDOG_MS must be one of the watchdog's periods"
#endif

/* MCUSR as found at reset (kept out of .bss so the C start-up leaves it). */
uint8_t hal_avr_reset_cause __attribute__((section(".noinit")));

/* Runs before main and before .data/.bss are set up. After a watchdog reset
 * the watchdog stays on (WDRF forces WDE) at its shortest period, and would
 * reset the board again before main could act: clear WDRF, then turn the
 * watchdog off (avr-libc FAQ, "How do I perform a software reset"). */
void hal_avr_watchdog_off_at_reset(void) __attribute__((naked, used, section(".init3")));
void hal_avr_watchdog_off_at_reset(void)
{
    hal_avr_reset_cause = MCUSR;
    MCUSR = 0;
    wdt_disable();
}

void hal_init(void)
{
    cli();
    /* UART first: bytes that arrive before RXEN are lost. */
    hal_avr_uart_init();
    DDRB |= _BV(BOARD_LED_PORTB_BIT);
    PORTB &= (uint8_t)~_BV(BOARD_LED_PORTB_BIT);
    hal_avr_coil_init();
    hal_avr_timer1_init();
    hal_avr_twi_init();
    wdt_enable(SYSTEM_WDTO);
    /* Idle mode (SM = 0), sleep enabled once: hal_idle and the TWI wait
     * sleep with a bare `sleep` (every interrupt wakes the CPU). */
    SMCR = _BV(SE);
    sei();
}

void hal_watchdog_kick(void)
{
    wdt_reset();
}

void hal_idle(uint32_t timeout_us)
{
    /* The AVR sleeps until any interrupt; Timer1 (servo frame, overflow)
     * wakes it at least every 20 ms, so the bound is kept. Idle mode with SE
     * stays set from hal_init: only the two `sleep` instructions of the HAL
     * (here and in the TWI wait) ever sleep. */
    (void)timeout_us;
    cli();
    if (!hal_avr_uart_rx_pending()) {
        /* sei takes effect after the next instruction, so an interrupt that
         * is already pending wakes the sleep at once: no lost wake-up. */
        sei();
        sleep_cpu();
    }
    sei();
}

uint8_t hal_board_flags(void)
{
    return 0;
}

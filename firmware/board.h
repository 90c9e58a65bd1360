/* board.h: one place for everything that depends on the board.
 *
 * Target: Arduino Pro Mini class, ATmega328P (or ATmega168) at 16 MHz
 * (8 MHz also supported). Override at build time with -D (the Makefile
 * passes F_CPU and BOARD_BAUD). docs/hardware.md explains the choices.
 *
 * Pin and timer allocation (ATmega328P/168, DIP/TQFP pin names):
 *   UART0        PD0 RXD, PD1 TXD                      (Arduino D0, D1)
 *   TWI          PC4 SDA, PC5 SCL                      (A4, A5)
 *   Timer1       16-bit, normal mode (free-running 0..0xFFFF), clk/8 =
 *                0.5 us ticks at 16 MHz: the time base (overflow ISR +
 *                TCNT1 = hal_micros) and the valve-servo sequencer (OCR1A
 *                compare ISR, software pulses on the four servo pins, one
 *                after another, then the rest of the frame low).
 *                Timer1's OC1A/OC1B pin outputs are not used (COM1x = 0).
 *   Valve servos PB0, PB1, PB2, PB4  = channels 0..3   (D8, D9, D10, D12)
 *   Timer2       phase-correct 8-bit PWM, clk/8: F_CPU / 4080 = 3.92 kHz
 *                at 16 MHz, coil drive (OCR2A, OCR2B = duty 0..255)
 *   Coil X PWM   PB3 OC2A (D11), direction PD4 (D4)    = coil channel 0
 *   Coil Z PWM   PD3 OC2B (D3),  direction PD7 (D7)    = coil channel 1
 *                Direction pin low: positive duty; high: negative duty.
 *                Zero duty: the OC2x output is disconnected and the pin
 *                driven low (fully off, no glitch pulse).
 *   Status LED   PB5                                   (D13), off
 *   Watchdog     BOARD_WATCHDOG_MS (system reset)
 *   Timer0       CTC mode, OCR0A compare ISR: the inner-loop tick of a law
 *                that has one (hal_tick_start; 4 ms = clk/256, OCR0A 249 at
 *                16 MHz); stopped for the guidance
 */
#ifndef BOARD_H
#define BOARD_H

#ifndef F_CPU
#define F_CPU 16000000UL
#endif

/* UART0 baud: 115200 (default), 250000, 500000 or 1000000. UBRR and U2X
 * are chosen at compile time for the smallest error (hal/avr/uart.c). */
#ifndef BOARD_BAUD
#define BOARD_BAUD 115200UL
#endif
/* UART0 frame: 8N1 (0, default) or 8E1 (1: even parity; the receiver
 * flags a frame whose parity bit disagrees, UPE0, and the firmware drops
 * the block that byte was in). `make firmware PARITY=even` sets it. */
#ifndef BOARD_UART_PARITY_EVEN
#define BOARD_UART_PARITY_EVEN 0
#endif
/* Ring sizes (powers of two, at most 256). The ATmega168's 1 KiB cannot
 * hold 256 B of rings and the stack the applications reach (270 to 330 B,
 * measured under the simavr board: docs/hardware.md), so its TX ring is
 * 64 B: a CTRL longer than that is written at the terminator instead of
 * being staged early, the same bytes later. */
#define BOARD_UART_RX_RING 128u
#ifndef BOARD_UART_TX_RING
#if defined(__AVR_ATmega168__)
#define BOARD_UART_TX_RING 64u   /* 32 for the launcher on the 168 (mk/firmware.mk) */
#else
#define BOARD_UART_TX_RING 128u
#endif
#endif

/* Valve servos: pulse limits and frame period. */
#define BOARD_SERVO_COUNT 4
#define BOARD_SERVO_MIN_US 1000u
#define BOARD_SERVO_MAX_US 2000u
#define BOARD_SERVO_NEUTRAL_US 1500u
#ifndef BOARD_SERVO_PERIOD_US
#define BOARD_SERVO_PERIOD_US 20000u /* 50 Hz */
#endif
/* PORTB bit of each servo channel, in channel order. */
#define BOARD_SERVO_PORTB_BITS {0u, 1u, 2u, 4u}

/* Magnetorquer coil pairs (H-bridge: PWM + direction pin each). */
#define BOARD_COIL_COUNT 2
/* Timer2's clock select (CS22:0) while a coil is driven: 2 = clk/8, the
 * 3.92 kHz PWM above. The satellite builds 7 = clk/1024, 30.6 Hz at 16 MHz
 * (docs/control.md: its coils' current follows either, the attitude
 * averages the 33 ms ripple, and simavr, which steps this timer count by
 * count, runs the satellite 25 times faster). */
#ifndef BOARD_COIL_TIMER2_CS
#define BOARD_COIL_TIMER2_CS 2u
#endif
#define BOARD_COIL_X_PWM_PORTB_BIT 3u  /* OC2A */
#define BOARD_COIL_X_DIR_PORTD_BIT 4u
#define BOARD_COIL_Z_PWM_PORTD_BIT 3u  /* OC2B */
#define BOARD_COIL_Z_DIR_PORTD_BIT 7u
#define BOARD_LED_PORTB_BIT 5u

/* TWI bus clock and the bound on one transaction. */
#define BOARD_TWI_HZ 400000UL
#define BOARD_TWI_TIMEOUT_US 2000u
#define BOARD_TWI_SDA_PORTC_BIT 4u
#define BOARD_TWI_SCL_PORTC_BIT 5u

/* Watchdog period: 15, 30, 60, 120, 250, 500, 1000 or 2000 ms. */
#define BOARD_WATCHDOG_MS 250u

/* I2C 7-bit addresses (thesis listing; ITG-3200 datasheet 6.1.1 with AD0
 * (pin 9) high, LIS331HH datasheet "I2C operation" with SA0 low). */
#define BOARD_ITG3200_ADDR 0x69u
#define BOARD_LIS331HH_ADDR 0x18u
/* HMC5883L magnetometer (the satellite's optional configuration): the
 * datasheet's fixed 7-bit address (0x3C write, 0x3D read). */
#define BOARD_HMC5883L_ADDR 0x1Eu

/* Constant tables kept in flash: on the AVR a plain const table is copied
 * into RAM at start-up (.data); BOARD_ROM puts it in program memory and
 * BOARD_ROM_I16 reads one int16_t entry back. Elsewhere both are plain. */
#if defined(__AVR__)
#include <avr/pgmspace.h>
#define BOARD_ROM PROGMEM
#define BOARD_ROM_I16(p) ((int16_t)pgm_read_word(p))
#else
#define BOARD_ROM
#define BOARD_ROM_I16(p) (*(p))
#endif

#endif

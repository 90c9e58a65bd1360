/* bench_uart.h: UART0 by polling, for the cycle benches (bench/cycles/).
 * The host drives them under simavr: a block comes in ended by a nul, and
 * each byte a bench writes out marks an instant, the cycle counter read by
 * the host when the byte reaches UDR0. */
#ifndef BENCH_UART_H
#define BENCH_UART_H

#include <avr/io.h>
#include <stdint.h>

/* UART0 at 1 Mbaud, 8N1, polled: U2X0 before UBRR0, since simavr latches
 * the byte time there. */
static inline void bench_uart_init(void)
{
    UCSR0A = _BV(U2X0);
    UBRR0 = 1; /* 16 MHz / (8 (1 + 1)) = 1 Mbaud */
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
    UCSR0B = _BV(RXEN0) | _BV(TXEN0);
}

static inline void bench_uart_put(uint8_t byte)
{
    while (!(UCSR0A & _BV(UDRE0))) {
    }
    UDR0 = byte;
}

/* The next block's bytes into buf (the rest of a longer one dropped), up
 * to its nul; returns how many were kept. */
static inline uint16_t bench_uart_block(uint8_t *buf, uint16_t cap)
{
    uint16_t n = 0;
    for (;;) {
        while (!(UCSR0A & _BV(RXC0))) {
        }
        const uint8_t byte = UDR0;
        if (byte == 0u) {
            return n;
        }
        if (n < cap) {
            buf[n++] = byte;
        }
    }
}

#endif

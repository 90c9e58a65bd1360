/* uart.c: UART0, interrupt-driven, 8N1 (or 8E1 with BOARD_UART_PARITY_EVEN),
 * with RX and TX rings.
 *
 * RX: the RX-complete ISR puts each byte into a ring (hal/uart_rx.h says
 * what it does with each byte: full ring, framing, overrun and parity
 * errors).
 * TX: bytes are staged into a 128-byte ring and published by commit; the
 * data-register-empty ISR sends them and turns itself off when the ring is
 * empty.
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "hal/avr/hal_avr.h"
#include "hal/hal.h"
#include "hal/ring.h"
#include "hal/uart_rx.h"

/* uart_rx.h names the UCSR0A flags without <avr/io.h>: check them here. */
_Static_assert(UART_RX_FE == _BV(FE0) && UART_RX_DOR == _BV(DOR0) && UART_RX_UPE == _BV(UPE0),
               "uart_rx.h: UCSR0A flag bits differ from <avr/io.h>");

/* ---- baud: UBRR and U2X chosen at compile time for the smallest error ---
 * Asynchronous normal mode: baud = F_CPU / (16 (UBRR + 1)); double speed
 * (U2X0 = 1): baud = F_CPU / (8 (UBRR + 1)) (ATmega328P datasheet, USART0
 * "Clock Generation", table "Equations for Calculating Baud Rate Register
 * Setting"). On a tie the normal mode wins: 16 samples a bit tolerate more
 * noise and clock error than 8. */
#define UART_UBRR_1X ((F_CPU + 8UL * BOARD_BAUD) / (16UL * BOARD_BAUD) - 1UL)
#define UART_UBRR_2X ((F_CPU + 4UL * BOARD_BAUD) / (8UL * BOARD_BAUD) - 1UL)
#define UART_BAUD_1X (F_CPU / (16UL * (UART_UBRR_1X + 1UL)))
#define UART_BAUD_2X (F_CPU / (8UL * (UART_UBRR_2X + 1UL)))
#define UART_DIFF(a, b) ((a) > (b) ? (a) - (b) : (b) - (a))

#if (F_CPU + 4UL * BOARD_BAUD) < 8UL * BOARD_BAUD
#error "BOARD_BAUD is above F_CPU / 8: no UBRR setting reaches it"
#endif

#if (F_CPU + 8UL * BOARD_BAUD) >= 16UL * BOARD_BAUD && \
    UART_DIFF(UART_BAUD_1X, BOARD_BAUD) <= UART_DIFF(UART_BAUD_2X, BOARD_BAUD)
#define UART_U2X 0
#define UART_UBRR UART_UBRR_1X
#define UART_BAUD_ACTUAL UART_BAUD_1X
#else
#define UART_U2X 1
#define UART_UBRR UART_UBRR_2X
#define UART_BAUD_ACTUAL UART_BAUD_2X
#endif

#if UART_UBRR > 4095UL
#error "BOARD_BAUD too low for the 12-bit UBRR0 at this F_CPU"
#endif
/* The datasheet's "maximum receiver baud rate error" for 8 data bits is
 * about +-4 % in normal mode and less with U2X; refuse anything worse. */
#if UART_DIFF(UART_BAUD_ACTUAL, BOARD_BAUD) * 1000UL > 40UL * BOARD_BAUD
#error "BOARD_BAUD cannot be reached within 4 % at this F_CPU"
#endif

/* 1: the RX interrupt's common case in assembly (below); 0: all of it in C
 * (the smaller image). */
#ifndef UART_RX_FAST_ISR
#define UART_RX_FAST_ISR 1
#endif

/* RX: a ring of its own at a fixed address rather than a `ring`, so the
 * interrupt needs no pointer loads and saves fewer registers (it runs for
 * every byte: at 1 Mbaud there are 160 cycles per byte in all). The same
 * discipline as ring.h: the ISR alone writes head, the main loop tail. */
static uart_rx_ring uart_rx;
static uint8_t uart_tx_storage[BOARD_UART_TX_RING];
static ring uart_tx;
static volatile hal_uart_counters uart_counters;

void hal_avr_uart_init(void)
{
    ring_init(&uart_tx, uart_tx_storage, sizeof uart_tx_storage);
    /* U2X0 before UBRR0: simavr 1.6 derives its byte time when UBRR0 is
     * written, from the U2X0 it sees then (real parts do not care). */
    UCSR0A = UART_U2X ? _BV(U2X0) : 0u;
    UBRR0H = (uint8_t)(UART_UBRR >> 8);
    UBRR0L = (uint8_t)UART_UBRR;
#if BOARD_UART_PARITY_EVEN
    UCSR0C = _BV(UPM01) | _BV(UCSZ01) | _BV(UCSZ00); /* 8 data bits, even parity, 1 stop */
#else
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00); /* 8 data bits, no parity, 1 stop */
#endif
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

bool hal_avr_uart_rx_pending(void)
{
    return uart_rx.head != uart_rx.tail;
}

/* A block that lost a byte is worthless: uart_rx_take marks it with
 * HAL_UART_LOST, which no block accepts, so the parser drops it and looks
 * for the next header. */
#if UART_RX_FAST_ISR
/* The RX interrupt in two parts. Almost every byte is good, finds no block
 * being lost and room in the ring: the naked vector below does exactly that
 * case (uart_rx_take's last two lines) with four registers saved: 58 cycles
 * with the interrupt response and the vector's jump, where the compiled ISR
 * took 90 (every byte at 1 Mbaud has 160). Anything else (an error flag, a block being lost, a
 * full ring) hands the flags and the byte over in GPIOR1 and GPIOR2, puts
 * every register back and jumps to the second part, an ordinary ISR
 * around uart_rx_take (the code the cmocka tests check), which returns
 * with reti in its place. Neither GPIOR is used anywhere else. A byte of a
 * block being lost that is no terminator is dropped and counted in the
 * vector too (uart_rx_take's loss branch), about 66 cycles where the
 * second part took about 135: past the line rate most bytes are such, and
 * at 1000000 baud the second part left the parser 25 of their 160. */
void __vector_uart_rx_rest(void) __attribute__((signal, used, externally_visible));
void __vector_uart_rx_rest(void)
{
    uart_rx_take(&uart_rx, &uart_counters, GPIOR1, GPIOR2);
}

ISR(USART_RX_vect, ISR_NAKED)
{
    __asm__ __volatile__(
        "push r24\n\t"
        "in r24, __SREG__\n\t"
        "push r24\n\t"
        "push r25\n\t"
        "push r30\n\t"
        "push r31\n\t"
        "lds r24, %[ucsra]\n\t"          /* flags first: reading UDR0 clears them */
        "lds r25, %[udr]\n\t"
        "andi r24, %[errors]\n\t"
        "lds r30, %[lost]\n\t"
        "or r30, r24\n\t"
        "brne 2f\n\t"                   /* an error, or a block being lost */
        "lds r30, %[head]\n\t"
        "mov r24, r30\n\t"
        "subi r24, 0xFF\n\t"            /* next = (head + 1) & mask */
        "andi r24, %[mask]\n\t"
        "lds r31, %[tail]\n\t"
        "cp r24, r31\n\t"
        "breq 1f\n\t"                   /* full */
        "ldi r31, 0\n\t"
        "subi r30, lo8(-(%[storage]))\n\t"
        "sbci r31, hi8(-(%[storage]))\n\t"
        "st Z, r25\n\t"
        "sts %[head], r24\n\t"
        "3:\n\t"                        /* the registers back, and return */
        "pop r31\n\t"
        "pop r30\n\t"
        "pop r25\n\t"
        "pop r24\n\t"
        "out __SREG__, r24\n\t"
        "pop r24\n\t"
        "reti\n\t"
        "2:\n\t"
        "tst r24\n\t"
        "brne 5f\n\t"                   /* an error flag: the second part */
        "cpi r25, %[t_nul]\n\t"         /* a block being lost: a terminator */
        "breq 5f\n\t"                   /* ends the loss (the second part), */
        "cpi r25, %[t_semi]\n\t"
        "breq 5f\n\t"
        "cpi r25, %[t_cr]\n\t"
        "breq 5f\n\t"
        "cpi r25, %[t_lf]\n\t"
        "breq 5f\n\t"
        "lds r30, %[overruns]\n\t"      /* any other byte is dropped and */
        "lds r31, %[overruns]+1\n\t"    /* counted, saturating at 0xFFFF */
        "adiw r30, 1\n\t"
        "breq 4f\n\t"
        "sts %[overruns]+1, r31\n\t"
        "sts %[overruns], r30\n\t"
        "4:\n\t"
        "rjmp 3b\n\t"
        "1:\n\t"
        "ldi r24, 0\n\t"                /* full: the flags had no error */
        "5:\n\t"
        "out %[gp_status], r24\n\t"
        "out %[gp_byte], r25\n\t"
        "pop r31\n\t"
        "pop r30\n\t"
        "pop r25\n\t"
        "pop r24\n\t"
        "out __SREG__, r24\n\t"
        "pop r24\n\t"
        "jmp __vector_uart_rx_rest\n\t"
        :
        : [ucsra] "i"(&UCSR0A), [udr] "i"(&UDR0), [errors] "M"(UART_RX_ERROR_FLAGS),
          [lost] "i"(&uart_rx.lost), [head] "i"(&uart_rx.head), [tail] "i"(&uart_rx.tail),
          [mask] "M"(UART_RX_MASK), [storage] "i"(uart_rx.storage),
          [gp_status] "I"(_SFR_IO_ADDR(GPIOR1)), [gp_byte] "I"(_SFR_IO_ADDR(GPIOR2)),
          [overruns] "i"(&uart_counters.rx_overruns), [t_nul] "M"(UART_RX_TERM_NUL),
          [t_semi] "M"(UART_RX_TERM_SEMI), [t_cr] "M"(UART_RX_TERM_CR), [t_lf] "M"(UART_RX_TERM_LF));
}
#else
ISR(USART_RX_vect)
{
    /* Flags first: reading UDR0 clears them. */
    const uint8_t status = UCSR0A;
    uart_rx_take(&uart_rx, &uart_counters, status, UDR0);
}
#endif

ISR(USART_UDRE_vect)
{
    int16_t byte = ring_get(&uart_tx);
    if (byte < 0) {
        UCSR0B &= (uint8_t)~_BV(UDRIE0);
        return;
    }
    UDR0 = (uint8_t)byte;
}

/* The RX interrupt's cycles per byte, from the interrupt response to reti,
 * rounded up (counted on the disassembly: the compiled ISR 90, the naked
 * fast path 58). */
#if UART_RX_FAST_ISR
#define UART_RX_ISR_CYCLES 64UL
#else
#define UART_RX_ISR_CYCLES 96UL
#endif
/* CPU cycles per received byte at the line rate: 10-bit 8N1 frames, 11-bit
 * 8E1 frames. */
#define UART_FRAME_BITS (BOARD_UART_PARITY_EVEN ? 11UL : 10UL)
#define UART_CYCLES_PER_BYTE (F_CPU * UART_FRAME_BITS / UART_BAUD_ACTUAL)

bool hal_uart_rx_can_wait(uint16_t cycles)
{
#if UART_CYCLES_PER_BYTE <= UART_RX_ISR_CYCLES
    (void)cycles;
    return false;
#else
    /* The main loop gets only what the interrupt leaves of each byte time. */
    const uint32_t arriving = (uint32_t)cycles / (UART_CYCLES_PER_BYTE - UART_RX_ISR_CYCLES);
    const uint8_t waiting = (uint8_t)((uint8_t)(uart_rx.head - uart_rx.tail) & UART_RX_MASK);
    return arriving + waiting < UART_RX_MASK;
#endif
}

int16_t hal_uart_read(void)
{
    const uint8_t tail = uart_rx.tail;
    if (tail == uart_rx.head) {
        return -1;
    }
    HAL_AVR_BARRIER(); /* the byte is read only after head said it is there */
    const uint8_t byte = uart_rx.storage[tail];
    HAL_AVR_BARRIER(); /* and before its slot is handed back */
    uart_rx.tail = (uint8_t)((tail + 1u) & UART_RX_MASK);
    return byte;
}

uint8_t hal_uart_rx_peek(const uint8_t **bytes)
{
    const uint8_t tail = uart_rx.tail;
    const uint8_t head = uart_rx.head;
    HAL_AVR_BARRIER(); /* the bytes are read only after head said they are there */
    *bytes = &uart_rx.storage[tail];
    return head >= tail ? (uint8_t)(head - tail) : (uint8_t)(BOARD_UART_RX_RING - tail);
}

void hal_uart_rx_take(uint8_t n)
{
    HAL_AVR_BARRIER(); /* and their slots handed back only after */
    uart_rx.tail = (uint8_t)((uart_rx.tail + n) & UART_RX_MASK);
}

bool hal_uart_stage(uint8_t byte)
{
    if (ring_stage(&uart_tx, byte)) {
        return true;
    }
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        uart_rx_count(&uart_counters.tx_overruns);
    }
    return false;
}

/* 1: a commit that finds the TX interrupt off and the data register empty
 * writes the first byte to UDR0 itself; 0: every byte through the
 * interrupt (the smaller image). A reply written as it goes (sink_send at
 * the terminator, 1000000 baud) commits one byte at a time, slower than the
 * line takes them: each then went through the data-register-empty
 * interrupt, about 70 cycles a byte on top of writing it. */
#ifndef UART_TX_DIRECT
#define UART_TX_DIRECT 1
#endif

void hal_uart_commit(void)
{
    ring_commit(&uart_tx);
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        /* UDRIE0 off: the interrupt, the ring's only other reader, is idle */
        if (UART_TX_DIRECT && !(UCSR0B & _BV(UDRIE0)) && (UCSR0A & _BV(UDRE0))) {
            const int16_t byte = ring_get(&uart_tx);
            if (byte >= 0) {
                UDR0 = (uint8_t)byte;
            }
        }
        if (!UART_TX_DIRECT || ring_used(&uart_tx) != 0u) {
            UCSR0B |= _BV(UDRIE0);
        }
    }
}

void hal_uart_discard(void)
{
    ring_discard(&uart_tx);
}

uint16_t hal_uart_tx_free(void)
{
    return ring_free(&uart_tx);
}

void hal_uart_get_counters(hal_uart_counters *out)
{
    if (out == 0) {
        return;
    }
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        out->rx_overruns = uart_counters.rx_overruns;
        out->rx_errors = uart_counters.rx_errors;
        out->tx_overruns = uart_counters.tx_overruns;
    }
}

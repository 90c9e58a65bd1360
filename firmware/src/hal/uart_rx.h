/* uart_rx.h: what the UART0 receive interrupt does with one byte.
 *
 * Shared by the AVR ISR (hal/avr/uart.c) and its native cmocka test
 * (tests/firmware/test_uart_rx.c): the ISR inlines it on a ring at fixed
 * addresses, so it costs what the open-coded ISR did.
 *
 * Per byte, from the UCSR0A flags read before UDR0:
 * - framing error (FE0): the byte is garbage, counted (rx_errors), dropped;
 * - data overrun (DOR0): counted (rx_errors) and replaced by HAL_UART_LOST:
 *   a byte before it was lost in the UART's own buffer, so the block it is
 *   in is not whole and the parser drops it (this byte, good itself, goes
 *   with it: when it began the next block's header, that block is lost
 *   too);
 * - parity error (UPE0, 8E1 builds only): counted (rx_errors) and replaced
 *   by HAL_UART_LOST, which no field accepts, so the parser drops the block
 *   it is in and resynchronises at the next header (a flipped terminator
 *   therefore costs one block, not two);
 * - a full ring: the byte is lost (rx_overruns) and the rest of its block
 *   up to its terminator is dropped here, HAL_UART_LOST in the
 *   terminator's place (a terminator that finds the ring still full is
 *   lost too, and the next block is kept: its header ends the lost one in
 *   the parser).
 */
#ifndef HAL_UART_RX_H
#define HAL_UART_RX_H

#include <stdbool.h>
#include <stdint.h>

#include "board.h"
#include "hal/hal.h"

/* UCSR0A error flags (ATmega328P datasheet, USART0 register "UCSR0A"). */
#define UART_RX_FE 0x10u  /* FE0, bit 4 */
#define UART_RX_DOR 0x08u /* DOR0, bit 3 */
#define UART_RX_UPE 0x04u /* UPE0, bit 2: meaningful only with parity on */

#if BOARD_UART_PARITY_EVEN
#define UART_RX_ERROR_FLAGS (UART_RX_FE | UART_RX_DOR | UART_RX_UPE)
#else
#define UART_RX_ERROR_FLAGS (UART_RX_FE | UART_RX_DOR)
#endif

#define UART_RX_MASK ((uint8_t)(BOARD_UART_RX_RING - 1u))
#if BOARD_UART_RX_RING < 2u || BOARD_UART_RX_RING > 256u || \
    (BOARD_UART_RX_RING & (BOARD_UART_RX_RING - 1u)) != 0u
#error "BOARD_UART_RX_RING must be a power of two in 2..256"
#endif

/* Forced inline: left to itself, LTO folds the terminator test into the
 * parser's identical function and the ISR then calls it, which costs it
 * eight more register saves per byte. */
#define UART_RX_INLINE static inline __attribute__((always_inline))

/* The ISR alone writes head and lost, the main loop alone tail. */
typedef struct {
    uint8_t storage[BOARD_UART_RX_RING];
    volatile uint8_t head, tail;
    volatile uint8_t lost; /* a byte was lost: drop up to the terminator */
} uart_rx_ring;

UART_RX_INLINE void uart_rx_count(volatile uint16_t *counter)
{
    if (*counter != UINT16_MAX) {
        (*counter)++;
    }
}

/* The block terminators the parser knows (proto.h), for the ISR's
 * assembly fast path too. */
#define UART_RX_TERM_NUL 0x00u
#define UART_RX_TERM_SEMI 0x3Bu /* ';' */
#define UART_RX_TERM_CR 0x0Du
#define UART_RX_TERM_LF 0x0Au

UART_RX_INLINE bool uart_rx_is_terminator(uint8_t byte)
{
    return byte == UART_RX_TERM_NUL || byte == UART_RX_TERM_SEMI || byte == UART_RX_TERM_CR ||
           byte == UART_RX_TERM_LF;
}

UART_RX_INLINE void uart_rx_take(uart_rx_ring *rx, volatile hal_uart_counters *counters,
                                uint8_t status, uint8_t byte)
{
    if (status & UART_RX_ERROR_FLAGS) {
        uart_rx_count(&counters->rx_errors);
        if (status & UART_RX_FE) {
            return;
        }
        /* DOR0: "one or more serial frames lost between the frame last
         * read and the next frame read" (datasheet) */
        if (status & (UART_RX_DOR | (BOARD_UART_PARITY_EVEN ? UART_RX_UPE : 0u))) {
            byte = HAL_UART_LOST;
        }
    }
    const uint8_t head = rx->head;
    const uint8_t next = (uint8_t)((head + 1u) & UART_RX_MASK);
    const bool full = next == rx->tail;
    if (rx->lost || full) {
        /* A terminator ends the loss even when it finds the ring full (then
         * it is lost with its block): the next block's bytes follow the lost
         * one's, and the parser, finding its header where a number should
         * be, drops the one and reads the other. Kept lost, the next block
         * would be dropped whole as well. */
        const bool end = uart_rx_is_terminator(byte);
        rx->lost = end ? 0u : 1u;
        if (full || !end) {
            uart_rx_count(&counters->rx_overruns);
            return;
        }
        byte = HAL_UART_LOST;
    }
    rx->storage[head] = byte;
    rx->head = next;
}

#endif

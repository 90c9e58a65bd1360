/* mb_uart.h: UART0 bridge between the host and simavr's UART.
 *
 * Receive: bytes queued by the host are fed to the firmware one at a time
 * at the real byte time of the baud the firmware configured (UBRR0, U2X0,
 * frame format from UCSR0C), never faster, and only once RXEN0 is set.
 * Transmit: every byte the firmware writes to UDR0 is captured with the
 * cycle at which it was handed to the UART.
 *
 * simavr 1.6 corrections made here (see docs/hil.md): its own byte time
 * counts an extra parity bit (11-bit frames for 8N1) and is replaced by the
 * real frame length; its 64-byte RX FIFO is held to the chip's two-level
 * receive buffer (a byte that completes while two wait unread, with another
 * right behind it, is lost, as the datasheet's Data OverRun, and DOR0 is
 * set with the next byte that enters the buffer; counted in
 * rx_chip_overruns), so firmware that leaves UDR0 unread for
 * more than two byte times loses bytes here as on the chip; bytes are held,
 * not dropped, until RXEN0 is set; AVR_UART_FLAG_POLL_SLEEP and
 * AVR_UART_FLAG_STDIO are cleared; the XON/XOFF IRQs (raised on every
 * UCSR0A poll) are not hooked at all.
 *
 * Line errors: simavr 1.6 has no parity. It keeps UCSR0A's UPE0 bit as the
 * firmware cannot write it and never sets it itself. The board models a
 * frame with one bit flipped on the line (mb_uart_flip): the byte arrives
 * with that data bit inverted, and when the firmware enabled parity (UPM01
 * in UCSR0C) the board sets UPE0 while that byte is the next one in the
 * receive buffer, as the chip does (one flipped bit always breaks even or
 * odd parity): at the feed when the buffer was empty, else when UDR0 is
 * read and the byte moves up (the board chains simavr's UDR0 read handler).
 */
#ifndef MB_UART_H
#define MB_UART_H

#include <stdbool.h>
#include <stdint.h>

#include "sim_avr.h"

#define MB_UART_RXQ 8192u   /* bytes waiting to enter the UART */
#define MB_UART_TXBUF 8192u /* bytes captured since the last take */
#define MB_UART_SHADOW 64u  /* simavr 1.6's RX FIFO: one UPE0 flag a byte */

typedef void (*mb_uart_sink)(void *ctx, uint8_t byte);

typedef struct {
    avr_t *avr;
    struct avr_uart_t *port;
    avr_irq_t *to_uart;
    uint8_t rxq[MB_UART_RXQ];
    uint32_t rxq_head, rxq_count;
    bool feeding;
    /* Stamps of the current exchange (0 when none yet). */
    uint64_t rx_first, rx_last;  /* cycle each byte became readable (RXC) */
    uint64_t tx_first, tx_last;  /* cycle each byte was written to UDR0 */
    uint8_t tx[MB_UART_TXBUF];
    uint32_t tx_len;
    uint32_t tx_lost;            /* captured bytes beyond MB_UART_TXBUF */
    uint32_t terminators;        /* terminator bytes sent since the take */
    uint8_t terminator;
    /* Totals since start. */
    uint64_t rx_total, tx_total, rxen_waits;
    uint64_t rx_chip_overruns;   /* bytes the chip's 2-byte buffer lost (DOR0) */
    mb_uart_sink sink;           /* optional: each byte sent, as it is sent */
    void *sink_ctx;
    /* A flipped frame to come: the byte fed as number flip_at (rx_total)
     * arrives with data bit flip_bit inverted. */
    bool flip_armed;
    uint64_t flip_at;
    uint8_t flip_bit;
    uint64_t flipped, parity_flagged; /* totals: flips fed, of them flagged */
    bool dor_pending;            /* a byte was lost: DOR0 on the next one */
    /* UPE0 and DOR0 of each byte in simavr's RX FIFO, oldest first. */
    uint8_t upe[MB_UART_SHADOW];
    uint32_t upe_head, upe_count;
    /* simavr's own UDR0 read handler, which the board's wraps. */
    uint8_t (*udr_read)(avr_t *avr, avr_io_addr_t addr, void *param);
    void *udr_param;
} mb_uart;

void mb_uart_attach(mb_uart *u, avr_t *avr, uint8_t terminator);
/* Queues bytes for reception; returns how many fitted. */
uint32_t mb_uart_queue(mb_uart *u, const uint8_t *bytes, uint32_t n);
uint32_t mb_uart_pending(const mb_uart *u);
/* Bytes the receive queue can still take. */
uint32_t mb_uart_room(const mb_uart *u);
void mb_uart_flush_rx(mb_uart *u);
/* Forgets the captured bytes and stamps: a new exchange begins. */
void mb_uart_take(mb_uart *u);
/* Cycles one frame takes at the baud the firmware set (start, data,
 * parity, stop bits), or 0 while UBRR0 has not been written. */
uint32_t mb_uart_frame_cycles(const mb_uart *u);
uint32_t mb_uart_frame_bits(const mb_uart *u);
double mb_uart_baud(const mb_uart *u);
/* The byte `index` bytes after those already queued (0: the next one
 * queued) arrives with data bit `bit` (0..7) inverted; with parity on in
 * UCSR0C, flagged with UPE0. One flip armed at a time. */
void mb_uart_flip(mb_uart *u, uint32_t index, uint8_t bit);
/* Whether the firmware enabled parity (UCSR0C UPM01). */
bool mb_uart_parity_on(const mb_uart *u);
/* Re-arms the feed after an MCU reset (which cancels cycle timers). */
void mb_uart_after_reset(mb_uart *u);

#endif

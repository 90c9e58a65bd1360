/* mb_uart.c: line-rate feeding and cycle-stamped capture of UART0. */
#include "mb_uart.h"

#include <string.h>

#include "avr_uart.h"

/* The FIFO helpers for simavr's RX FIFO type (avr_uart.h declares the
 * type; these static copies only read its cursors). */
DEFINE_FIFO(uint16_t, uart_fifo);

#define MB_UART_RXEN_POLL_CYCLES 1000u /* how often a held byte retries */
#define MB_UART_CHIP_BUFFER 2u /* the ATmega328P's two-level receive buffer */
#define MB_UART_FLAG_UPE 0x01u /* a byte's flags in the shadow of simavr's FIFO */
#define MB_UART_FLAG_DOR 0x02u

static avr_uart_t *mb_uart_find_port(avr_t *avr)
{
    for (avr_io_t *io = avr->io_port; io; io = io->next) {
        if (io->kind && strcmp(io->kind, "uart") == 0 &&
            ((avr_uart_t *)io)->name == '0')
            return (avr_uart_t *)io;
    }
    return NULL;
}

uint32_t mb_uart_frame_bits(const mb_uart *u)
{
    static const uint8_t data_bits[8] = { 5, 6, 7, 8, 8, 8, 8, 9 };
    avr_t *avr = u->avr;
    const avr_uart_t *p = u->port;
    uint8_t ucsz = (uint8_t)(avr_regbit_get(avr, p->ucsz) |
                             (avr_regbit_get(avr, p->ucsz2) << 2));
    uint8_t ucsrc = avr->data[p->r_ucsrc];
    uint32_t parity = ((ucsrc >> 4) & 3u) != 0 ? 1u : 0u; /* UPM01:0 */
    uint32_t stop = 1u + avr_regbit_get(avr, p->usbs);
    return 1u + data_bits[ucsz & 7u] + parity + stop;
}

static uint32_t mb_uart_bit_cycles(const mb_uart *u)
{
    avr_t *avr = u->avr;
    const avr_uart_t *p = u->port;
    uint32_t ubrr = avr_regbit_get(avr, p->ubrrl) |
                    ((uint32_t)avr_regbit_get(avr, p->ubrrh) << 8);
    uint32_t div = avr_regbit_get(avr, p->u2x) ? 8u : 16u;
    return div * (ubrr + 1u);
}

uint32_t mb_uart_frame_cycles(const mb_uart *u)
{
    return mb_uart_bit_cycles(u) * mb_uart_frame_bits(u);
}

double mb_uart_baud(const mb_uart *u)
{
    return (double)u->avr->frequency / (double)mb_uart_bit_cycles(u);
}

bool mb_uart_parity_on(const mb_uart *u)
{
    return (u->avr->data[u->port->r_ucsrc] & 0x20u) != 0; /* UPM01 */
}

void mb_uart_flip(mb_uart *u, uint32_t index, uint8_t bit)
{
    u->flip_armed = true;
    u->flip_at = u->rx_total + u->rxq_count + index;
    u->flip_bit = bit;
}

/* UPE0 and DOR0 show the flags of the next byte in the receive buffer. */
static void mb_uart_show_upe(mb_uart *u)
{
    uint8_t flag = u->upe_count ? u->upe[u->upe_head] : 0u;
    avr_regbit_setto(u->avr, u->port->upe, (flag & MB_UART_FLAG_UPE) != 0u);
    avr_regbit_setto(u->avr, u->port->dor, (flag & MB_UART_FLAG_DOR) != 0u);
}

static void mb_uart_push_upe(mb_uart *u, uint8_t flag)
{
    if (u->upe_count == MB_UART_SHADOW) /* simavr would drop it (DOR) */
        return;
    u->upe[(u->upe_head + u->upe_count) % MB_UART_SHADOW] = flag;
    u->upe_count++;
}

static uint8_t mb_uart_read_udr(avr_t *avr, avr_io_addr_t addr, void *param)
{
    mb_uart *u = param;
    uint16_t before = uart_fifo_get_read_size(&u->port->input);
    uint8_t v = u->udr_read(avr, addr, u->udr_param);
    uint16_t after = uart_fifo_get_read_size(&u->port->input);
    for (uint16_t n = before; n > after && u->upe_count; n--) {
        u->upe_head = (u->upe_head + 1u) % MB_UART_SHADOW;
        u->upe_count--;
    }
    mb_uart_show_upe(u);
    return v;
}

/* The byte as the line delivers it, and the UPE0 the chip gives it. */
static uint8_t mb_uart_line_byte(mb_uart *u, uint8_t byte, uint8_t *upe)
{
    *upe = 0u;
    if (!u->flip_armed || u->rx_total != u->flip_at)
        return byte;
    u->flip_armed = false;
    u->flipped++;
    if (mb_uart_parity_on(u)) {
        *upe = MB_UART_FLAG_UPE;
        u->parity_flagged++;
    }
    return (uint8_t)(byte ^ (1u << u->flip_bit));
}

static avr_cycle_count_t mb_uart_feed(avr_t *avr, avr_cycle_count_t when, void *param)
{
    mb_uart *u = param;
    if (u->rxq_count == 0) {
        u->feeding = false;
        return 0;
    }
    uint32_t frame = mb_uart_frame_cycles(u);
    if (!avr_regbit_get(avr, u->port->rxen)) {
        u->rxen_waits++; /* simavr drops bytes before RXEN: hold them */
        return when + MB_UART_RXEN_POLL_CYCLES;
    }
    /* Called when this byte's stop bit ends. simavr raises RXC one
     * cycles_per_byte after a byte enters its empty FIFO: make that one
     * cycle, then restore the real frame time for its TX and RX pumps. */
    uint8_t upe;
    uint8_t byte = mb_uart_line_byte(u, u->rxq[u->rxq_head], &upe);
    u->rxq_head = (u->rxq_head + 1u) % MB_UART_RXQ;
    u->rxq_count--;
    u->rx_total++;
    if (uart_fifo_get_read_size(&u->port->input) >= MB_UART_CHIP_BUFFER && u->rxq_count > 0) {
        /* The chip's receive buffer is full and the next start bit comes:
         * this byte, waiting in the shift register, is lost (Data OverRun).
         * DOR0 goes with the next byte that enters the buffer: frames were
         * lost between the one read before it and it. */
        u->rx_chip_overruns++;
        u->dor_pending = true;
        return when + frame;
    }
    if (u->dor_pending) {
        upe |= MB_UART_FLAG_DOR;
        u->dor_pending = false;
    }
    bool was_empty = uart_fifo_isempty(&u->port->input);
    u->port->cycles_per_byte = 1;
    avr_raise_irq(u->to_uart, byte);
    u->port->cycles_per_byte = frame;
    if (was_empty)
        u->upe_count = 0; /* whatever the shadow held was read or reset */
    mb_uart_push_upe(u, upe);
    if (was_empty)
        mb_uart_show_upe(u);
    uint64_t readable = when + 1u;
    if (u->rx_first == 0)
        u->rx_first = readable;
    u->rx_last = readable;
    if (u->rxq_count == 0) {
        u->feeding = false;
        return 0;
    }
    return when + frame; /* the next byte follows back to back */
}

static void mb_uart_start_feed(mb_uart *u)
{
    if (u->feeding || u->rxq_count == 0)
        return;
    u->feeding = true;
    /* The first byte is complete one frame after the line starts sending. */
    avr_cycle_timer_register(u->avr, mb_uart_frame_cycles(u), mb_uart_feed, u);
}

uint32_t mb_uart_queue(mb_uart *u, const uint8_t *bytes, uint32_t n)
{
    uint32_t fitted = 0;
    while (fitted < n && u->rxq_count < MB_UART_RXQ) {
        u->rxq[(u->rxq_head + u->rxq_count) % MB_UART_RXQ] = bytes[fitted];
        u->rxq_count++;
        fitted++;
    }
    mb_uart_start_feed(u);
    return fitted;
}

uint32_t mb_uart_room(const mb_uart *u)
{
    return MB_UART_RXQ - u->rxq_count;
}

uint32_t mb_uart_pending(const mb_uart *u)
{
    return u->rxq_count;
}

void mb_uart_flush_rx(mb_uart *u)
{
    u->rxq_count = 0;
    u->flip_armed = false;
}

void mb_uart_take(mb_uart *u)
{
    u->rx_first = u->rx_last = 0;
    u->tx_first = u->tx_last = 0;
    u->tx_len = 0;
    u->tx_lost = 0;
    u->terminators = 0;
}

static void mb_uart_on_tx(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    mb_uart *u = param;
    uint8_t byte = (uint8_t)value;
    uint64_t now = u->avr->cycle;
    u->port->cycles_per_byte = mb_uart_frame_cycles(u); /* TXC/UDRE timing */
    if (u->tx_first == 0)
        u->tx_first = now;
    u->tx_last = now;
    u->tx_total++;
    if (u->tx_len < MB_UART_TXBUF)
        u->tx[u->tx_len++] = byte;
    else
        u->tx_lost++;
    if (byte == u->terminator)
        u->terminators++;
    if (u->sink)
        u->sink(u->sink_ctx, byte);
}

void mb_uart_after_reset(mb_uart *u)
{
    uint32_t flags = 0; /* no usleep on polls, no console echo */
    avr_ioctl(u->avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    u->feeding = false;
    u->upe_count = 0;
    u->dor_pending = false;
    mb_uart_start_feed(u);
}

/* simavr registers one reader an I/O address and refuses a second: the
 * board takes UDR0's slot and calls simavr's handler from its own. */
static void mb_uart_wrap_udr(mb_uart *u)
{
    unsigned io = AVR_DATA_TO_IO(u->port->r_udr);
    u->udr_read = u->avr->io[io].r.c;
    u->udr_param = u->avr->io[io].r.param;
    if (!u->udr_read)
        return;
    u->avr->io[io].r.c = mb_uart_read_udr;
    u->avr->io[io].r.param = u;
}

void mb_uart_attach(mb_uart *u, avr_t *avr, uint8_t terminator)
{
    memset(u, 0, sizeof *u);
    u->avr = avr;
    u->terminator = terminator;
    u->port = mb_uart_find_port(avr);
    if (!u->port)
        return;
    mb_uart_wrap_udr(u);
    u->to_uart = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_register_notify(
        avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
        mb_uart_on_tx, u);
    mb_uart_after_reset(u);
}

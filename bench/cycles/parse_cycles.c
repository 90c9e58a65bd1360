/* parse_cycles: a bench program for the simavr board, not the firmware.
 *
 * It receives one block over UART0 (polled, 1 Mbaud) up to its NUL, then
 * runs one measurement on the copy in RAM, chosen by the block's first byte,
 * and brackets exactly that work between two bytes written to UDR0: 'S'
 * before, NUL after. The board stamps both writes, so the caller reads the
 * work's cycles as tx_last - tx_first (bench/bench_cycles.py). Interrupts
 * stay off: nothing else runs inside the bracket.
 *
 * Modes (first byte, then the block text):
 *   E  an empty loop over the bytes (the loop's own cost, to subtract)
 *   A  proto_feed over the bytes, every DATA field converted
 *   G  proto_feed with the guidance's field mask (M, Mt, Mf, eX, eY, eZ, eA)
 *   R  proto_feed_run in pieces of up to 64 bytes, the guidance's mask and
 *      the shell's quiet fields (as its main loop feeds it from the RX ring)
 *   C  proto_feed_run in pieces of up to 64 bytes, no field converted
 *   K  as C with every field after T quiet (the field loop alone)
 *   V  as R with every field after T quiet (the loop and the conversions)
 *   T  sinf and cosf of one angle
 *   I  parse an INIT untimed and keep its guidance parameters
 *   D  parse a DATA untimed, then time guidance_direction
 *   P  parse a DATA untimed, then time guidance_prepare (the position's part)
 *   Q  parse and prepare untimed, then time guidance_direction_prepared
 *   L  parse a DATA untimed, then time the guidance law's law_compute
 *   M  the same after law_prepare (untimed): law_compute's rest
 *   W  parse a DATA untimed, then time proto_write_ctrl into RAM
 *   X  as W with the throttle at 1, as the guidance's CTRL has it
 *   F  time proto_format_float on the four floats W writes (no sink)
 */
#include <avr/io.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>

#include "control/guidance.h"
#include "control/law.h"
#include "proto/proto.h"

#include "bench_uart.h"

#define CYCLES_BUF 600u

static uint8_t s_buf[CYCLES_BUF];
static uint8_t s_out[PROTO_BLOCK_MAX];
static uint16_t s_out_len;
static proto_parser s_parser;
static guidance_params s_guidance;
static guidance_prepared s_prepared;
static proto_init s_init;
static law_ctrl s_ctrl;
static volatile uint8_t s_sink;

static void uart_put(uint8_t byte)
{
    bench_uart_put(byte);
}

static uint16_t uart_block(void)
{
    return bench_uart_block(s_buf, CYCLES_BUF);
}

static bool sink_ram(void *ctx, uint8_t byte)
{
    (void)ctx;
    if (s_out_len >= sizeof s_out) {
        return false;
    }
    s_out[s_out_len++] = byte;
    return true;
}

/* The text after the mode byte, with its NUL terminator back on. */
static void feed_all(const uint8_t *text, uint16_t n)
{
    for (uint16_t i = 0; i < n; i++) {
        (void)proto_feed(&s_parser, text[i]);
    }
    (void)proto_feed(&s_parser, 0u);
}

static void feed_runs(const uint8_t *text, uint16_t n)
{
    uint16_t i = 0;
    while (i < n) {
        const uint8_t piece = (uint8_t)(n - i > 64u ? 64u : n - i);
        proto_event ev;
        i = (uint16_t)(i + proto_feed_run(&s_parser, text + i, piece, &ev));
    }
    (void)proto_feed(&s_parser, 0u);
}

static void set_guidance_fields(void)
{
#ifdef PROTO_DATA_ALL
    proto_set_data_fields(&s_parser, PROTO_FIELD(PROTO_DATA_M) | PROTO_FIELD(PROTO_DATA_MT) |
                                         PROTO_FIELD(PROTO_DATA_MF) | PROTO_FIELD(PROTO_DATA_EX) |
                                         PROTO_FIELD(PROTO_DATA_EY) | PROTO_FIELD(PROTO_DATA_EZ) |
                                         PROTO_FIELD(PROTO_DATA_EA));
#endif
}

static void measure(uint8_t mode, const uint8_t *text, uint16_t n)
{
    const float *f = s_parser.msg.data.f;
    vec3 dir;
    proto_init_parser(&s_parser);
    switch (mode) {
    case 'E':
        uart_put('S');
        for (uint16_t i = 0; i < n; i++) {
            s_sink = text[i];
        }
        uart_put(0);
        break;
    case 'A':
        uart_put('S');
        feed_all(text, n);
        uart_put(0);
        break;
    case 'G':
        set_guidance_fields();
        uart_put('S');
        feed_all(text, n);
        uart_put(0);
        break;
    case 'R': /* the guidance's mask; events at T and eA on, as the shell */
    case 'V': /* the guidance's mask, every field after T quiet */
    case 'C': /* nothing converted, every field an event */
    case 'K': /* nothing converted, every field after T quiet */
        if (mode == 'R' || mode == 'V') {
            set_guidance_fields();
        } else {
            proto_set_data_fields(&s_parser, 0u);
        }
        if (mode != 'C') {
            proto_set_quiet_fields(&s_parser, 1u, mode == 'R' ? 10u : PROTO_DATA_FIELDS - 1u);
        }
        uart_put('S');
        feed_runs(text, n);
        uart_put(0);
        break;
    case 'I':
        feed_all(text, n);
        s_init = s_parser.msg.init;
        s_guidance = guidance_params_from_init(
            s_parser.msg.init.f[PROTO_INIT_ALT], s_parser.msg.init.f[PROTO_INIT_START_ALT],
            s_parser.msg.init.f[PROTO_INIT_END_ALT], s_parser.msg.init.f[PROTO_INIT_START_ANGLE],
            s_parser.msg.init.f[PROTO_INIT_END_ANGLE], s_parser.msg.init.f[PROTO_INIT_HEADING]);
        uart_put('S');
        uart_put(0);
        break;
    case 'D':
        feed_all(text, n);
        {
            const vec3 centre = {{f[PROTO_DATA_EX], f[PROTO_DATA_EY], f[PROTO_DATA_EZ]}};
            uart_put('S');
            (void)guidance_direction(&s_guidance, &centre, f[PROTO_DATA_EA], &dir);
        }
        uart_put(0);
        break;
    case 'P':
        feed_all(text, n);
        {
            const vec3 centre = {{f[PROTO_DATA_EX], f[PROTO_DATA_EY], f[PROTO_DATA_EZ]}};
            uart_put('S');
            (void)guidance_prepare(&s_guidance, &centre, &s_prepared);
        }
        uart_put(0);
        break;
    case 'Q':
        feed_all(text, n);
        {
            const vec3 centre = {{f[PROTO_DATA_EX], f[PROTO_DATA_EY], f[PROTO_DATA_EZ]}};
            (void)guidance_prepare(&s_guidance, &centre, &s_prepared);
            uart_put('S');
            (void)guidance_direction_prepared(&s_guidance, &s_prepared, &centre,
                                              f[PROTO_DATA_EA], &dir);
        }
        uart_put(0);
        break;
    case 'L':
        /* the guidance law's whole reply (law_compute: the masses' mission
         * and the direction), unprepared, then prepared at eZ */
        feed_all(text, n);
        law_on_init(&s_init);
        law_accept(f, &s_ctrl);
        uart_put('S');
        law_compute(f, &s_ctrl);
        uart_put(0);
        break;
    case 'M':
        feed_all(text, n);
        law_on_init(&s_init);
        law_prepare(f);
        uart_put('S');
        law_compute(f, &s_ctrl);
        uart_put(0);
        break;
    case 'W':
        feed_all(text, n);
        s_out_len = 0;
        uart_put('S');
        (void)proto_write_ctrl(sink_ram, 0, s_parser.msg.data.tt, 2, 1, 0.0123456f,
                               0.15185231f, 0.98445272f, -0.08828195f, 0u, false);
        uart_put(0);
        break;
    case 'X':
        /* the CTRL as the guidance writes it: throttle 1 */
        feed_all(text, n);
        s_out_len = 0;
        uart_put('S');
        (void)proto_write_ctrl(sink_ram, 0, s_parser.msg.data.tt, 2, 1, 1.0f, 0.15185231f,
                               0.98445272f, -0.08828195f, 0u, false);
        uart_put(0);
        break;
    case 'F': {
        char digits[PROTO_FLOAT_TEXT_MAX];
        uart_put('S');
        s_sink = proto_format_float(digits, 0.0123456f);
        s_sink = proto_format_float(digits, 0.15185231f);
        s_sink = proto_format_float(digits, 0.98445272f);
        s_sink = proto_format_float(digits, -0.08828195f);
        uart_put(0);
        break;
    }
    case 'T': {
        /* the pitch program's trigonometry: sinf and cosf of one angle */
        volatile float angle = 0.7f;
        volatile float out;
        uart_put('S');
        out = sinf(angle);
        out = cosf(angle);
        (void)out;
        uart_put(0);
        break;
    }
    default:
        uart_put('?');
        uart_put(0);
        break;
    }
}

int main(void)
{
    bench_uart_init();
    for (;;) {
        const uint16_t n = uart_block();
        if (n > 0u) {
            measure(s_buf[0], s_buf + 1, (uint16_t)(n - 1u));
        }
    }
}

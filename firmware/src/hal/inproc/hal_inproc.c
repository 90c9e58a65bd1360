/* hal_inproc.c: hal.h for the firmware loaded into the host's process
 * (inproc.h). The posix HAL's behaviour without its descriptors: the UART
 * reads the bytes the host queued and its TX ring (the board's size, so a
 * reply that would not fit the board does not fit here either) commits to
 * an output buffer the host drains; the TWI is the virtual bus; the clock
 * is CLOCK_MONOTONIC, or in plant mode the virtual clock that only
 * inproc_tick() moves, serving the bytes queued before each tick first, as
 * the pipe-driven box serves stdin before its next TICK line. */
#include "hal/inproc/inproc.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "app/app.h"
#include "board.h"
#include "control/law.h"
#include "hal/hal.h"
#include "hal/posix/outputs.h"
#include "hal/posix/vbus.h"
#include "hal/ring.h"
#include "proto/proto.h"

#ifndef INPROC_APP_NAME
#define INPROC_APP_NAME "guidance"
#endif

#define INPROC_WALL_TICKS_MAX 4u    /* wall clock: ticks run at once after a stall */
#define INPROC_POLL_SLACK 16u       /* polls beyond the bytes or ticks to serve */

/* The AVR's first servo frame starts 50 us after start-up (as the posix HAL). */
#define INPROC_SERVO_FIRST_FRAME_US 50u

static struct {
    struct timespec start;
    bool plant;
    uint8_t in[INPROC_IN_MAX];
    uint32_t in_len, in_pos;
    uint8_t out[INPROC_OUT_MAX];
    uint32_t out_len;
    uint8_t tx_storage[BOARD_UART_TX_RING];
    ring tx;
    hal_uart_counters counters;
    uint32_t in_dropped;
    uint32_t polls;
    posix_vbus bus;
    bool have_sample;
    host_outputs act;               /* servos and coils as written; the pins (plant mode) */
    uint32_t tick_period_us;        /* 0: stopped */
    uint32_t tick_next_us;
    uint32_t ticks_owed;            /* plant mode: due, not yet taken */
    bool act_owed;                  /* plant mode: a tick waits for its actuators */
    uint32_t virtual_us;
} inproc;

static void inproc_count(uint16_t *counter, uint32_t n)
{
    *counter = (uint16_t)(*counter > UINT16_MAX - n ? UINT16_MAX : *counter + n);
}

static uint32_t inproc_wall_us(void)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    int64_t us = (int64_t)(now.tv_sec - inproc.start.tv_sec) * 1000000 +
                 (now.tv_nsec - inproc.start.tv_nsec) / 1000;
    return (uint32_t)us; /* wraps at 2^32 like the AVR's */
}

/* ---- hal.h ------------------------------------------------------------------ */
void hal_init(void)
{
    clock_gettime(CLOCK_MONOTONIC, &inproc.start);
    posix_vbus_reset(&inproc.bus);
    host_outputs_init(&inproc.act, INPROC_SERVO_FIRST_FRAME_US);
    ring_init(&inproc.tx, inproc.tx_storage, sizeof inproc.tx_storage);
}

uint32_t hal_micros(void)
{
    return inproc.plant ? inproc.virtual_us : inproc_wall_us();
}

void hal_watchdog_kick(void)
{
}

void hal_idle(uint32_t timeout_us)
{
    (void)timeout_us; /* nothing to wait for: the host runs the box when it has input */
}

uint8_t hal_board_flags(void)
{
    return inproc.have_sample ? 0u : HAL_FLAG_SENSORS_PLACEHOLDER;
}

void hal_tick_start(uint32_t period_us)
{
    inproc.tick_period_us = period_us;
    inproc.tick_next_us = hal_micros() + period_us;
    inproc.ticks_owed = 0;
}

uint8_t hal_tick_take(void)
{
    if (inproc.plant) {
        const uint32_t n = inproc.ticks_owed > UINT8_MAX ? UINT8_MAX : inproc.ticks_owed;
        inproc.ticks_owed -= n;
        return (uint8_t)n;
    }
    if (inproc.tick_period_us == 0u) {
        return 0;
    }
    uint32_t n = 0;
    const uint32_t now = inproc_wall_us();
    while ((int32_t)(now - inproc.tick_next_us) >= 0 && n < INPROC_WALL_TICKS_MAX) {
        n++;
        inproc.tick_next_us += inproc.tick_period_us;
    }
    if ((int32_t)(now - inproc.tick_next_us) >= 0) {
        inproc.tick_next_us = now + inproc.tick_period_us; /* stalled: skip, do not race */
    }
    return (uint8_t)n;
}

void hal_tick_done(void)
{
    if (inproc.plant && inproc.act_owed && inproc.ticks_owed == 0u) {
        inproc.act_owed = false;
    }
}

int16_t hal_uart_read(void)
{
    if (inproc.in_pos >= inproc.in_len) {
        return -1;
    }
    return inproc.in[inproc.in_pos++];
}

/* The bytes hal_uart_read() would give, a run (at most 255) at a time. */
uint8_t hal_uart_rx_peek(const uint8_t **bytes)
{
    const uint32_t left = inproc.in_len - inproc.in_pos;
    *bytes = &inproc.in[inproc.in_pos];
    return left > UINT8_MAX ? UINT8_MAX : (uint8_t)left;
}

void hal_uart_rx_take(uint8_t n)
{
    const uint32_t left = inproc.in_len - inproc.in_pos;
    inproc.in_pos += n < left ? n : left;
}

bool hal_uart_rx_can_wait(uint16_t cycles)
{
    (void)cycles;
    return true; /* the host's queue holds whatever it sent */
}

bool hal_uart_stage(uint8_t byte)
{
    if (ring_stage(&inproc.tx, byte)) {
        return true;
    }
    inproc_count(&inproc.counters.tx_overruns, 1u);
    return false;
}

void hal_uart_commit(void)
{
    ring_commit(&inproc.tx);
    for (int16_t b = ring_get(&inproc.tx); b >= 0; b = ring_get(&inproc.tx)) {
        if (inproc.out_len < INPROC_OUT_MAX) {
            inproc.out[inproc.out_len++] = (uint8_t)b;
        } else {
            inproc_count(&inproc.counters.tx_overruns, 1u); /* the host did not read */
        }
    }
}

void hal_uart_discard(void)
{
    ring_discard(&inproc.tx);
}

uint16_t hal_uart_tx_free(void)
{
    return ring_free(&inproc.tx);
}

void hal_uart_get_counters(hal_uart_counters *out)
{
    if (out != NULL) {
        *out = inproc.counters;
    }
}

hal_status hal_twi_read_registers(const hal_twi_dev *dev, uint8_t reg, uint8_t *buf, uint8_t len)
{
    if (dev == NULL || buf == NULL || len == 0u || len > 32u || dev->address > 0x7Fu) {
        return HAL_ERR_ARG;
    }
    return posix_vbus_read(&inproc.bus, dev->address, reg, buf, len);
}

hal_status hal_twi_write_register(const hal_twi_dev *dev, uint8_t reg, uint8_t value)
{
    if (dev == NULL || dev->address > 0x7Fu) {
        return HAL_ERR_ARG;
    }
    return posix_vbus_write(&inproc.bus, dev->address, reg, value);
}

void hal_servo_write_us(uint8_t ch, uint16_t pulse_us)
{
    host_outputs_servo(&inproc.act, ch, pulse_us);
}

void hal_coil_write(uint8_t ch, int16_t duty_q15)
{
    host_outputs_coil(&inproc.act, ch, duty_q15);
}

/* ---- inproc.h ------------------------------------------------------------- */
int inproc_version(void)
{
    return INPROC_VERSION;
}

bool inproc_claim(void)
{
    static bool claimed; /* outside the HAL's state: inproc_start() keeps it */
    const bool first = !claimed;
    claimed = true;
    return first;
}

const char *inproc_app(void)
{
    return INPROC_APP_NAME;
}

void inproc_start(uint8_t terminator, bool pad, bool plant)
{
    memset(&inproc, 0, sizeof inproc);
    inproc.plant = plant;
    hal_init();
    app_init();
    app_set_terminator(terminator);
    app_set_padding(pad);
}

uint32_t inproc_write(const uint8_t *bytes, uint32_t n)
{
    if (inproc.in_pos == inproc.in_len) {
        inproc.in_pos = inproc.in_len = 0;
    } else if (inproc.in_pos > 0u && inproc.in_len + n > INPROC_IN_MAX) {
        memmove(inproc.in, inproc.in + inproc.in_pos, inproc.in_len - inproc.in_pos);
        inproc.in_len -= inproc.in_pos;
        inproc.in_pos = 0;
    }
    const uint32_t room = INPROC_IN_MAX - inproc.in_len;
    const uint32_t take = bytes == NULL ? 0u : (n < room ? n : room);
    if (take > 0u) {
        memcpy(inproc.in + inproc.in_len, bytes, take);
        inproc.in_len += take;
    }
    inproc.in_dropped += n - take;
    return take;
}

static void inproc_poll(void)
{
    inproc.polls++;
    app_poll();
}

/* Every queued byte served: each poll takes at least one. */
static void inproc_serve_input(void)
{
    for (uint32_t i = 0; i < INPROC_IN_MAX + INPROC_POLL_SLACK && inproc.in_pos < inproc.in_len;
         i++) {
        inproc_poll();
    }
}

void inproc_run(void)
{
    inproc_serve_input();
    if (!inproc.plant) {
        inproc_poll(); /* the wall clock's ticks due now */
    }
}

uint32_t inproc_read(uint8_t *out, uint32_t cap)
{
    if (out == NULL) {
        return 0;
    }
    const uint32_t n = inproc.out_len < cap ? inproc.out_len : cap;
    memcpy(out, inproc.out, n);
    memmove(inproc.out, inproc.out + n, inproc.out_len - n);
    inproc.out_len -= n;
    return n;
}

uint32_t inproc_exchange(const uint8_t *bytes, uint32_t n, uint8_t *out, uint32_t cap)
{
    (void)inproc_write(bytes, n);
    inproc_run();
    return inproc_read(out, cap);
}

static void inproc_show(const inproc_sample *sample)
{
    posix_sensor_sample s;
    memcpy(s.gyro_rad_s, sample->gyro_rad_s, sizeof s.gyro_rad_s);
    memcpy(s.accel_m_s2, sample->accel_m_s2, sizeof s.accel_m_s2);
    s.temp_c = sample->temp_c;
    posix_vbus_set_sample(&inproc.bus, &s);
    inproc.have_sample = true;
}

void inproc_set_sensors(const inproc_sample *sample)
{
    if (sample != NULL && !inproc.plant) {
        inproc_show(sample);
    }
}

bool inproc_tick(uint32_t t_us, const inproc_sample *sample, inproc_act *out)
{
    if (!inproc.plant || sample == NULL || out == NULL) {
        return false;
    }
    inproc_serve_input();
    inproc_show(sample);
    /* A tick back in time only changes the sample (as a TICK line). */
    if ((int32_t)(t_us - inproc.virtual_us) > 0) {
        while (inproc.tick_period_us != 0u && (int32_t)(t_us - inproc.tick_next_us) >= 0) {
            inproc.ticks_owed++;
            inproc.tick_next_us += inproc.tick_period_us;
        }
        inproc.virtual_us = t_us;
    }
    inproc.act_owed = true;
    const uint32_t bound = inproc.ticks_owed + INPROC_POLL_SLACK;
    for (uint32_t i = 0; i < bound && inproc.act_owed; i++) {
        inproc_poll();
    }
    out->t_us = inproc.virtual_us;
    memcpy(out->servo_us, host_outputs_pins(&inproc.act, inproc.virtual_us), sizeof out->servo_us);
    memcpy(out->coil_q15, inproc.act.coil_q15, sizeof out->coil_q15);
    return !inproc.act_owed;
}

void inproc_get_counters(inproc_counters *out)
{
    if (out == NULL) {
        return;
    }
    out->in_dropped = inproc.in_dropped;
    out->rx_overruns = inproc.counters.rx_overruns;
    out->rx_errors = inproc.counters.rx_errors;
    out->tx_overruns = inproc.counters.tx_overruns;
    out->polls = inproc.polls;
}

/* ---- the law without the text (inproc_law_step) ---------------------------- */

/* Powers of ten, exact in uint64 and (to 10^22) in double. */
static const uint64_t inproc_pow10_u64[20] = {
    1u, 10u, 100u, 1000u, 10000u, 100000u, 1000000u, 10000000u, 100000000u, 1000000000u,
    10000000000u, 100000000000u, 1000000000000u, 10000000000000u, 100000000000000u,
    1000000000000000u, 10000000000000000u, 100000000000000000u, 1000000000000000000u,
    10000000000000000000u};

#define INPROC_G15_MIN 1e14   /* 15 significant digits: N in [10^14, 10^15) */
#define INPROC_G15_END 1e15

/* printf's "%.15g" of x without printf, for 1e-5 <= |x| < 1e15 (false
 * outside, or when the decimal exponent cannot be settled): the 15-digit
 * decimal of x's exact binary value rounded half to even, as glibc and
 * Python round, by integer arithmetic; then %g's layout. */
static bool inproc_g15_fast(double x, char *out)
{
    const double a = fabs(x);
    if (!(a >= 1e-5 && a < INPROC_G15_END)) {
        return false;
    }
    int e2 = 0; /* frexp's type */
    const double fr = frexp(a, &e2);
    const uint64_t m = (uint64_t)ldexp(fr, 53);    /* a = m 2^(e2 - 53), exactly */
    const int32_t shift = 53 - (int32_t)e2;        /* 3 .. 69 in this range */
    int32_t e10 = (int32_t)floor(log10(a));
    uint64_t n = 0;
    bool found = false;
    for (uint8_t tries = 0; tries < 3u && !found; tries++) {
        const int32_t k = 14 - e10;
        if (k < 0 || k > 19) {
            return false;
        }
        const unsigned __int128 p = (unsigned __int128)m * inproc_pow10_u64[k];
        const unsigned __int128 q = p >> shift;
        const unsigned __int128 r = p - (q << shift);
        const unsigned __int128 half = (unsigned __int128)1 << (shift - 1);
        n = (uint64_t)q;
        if (r > half || (r == half && (n & 1u) != 0u)) {
            n++;
        }
        if ((double)n < INPROC_G15_MIN) {
            e10--;
        } else if (!((double)n < INPROC_G15_END)) {
            e10++;
        } else {
            found = true;
        }
    }
    if (!found || e10 < -5 || e10 > 14) {
        return false;
    }
    char digits[15];
    for (int8_t i = 14; i >= 0; i--) {
        digits[i] = (char)('0' + n % 10u);
        n /= 10u;
    }
    int8_t last = 14; /* trailing zeros dropped, as %g does */
    while (last > 0 && digits[last] == '0') {
        last--;
    }
    uint8_t len = 0;
    if (x < 0.0) {
        out[len++] = '-';
    }
    if (e10 >= -4) { /* fixed notation */
        if (e10 >= 0) {
            for (int8_t i = 0; i <= e10; i++) {
                out[len++] = digits[i];
            }
            if (last > e10) {
                out[len++] = '.';
                for (int8_t i = (int8_t)(e10 + 1); i <= last; i++) {
                    out[len++] = digits[i];
                }
            }
        } else {
            out[len++] = '0';
            out[len++] = '.';
            for (int8_t i = -1; i > e10; i--) {
                out[len++] = '0';
            }
            for (int8_t i = 0; i <= last; i++) {
                out[len++] = digits[i];
            }
        }
    } else { /* e10 == -5: d.ddde-05 */
        out[len++] = digits[0];
        if (last > 0) {
            out[len++] = '.';
            for (int8_t i = 1; i <= last; i++) {
                out[len++] = digits[i];
            }
        }
        memcpy(out + len, "e-05", 4);
        len = (uint8_t)(len + 4u);
    }
    out[len] = '\0';
    return true;
}

/* x as the host writes a DATA field: protocol.format_number's 15
 * significant digits (the same digits and exponent: its other spellings,
 * ".5" for "0.5", Moon2.0's exponents, give the firmware's parser the same
 * number), zero (also -0) as "0". False for NaN and infinities. */
static bool inproc_field_text(double x, char *text, size_t cap)
{
    if (!(x == x) || x > 1.7976931348623157e308 || x < -1.7976931348623157e308 || cap < 32u) {
        return false;
    }
    if (x == 0.0) {
        text[0] = '0';
        text[1] = '\0';
    } else if (!inproc_g15_fast(x, text)) {
        (void)snprintf(text, cap, "%.15g", x);
    }
    return true;
}

/* The float32 the firmware's parser makes of field x's text. */
static bool inproc_field(double x, float *out)
{
    char text[40];
    return inproc_field_text(x, text, sizeof text) && proto_parse_float(text, out);
}

/* A reply number's text as the host reads it (Python's float(), strtod:
 * correctly rounded). proto_format_float writes [-]digits[.digits]: with
 * at most 15 digits the value is digits / 10^decimals, one correctly
 * rounded division of two exact doubles, the same number; anything else
 * goes to strtod. */
static double inproc_text_value(const char *text)
{
    static const double pow10_d[16] = {1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7,
                                       1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15};
    const char *c = text;
    const bool negative = *c == '-';
    if (negative) {
        c++;
    }
    uint64_t d = 0;
    uint8_t digits = 0, decimals = 0;
    bool dot = false;
    for (uint8_t i = 0; *c != '\0'; c++, i++) {
        if (i >= PROTO_FLOAT_TEXT_MAX) {
            return strtod(text, NULL);
        }
        if (*c == '.' && !dot) {
            dot = true;
            continue;
        }
        if (*c < '0' || *c > '9' || digits >= 15u) {
            return strtod(text, NULL);
        }
        d = d * 10u + (uint64_t)(*c - '0');
        digits++;
        if (dot) {
            decimals++;
        }
    }
    if (digits == 0u) {
        return strtod(text, NULL);
    }
    const double v = (double)d / pow10_d[decimals];
    return negative ? -v : v;
}

/* v as CTRL carries it (proto_format_float) and the host reads it back. */
static double inproc_reply_value(float v)
{
    char text[PROTO_FLOAT_TEXT_MAX];
    proto_format_float(text, v);
    return inproc_text_value(text);
}

bool inproc_field_format(double x, char *out, uint32_t cap)
{
    return out != NULL && inproc_field_text(x, out, cap);
}

double inproc_reply_number(float v)
{
    return inproc_reply_value(v);
}

uint32_t inproc_law_fields(void)
{
    return law_data_fields();
}

uint32_t inproc_law_tick_us(void)
{
    return law_tick_period_us();
}

bool inproc_parse_number(const char *text, float *out)
{
    return text != NULL && out != NULL && proto_parse_float(text, out);
}

bool inproc_law_step(const double *data, double *ctrl)
{
    if (data == NULL || ctrl == NULL) {
        return false;
    }
    float f[PROTO_DATA_FIELDS];
    memset(f, 0, sizeof f);
    const uint32_t mask = law_data_fields() | PROTO_FIELD(PROTO_DATA_T);
    for (uint8_t i = 0; i < PROTO_DATA_FIELDS; i++) {
        if ((mask & PROTO_FIELD(i)) != 0u && !inproc_field(data[i], &f[i])) {
            return false;
        }
    }
    law_ctrl c;
    app_law_step(f, &c);
    ctrl[0] = (double)c.st;
    ctrl[1] = (double)c.nt;
    ctrl[2] = inproc_reply_value(c.rt);
    for (uint8_t i = 0; i < 3u; i++) {
        ctrl[3u + i] = inproc_reply_value(c.dir[i]);
    }
    return true;
}

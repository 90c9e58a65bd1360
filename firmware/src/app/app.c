/* app.c: the black box's shell around its control law (control/law.h).
 *
 * Bytes from the UART go to the streaming parser, a run at a time. As soon
 * as a DATA block's last field that the law needs (law_last_data_field())
 * has arrived, the reply is computed and staged in the TX ring (in two
 * parts, each when the RX ring can wait for it); the block's terminator
 * then only has to commit it, so the answer leaves within a few hundred
 * cycles of the terminator. A block that turns out malformed discards the
 * staged reply; one that arrives while the board is far behind is skipped. A law with an inner loop gets its IMU sample and law_tick() on the
 * HAL's timer tick, between bytes; a law without one (the guidance) has the
 * sensors read after each reply, off the critical path.
 */
#include "app/app.h"

#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "board.h"
#include "control/law.h"
#include "drivers/itg3200.h"
#include "drivers/lis331hh.h"
#include "hal/hal.h"
#include "proto/proto.h"

/* The satellite's additions (docs/control.md), 0 elsewhere: the HMC5883L
 * read when the law asks (law_mag_due), and DATA's T converted to a float
 * from its text (data[PROTO_DATA_T]) for a law that needs the time. */
#ifndef APP_WITH_MAG
#define APP_WITH_MAG 0
#endif
#ifndef APP_WITH_DATA_TIME
#define APP_WITH_DATA_TIME 0
#endif
#if APP_WITH_MAG
#include "drivers/hmc5883l.h"
#endif
#if APP_WITH_DATA_TIME
#include "proto/proto_num.h"
#endif

/* Blocks an application can compile out to make room (docs/control.md). */
#ifndef APP_WITH_DIAG
#define APP_WITH_DIAG 1
#endif
#ifndef APP_WITH_ACTS
#define APP_WITH_ACTS 1
#endif
#ifndef APP_WITH_COILS
#define APP_WITH_COILS 1   /* 0: the coils are never driven (the HAL leaves them off) */
#endif
#ifndef APP_WITH_PAD
#define APP_WITH_PAD 1     /* 0: no 512-byte padding (app_set_padding is ignored) */
#endif
#ifndef APP_WITH_EARLY_REPLY
#define APP_WITH_EARLY_REPLY 1 /* 0: the reply is worked out at the terminator */
#endif
#ifndef APP_PAD_TO_512
#define APP_PAD_TO_512 0   /* default: no padding (app_set_padding changes it) */
#endif
#define APP_BYTES_PER_POLL 64u
#define APP_IDLE_US 20000u
#define APP_TX_WAIT_US 20000u      /* longest wait for room for one byte */
#define APP_TX_WAIT_TRIES 20000u
#define APP_SENSOR_PROBE_STEPS 64u /* retry absent sensors every so many reads */
#define APP_TICKS_PER_POLL 8u      /* inner-loop ticks run before the UART is served again */
/* 1: a tick found due while bytes wait that the RX ring could not hold
 * with what arrives during the tick (APP_TICK_CYCLES: its two TWI reads
 * and the law, about 22,000 cycles on the 328P) is held while the parser
 * drains the ring, at most APP_TICK_HOLD_US after the loop first saw it
 * (or after the tick before it), and a DATA's terminator runs the ticks
 * held for it before the reply (nothing arrives until the reply), or after
 * it when the ring could wait for them and law_accept; a block given up
 * (the busy skip) holds nothing. 0: a tick runs as soon as the
 * loop sees it. Above 250000 baud a tick met while the ring was half full
 * overran it (docs/protocol.md, "Line rate"). */
#ifndef APP_WITH_TICK_HOLD
#define APP_WITH_TICK_HOLD 0
#endif
#ifndef APP_TICK_CYCLES
#define APP_TICK_CYCLES 24000u
#endif
#ifndef APP_TICK_HOLD_US
#define APP_TICK_HOLD_US 1000u
#endif
/* CPU cycles to work out and stage a reply on the 328P at 16 MHz
 * (bench/bench_cycles.py: guidance 17.5k, CTRL writer 12.8k, rounded up),
 * in two parts: the law, then the CTRL staged. Each is done at the end of
 * the first field from law_last_data_field() on where the RX ring can hold
 * what arrives meanwhile (at 500000 baud the law at the law's last field,
 * the CTRL a few fields later, once the ring has drained). What is not done
 * by the terminator is done then: the CTRL is then sent as it is formatted,
 * later, but no block is lost. */
#define APP_LAW_CYCLES 20000u
#define APP_LAW_REST_CYCLES 9000u  /* law_compute after law_prepare: 8.1k */
/* 1: the law has a part it works out early (law_prepare, at the end of
 * field law_prepare_field(): the guidance's position geometry), when the RX
 * ring can wait APP_PREPARE_CYCLES for it; law_compute then does the rest.
 * The cycles are the 328P's (bench/bench_cycles.py), rounded up. */
#ifndef APP_WITH_LAW_PREPARE
#define APP_WITH_LAW_PREPARE 0
#endif
#ifndef APP_PREPARE_CYCLES
#define APP_PREPARE_CYCLES 10000u  /* the guidance's law_prepare: 7.5k (the launcher's: mk/firmware.mk) */
#endif
/* 1: law_prepare is law_accept's part, not law_compute's (the launcher's
 * reference from the position): it is tried once the reply is staged, and
 * at the terminator law_accept goes before the reply when the RX ring could
 * not wait for it (APP_ACCEPT_CYCLES, APP_ACCEPT_REST_CYCLES once prepared),
 * so that the next DATA, which the simulator sends once the reply is in,
 * finds the board free (docs/protocol.md, "Line rate"). Needs
 * APP_WITH_LAW_PREPARE and APP_WITH_SPLIT_REPLY. */
#ifndef APP_WITH_ACCEPT_PREPARE
#define APP_WITH_ACCEPT_PREPARE 0
#endif
/* Below this baud law_accept fits after the reply whole (the ring holds
 * what arrives meanwhile) and law_prepare is not called early: there it
 * would only delay the ticks it meets (1.6 ms on the launcher), and with
 * them move the closed loop against SIL's (docs/control.md). */
#ifndef APP_ACCEPT_PREPARE_BAUD
#define APP_ACCEPT_PREPARE_BAUD 400000UL
#endif
#define APP_ACCEPT_PREPARE_EARLY (APP_WITH_ACCEPT_PREPARE && BOARD_BAUD >= APP_ACCEPT_PREPARE_BAUD)
/* law_accept's cycles on the 328P, whole and after law_prepare (the
 * launcher on the pad: 35.6k and 9.7k, bench_hil's trace; rounded up). */
#ifndef APP_ACCEPT_CYCLES
#define APP_ACCEPT_CYCLES 40000u
#endif
#ifndef APP_ACCEPT_REST_CYCLES
#define APP_ACCEPT_REST_CYCLES 12000u
#endif
#define APP_WRITE_CYCLES 15000u
/* 0: the reply in one part, as before the line-rate work: law and CTRL at
 * the law's last field when the ring can wait APP_REPLY_CYCLES for both,
 * else at the terminator (the launcher's images and the 168's). */
#ifndef APP_WITH_FAST_SEND
#define APP_WITH_FAST_SEND 1
#endif
#ifndef APP_WITH_SPLIT_REPLY
#define APP_WITH_SPLIT_REPLY 1
#endif
#define APP_REPLY_CYCLES 33000u
/* A DATA whose time stamp ends while the RX ring could not wait this long
 * (at 1000000 baud: 107 bytes or more waiting) finds the board too far
 * behind to parse it at the line rate, let alone answer it: it is skipped
 * (proto_skip_block), which costs about half of parsing it, so that the next
 * one starts with the ring drained. Without this, a line faster than the
 * board overruns the ring in every block and none is answered. */
/* 1: bytes to the parser a run at a time (hal_uart_rx_peek, proto_feed_run);
 * 0: one at a time (hal_uart_read, proto_feed), the smaller image. */
#ifndef APP_WITH_RUNS
#define APP_WITH_RUNS 1
#endif
#ifndef APP_WITH_BUSY_SKIP
#define APP_WITH_BUSY_SKIP 1
#endif
#define APP_BEHIND_CYCLES 2000u
#if APP_WITH_ACCEPT_PREPARE && !(APP_WITH_LAW_PREPARE && APP_WITH_SPLIT_REPLY)
#error "APP_WITH_ACCEPT_PREPARE needs APP_WITH_LAW_PREPARE and APP_WITH_SPLIT_REPLY"
#endif
#if APP_WITH_BUSY_SKIP && !PROTO_WITH_SKIP
#error "APP_WITH_BUSY_SKIP needs proto_skip_block (PROTO_WITH_SKIP)"
#endif
/* The guidance's sensor read after a reply (two TWI reads, about 10,000
 * cycles) and as much again for the parser to catch up with the next DATA
 * that arrives meanwhile: at 1000000 baud the read is left to DIAG, which
 * reads afresh anyway (it cost every other DATA there). */
#define APP_SENSOR_CYCLES 20000u

enum {
    APP_SENSOR_GYRO_FAILED = 0x01u,
    APP_SENSOR_ACCEL_FAILED = 0x02u,
    APP_SENSOR_PLACEHOLDER = 0x04u,
};

typedef struct {
    bool active;                    /* set by ACTS, cleared by INIT */
    uint16_t valve_us[BOARD_SERVO_COUNT];
    int16_t coil_q15[BOARD_COIL_COUNT];
} app_actuators;

/* The reply worked out while its DATA block was still arriving. */
typedef struct {
    bool staged;                    /* its bytes wait uncommitted in the TX ring */
    bool computed;
#if APP_WITH_LAW_PREPARE
    bool prepared;                  /* law_prepare ran for this block */
#endif
#if APP_WITH_SPLIT_REPLY
    bool unstageable;               /* the TX ring had no room for it: sent at the end */
#endif
    law_ctrl ctrl;
} app_reply;

typedef struct {
    proto_parser parser;
    app_reply reply;
    uint8_t terminator;
    bool pad_to_512;
    uint16_t reply_len;             /* bytes of the CTRL being written */
    uint16_t held_commands;
#if APP_WITH_DIAG
    uint16_t inits;                 /* INITs accepted since reset, for DIAG */
#endif
    uint16_t twi_errors;
    itg3200 gyro;
    lis331hh accel;
#if APP_WITH_MAG
    hmc5883l mag;
#endif
#if APP_WITH_DIAG
    itg3200_sample gyro_sample;     /* the last samples, for DIAG */
    lis331hh_sample accel_sample;
#endif
    uint8_t steps_since_probe;
#if APP_WITH_TICK_HOLD
    uint8_t ticks_held;             /* due, not run yet */
    bool skipping;                  /* the block being read was given up: ticks need not wait */
    uint32_t ticks_held_since;      /* hal_micros() when the first was seen */
#endif
#if APP_WITH_ACTS
    app_actuators actuators;
#endif
} app_state;

static app_state s_app;

/* A counter only DIAG reports: nothing to keep without it. */
#define APP_COUNT(counter) \
    do { \
        if (APP_WITH_DIAG) { \
            (counter)++; \
        } \
    } while (0)

/* ---- UART sinks --------------------------------------------------------- */

/* Stages without waiting: the reply is built while the request arrives. */
static bool sink_stage(void *ctx, uint8_t byte)
{
    (void)ctx;
    if (hal_uart_tx_free() == 0 || !hal_uart_stage(byte)) {
        return false;
    }
    s_app.reply_len++;
    return true;
}

/* Sends at once, waiting (bounded) for room: for replies known valid. */
static bool sink_send(void *ctx, uint8_t byte)
{
    (void)ctx;
    /* Bounded twice: by the clock, and by a count in case time stands still.
     * APP_WITH_FAST_SEND reads the clock only once there is a wait: it costs
     * tens of cycles a byte, and a reply written at the terminator races the
     * line (at 1000000 baud). */
    uint32_t start = APP_WITH_FAST_SEND ? 0u : hal_micros();
    for (uint16_t tries = 0; hal_uart_tx_free() == 0; tries++) {
        if (APP_WITH_FAST_SEND && tries == 0u) {
            start = hal_micros();
        } else if (hal_micros() - start > APP_TX_WAIT_US || tries >= APP_TX_WAIT_TRIES) {
            return false;
        }
        hal_idle(100);
    }
    if (!hal_uart_stage(byte)) {
        return false;
    }
    hal_uart_commit();
    s_app.reply_len++;
    return true;
}

/* ---- sensors and actuators -------------------------------------------- */

static void app_probe_sensors(void)
{
    if (!s_app.gyro.ready && itg3200_init(&s_app.gyro, BOARD_ITG3200_ADDR) != HAL_OK) {
        APP_COUNT(s_app.twi_errors);
    }
    if (!s_app.accel.ready &&
        lis331hh_init(&s_app.accel, BOARD_LIS331HH_ADDR, LIS331HH_FS_6G) != HAL_OK) {
        APP_COUNT(s_app.twi_errors);
    }
#if APP_WITH_MAG
    if (!s_app.mag.ready) {
        (void)hmc5883l_init(&s_app.mag, BOARD_HMC5883L_ADDR); /* optional: no error counted */
    }
#endif
    s_app.steps_since_probe = 0;
}

/* True when both sensors gave a fresh sample. */
static bool app_read_sensors(itg3200_sample *gyro_sample, lis331hh_sample *accel_sample)
{
    if ((!s_app.gyro.ready || !s_app.accel.ready) &&
        ++s_app.steps_since_probe >= APP_SENSOR_PROBE_STEPS) {
        app_probe_sensors();
    }
    bool fresh = s_app.gyro.ready && s_app.accel.ready;
    if (s_app.gyro.ready && itg3200_read(&s_app.gyro, gyro_sample) != HAL_OK) {
        APP_COUNT(s_app.twi_errors);
        fresh = false;
    }
    if (s_app.accel.ready && lis331hh_read(&s_app.accel, accel_sample) != HAL_OK) {
        APP_COUNT(s_app.twi_errors);
        fresh = false;
    }
    return fresh;
}

#if APP_WITH_DIAG
static uint8_t app_sensor_status(void)
{
    uint8_t status = 0;
    if (!s_app.gyro.ready) {
        status |= APP_SENSOR_GYRO_FAILED;
    }
    if (!s_app.accel.ready) {
        status |= APP_SENSOR_ACCEL_FAILED;
    }
    if (hal_board_flags() & HAL_FLAG_SENSORS_PLACEHOLDER) {
        status |= APP_SENSOR_PLACEHOLDER;
    }
    return status;
}
#endif

/* The law's commands, or ACTS' while a host drives the actuators itself. */
static void app_write_actuators(void)
{
    law_actuators out;
    law_outputs(&out);
#if APP_WITH_ACTS
    if (s_app.actuators.active) {
        memcpy(out.valve_us, s_app.actuators.valve_us, sizeof out.valve_us);
        memcpy(out.coil_q15, s_app.actuators.coil_q15, sizeof out.coil_q15);
    }
#endif
    for (uint8_t i = 0; i < BOARD_SERVO_COUNT; i++) {
        hal_servo_write_us(i, out.valve_us[i]);
    }
#if APP_WITH_COILS
    for (uint8_t i = 0; i < BOARD_COIL_COUNT; i++) {
        hal_coil_write(i, out.coil_q15[i]);
    }
#endif
}

#if APP_WITH_ACTS
static float clamp_or(float v, float lo, float hi, float fallback)
{
    if (!(v == v)) {
        return fallback;
    }
    return v < lo ? lo : (v > hi ? hi : v);
}
#endif

/* One inner-loop step: the IMU, the law, the actuators. */
LAW_NOINLINE static void app_on_tick(void)
{
    law_imu_sample imu;
    itg3200_sample *g;
    lis331hh_sample *a;
#if APP_WITH_DIAG
    g = &s_app.gyro_sample;
    a = &s_app.accel_sample;
#else
    itg3200_sample gyro;
    lis331hh_sample accel;
    memset(&gyro, 0, sizeof gyro);
    memset(&accel, 0, sizeof accel);
    g = &gyro;
    a = &accel;
#endif
    imu.valid = app_read_sensors(g, a);
    memcpy(imu.rate_rad_s, g->rate_rad_s, sizeof imu.rate_rad_s);
    memcpy(imu.accel_m_s2, a->accel_m_s2, sizeof imu.accel_m_s2);
#if APP_WITH_MAG
    if (law_mag_due()) {
        hmc5883l_sample ms;
        law_mag_sample mag;
        memset(&ms, 0, sizeof ms);
        mag.valid = hmc5883l_read(&s_app.mag, &ms) == HAL_OK;
        memcpy(mag.field_T, ms.field_T, sizeof mag.field_T);
        law_mag(&mag);
    }
#endif
    law_tick(&imu, (float)law_tick_period_us() * 1e-6f);
    app_write_actuators();
}

/* ---- blocks ------------------------------------------------------------- */

#if APP_WITH_DATA_TIME
/* DATA's T from its text (at most PROTO_TT_MAX characters), NaN when it is
 * not a plain number. */
static void app_data_time(void)
{
    proto_num n;
    proto_num_reset(&n);
    float t = NAN;
    bool ok = true;
    for (const char *c = s_app.parser.msg.data.tt; ok && *c != '\0'; c++) {
        ok = proto_num_feed(&n, (uint8_t)*c);
    }
    if (!ok || !proto_num_finish(&n, &t)) {
        t = NAN;
    }
    s_app.parser.msg.data.f[PROTO_DATA_T] = t;
}
#endif

static void app_compute_reply(void)
{
#if APP_WITH_DATA_TIME
    app_data_time();
#endif
    law_compute(s_app.parser.msg.data.f, &s_app.reply.ctrl);
    s_app.reply.computed = true;
}

static bool app_write_ctrl(proto_sink sink)
{
    const law_ctrl *c = &s_app.reply.ctrl;
    s_app.reply_len = 0;
    return proto_write_ctrl(sink, NULL, s_app.parser.msg.data.tt, c->st, c->nt, c->rt,
                            c->dir[0], c->dir[1], c->dir[2], s_app.terminator, false);
}

/* The shell acts on the end of DATA's T (field 0), of the law's prepare
 * field and of the fields from the law's last on: the others need not come
 * back as events. */
static void app_quiet_fields(void)
{
    if (APP_WITH_RUNS) {
        uint8_t loud = law_last_data_field();
#if APP_WITH_LAW_PREPARE
        if (law_prepare_field() < loud) {
            loud = law_prepare_field();
        }
#endif
        proto_set_quiet_fields(&s_app.parser, 1u, (uint8_t)(loud - 1u));
    }
}

/* A DATA field from the law's last on has ended: work the reply out and
 * stage it, each part when the RX ring can wait for it. */
static void app_early_reply(void)
{
    app_reply *r = &s_app.reply;
    if (!APP_WITH_SPLIT_REPLY) {
        if (s_app.parser.field_done == law_last_data_field() &&
            hal_uart_rx_can_wait(APP_REPLY_CYCLES)) {
            app_compute_reply();
            r->staged = app_write_ctrl(sink_stage);
            if (!r->staged) {
                hal_uart_discard(); /* no room yet: written when the block ends */
            }
        }
        return;
    }
#if APP_WITH_SPLIT_REPLY
    if (!r->computed) {
#if APP_WITH_LAW_PREPARE
        const uint16_t law_cycles =
            r->prepared && !APP_WITH_ACCEPT_PREPARE ? APP_LAW_REST_CYCLES : APP_LAW_CYCLES;
#else
        const uint16_t law_cycles = APP_LAW_CYCLES;
#endif
        if (!hal_uart_rx_can_wait(law_cycles)) {
            return;
        }
        app_compute_reply();
    }
    if (!r->staged && !r->unstageable && hal_uart_rx_can_wait(APP_WRITE_CYCLES)) {
        r->staged = app_write_ctrl(sink_stage);
        if (!r->staged) {
            hal_uart_discard(); /* no room: written when the block ends */
            r->unstageable = true;
        }
    }
#endif
}

/* Fills the block to 512 bytes with 'A' after its terminator, as the
 * thesis' first firmware did (Moon2.0 reads 512-byte blocks). */
static void app_pad_reply(void)
{
    if (!APP_WITH_PAD) {
        return;
    }
    for (uint16_t n = s_app.reply_len; s_app.pad_to_512 && n < PROTO_BLOCK_MAX; n++) {
        if (!sink_send(NULL, 'A')) {
            break;
        }
    }
}

static void app_run_ticks(bool now);

/* law_accept with the DATA and the reply worked out for it. */
static void app_accept(void)
{
    app_reply *r = &s_app.reply;
    law_accept(s_app.parser.msg.data.f, &r->ctrl);
    if (r->ctrl.held) {
        APP_COUNT(s_app.held_commands);
    }
    app_write_actuators();
}

static void app_on_data(void)
{
    app_reply *r = &s_app.reply;
#if APP_WITH_ACCEPT_PREPARE
    const uint32_t accept_cycles = r->prepared ? APP_ACCEPT_REST_CYCLES : APP_ACCEPT_CYCLES;
#else
    const uint32_t accept_cycles = 0u;
#endif
#if APP_WITH_TICK_HOLD
    /* The ticks held for the block, and law_accept, go after the reply
     * when the ring could wait for them all (the next DATA comes once the
     * reply is in); else the ticks go before it, when nothing arrives. */
    const uint32_t after = (uint32_t)s_app.ticks_held * APP_TICK_CYCLES + accept_cycles;
    const bool all_after = after <= UINT16_MAX && hal_uart_rx_can_wait((uint16_t)after);
    if (!all_after) {
        app_run_ticks(true);
    }
#else
    const bool all_after = true;
#endif
#if APP_WITH_ACCEPT_PREPARE
    /* law_accept after the reply overlaps the next DATA by what the reply's
     * line time does not cover: when the ring could not wait for it, it
     * goes first and the reply after it, later, so that the next block
     * finds the board free (docs/protocol.md, "Line rate") */
    const bool accept_first = !all_after && !hal_uart_rx_can_wait((uint16_t)accept_cycles);
    if (accept_first) {
        if (!r->computed) {
            app_compute_reply();
        }
        app_accept();
    }
#else
    (void)accept_cycles;
    const bool accept_first = false;
#endif
    if (APP_WITH_EARLY_REPLY && r->staged) {
        hal_uart_commit();
    } else {
        if (!r->computed) {
            app_compute_reply();
        }
        (void)app_write_ctrl(sink_send);
    }
    app_pad_reply();
#if APP_WITH_TICK_HOLD
    if (all_after) {
        app_run_ticks(true);
    }
#else
    (void)all_after;
#endif
    if (!accept_first) {
        app_accept();
    }
#if APP_WITH_DIAG
    if (law_tick_period_us() == 0u && hal_uart_rx_can_wait(APP_SENSOR_CYCLES)) {
        /* no inner loop: keep DIAG's view fresh (DIAG reads afresh anyway) */
        (void)app_read_sensors(&s_app.gyro_sample, &s_app.accel_sample);
    }
#endif
}

static void app_on_init(void)
{
    law_on_init(&s_app.parser.msg.init);
#if APP_WITH_DIAG
    s_app.inits++;
#endif
#if APP_WITH_ACTS
    s_app.actuators.active = false;
#endif
    app_write_actuators();
    app_probe_sensors();
}

#if APP_WITH_DIAG
/* DIAG's whole-number fields, in their order (docs/protocol.md). */
enum {
    DIAG_VERSION = 0, DIAG_BLOCKS_OK, DIAG_DROPPED, DIAG_DROPPED_BY_REASON,
    DIAG_UART = DIAG_DROPPED_BY_REASON + PROTO_ERR_COUNT - 1, DIAG_TWI_ERRORS = DIAG_UART + 3,
    DIAG_SENSOR_STATUS, DIAG_HELD, DIAG_INITS, DIAG_COUNTS
};

LAW_NOINLINE static void app_on_diag(void)
{
    app_probe_sensors();
    (void)app_read_sensors(&s_app.gyro_sample, &s_app.accel_sample);
    const proto_counters *c = &s_app.parser.counters;
    hal_uart_counters u;
    hal_uart_get_counters(&u);
    uint16_t counts[DIAG_COUNTS];
    counts[DIAG_VERSION] = 2u;
    counts[DIAG_BLOCKS_OK] = c->blocks_ok;
    counts[DIAG_DROPPED] = 0;
    for (uint8_t i = 1; i < PROTO_ERR_COUNT; i++) {
        counts[DIAG_DROPPED] = (uint16_t)(counts[DIAG_DROPPED] + c->dropped[i]);
        counts[DIAG_DROPPED_BY_REASON + i - 1] = c->dropped[i];
    }
    counts[DIAG_UART] = u.rx_overruns;
    counts[DIAG_UART + 1] = u.rx_errors;
    counts[DIAG_UART + 2] = u.tx_overruns;
    counts[DIAG_TWI_ERRORS] = s_app.twi_errors;
    counts[DIAG_SENSOR_STATUS] = app_sensor_status();
    counts[DIAG_HELD] = s_app.held_commands;
    counts[DIAG_INITS] = s_app.inits;
    float values[7];
    values[0] = s_app.gyro_sample.temperature_c;
    memcpy(&values[1], s_app.gyro_sample.rate_rad_s, sizeof s_app.gyro_sample.rate_rad_s);
    memcpy(&values[4], s_app.accel_sample.accel_m_s2, sizeof s_app.accel_sample.accel_m_s2);
    (void)proto_write_fields(sink_send, NULL, "DIAG", counts, DIAG_COUNTS, values, 7,
                             s_app.terminator);
}
#endif

#if APP_WITH_ACTS
LAW_NOINLINE static void app_on_acts(void)
{
    const float *a = s_app.parser.msg.acts;
    app_actuators *act = &s_app.actuators;
    float duty[BOARD_COIL_COUNT];
    for (uint8_t i = 0; i < BOARD_SERVO_COUNT; i++) {
        act->valve_us[i] = (uint16_t)(clamp_or(a[i], (float)BOARD_SERVO_MIN_US,
                                               (float)BOARD_SERVO_MAX_US,
                                               (float)BOARD_SERVO_NEUTRAL_US) + 0.5f);
    }
    for (uint8_t i = 0; i < BOARD_COIL_COUNT; i++) {
        /* duty -1..1 in per-32767 steps */
        float d = clamp_or(a[BOARD_SERVO_COUNT + i], -1.0f, 1.0f, 0.0f) * 32767.0f;
        act->coil_q15[i] = (int16_t)(d + (d < 0.0f ? -0.5f : 0.5f));
        duty[i] = (float)act->coil_q15[i] / 32767.0f;
    }
    act->active = true;
    app_write_actuators();
    (void)proto_write_fields(sink_send, NULL, "ACTS", act->valve_us, BOARD_SERVO_COUNT, duty,
                             BOARD_COIL_COUNT, s_app.terminator);
}
#endif

static void app_on_block(proto_block block)
{
    switch (block) {
    case PROTO_BLOCK_DATA: app_on_data(); break;
    case PROTO_BLOCK_INIT: app_on_init(); break;
#if APP_WITH_DIAG
    case PROTO_BLOCK_DIAG: app_on_diag(); break;
#endif
#if APP_WITH_ACTS
    case PROTO_BLOCK_ACTS: app_on_acts(); break;
#endif
    default: break; /* a CTRL is another black box's answer: nothing to do */
    }
}

/* The law's part it works out early (law_prepare), at the first field from
 * its prepare field on where the RX ring can wait for it. */
static void app_prepare(void)
{
#if APP_WITH_LAW_PREPARE
    app_reply *r = &s_app.reply;
    if (s_app.parser.field_done >= law_prepare_field() && !r->prepared &&
        (APP_WITH_ACCEPT_PREPARE || !r->computed) && hal_uart_rx_can_wait(APP_PREPARE_CYCLES)) {
        law_prepare(s_app.parser.msg.data.f);
        r->prepared = true;
    }
#endif
}

/* Once the reply is staged nothing is left to do before the terminator:
 * the block's other fields need not come back as events (app_quiet_fields
 * puts them back at the next DATA's T). Not with held ticks: there the
 * runs then grew to 64 bytes, whose ring slots are handed back only when
 * a run ends, and the launcher lost 1 of 50 DATA at 400000 baud. */
static void app_quiet_when_done(void)
{
#if APP_WITH_RUNS && APP_WITH_SPLIT_REPLY && !APP_WITH_TICK_HOLD
    if (!s_app.reply.staged) {
        return;
    }
    proto_set_quiet_fields(&s_app.parser, 1u, PROTO_DATA_FIELDS - 1u);
#endif
}

static void app_handle_event(proto_event event)
{
    switch (event) {
    case PROTO_EV_FIELD:
        if (s_app.parser.block == PROTO_BLOCK_DATA) {
            if (s_app.parser.field_done == 0) {
                app_quiet_fields();
                s_app.reply.staged = false;
                s_app.reply.computed = false;
#if APP_WITH_LAW_PREPARE
                s_app.reply.prepared = false;
#endif
#if APP_WITH_SPLIT_REPLY
                s_app.reply.unstageable = false;
#endif
#if APP_WITH_TICK_HOLD
                s_app.skipping = false;
#endif
#if APP_WITH_BUSY_SKIP
                if (!hal_uart_rx_can_wait(APP_BEHIND_CYCLES)) {
                    proto_skip_block(&s_app.parser);
#if APP_WITH_TICK_HOLD
                    s_app.skipping = true;
#endif
                }
#endif
            } else {
                if (!APP_WITH_ACCEPT_PREPARE) {
                    app_prepare();
                }
                if (APP_WITH_EARLY_REPLY && s_app.parser.field_done >= law_last_data_field()) {
                    app_early_reply();
                }
#if APP_ACCEPT_PREPARE_EARLY
                if (s_app.reply.staged || s_app.reply.unstageable) {
                    app_prepare(); /* law_accept's part, once the reply is ready */
                }
#endif
                app_quiet_when_done();
            }
        }
        break;
    case PROTO_EV_BLOCK:
        app_on_block(s_app.parser.block);
        s_app.reply.staged = false;
        s_app.reply.computed = false;
        break;
    case PROTO_EV_DROPPED:
        if (APP_WITH_EARLY_REPLY && s_app.reply.staged) {
            hal_uart_discard();
        }
        s_app.reply.staged = false;
        s_app.reply.computed = false;
        break;
    default:
        break;
    }
}

/* ---- entry points ------------------------------------------------------- */

void app_set_terminator(uint8_t terminator)
{
    s_app.terminator = terminator;
}

#ifdef INPROC_APP_NAME
void app_law_step(const float *data, law_ctrl *out)
{
    law_compute(data, out);
    law_accept(data, out);
    s_app.parser.counters.blocks_ok++; /* as accept_block counts the DATA */
    if (out->held) {
        APP_COUNT(s_app.held_commands);
    }
    app_write_actuators();
}
#endif

void app_set_padding(bool pad_to_512)
{
    s_app.pad_to_512 = pad_to_512;
}

void app_init(void)
{
    const uint8_t terminator = s_app.terminator;
    const bool pad = s_app.pad_to_512;
    memset(&s_app, 0, sizeof s_app);
    s_app.terminator = terminator ? terminator : PROTO_TERMINATOR;
    s_app.pad_to_512 = pad || APP_PAD_TO_512;
    proto_init_parser(&s_app.parser);
    proto_set_data_fields(&s_app.parser, law_data_fields());
    app_quiet_fields();
    law_reset();
    app_write_actuators();
    app_probe_sensors();
    hal_tick_start(law_tick_period_us());
}

/* Runs the inner-loop ticks due (bounded), then tells the HAL they ran;
 * with APP_WITH_TICK_HOLD, `now` runs the ones held so far whatever the
 * ring holds (at a DATA's terminator: nothing arrives before the reply). */
static void app_run_ticks(bool now)
{
#if APP_WITH_TICK_HOLD
    const uint8_t due = now ? 0u : hal_tick_take();
    if (due != 0u) {
        if (s_app.ticks_held == 0u) {
            s_app.ticks_held_since = hal_micros();
        }
        const uint16_t held = (uint16_t)(s_app.ticks_held + due);
        s_app.ticks_held = held > UINT8_MAX ? UINT8_MAX : (uint8_t)held;
    }
    /* one at a time, each when the ring can wait for it or its hold is up
     * (a tick held long has the next one due behind it) */
    for (uint8_t round = 0; s_app.ticks_held != 0u && round < APP_TICKS_PER_POLL; round++) {
        const uint8_t *waiting;
        if (!now && !s_app.skipping && hal_uart_rx_peek(&waiting) != 0u &&
            !hal_uart_rx_can_wait(APP_TICK_CYCLES) &&
            hal_micros() - s_app.ticks_held_since < APP_TICK_HOLD_US) {
            return; /* the parser drains the ring first: the HAL is told later */
        }
        app_on_tick();
        s_app.ticks_held--;
        s_app.ticks_held_since = hal_micros();
    }
#else
    (void)now;
    for (uint8_t round = 0; round < APP_TICKS_PER_POLL; round++) {
        uint8_t n = hal_tick_take();
        if (n == 0u) {
            break;
        }
        for (; n > 0u; n--) {
            app_on_tick();
        }
    }
#endif
    hal_tick_done();
}

void app_poll(void)
{
    hal_watchdog_kick();
    app_run_ticks(false);
#if APP_WITH_RUNS
    /* The bytes a run at a time (proto_feed_run), up to an event each. */
    for (uint8_t n = 0; n < APP_BYTES_PER_POLL;) {
        const uint8_t *bytes;
        uint8_t count = hal_uart_rx_peek(&bytes);
        if (count == 0u) {
            hal_idle(APP_IDLE_US);
            return;
        }
        if (count > (uint8_t)(APP_BYTES_PER_POLL - n)) {
            count = (uint8_t)(APP_BYTES_PER_POLL - n);
        }
        proto_event event;
        const uint8_t used = proto_feed_run(&s_app.parser, bytes, count, &event);
        hal_uart_rx_take(used);
        n = (uint8_t)(n + used);
        app_handle_event(event);
    }
#else
    for (uint8_t n = 0; n < APP_BYTES_PER_POLL; n++) {
        int16_t c = hal_uart_read();
        if (c < 0) {
            hal_idle(APP_IDLE_US);
            return;
        }
        app_handle_event(proto_feed(&s_app.parser, (uint8_t)c));
    }
#endif
}

/* fuzz_app.c: libFuzzer target for the whole native application (ASan +
 * UBSan): app.c, the parser, the mission logic, guidance and the sensor
 * drivers, over the posix HAL with its virtual sensor bus (vbus.c).
 *
 * Input: one options byte, then (when its bit 0 is set) a sensor sample of
 * seven floats (gyro rad/s x3, accel m/s^2 x3, temperature deg C, the SENS
 * line's order; non-finite values become 0, as a SENS line cannot carry
 * them), then the bytes the UART receives. Options bit 1 pads replies to
 * 512 bytes; bits 2-3 choose the reply terminator (NUL, ';', LF, CR).
 * After the input the application receives a well-formed DATA block.
 *
 * What must hold, whatever the bytes: no crash, no undefined behaviour, a
 * bounded number of polls to consume the input; the actuators within
 * their documented ranges; every CTRL's attitude a unit vector; and the
 * replies exactly those the protocol asks for: a second parser (the
 * parser alone, which fuzz_proto covers) reads the same bytes, and the
 * application must answer each well-formed DATA with one CTRL echoing its
 * time stamp, each DIAG with a DIAG and each ACTS with an ACTS, in order,
 * and nothing else: no reply to a dropped block, none lost (the good DATA
 * after any garbage included). */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <unistd.h>

#include "app/app.h"
#include "board.h"
#include "hal/hal.h"
#include "hal/posix/hal_posix.h"
#include "proto/proto.h"

#define FUZZ_OPT_SAMPLE 0x01u
#define FUZZ_OPT_PAD 0x02u
#define FUZZ_SAMPLE_BYTES (7u * sizeof(float))
#define FUZZ_OUT_MAX (1u << 20)
/* Longer inputs are skipped: libFuzzer's default max_len is 4096. */
#define FUZZ_INPUT_MAX 16384u
/* The shortest block is "DIAG;": at most one reply per 5 bytes. */
#define FUZZ_REPLIES_MAX (FUZZ_INPUT_MAX / 5u + 2u)
/* |(u, v, w)| - 1 for a float32 unit vector printed with 8 decimals. */
#define FUZZ_UNIT_TOLERANCE 1e-5

static const char k_good[] =
    "\nDATA,42.5,34.7,34.7,6.6092,0,.2224,9.8006,6378137,-968534.7,-6278974.4,"
    "-563074.4,1e-9,1e-9,409.9,-403.8,64.8,-28.1,0,0,0,0;";

static const uint8_t k_terminators[4] = {'\0', ';', '\n', '\r'};

typedef struct {
    proto_block kind;
    char tt[PROTO_TT_MAX + 1]; /* a DATA's time stamp, for its CTRL */
} fuzz_reply;

static fuzz_reply fuzz_expected[FUZZ_REPLIES_MAX];
static size_t fuzz_expected_count;

static int fuzz_in_fd = -1;
static int fuzz_out_fd = -1;
static char fuzz_out[FUZZ_OUT_MAX + 1];

/* Two scratch files: a regular file never blocks, and gives end-of-input
 * once read through. */
static void fuzz_open_files(void)
{
    if (fuzz_in_fd >= 0) {
        return;
    }
    FILE *in = tmpfile();
    FILE *out = tmpfile();
    if (in == NULL || out == NULL) {
        abort();
    }
    fuzz_in_fd = fileno(in);
    fuzz_out_fd = fileno(out);
}

static void fuzz_put_input(const uint8_t *data, size_t size)
{
    if (ftruncate(fuzz_in_fd, 0) != 0 || ftruncate(fuzz_out_fd, 0) != 0 ||
        pwrite(fuzz_in_fd, data, size, 0) != (ssize_t)size ||
        pwrite(fuzz_in_fd, k_good, sizeof k_good - 1, (off_t)size) != (ssize_t)(sizeof k_good - 1) ||
        lseek(fuzz_in_fd, 0, SEEK_SET) != 0 || lseek(fuzz_out_fd, 0, SEEK_SET) != 0) {
        abort();
    }
}

static float fuzz_finite(const uint8_t *bytes)
{
    float v;
    memcpy(&v, bytes, sizeof v);
    return isfinite(v) ? v : 0.0f;
}

/* The replies the protocol asks for: one per well-formed DATA, DIAG, ACTS. */
static void fuzz_expect_replies(const uint8_t *wire, size_t size)
{
    static proto_parser p;
    proto_init_parser(&p);
    fuzz_expected_count = 0;
    for (size_t i = 0; i < size + sizeof k_good - 1; i++) {
        uint8_t c = i < size ? wire[i] : (uint8_t)k_good[i - size];
        if (proto_feed(&p, c) != PROTO_EV_BLOCK || p.block == PROTO_BLOCK_INIT ||
            p.block == PROTO_BLOCK_CTRL) {
            continue;
        }
        fuzz_reply *r = &fuzz_expected[fuzz_expected_count++];
        r->kind = p.block;
        r->tt[0] = '\0';
        if (p.block == PROTO_BLOCK_DATA) {
            memcpy(r->tt, p.msg.data.tt, sizeof r->tt);
        }
    }
}

static void fuzz_set_sensors(const uint8_t *bytes)
{
    posix_sensor_sample s;
    memset(&s, 0, sizeof s); /* no magnetometer field */
    for (size_t i = 0; i < 3; i++) {
        s.gyro_rad_s[i] = fuzz_finite(bytes + 4 * i);
        s.accel_m_s2[i] = fuzz_finite(bytes + 4 * (i + 3));
    }
    s.temp_c = fuzz_finite(bytes + 24);
    hal_posix_inject_sample(&s);
}

/* Every byte of the input gets read within this many polls (one poll
 * reads at least one byte or reaches the end). */
static void fuzz_run_app(size_t input_bytes)
{
    size_t polls = 0;
    while (!hal_posix_input_done() && !hal_posix_output_failed()) {
        if (++polls > 2 * input_bytes + 64) {
            abort(); /* the application stopped consuming its input */
        }
        app_poll();
    }
    if (hal_posix_output_failed()) {
        abort();
    }
}

static void fuzz_check_actuators(void)
{
    for (uint8_t ch = 0; ch < BOARD_SERVO_COUNT; ch++) {
        uint16_t us = hal_posix_servo_us(ch);
        if (us < BOARD_SERVO_MIN_US || us > BOARD_SERVO_MAX_US) {
            abort();
        }
    }
    for (uint8_t ch = 0; ch < BOARD_COIL_COUNT; ch++) {
        int16_t duty = hal_posix_coil_duty(ch);
        if (duty < -32767 || duty > 32767) {
            abort();
        }
    }
}

static size_t fuzz_read_output(void)
{
    ssize_t got = pread(fuzz_out_fd, fuzz_out, FUZZ_OUT_MAX, 0);
    if (got < 0) {
        abort();
    }
    fuzz_out[got] = '\0';
    return (size_t)got;
}

/* A CTRL (without its terminator and padding): the time stamp expected,
 * seven numbers, a unit attitude. */
static void fuzz_check_ctrl(const char *reply, size_t len, const char *tt)
{
    const size_t tt_len = strlen(tt);
    if (len < 5 + tt_len + 1 || memcmp(reply + 5, tt, tt_len) != 0 || reply[5 + tt_len] != ',') {
        abort(); /* the wrong time stamp */
    }
    char text[PROTO_BLOCK_MAX + 1];
    if (len > PROTO_BLOCK_MAX) {
        abort();
    }
    memcpy(text, reply, len);
    text[len] = '\0';
    double f[7];
    const char *p = text + 5;
    for (int i = 0; i < 7; i++) {
        char *end;
        f[i] = strtod(p, &end);
        if (end == p || (i < 6 && *end != ',') || (i == 6 && *end != '\0')) {
            abort();
        }
        p = end + 1;
    }
    if (fabs(sqrt(f[4] * f[4] + f[5] * f[5] + f[6] * f[6]) - 1.0) > FUZZ_UNIT_TOLERANCE) {
        abort();
    }
}

/* Reply number `index`: the kind expected, and a good CTRL. */
static void fuzz_check_reply(size_t index, const char *reply, size_t len)
{
    static const char *const headers[] = {
        [PROTO_BLOCK_DATA] = "CTRL,", [PROTO_BLOCK_DIAG] = "DIAG,", [PROTO_BLOCK_ACTS] = "ACTS,"};
    if (index >= fuzz_expected_count) {
        abort(); /* a reply nobody asked for */
    }
    const fuzz_reply *want = &fuzz_expected[index];
    if (len < 5 || memcmp(reply, headers[want->kind], 5) != 0) {
        abort(); /* not the reply the block asks for */
    }
    if (want->kind == PROTO_BLOCK_DATA) {
        fuzz_check_ctrl(reply, len, want->tt);
    }
}

/* Splits the output at the terminator, skips padding, checks each reply
 * against the list expected; none may be missing. */
static void fuzz_check_output(size_t n, uint8_t terminator)
{
    size_t replies = 0;
    size_t i = 0;
    while (i < n) {
        /* Padding of the previous reply, up to an ACTS that may follow. */
        while (i < n && fuzz_out[i] == 'A' && !(i + 4 < n && memcmp(fuzz_out + i + 1, "CTS,", 4) == 0)) {
            i++;
        }
        size_t start = i;
        while (i < n && (uint8_t)fuzz_out[i] != terminator) {
            i++;
        }
        if (i == n && start < n) {
            abort(); /* a reply without its terminator */
        }
        if (i > start) {
            fuzz_check_reply(replies++, fuzz_out + start, i - start);
        }
        i++;
    }
    if (replies != fuzz_expected_count) {
        abort(); /* a reply went missing (the good DATA's, perhaps) */
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1 || size > FUZZ_INPUT_MAX) {
        return 0;
    }
    const uint8_t options = data[0];
    size_t skip = 1;
    fuzz_open_files();
    hal_posix_close_sensors();
    if ((options & FUZZ_OPT_SAMPLE) != 0u) {
        if (size < 1 + FUZZ_SAMPLE_BYTES) {
            return 0;
        }
        fuzz_set_sensors(data + 1);
        skip += FUZZ_SAMPLE_BYTES;
    }
    fuzz_put_input(data + skip, size - skip);
    fuzz_expect_replies(data + skip, size - skip);
    const uint8_t terminator = k_terminators[(options >> 2) & 3u];
    hal_init();
    hal_posix_set_io(fuzz_in_fd, fuzz_out_fd);
    app_init();
    app_set_terminator(terminator);
    app_set_padding((options & FUZZ_OPT_PAD) != 0u);
    fuzz_run_app(size - skip + sizeof k_good);
    fuzz_check_actuators();
    fuzz_check_output(fuzz_read_output(), terminator);
    return 0;
}

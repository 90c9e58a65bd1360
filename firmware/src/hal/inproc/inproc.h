/* inproc.h: the firmware as a shared library, driven from the host's own
 * process (build/native/libblackbox-APP.so, `make inprocess APP=...`).
 *
 * The same application, law, protocol and drivers as the native black box
 * (hal/posix/main.c), over a HAL whose UART is two byte buffers in memory,
 * whose TWI is the posix build's virtual bus (hal/posix/vbus.c) and whose
 * clock is the host's: the wall clock between ticks (as the pipe-driven
 * box), or the virtual clock that inproc_tick() moves (plant mode, the
 * same contract as the box's TICK/ACT lines, docs/physical-loop.md). No
 * pipes, no threads, no allocation.
 *
 * One instance per loaded copy: the firmware's state is its statics (as on
 * the board). The host loads a private copy of the file for each instance
 * (host/moonloop/transports/inprocess.py). Only these inproc_* symbols are
 * exported (-fvisibility=hidden), so copies never bind to each other.
 */
#ifndef INPROC_H
#define INPROC_H

#include <stdbool.h>
#include <stdint.h>

#define INPROC_API __attribute__((visibility("default")))

/* Bumped when a declaration below changes (the host checks it). */
#define INPROC_VERSION 2
/* Bytes the host may queue before the box has run (several whole blocks). */
#define INPROC_IN_MAX 4096u
/* Bytes the box may send before the host reads them (a padded reply fits
 * several times); past it, bytes are dropped and counted as TX overruns. */
#define INPROC_OUT_MAX 8192u

typedef struct {
    float gyro_rad_s[3];    /* body rates, rad/s */
    float accel_m_s2[3];    /* specific force, m/s^2 */
    float temp_c;           /* deg C */
} inproc_sample;

typedef struct {
    uint32_t t_us;          /* the box's clock */
    uint16_t servo_us[4];   /* valve pulses as the HAL applied them */
    int16_t coil_q15[2];    /* coil duties, -32767..32767 (the ACT line's cx, cz times 32767) */
} inproc_act;

typedef struct {
    uint32_t in_dropped;    /* bytes refused: the input queue was full */
    uint16_t rx_overruns, rx_errors, tx_overruns;
    uint32_t polls;         /* app_poll() calls so far */
} inproc_counters;

INPROC_API int inproc_version(void);
/* True the first time it is called in this loaded copy, false after: the
 * host's check that a copy it loaded is its own, not one already in use. */
INPROC_API bool inproc_claim(void);
/* The firmware's application name ("guidance", "launcher"). */
INPROC_API const char *inproc_app(void);
/* Power-on: the HAL and app_init(); terminator ends each reply, pad pads
 * it to 512 bytes, plant puts the box on the virtual clock. */
INPROC_API void inproc_start(uint8_t terminator, bool pad, bool plant);
/* Queues bytes for the UART; returns how many were taken (the rest did not
 * fit INPROC_IN_MAX and are counted in in_dropped). */
INPROC_API uint32_t inproc_write(const uint8_t *bytes, uint32_t n);
/* Runs app_poll() until every queued byte has been served (wall clock:
 * also the inner-loop ticks due). Bounded. */
INPROC_API void inproc_run(void);
/* inproc_write, inproc_run, then inproc_read into out: one call a step. */
INPROC_API uint32_t inproc_exchange(const uint8_t *bytes, uint32_t n, uint8_t *out,
                                    uint32_t cap);
/* Copies out at most cap bytes the box has sent; returns how many. */
INPROC_API uint32_t inproc_read(uint8_t *out, uint32_t cap);
/* The sensors show this sample from now on (not in plant mode: ticks carry it). */
INPROC_API void inproc_set_sensors(const inproc_sample *sample);
/* Plant mode: the bytes queued are served first, then the clock moves to
 * t_us with the sensors showing sample, the inner-loop ticks due on the way
 * run, and out gets the actuators (the ACT line's values). Returns false
 * when not in plant mode or the box did not finish the tick (bounded). */
INPROC_API bool inproc_tick(uint32_t t_us, const inproc_sample *sample, inproc_act *out);
INPROC_API void inproc_get_counters(inproc_counters *out);

/* The law without the protocol's text (the host's in-process flight loop,
 * sim/flight.h): one DATA's step on its fields as the host computes them,
 * data[PROTO_DATA_*] in double precision. Each field the law reads
 * (inproc_law_fields()) and T is written as the host writes DATA (15
 * significant digits) and converted by the firmware's own number parser, so
 * the law sees the float32 values the text would have given it; then
 * app_law_step() (the law, its acceptance, the counts and actuators of a
 * valid DATA). ctrl gets St, Nt, Rt, Ut, Vt, Wt as the host reads them back
 * from the CTRL the firmware would have written. False, and nothing done,
 * when a field is not a finite number (the text path then handles it). */
INPROC_API bool inproc_law_step(const double *data, double *ctrl);
/* The DATA fields the law reads (PROTO_FIELD bits). */
INPROC_API uint32_t inproc_law_fields(void);
/* The law's inner-loop period (law_tick_period_us(), 0: none): a law with
 * an inner loop needs its ticks between DATA, which only the text path
 * (or plant mode) runs. */
INPROC_API uint32_t inproc_law_tick_us(void);
/* Tests: the firmware's number parser on one field's text; the text
 * inproc_law_step gives it for x (false for NaN, infinities or cap < 32);
 * the number the host reads back from a reply's v. */
INPROC_API bool inproc_parse_number(const char *text, float *out);
INPROC_API bool inproc_field_format(double x, char *out, uint32_t cap);
INPROC_API double inproc_reply_number(float v);

#endif

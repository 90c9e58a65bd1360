/* law.h: the seam between the black box's shell (app/) and its control law.
 *
 * A build links exactly one law (make firmware APP=guidance|launcher|
 * satellite): control/law_guidance.c, law_launcher.c or law_satellite.c. A law makes no HAL and
 * no protocol calls; it sees DATA's fields as floats, the IMU's samples in
 * body axes and the time step, and it answers with CTRL's fields and the
 * actuators' commands. docs/control.md describes the seam and the laws.
 *
 * The shell's side of the contract:
 *  - law_reset() at start-up, law_on_init() for every valid INIT;
 *  - law_compute() as soon as DATA field law_last_data_field() has arrived
 *    (the early reply: fields 0..law_last_data_field() are valid then), and
 *    law_accept() with the same fields once the block turned out valid;
 *  - every law_tick_period_us() (0: the law has no inner loop), the IMU read
 *    and law_tick() with it, then law_outputs() written to the HAL.
 */
#ifndef LAW_H
#define LAW_H

#include <stdbool.h>
#include <stdint.h>

#include "board.h"
#include "proto/proto.h"

/* For a law's entry points: left out of line, each keeps its own small
 * stack frame. Inlined into the main loop they share one frame of over 63
 * bytes, past the AVR's displacement reach, and every access costs more
 * flash (about 250 B for the launcher). */
#define LAW_NOINLINE __attribute__((noinline))

/* CTRL's fields but Tt (the shell copies DATA's T). */
typedef struct {
    int8_t st;            /* mission phase */
    uint8_t nt;           /* active stage */
    float rt;             /* throttle, 0 or 1 */
    float dir[3];         /* Ut, Vt, Wt: unit vector, simulator frame */
    bool held;            /* the law could not compute dir and repeated the last */
} law_ctrl;

/* What the actuators should show. */
typedef struct {
    uint16_t valve_us[BOARD_SERVO_COUNT];  /* servo pulse, 1000 closed .. 2000 open */
    int16_t coil_q15[BOARD_COIL_COUNT];    /* coil duty, -32767..32767 */
} law_actuators;

/* One IMU sample as the drivers convert it, in body axes (the board is
 * mounted with its sensor axes on the body axes, docs/physical-loop.md). */
typedef struct {
    float rate_rad_s[3];     /* gyro, raw (bias not removed) */
    float accel_m_s2[3];     /* specific force */
    bool valid;              /* both reads succeeded */
} law_imu_sample;

/* One magnetometer sample (APP_WITH_MAG builds: the satellite), sensor
 * axes = body axes, tesla; valid false when the read failed or no part
 * answered. */
typedef struct {
    float field_T[3];
    bool valid;
} law_mag_sample;

/* The DATA field whose end triggers the early reply (PROTO_DATA_*). */
uint8_t law_last_data_field(void);
/* The DATA fields the law reads, as a PROTO_FIELD() mask: the parser checks
 * the others but does not convert them (a float conversion saved each). */
uint32_t law_data_fields(void);
/* APP_WITH_LAW_PREPARE builds only (the guidance; the 328P launcher): the
 * DATA field whose end lets the law do part of law_compute()'s work early
 * (the guidance), or of law_accept()'s (the launcher, with
 * APP_WITH_ACCEPT_PREPARE), law_prepare(), with fields
 * 0..law_prepare_field() valid; law_compute() or law_accept() then uses
 * that work only if it was done on the same inputs, and gives the same
 * result either way (docs/protocol.md, "Line rate"). PROTO_DATA_FIELDS:
 * nothing to prepare. */
uint8_t law_prepare_field(void);
void law_prepare(const float *data);
/* Inner-loop period in microseconds, 0 when the law has none. */
uint32_t law_tick_period_us(void);

void law_reset(void);
void law_on_init(const proto_init *init);
/* Pure: works CTRL out of DATA's fields (data[PROTO_DATA_*]). */
void law_compute(const float *data, law_ctrl *out);
/* The DATA block was valid and ctrl (from law_compute) went out. */
void law_accept(const float *data, const law_ctrl *ctrl);
/* One inner-loop step of dt_s seconds with this IMU sample. */
void law_tick(const law_imu_sample *imu, float dt_s);
void law_outputs(law_actuators *out);
/* APP_WITH_MAG builds only. Before each tick the shell asks whether the law
 * wants the magnetometer read now (its coils have been off long enough);
 * if so it reads it and hands the sample over before law_tick(). */
bool law_mag_due(void);
void law_mag(const law_mag_sample *mag);

#endif

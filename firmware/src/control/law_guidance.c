/* law_guidance.c: the guidance law (APP=guidance): Moon2.0's 3-DOF black
 * box. St, Nt, Rt from the masses (app/mission.c), the thrust direction
 * from the pitch program (control/guidance.c); no inner loop, the valves
 * at neutral and the coils off. */
#include "control/law.h"

#include <string.h>

#include "app/mission.h"
#include "control/guidance.h"

static struct {
    guidance_params guidance;
    mission_state mission;
    vec3 last_direction;
#if GUIDANCE_WITH_FAST_DIRECTION
    guidance_prepared prepared; /* the position's part, from law_prepare() */
#endif
} s_law;

uint8_t law_prepare_field(void)
{
    /* the position's last field: its geometry is half of the law */
    return GUIDANCE_WITH_FAST_DIRECTION ? PROTO_DATA_EZ : PROTO_DATA_FIELDS;
}

void law_prepare(const float *f)
{
#if GUIDANCE_WITH_FAST_DIRECTION
    const vec3 to_centre = {{f[PROTO_DATA_EX], f[PROTO_DATA_EY], f[PROTO_DATA_EZ]}};
    (void)guidance_prepare(&s_law.guidance, &to_centre, &s_law.prepared);
#else
    (void)f;
#endif
}

uint8_t law_last_data_field(void)
{
    return PROTO_DATA_EA; /* the altitude, the last field the pitch program reads */
}

uint32_t law_data_fields(void)
{
    /* the masses (mission) and the pitch program's position and altitude */
    return PROTO_FIELD(PROTO_DATA_M) | PROTO_FIELD(PROTO_DATA_MT) | PROTO_FIELD(PROTO_DATA_MF) |
           PROTO_FIELD(PROTO_DATA_EX) | PROTO_FIELD(PROTO_DATA_EY) | PROTO_FIELD(PROTO_DATA_EZ) |
           PROTO_FIELD(PROTO_DATA_EA);
}

uint32_t law_tick_period_us(void)
{
    return 0;
}

void law_reset(void)
{
    mission_reset(&s_law.mission);
    s_law.guidance = guidance_params_from_init(0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f);
    s_law.last_direction = s_law.guidance.spin_axis;
#if GUIDANCE_WITH_FAST_DIRECTION
    s_law.prepared.valid = false;
#endif
}

void law_on_init(const proto_init *in)
{
    s_law.guidance = guidance_params_from_init(
        in->f[PROTO_INIT_ALT], in->f[PROTO_INIT_START_ALT], in->f[PROTO_INIT_END_ALT],
        in->f[PROTO_INIT_START_ANGLE], in->f[PROTO_INIT_END_ANGLE], in->f[PROTO_INIT_HEADING]);
    mission_init(&s_law.mission, in);
    s_law.last_direction = s_law.guidance.spin_axis;
#if GUIDANCE_WITH_FAST_DIRECTION
    s_law.prepared.valid = false; /* prepared with the old heading */
#endif
}

void law_compute(const float *f, law_ctrl *out)
{
    const mission_command cmd = mission_command_for(&s_law.mission, f[PROTO_DATA_M],
                                                    f[PROTO_DATA_MT], f[PROTO_DATA_MF]);
    out->st = cmd.st;
    out->nt = cmd.nt;
    out->rt = cmd.rt;
    const vec3 to_centre = {{f[PROTO_DATA_EX], f[PROTO_DATA_EY], f[PROTO_DATA_EZ]}};
    vec3 dir;
#if GUIDANCE_WITH_FAST_DIRECTION
    out->held = !guidance_direction_prepared(&s_law.guidance, &s_law.prepared, &to_centre,
                                             f[PROTO_DATA_EA], &dir);
#else
    out->held = !guidance_direction(&s_law.guidance, &to_centre, f[PROTO_DATA_EA], &dir);
#endif
    if (out->held) {
        dir = s_law.last_direction;
    }
    memcpy(out->dir, dir.c, sizeof out->dir);
}

void law_accept(const float *data, const law_ctrl *ctrl)
{
    (void)data;
    const mission_command cmd = {.st = ctrl->st, .nt = ctrl->nt, .rt = ctrl->rt};
    mission_accept(&s_law.mission, cmd);
    if (!ctrl->held) {
        memcpy(s_law.last_direction.c, ctrl->dir, sizeof ctrl->dir);
    }
}

void law_tick(const law_imu_sample *imu, float dt_s)
{
    (void)imu;
    (void)dt_s;
}

void law_outputs(law_actuators *out)
{
    for (uint8_t i = 0; i < BOARD_SERVO_COUNT; i++) {
        out->valve_us[i] = BOARD_SERVO_NEUTRAL_US;
    }
    for (uint8_t i = 0; i < BOARD_COIL_COUNT; i++) {
        out->coil_q15[i] = 0;
    }
}

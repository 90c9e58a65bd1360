#include "control/pid.h"

#include <stdbool.h>

/* 0: a PD law, the integral stays 0 (the launcher on the ATmega168,
 * docs/control.md). */
#ifndef PID_WITH_INTEGRAL
#define PID_WITH_INTEGRAL 1
#endif

/* Out of line: used twice, and each use is two float compares. */
__attribute__((noinline)) static float pid_clamp(float v, float limit)
{
    return v > limit ? limit : (v < -limit ? -limit : v);
}

float pid_step(pid_axis *s, const pid_gains *g, float error, float rate, float dt_s)
{
    const float pd = g->kp * error - g->kd * rate;
    const float unclamped = pd + s->integral;
    const float out = pid_clamp(unclamped, g->out_limit);
    /* Integrate unless the output is pinned and the error would pin it more. */
    const bool pinned = unclamped != out && (error > 0.0f) == (unclamped > 0.0f);
    if (PID_WITH_INTEGRAL && !pinned) {
        s->integral = pid_clamp(s->integral + g->ki * error * dt_s, g->i_limit);
    }
    return out;
}

float pid_rate_step(const pid_gains *g, float rate)
{
    return pid_clamp(-(g->kd * rate), g->out_limit);
}

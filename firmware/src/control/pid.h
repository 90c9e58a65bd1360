/* pid.h: one axis of a PID with the derivative on the measurement and an
 * anti-windup integrator. */
#ifndef PID_H
#define PID_H

typedef struct {
    float kp;          /* per unit of error */
    float ki;          /* per unit of error and second */
    float kd;          /* per unit of measured rate (error units per second) */
    float i_limit;     /* |integral term| never exceeds this */
    float out_limit;   /* |output| never exceeds this */
} pid_gains;

typedef struct {
    float integral;    /* the integral term itself (ki already applied) */
} pid_axis;

/* u = kp e + ki integral(e) - kd rate, clamped to +-out_limit. The rate is
 * the measured derivative of the controlled quantity (a gyro), so a step in
 * the reference gives no derivative kick. Anti-windup: the integral is
 * clamped to +-i_limit, and it does not grow while the output is saturated
 * in the direction the error pushes (conditional integration). */
float pid_step(pid_axis *s, const pid_gains *g, float error, float rate, float dt_s);

/* An axis whose error is always 0 (the launcher's roll: its rate alone):
 * -kd rate, clamped to +-out_limit. Bit for bit what pid_step gives such an
 * axis, whose integral never leaves 0 (ki 0 dt adds exactly 0), without
 * the integral's work or state. */
float pid_rate_step(const pid_gains *g, float rate);

#endif

/* law_launcher.h: the launcher law's parameters (docs/control.md says how
 * they were chosen; the host's models must match the conventions).
 *
 * Units: the PID's output is a fraction of one nozzle's torque (-1..1),
 * its input the attitude error in radians (body axes) and the gyro rate
 * in rad/s. */
#ifndef LAW_LAUNCHER_H
#define LAW_LAUNCHER_H

#define LAUNCHER_TICK_US 4000u          /* 250 Hz inner loop */

/* Pitch and yaw (x_b, y_b): full command at 1/KP rad = 7.2 deg of error;
 * KD/KP = 0.5 s is the switching line's time constant. */
#ifndef LAUNCHER_KP
#define LAUNCHER_KP 8.0f                /* 1/rad */
#endif
#ifndef LAUNCHER_KI
#define LAUNCHER_KI 0.5f                /* 1/(rad s) */
#endif
#ifndef LAUNCHER_KD
#define LAUNCHER_KD 4.0f                /* s/rad */
#endif
/* After separation (Nt > 1): the upper stage alone. */
#ifndef LAUNCHER_KP_UPPER
#define LAUNCHER_KP_UPPER LAUNCHER_KP
#endif
#ifndef LAUNCHER_KD_UPPER
#define LAUNCHER_KD_UPPER LAUNCHER_KD
#endif
/* Roll (z_b): the same shape at half the gains (a smaller, alternating torque). */
#define LAUNCHER_ROLL_SCALE 0.5f
/* Roll's angle is no part of the pointing (z_b), and holding it costs the
 * pitch and yaw loops dearly (each roll pulse kicks them about 100 times
 * harder than it rolls): the roll loop damps the roll rate alone, on past
 * 0.25 / (0.5 KD) = 0.125 rad/s (docs/control.md). */
#define LAUNCHER_I_LIMIT 0.3f           /* the integral term alone may pass the 0.25 on threshold: it holds a steady torque */

/* Schmitt trigger: on above 0.25, off below 0.1, at least 40 ms on (two
 * servo frames of 20 ms). */
#define LAUNCHER_MOD_ON 0.25f
#define LAUNCHER_MOD_OFF 0.10f
#define LAUNCHER_MIN_ON_TICKS 10u

/* Mixer: the servo pulse of an open valve per combination (2000 us: fully
 * open), and the roll hand-over period. */
#define LAUNCHER_PULSE_SINGLE_US 2000u
#define LAUNCHER_PULSE_PAIR_US 2000u
#define LAUNCHER_PULSE_ROLL_US 2000u
#define LAUNCHER_ROLL_ALTERNATE_TICKS 10u /* 40 ms per nozzle */

/* Aiding (law_accept): each DATA while the specific force the trajectory
 * shows is above 2 m/s^2 (a burning engine), the estimate's z_b turns 10 %
 * of the way onto it: a time constant of 10 DATA (0.5 s at 20 Hz). DATA
 * more than 0.5 s apart (lost blocks) are not differenced. */
#ifndef LAUNCHER_WITH_AIDING
#define LAUNCHER_WITH_AIDING 1
#endif
#ifndef LAUNCHER_AID_GAIN
#define LAUNCHER_AID_GAIN 0.1f
#endif
#define LAUNCHER_AID_MIN_FORCE 2.0f     /* m/s^2 */
#define LAUNCHER_AID_MAX_DT_S 0.5f

/* The inner loop steps the pointing error's quaternion (q* (x) reference)
 * instead of the attitude, and reads the error from it without a product
 * each tick, and roll's PID is its rate term alone (pid_rate_step, what
 * pid_step gives an axis whose error is 0) (docs/control.md, "What the
 * inner loop costs"); 0: the attitude itself and three full PIDs (the
 * ATmega168: less flash, more cycles; the same outputs to float rounding). */
#ifndef LAUNCHER_WITH_FAST_TICK
#define LAUNCHER_WITH_FAST_TICK 1
#endif

/* The per-DATA work (law_compute, law_accept) in fewer float operations:
 * the products with the reference written out without its zero z part,
 * the reference's direction from guidance_prepare() (no second
 * normalisation of the position: aiding's down is its 1/|r|), aiding's
 * specific force without a division and its turn without its zero
 * products, renormalised by a series, and the reply's z_b renormalised by
 * a series (docs/control.md, "What the inner loop costs"); 0: the general
 * forms (the ATmega168: less flash; the same outputs to float rounding).
 * Needs LAUNCHER_WITH_FAST_TICK and GUIDANCE_WITH_FAST_DIRECTION. */
#ifndef LAUNCHER_WITH_FAST_ACCEPT
#define LAUNCHER_WITH_FAST_ACCEPT LAUNCHER_WITH_FAST_TICK
#endif

/* law_accept's part that depends on DATA's position and altitude alone
 * (guidance_prepare, the reference, the pad attitude) worked out early by
 * law_prepare() at the end of eA, while the block still arrives, when the
 * shell calls it (APP_WITH_LAW_PREPARE); law_accept() uses it when it was
 * worked out for the very same eX, eY, eZ, eA (bit for bit), else works it
 * out itself: the same result either way (docs/control.md, "The per-DATA
 * work"). Needs LAUNCHER_WITH_FAST_ACCEPT. */
#ifndef LAUNCHER_WITH_PREPARE
#define LAUNCHER_WITH_PREPARE LAUNCHER_WITH_FAST_ACCEPT
#endif

/* Lift-off: |specific force| more than 2.5 m/s^2 away from g0 for 5 ticks. */
#define LAUNCHER_G0 9.80665f
#define LAUNCHER_STILL_BAND 2.5f
#define LAUNCHER_LIFTOFF_TICKS 5u

#endif

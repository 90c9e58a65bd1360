/* law_satellite.h: the satellite law's parameters (docs/control.md, "The
 * satellite law", says how they were chosen). Body axes: the camera looks
 * along +Y, the coil pairs are along X and Z; the IMU's and the
 * magnetometer's axes are the body axes. */
#ifndef LAW_SATELLITE_H
#define LAW_SATELLITE_H

#include <stdint.h>

#define SAT_TICK_US 100000u            /* 10 Hz inner loop */
#define SAT_TICK_S 0.1f

/* The magnetometer cycle: SAT_CYCLE_TICKS ticks (1 s); the coils go off at
 * tick SAT_OFF_TICK of the cycle, the magnetometer is read at the next one
 * (100 ms later: more than a whole 13.3 ms measurement of the HMC5883L at
 * 75 Hz after the coils' current died away), and the coils come back on
 * with that tick's command. Without a magnetometer there is no window. */
#define SAT_CYCLE_TICKS 10u
#define SAT_OFF_TICK (SAT_CYCLE_TICKS - 2u)
#define SAT_CYCLE_S 1.0f

/* The plant as the law assumes it: WikiSat v3's inertia (the thesis'
 * geometry, 1.773e-5 kg m^2 about each axis) and 0.02 A m^2 per coil pair
 * at full duty. */
#define SAT_INERTIA_KG_M2 1.773e-5f
#define SAT_COIL_DIPOLE_A_M2 0.02f

/* Detumbling: m = k (w x B)/|B|^2 with k = I / 20 s: the rate across the
 * field decays with a 20 s time constant (20 loop periods of a 1 s physics
 * step, 200 ticks). */
#ifndef SAT_DETUMBLE_TAU_S
#define SAT_DETUMBLE_TAU_S 20.0f
#endif
/* Modes: detumbled below 1 deg/s, tumbling again above 3 deg/s; pointing
 * once the rate has stayed within 0.2 deg/s of the orbit's for 30 s. */
#define SAT_DETUMBLED_RAD_S 0.0174533f
#define SAT_TUMBLING_RAD_S 0.0523599f
#define SAT_STEADY_RAD_S 0.00349066f
#define SAT_STEADY_TICKS 300u
/* Rate hold: torque -I Kd (w - w_ref), Kd = 0.1 /s (a 10 s time constant). */
#ifndef SAT_HOLD_KD
#define SAT_HOLD_KD 0.1f
#endif
/* Pointing: +Y to nadir, torque I (Kp e - Kd (w - w_ref)), a second-order
 * loop of natural frequency 0.01 rad/s (nine times the orbit's rate: the
 * field's direction, and with it what two coils can do, changes with the
 * orbit, and a projected PD law converges only if it is slow against that)
 * and damping 0.8. */
#ifndef SAT_POINT_KP
#define SAT_POINT_KP 1.0e-4f
#endif
#ifndef SAT_POINT_KD
#define SAT_POINT_KD 0.016f
#endif
/* Without a magnetometer the field in body axes is the model turned by the
 * gyro-only attitude, whose error grows without bound: a residual bias b
 * turns it by |b| t, a scale-factor error s by s |w| t. Past 90 deg the
 * cross-product law's torque, -k (w x B_est) x B / |B|^2, pumps energy in
 * instead of out. So the law keeps a bound on that error, integrating
 * SAT_DRIFT_BIAS_RAD_S + SAT_DRIFT_SCALE |w| every tick from the start-up
 * attitude (0.1 deg/s residual bias per axis after the pad calibration,
 * 0.17 deg/s as a norm; the ITG-3200's +-6 % sensitivity tolerance read as
 * 3 sigma, 2 % per axis, 3.5 % as a norm), and stops trusting the model's
 * field once the bound passes SAT_DRIFT_MAX_RAD (60 deg, where the law
 * still removes half the energy it would with the true field): from then
 * on the coils stay off unless a magnetometer gives the field. */
#ifndef SAT_DRIFT_BIAS_RAD_S
#define SAT_DRIFT_BIAS_RAD_S 0.0030230f   /* 0.1732 deg/s */
#endif
#ifndef SAT_DRIFT_SCALE
#define SAT_DRIFT_SCALE 0.03464f
#endif
#ifndef SAT_DRIFT_MAX_RAD
#define SAT_DRIFT_MAX_RAD 1.0471976f      /* 60 deg */
#endif
/* Regularisation of the two-coil least squares (magctl_torque_to_dipole). */
#ifndef SAT_COIL_REG
#define SAT_COIL_REG 0.05f
#endif

/* The law's mode, for tests and the docs' figures: detumbling, rate hold,
 * pointing. */
enum { SAT_MODE_DETUMBLE = 0, SAT_MODE_HOLD, SAT_MODE_POINT };
uint8_t law_satellite_mode(void);

#endif

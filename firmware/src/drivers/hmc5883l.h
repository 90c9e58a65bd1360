/* hmc5883l.h: Honeywell HMC5883L three-axis magnetometer, written against
 * hal_twi.
 *
 * Every number below is from the HMC5883L datasheet (Honeywell, "3-Axis
 * Digital Compass IC HMC5883L", Form #900405 Rev E, February 2013); the
 * table is given where it is used.
 */
#ifndef HMC5883L_H
#define HMC5883L_H

#include <stdbool.h>
#include <stdint.h>
#include "hal/hal.h"

/* Register list (table 2). */
#define HMC5883L_REG_CRA 0x00u         /* configuration register A */
#define HMC5883L_REG_CRB 0x01u         /* configuration register B */
#define HMC5883L_REG_MODE 0x02u
#define HMC5883L_REG_DATA_X_MSB 0x03u  /* 0x03..0x08: X, Z, Y, each MSB first */
#define HMC5883L_REG_STATUS 0x09u
#define HMC5883L_REG_ID_A 0x0Au        /* 0x0A..0x0C: 'H', '4', '3' */
#define HMC5883L_ID_LEN 3u
#define HMC5883L_BURST_LEN 6u          /* the six data registers */

/* Configuration register A (tables 3 to 6): MA1:0 (bits 6:5) samples
 * averaged, DO2:0 (bits 4:2) output rate, MS1:0 (bits 1:0) measurement
 * configuration. Written 0x18: one sample per output, 75 Hz (DO = 110),
 * normal measurement (no bias): a fresh measurement every 13.3 ms, so one
 * read 100 ms after the coils went off sees the field without them. */
#define HMC5883L_CRA_AVG1 (0u << 5)
#define HMC5883L_CRA_DO_75HZ (6u << 2)
#define HMC5883L_CRA_NORMAL 0u
#define HMC5883L_CRA_VALUE (HMC5883L_CRA_AVG1 | HMC5883L_CRA_DO_75HZ | HMC5883L_CRA_NORMAL)

/* Configuration register B (tables 7 to 9): GN2:0 (bits 7:5), the gain;
 * bits 4:0 must be 0. GN = 0: +-0.88 Ga, 1370 LSb/Gauss (0.73 mG per count):
 * the field in low orbit is at most 0.6 Ga, and the finest gain resolves
 * 73 nT. */
#define HMC5883L_GAIN_SHIFT 5u
#define HMC5883L_GAIN_088GA 0u
#define HMC5883L_CRB_VALUE (HMC5883L_GAIN_088GA << HMC5883L_GAIN_SHIFT)

/* Mode register (tables 10 to 12): MD1:0 = 00 continuous measurement. */
#define HMC5883L_MODE_CONTINUOUS 0x00u

/* Data output (tables 13 to 15): 16-bit two's complement, -2048..2047; an
 * ADC overflow reads -4096 on that axis. */
#define HMC5883L_OVERFLOW (-4096)
#define HMC5883L_COUNT_MIN (-2048)
#define HMC5883L_COUNT_MAX 2047
#define HMC5883L_TESLA_PER_GAUSS 1.0e-4f

typedef struct {
    float field_T[3];      /* x, y, z (sensor axes), tesla */
    int16_t raw[3];        /* x, y, z counts (the chip sends x, z, y) */
} hmc5883l_sample;

typedef struct {
    hal_twi_dev dev;
    bool ready;            /* init succeeded and no read has failed since */
} hmc5883l;

/* Gain (LSb/Gauss) of the GN code 0..7 (table 9); 0 for any other code. */
float hmc5883l_lsb_per_gauss(uint8_t gain_code);
/* Checks the identification registers ('H', '4', '3'), then writes CRA
 * (0x18), CRB (gain 0x00) and the mode register (continuous). Returns the
 * first failing transaction's status, HAL_ERR_DEVICE when the ID differs. */
hal_status hmc5883l_init(hmc5883l *m, uint8_t address);
/* One burst read of the six data registers (0x03..0x08, which also lets
 * the chip update them again), converted into *out. A failed read, or an
 * axis in overflow, leaves *out untouched: HAL_ERR_DEVICE for the overflow,
 * the transaction's status (and the device marked not ready) otherwise. A
 * device not ready is initialised again first. */
hal_status hmc5883l_read(hmc5883l *m, hmc5883l_sample *out);
/* counts to tesla at the driver's gain (1370 LSb/Gauss). */
float hmc5883l_field_T(int16_t raw);

#endif

/* vbus.h: the native build's virtual TWI bus (hal/posix/ only).
 *
 * Two parts at their board addresses with the register files the drivers
 * use, converting a physical sample as the chips do:
 *   ITG-3200 (BOARD_ITG3200_ADDR): WHO_AM_I 0x68 (power-on value of bits
 *     6:1, bit 0 reading 0), SMPLRT_DIV, DLPF_FS, INT_CFG, PWR_MGM writable;
 *     TEMP/GYRO data big-endian at 0x1B..0x22, 14.375 LSB per deg/s,
 *     -13200 LSB at 35 deg C, 280 LSB per deg C, saturated to 16 bits;
 *     bursts always auto-increment; SLEEP in PWR_MGM reads zeros.
 *   LIS331HH (BOARD_LIS331HH_ADDR): WHO_AM_I 0x32 (read-only); CTRL_REG1
 *     (power-on 0x07: power-down, so zeros until set), CTRL_REG2..5 writable;
 *     OUT_X_L..OUT_Z_H: 12-bit digits, left-justified, 3/6/12 mg per digit
 *     by CTRL_REG4 FS, saturated to -2048..2047, little-endian unless BLE;
 *     a disabled axis reads 0; sub-address bit 7 selects auto-increment.
 *   HMC5883L (BOARD_HMC5883L_ADDR), only while the sample has a field
 *     (TICK's optional fields): ID 'H' '4' '3' at 0x0A..0x0C; CRA, CRB, MODE
 *     writable (power-on 0x10, 0x20, single); data X, Z, Y big-endian at
 *     0x03..0x08, counts = field x gain of CRB's GN (1370 .. 230 LSb/Gauss),
 *     -4096 outside -2048..2047; continuous mode measures the field shown
 *     at each read, a write of single mode measures once and sleeps; the
 *     pointer rolls from 0x08 back to 0x03 and from 0x0C to 0x00.
 * Every other address NACKs.
 */
#ifndef POSIX_VBUS_H
#define POSIX_VBUS_H

#include <stdbool.h>
#include <stdint.h>

#include "hal/hal.h"
#include "hal/posix/sensors.h"

typedef struct {
    uint8_t itg[0x40];
    uint8_t lis[0x40];
    uint8_t hmc[0x0D];
    posix_sensor_sample sample;
} posix_vbus;

void posix_vbus_reset(posix_vbus *bus);   /* power-on register values, zero sample */
void posix_vbus_set_sample(posix_vbus *bus, const posix_sensor_sample *sample);
hal_status posix_vbus_read(posix_vbus *bus, uint8_t address, uint8_t sub,
                           uint8_t *buf, uint8_t len);
hal_status posix_vbus_write(posix_vbus *bus, uint8_t address, uint8_t sub, uint8_t value);

/* The chips' conversions (physical to register value), saturated. */
int16_t posix_itg3200_rate_raw(float rad_s);
int16_t posix_itg3200_temp_raw(float temp_c);
/* fs: CTRL_REG4 FS bits (0: 6 g, 1: 12 g, 3: 24 g); returns the 16-bit
 * left-justified value. */
int16_t posix_lis331hh_accel_raw(float m_s2, uint8_t fs);
/* gain_code: CRB's GN bits (0..7); -4096 (the chip's overflow) out of range. */
int16_t posix_hmc5883l_field_raw(float tesla, uint8_t gain_code);

#endif

/* vbus.c: virtual ITG-3200 and LIS331HH on the native build's TWI (see
 * vbus.h). The conversions are written here from the datasheets again, not
 * taken from the drivers, so the native loop checks one against the other. */
#include "hal/posix/vbus.h"

#include <math.h>
#include <string.h>

#include "board.h"

/* ITG-3200 (PS-ITG-3200A-00-01.4, sections 3.1 and 8). */
#define ITG_WHO_AM_I 0x00u
#define ITG_SMPLRT_DIV 0x15u
#define ITG_DLPF_FS 0x16u
#define ITG_INT_CFG 0x17u
#define ITG_INT_STATUS 0x1Au
#define ITG_TEMP_OUT_H 0x1Bu
#define ITG_GYRO_ZOUT_L 0x22u
#define ITG_PWR_MGM 0x3Eu
#define ITG_PWR_MGM_SLEEP 0x40u
#define ITG_POWER_ON_ID 0x68u            /* bits 6:1 = 110100 */
#define ITG_LSB_PER_DPS 14.375
#define ITG_TEMP_LSB_AT_35C (-13200.0)
#define ITG_TEMP_LSB_PER_C 280.0

/* LIS331HH (ST datasheet: register description, table 3). */
#define LIS_WHO_AM_I 0x0Fu
#define LIS_CTRL_REG1 0x20u
#define LIS_CTRL_REG4 0x23u
#define LIS_CTRL_REG5 0x24u
#define LIS_STATUS 0x27u
#define LIS_OUT_X_L 0x28u
#define LIS_OUT_Z_H 0x2Du
#define LIS_ID 0x32u
#define LIS_CTRL_REG1_POWER_ON 0x07u
#define LIS_PM_MASK 0xE0u
#define LIS_BLE 0x40u
#define LIS_SUB_AUTO_INC 0x80u
#define LIS_G0 9.80665

/* HMC5883L (Honeywell datasheet Rev E: register list, configuration B's
 * gain table, the mode register, the data output registers). */
#define HMC_CRA 0x00u
#define HMC_CRB 0x01u
#define HMC_MODE 0x02u
#define HMC_DATA 0x03u                   /* X MSB, X LSB, Z MSB, Z LSB, Y MSB, Y LSB */
#define HMC_DATA_LAST 0x08u
#define HMC_STATUS 0x09u
#define HMC_ID_A 0x0Au
#define HMC_LAST 0x0Cu
#define HMC_MODE_MASK 0x03u
#define HMC_MODE_CONTINUOUS 0x00u
#define HMC_MODE_SINGLE 0x01u
#define HMC_MODE_IDLE 0x03u
#define HMC_OVERFLOW (-4096)

static const double rad_to_deg = 57.29577951308232;

static int16_t vbus_saturate(double value, double lo, double hi)
{
    double r = round(value);
    if (r < lo) {
        r = lo;
    } else if (r > hi) {
        r = hi;
    }
    return (int16_t)r;
}

int16_t posix_itg3200_rate_raw(float rad_s)
{
    return vbus_saturate((double)rad_s * rad_to_deg * ITG_LSB_PER_DPS, -32768.0, 32767.0);
}

int16_t posix_itg3200_temp_raw(float temp_c)
{
    return vbus_saturate(ITG_TEMP_LSB_AT_35C + ((double)temp_c - 35.0) * ITG_TEMP_LSB_PER_C,
                         -32768.0, 32767.0);
}

int16_t posix_lis331hh_accel_raw(float m_s2, uint8_t fs)
{
    double mg_per_digit = fs == 0u ? 3.0 : fs == 1u ? 6.0 : 12.0;
    double digits = (double)m_s2 / LIS_G0 * 1000.0 / mg_per_digit;
    int16_t d = vbus_saturate(digits, -2048.0, 2047.0);
    return (int16_t)(d * 16); /* left-justified: the low 4 bits read 0 */
}

int16_t posix_hmc5883l_field_raw(float tesla, uint8_t gain_code)
{
    static const double lsb_per_gauss[8] = {1370.0, 1090.0, 820.0, 660.0,
                                            440.0, 390.0, 330.0, 230.0};
    double counts = round((double)tesla * 1.0e4 * lsb_per_gauss[gain_code & 7u]);
    if (counts < -2048.0 || counts > 2047.0) {
        return HMC_OVERFLOW; /* the ADC's overflow reading */
    }
    return (int16_t)counts;
}

void posix_vbus_reset(posix_vbus *bus)
{
    memset(bus, 0, sizeof *bus);
    bus->hmc[HMC_CRA] = 0x10u;           /* power-on: 15 Hz, one sample, normal */
    bus->hmc[HMC_CRB] = 0x20u;           /* gain 1 (1090 LSb/Gauss) */
    bus->hmc[HMC_MODE] = HMC_MODE_SINGLE;
    bus->hmc[HMC_ID_A] = 'H';
    bus->hmc[HMC_ID_A + 1u] = '4';
    bus->hmc[HMC_ID_A + 2u] = '3';
    bus->itg[ITG_WHO_AM_I] = ITG_POWER_ON_ID;
    bus->lis[LIS_WHO_AM_I] = LIS_ID;
    bus->lis[LIS_CTRL_REG1] = LIS_CTRL_REG1_POWER_ON;
}

void posix_vbus_set_sample(posix_vbus *bus, const posix_sensor_sample *sample)
{
    bus->sample = *sample;
}

/* ---- ITG-3200 ------------------------------------------------------------ */
static void itg_put_be16(uint8_t *regs, uint8_t at, int16_t value)
{
    uint16_t u = (uint16_t)value;
    regs[at] = (uint8_t)(u >> 8);
    regs[at + 1u] = (uint8_t)u;
}

/* Sensor registers as they read now (the chip samples continuously). */
static void itg_refresh(posix_vbus *bus)
{
    bool asleep = (bus->itg[ITG_PWR_MGM] & ITG_PWR_MGM_SLEEP) != 0u;
    const posix_sensor_sample *s = &bus->sample;
    itg_put_be16(bus->itg, ITG_TEMP_OUT_H, asleep ? 0 : posix_itg3200_temp_raw(s->temp_c));
    for (uint8_t axis = 0; axis < 3u; axis++) {
        int16_t raw = asleep ? 0 : posix_itg3200_rate_raw(s->gyro_rad_s[axis]);
        itg_put_be16(bus->itg, (uint8_t)(ITG_TEMP_OUT_H + 2u + 2u * axis), raw);
    }
    bus->itg[ITG_INT_STATUS] = asleep ? 0u : 0x01u; /* RAW_DATA_RDY */
}

static hal_status itg_read(posix_vbus *bus, uint8_t reg, uint8_t *buf, uint8_t len)
{
    itg_refresh(bus);
    for (uint8_t i = 0; i < len; i++) {
        /* The pointer increments on every byte (section 8); past the map the
         * reserved registers read 0. */
        unsigned at = (unsigned)reg + i;
        buf[i] = at < sizeof bus->itg ? bus->itg[at] : 0u;
    }
    return HAL_OK;
}

static hal_status itg_write(posix_vbus *bus, uint8_t reg, uint8_t value)
{
    switch (reg) {
    case ITG_WHO_AM_I:       /* writable: it sets the address bits */
    case ITG_SMPLRT_DIV:
    case ITG_DLPF_FS:
    case ITG_INT_CFG:
    case ITG_PWR_MGM:
        bus->itg[reg] = value;
        return HAL_OK;
    default:
        return HAL_OK;       /* read-only or reserved: the chip ignores it */
    }
}

/* ---- LIS331HH ------------------------------------------------------------ */
static void lis_refresh(posix_vbus *bus)
{
    uint8_t ctrl1 = bus->lis[LIS_CTRL_REG1];
    uint8_t ctrl4 = bus->lis[LIS_CTRL_REG4];
    bool powered = (ctrl1 & LIS_PM_MASK) != 0u;
    uint8_t fs = (uint8_t)((ctrl4 >> 4) & 0x03u);
    bool big_endian = (ctrl4 & LIS_BLE) != 0u;
    for (uint8_t axis = 0; axis < 3u; axis++) {
        bool enabled = powered && (ctrl1 & (1u << axis)) != 0u;
        uint16_t u = enabled ? (uint16_t)posix_lis331hh_accel_raw(bus->sample.accel_m_s2[axis], fs) : 0u;
        uint8_t at = (uint8_t)(LIS_OUT_X_L + 2u * axis);
        bus->lis[at] = (uint8_t)(big_endian ? u >> 8 : u);
        bus->lis[at + 1u] = (uint8_t)(big_endian ? u : u >> 8);
    }
    bus->lis[LIS_STATUS] = powered ? (uint8_t)(0x08u | (ctrl1 & 0x07u)) : 0u; /* ZYXDA, axis DA */
}

static hal_status lis_read(posix_vbus *bus, uint8_t sub, uint8_t *buf, uint8_t len)
{
    lis_refresh(bus);
    uint8_t reg = (uint8_t)(sub & 0x7Fu);
    bool increment = (sub & LIS_SUB_AUTO_INC) != 0u;
    for (uint8_t i = 0; i < len; i++) {
        buf[i] = reg < sizeof bus->lis ? bus->lis[reg] : 0u;
        if (increment) {
            reg++;
        }
    }
    return HAL_OK;
}

static hal_status lis_write(posix_vbus *bus, uint8_t sub, uint8_t value)
{
    uint8_t reg = (uint8_t)(sub & 0x7Fu);
    if (reg >= LIS_CTRL_REG1 && reg <= LIS_CTRL_REG5) {
        bus->lis[reg] = value;
    }
    return HAL_OK; /* other registers are read-only here: ignored */
}

/* ---- HMC5883L ------------------------------------------------------------ */
/* One measurement of the field shown now into the data registers (X, Z, Y). */
static void hmc_measure(posix_vbus *bus)
{
    static const uint8_t axis_at[3] = {0u, 4u, 2u}; /* x, y, z: offsets from HMC_DATA */
    const uint8_t gain = (uint8_t)(bus->hmc[HMC_CRB] >> 5);
    for (uint8_t axis = 0; axis < 3u; axis++) {
        uint16_t u = (uint16_t)posix_hmc5883l_field_raw(bus->sample.mag_T[axis], gain);
        bus->hmc[HMC_DATA + axis_at[axis]] = (uint8_t)(u >> 8);
        bus->hmc[HMC_DATA + axis_at[axis] + 1u] = (uint8_t)u;
    }
    bus->hmc[HMC_STATUS] = 0x01u; /* RDY */
}

static hal_status hmc_read(posix_vbus *bus, uint8_t reg, uint8_t *buf, uint8_t len)
{
    /* Continuous mode: the registers hold the latest measurement of the
     * field shown (the host's sample stands for the whole step). */
    if ((bus->hmc[HMC_MODE] & HMC_MODE_MASK) == HMC_MODE_CONTINUOUS) {
        hmc_measure(bus);
    }
    for (uint8_t i = 0; i < len; i++) {
        buf[i] = reg <= HMC_LAST ? bus->hmc[reg] : 0u;
        /* the pointer: 08 rolls back to 03, past 12 to 00 */
        reg = reg == HMC_DATA_LAST ? HMC_DATA : (reg >= HMC_LAST ? 0u : (uint8_t)(reg + 1u));
    }
    return HAL_OK;
}

static hal_status hmc_write(posix_vbus *bus, uint8_t reg, uint8_t value)
{
    if (reg == HMC_CRA || reg == HMC_CRB) {
        bus->hmc[reg] = value;
    } else if (reg == HMC_MODE) {
        bus->hmc[reg] = value;
        if ((value & HMC_MODE_MASK) == HMC_MODE_SINGLE) {
            hmc_measure(bus); /* one measurement, then the chip sleeps */
            bus->hmc[HMC_MODE] = (uint8_t)((value & ~HMC_MODE_MASK) | HMC_MODE_IDLE);
        }
    }
    return HAL_OK; /* the rest is read-only: ignored */
}

/* ---- the bus --------------------------------------------------------------- */
hal_status posix_vbus_read(posix_vbus *bus, uint8_t address, uint8_t sub,
                           uint8_t *buf, uint8_t len)
{
    if (address == BOARD_ITG3200_ADDR) {
        return itg_read(bus, sub, buf, len);
    }
    if (address == BOARD_LIS331HH_ADDR) {
        return lis_read(bus, sub, buf, len);
    }
    if (address == BOARD_HMC5883L_ADDR && bus->sample.has_mag) {
        return hmc_read(bus, sub, buf, len);
    }
    return HAL_ERR_NACK_ADDR;
}

hal_status posix_vbus_write(posix_vbus *bus, uint8_t address, uint8_t sub, uint8_t value)
{
    if (address == BOARD_ITG3200_ADDR) {
        return itg_write(bus, sub, value);
    }
    if (address == BOARD_LIS331HH_ADDR) {
        return lis_write(bus, sub, value);
    }
    if (address == BOARD_HMC5883L_ADDR && bus->sample.has_mag) {
        return hmc_write(bus, sub, value);
    }
    return HAL_ERR_NACK_ADDR;
}

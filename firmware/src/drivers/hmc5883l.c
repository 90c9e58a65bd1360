/* hmc5883l.c: HMC5883L magnetometer driver (Honeywell datasheet Rev E). */
#include "drivers/hmc5883l.h"

#include <stddef.h>

static int16_t hmc5883l_be16(const uint8_t *p)
{
    /* MSB register first (tables 13 to 15); built unsigned, then reinterpreted. */
    uint16_t u = (uint16_t)(((uint16_t)p[0] << 8) | p[1]);
    return (int16_t)u;
}

float hmc5883l_lsb_per_gauss(uint8_t gain_code)
{
    /* Table 9, an if-chain (a switch or a const table would land in RAM). */
    if (gain_code == 0u) { return 1370.0f; }
    if (gain_code == 1u) { return 1090.0f; }
    if (gain_code == 2u) { return 820.0f; }
    if (gain_code == 3u) { return 660.0f; }
    if (gain_code == 4u) { return 440.0f; }
    if (gain_code == 5u) { return 390.0f; }
    if (gain_code == 6u) { return 330.0f; }
    if (gain_code == 7u) { return 230.0f; }
    return 0.0f;
}

hal_status hmc5883l_init(hmc5883l *m, uint8_t address)
{
    if (m == NULL) {
        return HAL_ERR_ARG;
    }
    m->dev.address = address;
    m->ready = false;
    uint8_t id[HMC5883L_ID_LEN] = {0};
    hal_status st = hal_twi_read_registers(&m->dev, HMC5883L_REG_ID_A, id, HMC5883L_ID_LEN);
    if (st != HAL_OK) {
        return st;
    }
    if (id[0] != 'H' || id[1] != '4' || id[2] != '3') {
        return HAL_ERR_DEVICE;
    }
    st = hal_twi_write_register(&m->dev, HMC5883L_REG_CRA, HMC5883L_CRA_VALUE);
    if (st == HAL_OK) {
        st = hal_twi_write_register(&m->dev, HMC5883L_REG_CRB, HMC5883L_CRB_VALUE);
    }
    if (st == HAL_OK) {
        st = hal_twi_write_register(&m->dev, HMC5883L_REG_MODE, HMC5883L_MODE_CONTINUOUS);
    }
    if (st != HAL_OK) {
        return st;
    }
    m->ready = true;
    return HAL_OK;
}

hal_status hmc5883l_read(hmc5883l *m, hmc5883l_sample *out)
{
    if (m == NULL || out == NULL) {
        return HAL_ERR_ARG;
    }
    if (!m->ready) {
        hal_status st = hmc5883l_init(m, m->dev.address);
        if (st != HAL_OK) {
            return st;
        }
    }
    uint8_t burst[HMC5883L_BURST_LEN];
    hal_status st = hal_twi_read_registers(&m->dev, HMC5883L_REG_DATA_X_MSB, burst,
                                           HMC5883L_BURST_LEN);
    if (st != HAL_OK) {
        m->ready = false;
        return st;
    }
    int16_t raw[3];
    /* the registers hold X, Z, Y */
    raw[0] = hmc5883l_be16(&burst[0]);
    raw[2] = hmc5883l_be16(&burst[2]);
    raw[1] = hmc5883l_be16(&burst[4]);
    for (uint8_t axis = 0; axis < 3u; axis++) {
        if (raw[axis] < HMC5883L_COUNT_MIN || raw[axis] > HMC5883L_COUNT_MAX) {
            return HAL_ERR_DEVICE; /* -4096: overflow (or a value no chip sends) */
        }
    }
    for (uint8_t axis = 0; axis < 3u; axis++) {
        out->raw[axis] = raw[axis];
        out->field_T[axis] = hmc5883l_field_T(raw[axis]);
    }
    return HAL_OK;
}

float hmc5883l_field_T(int16_t raw)
{
    /* Table 9, GN = 0: 1370 LSb per gauss; 1 gauss = 1e-4 T. */
    return (float)raw * (HMC5883L_TESLA_PER_GAUSS / 1370.0f);
}

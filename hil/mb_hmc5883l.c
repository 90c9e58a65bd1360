/* mb_hmc5883l.c: HMC5883L register semantics over mb_i2c. */
#include "mb_hmc5883l.h"

#include <math.h>
#include <string.h>

enum {
    HMC_CRA = 0x00,
    HMC_CRB = 0x01,
    HMC_MODE = 0x02,
    HMC_DATA = 0x03,
    HMC_DATA_LAST = 0x08,
    HMC_STATUS = 0x09,
    HMC_ID_A = 0x0A,
    HMC_LAST = 0x0C,
};
#define HMC_MD_MASK 0x03u
#define HMC_MD_CONTINUOUS 0x00u
#define HMC_MD_SINGLE 0x01u
#define HMC_MD_IDLE 0x03u
#define HMC_STATUS_RDY 0x01u
#define HMC_STATUS_LOCK 0x02u
#define HMC_ALL_DATA 0x3Fu

int16_t mb_hmc5883l_counts(double field_T, uint8_t gain_code)
{
    static const double lsb_per_gauss[8] = {1370, 1090, 820, 660, 440, 390, 330, 230};
    double c = nearbyint(field_T * 1e4 * lsb_per_gauss[gain_code & 7u]);
    if (c < -2048.0 || c > 2047.0)
        return -4096; /* ADC overflow */
    return (int16_t)c;
}

/* One measurement into the data registers (X, Z, Y), unless they are locked. */
static void mb_hmc_measure(mb_hmc5883l *m)
{
    if (m->data_read != 0u && m->data_read != HMC_ALL_DATA)
        return; /* LOCK: some but not all six read */
    if (m->fault == MB_FAULT_STUCK)
        return;
    static const uint8_t at[3] = {HMC_DATA, HMC_DATA + 4, HMC_DATA + 2}; /* x, y, z */
    uint8_t gain = (uint8_t)(m->reg[HMC_CRB] >> 5);
    for (unsigned axis = 0; axis < 3; axis++) {
        uint16_t u = (uint16_t)mb_hmc5883l_counts(m->field_T[axis], gain);
        m->reg[at[axis]] = (uint8_t)(u >> 8);
        m->reg[at[axis] + 1] = (uint8_t)(u & 0xFFu);
    }
    m->data_read = 0;
    m->reg[HMC_STATUS] = HMC_STATUS_RDY;
    m->measurements++;
}

static void mb_hmc_pointer(void *chip, uint8_t byte)
{
    mb_hmc5883l *m = chip;
    m->ptr = byte;
}

static void mb_hmc_advance(mb_hmc5883l *m)
{
    m->ptr = m->ptr == HMC_DATA_LAST ? HMC_DATA : m->ptr >= HMC_LAST ? 0 : (uint8_t)(m->ptr + 1);
}

static void mb_hmc_write(void *chip, uint8_t byte)
{
    mb_hmc5883l *m = chip;
    uint8_t reg = m->ptr;
    mb_hmc_advance(m);
    if (reg == HMC_CRA || reg == HMC_CRB) {
        m->reg[reg] = byte;
        m->data_read = 0; /* a configuration change unlocks */
    } else if (reg == HMC_MODE) {
        m->reg[reg] = byte;
        m->data_read = 0;
        if ((byte & HMC_MD_MASK) == HMC_MD_SINGLE) {
            mb_hmc_measure(m);
            m->reg[HMC_MODE] = (uint8_t)((byte & ~HMC_MD_MASK) | HMC_MD_IDLE);
        } else if ((byte & HMC_MD_MASK) == HMC_MD_CONTINUOUS) {
            mb_hmc_measure(m);
        }
    }
    /* the rest is read-only: ignored */
}

static uint8_t mb_hmc_read(void *chip)
{
    mb_hmc5883l *m = chip;
    uint8_t reg = m->ptr;
    mb_hmc_advance(m);
    if (reg > HMC_LAST)
        return 0;
    uint8_t v = m->reg[reg];
    if (reg >= HMC_DATA && reg <= HMC_DATA_LAST) {
        m->data_read |= (uint8_t)(1u << (reg - HMC_DATA));
        if (m->data_read == HMC_ALL_DATA) {
            m->reg[HMC_STATUS] &= (uint8_t)~HMC_STATUS_RDY;
            if ((m->reg[HMC_MODE] & HMC_MD_MASK) == HMC_MD_CONTINUOUS)
                mb_hmc_measure(m); /* the next set is there at once: the field holds */
        }
    }
    if (reg == HMC_STATUS) {
        bool locked = m->data_read != 0u && m->data_read != HMC_ALL_DATA;
        v = (uint8_t)((v & ~HMC_STATUS_LOCK) | (locked ? HMC_STATUS_LOCK : 0u));
    }
    return v;
}

static const mb_i2c_ops mb_hmc_ops = {
    .pointer = mb_hmc_pointer,
    .write = mb_hmc_write,
    .read = mb_hmc_read,
};

static void mb_hmc_apply_fault(mb_hmc5883l *m)
{
    m->bus.fault = m->present ? m->fault : MB_FAULT_ABSENT;
}

void mb_hmc5883l_init(mb_hmc5883l *m, avr_t *avr, uint8_t address)
{
    memset(m, 0, sizeof *m);
    m->reg[HMC_CRA] = 0x10;
    m->reg[HMC_CRB] = 0x20;
    m->reg[HMC_MODE] = HMC_MD_SINGLE;
    m->reg[HMC_ID_A] = 'H';
    m->reg[HMC_ID_A + 1] = '4';
    m->reg[HMC_ID_A + 2] = '3';
    mb_i2c_init(&m->bus, avr, address, &mb_hmc_ops, m, "8<hmc5883l");
    mb_hmc_apply_fault(m);
}

void mb_hmc5883l_set(mb_hmc5883l *m, const double *field_T)
{
    m->present = field_T != NULL;
    if (field_T != NULL) {
        memcpy(m->field_T, field_T, sizeof m->field_T);
        if ((m->reg[HMC_MODE] & HMC_MD_MASK) == HMC_MD_CONTINUOUS)
            mb_hmc_measure(m);
    }
    mb_hmc_apply_fault(m);
}

void mb_hmc5883l_set_fault(mb_hmc5883l *m, mb_fault f)
{
    m->fault = f;
    mb_hmc_apply_fault(m);
}

/* mb_hmc5883l.h: virtual Honeywell HMC5883L magnetometer (datasheet Rev E).
 *
 * Register list as the datasheet's: configuration A 0x00 (power-on 0x10),
 * configuration B 0x01 (GN bits 7:5, power-on 0x20: gain 1090 LSb/Gauss),
 * mode 0x02 (MD bits 1:0: 00 continuous, 01 single, 1x idle; power-on 01),
 * data X, Z, Y at 0x03..0x08 (16-bit two's complement, MSB first, counts =
 * field in gauss x the gain of GN: 1370, 1090, 820, 660, 440, 390, 330, 230;
 * -4096 when an axis leaves -2048..2047), status 0x09 (RDY bit 0, LOCK bit
 * 1), identification 'H' '4' '3' at 0x0A..0x0C. The pointer moves on after
 * each byte read, from 0x08 back to 0x03 and from 0x0C to 0x00.
 * Measurements: continuous mode puts the field shown into the data
 * registers whenever it changes (the host's sample stands for its whole
 * step), unless they are locked (some but not all six read); a write of
 * single mode measures once and the part goes idle.
 *
 * The part is on the bus only while the host gives it a field (a `step` or
 * `sensors` command with BX BY BZ, docs/hil.md): without one it never
 * acknowledges its address, as a board without a magnetometer.
 */
#ifndef MB_HMC5883L_H
#define MB_HMC5883L_H

#include <stdbool.h>
#include <stdint.h>

#include "mb_i2c.h"

#define MB_HMC5883L_REGS 13u

typedef struct {
    mb_i2c_slave bus;
    uint8_t reg[MB_HMC5883L_REGS];
    uint8_t ptr;
    uint8_t data_read;      /* data registers read since the last measurement (bit each) */
    bool present;           /* the host gives a field: the part answers */
    mb_fault fault;         /* the fault command's, applied while present */
    double field_T[3];
    uint32_t measurements;
} mb_hmc5883l;

void mb_hmc5883l_init(mb_hmc5883l *m, avr_t *avr, uint8_t address);
/* A field in tesla (sensor axes), or NULL: no magnetometer on the bus. */
void mb_hmc5883l_set(mb_hmc5883l *m, const double *field_T);
void mb_hmc5883l_set_fault(mb_hmc5883l *m, mb_fault f);
/* The chip's conversion (exposed for the board's tests). */
int16_t mb_hmc5883l_counts(double field_T, uint8_t gain_code);

#endif

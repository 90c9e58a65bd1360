/* mb_board.h: the emulated Pro Mini: an ATmega328P/168 under simavr with
 * its sensors, actuator probes and UART bridge. */
#ifndef MB_BOARD_H
#define MB_BOARD_H

#include <stdbool.h>
#include <stdint.h>

#include "sim_avr.h"
#include "sim_vcd_file.h"

#include "mb_acts.h"
#include "mb_hmc5883l.h"
#include "mb_itg3200.h"
#include "mb_lis331hh.h"
#include "mb_twi.h"
#include "mb_uart.h"

#define MB_ITG3200_ADDR 0x69u  /* firmware/board.h BOARD_ITG3200_ADDR */
#define MB_LIS331HH_ADDR 0x18u /* firmware/board.h BOARD_LIS331HH_ADDR */
#define MB_HMC5883L_ADDR 0x1Eu /* firmware/board.h BOARD_HMC5883L_ADDR */

typedef struct {
    const char *mcu;       /* "atmega328p" or "atmega168" */
    uint32_t freq;         /* Hz */
    const char *elf;       /* application image (ELF), optional with boot */
    const char *hex;       /* application image (Intel hex), optional */
    const char *boot;      /* bootloader (Intel hex): reset vector at its base */
    const char *vcd;       /* VCD trace file, optional */
    uint8_t terminator;    /* byte that ends a reply block */
    bool raw_twi;          /* leave simavr's TWI status and timing as they are */
} mb_config;

/* An IO module of the board's own: simavr calls its reset on every MCU
 * reset (watchdog, external), which cancels the bridge's cycle timers. */
typedef struct {
    avr_io_t io;
    bool pending;   /* a reset happened; re-arm before running on */
    uint32_t count;
} mb_reset_watch;

typedef struct {
    avr_t *avr;
    mb_config cfg;
    mb_reset_watch watch;
    mb_uart uart;
    mb_twi twi;
    mb_itg3200 gyro;
    mb_lis331hh accel;
    mb_hmc5883l mag;       /* on the bus only while the host gives it a field */
    mb_acts acts;
    avr_vcd_t vcd;
    bool vcd_on;
} mb_board;

/* Builds the board; on failure returns false with a message in err. */
bool mb_board_open(mb_board *b, const mb_config *cfg, char *err, size_t errlen);
void mb_board_close(mb_board *b);
/* Resets the MCU as an external reset would (the parts keep their state). */
void mb_board_reset(mb_board *b);
/* Runs until stop(ctx) is true or the cycle counter reaches `until`;
 * returns false when the core stopped (crash, sleep with interrupts off). */
typedef bool (*mb_stop_fn)(const mb_board *b, void *ctx);
bool mb_board_run(mb_board *b, uint64_t until, mb_stop_fn stop, void *ctx);
const char *mb_board_state_name(const mb_board *b);
bool mb_board_alive(const mb_board *b);

/* How close the stack has come to the data: SRAM is painted before the
 * firmware starts, and this counts the bytes from `from` (the end of .bss,
 * the ELF's `_end`) up that still hold the paint, none when the stack has
 * reached it. */
uint32_t mb_board_untouched_from(const mb_board *b, uint32_t from);

#endif

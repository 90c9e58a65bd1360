/* mb_report.h: the board's state as one JSON object (lockstep replies). */
#ifndef MB_REPORT_H
#define MB_REPORT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

#include "mb_board.h"

/* Appends `"acts":{...},"counters":{...},"state":"..."` to out. */
void mb_report_state(const mb_board *b, FILE *out);
/* Appends `"acts":{"servo_us":[...],"coil_duty":[x,z]},"cycle":N,"freq":F`:
 * the readback a plant step needs, nothing else (`pstep`). */
void mb_report_readback(const mb_board *b, FILE *out);
/* Writes the captured output as lowercase hex. */
void mb_report_hex(FILE *out, const uint8_t *bytes, size_t n);

#endif

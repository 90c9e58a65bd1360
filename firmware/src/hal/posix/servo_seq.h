/* servo_seq.h: the AVR's servo sequencer (hal/avr/timer1.c) on a virtual
 * clock, for the host builds (posix, inproc) that report the pulses a board's
 * pins would show. */
#ifndef SERVO_SEQ_H
#define SERVO_SEQ_H

#include <stdint.h>

#include "board.h"

typedef struct {
    uint16_t pin_us[BOARD_SERVO_COUNT]; /* the width of each channel's latest pulse */
    uint32_t frame_us;                  /* start of the frame in progress */
    uint32_t slot_us;                   /* when the next pulse (or the gap) starts */
    uint8_t slot;                       /* the channel whose pulse starts then; COUNT: the gap */
} servo_seq;

/* Every channel at neutral, the first frame starting at first_frame_us. */
void servo_seq_init(servo_seq *s, uint32_t first_frame_us);
/* Runs every pulse start up to now_us: each channel takes its latest written
 * width (written_us) as its pulse starts. */
void servo_seq_advance(servo_seq *s, uint32_t now_us, const uint16_t written_us[BOARD_SERVO_COUNT]);

#endif

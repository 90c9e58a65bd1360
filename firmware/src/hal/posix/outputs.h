/* outputs.h: the actuators of the host builds (posix, inproc): the servo
 * and coil commands as written, and the AVR's servo sequencer
 * (hal/avr/timer1.c) on a virtual clock, for the pulses a board's pins would
 * show. */
#ifndef HOST_OUTPUTS_H
#define HOST_OUTPUTS_H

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

/* What the law wrote (clamped as the AVR's HAL clamps it) and the pins. */
typedef struct {
    uint16_t servo_us[BOARD_SERVO_COUNT];
    int16_t coil_q15[BOARD_COIL_COUNT];
    servo_seq pins;
} host_outputs;

/* Neutral servos, coils off, the first servo frame at first_frame_us. */
void host_outputs_init(host_outputs *o, uint32_t first_frame_us);
void host_outputs_servo(host_outputs *o, uint8_t ch, uint16_t pulse_us);
void host_outputs_coil(host_outputs *o, uint8_t ch, int16_t duty_q15);
/* The pulse widths the pins show at now_us (the sequencer run up to it). */
const uint16_t *host_outputs_pins(host_outputs *o, uint32_t now_us);

#endif

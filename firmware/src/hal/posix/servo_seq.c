/* servo_seq.c: frames of BOARD_SERVO_PERIOD_US, the four pulses one after
 * another from each frame's start, and each channel takes its latest
 * written width as its pulse starts; so a width written by a tick shows at
 * the channel's next pulse start, 0 to 20 ms later, as on the board. (The
 * ticks of one host step all count as written before the pulse starts of
 * that step; on the board one that starts before the tick's write waits a
 * frame more: about 2.5 ms on average at 5 ms a step.) */
#include "hal/posix/servo_seq.h"

#include <string.h>

void servo_seq_init(servo_seq *s, uint32_t first_frame_us)
{
    for (uint8_t ch = 0; ch < BOARD_SERVO_COUNT; ch++) {
        s->pin_us[ch] = BOARD_SERVO_NEUTRAL_US;
    }
    s->frame_us = first_frame_us;
    s->slot_us = first_frame_us;
    s->slot = 0;
}

void servo_seq_advance(servo_seq *s, uint32_t now_us, const uint16_t written_us[BOARD_SERVO_COUNT])
{
    const uint32_t period = BOARD_SERVO_PERIOD_US;
    if ((int32_t)(now_us - s->frame_us) >= (int32_t)(2u * period)) {
        /* whole frames behind: every channel has taken its width since */
        s->frame_us += ((now_us - s->frame_us) / period - 1u) * period;
        memcpy(s->pin_us, written_us, sizeof s->pin_us);
        s->slot_us = s->frame_us;
        s->slot = 0;
    }
    /* at most two frames are left: their pulses and gaps */
    for (uint8_t i = 0; i < 2u * (BOARD_SERVO_COUNT + 1u) && (int32_t)(now_us - s->slot_us) >= 0; i++) {
        if (s->slot < BOARD_SERVO_COUNT) {
            s->pin_us[s->slot] = written_us[s->slot];
            s->slot_us += s->pin_us[s->slot];
            s->slot++;
        } else {
            s->frame_us += period;
            s->slot_us = s->frame_us;
            s->slot = 0;
        }
    }
}

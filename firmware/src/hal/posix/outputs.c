/* outputs.c: the host builds' actuators. The sequencer: frames of BOARD_SERVO_PERIOD_US, the four pulses one after
 * another from each frame's start, and each channel takes its latest
 * written width as its pulse starts; so a width written by a tick shows at
 * the channel's next pulse start, 0 to 20 ms later, as on the board. (The
 * ticks of one host step all count as written before the pulse starts of
 * that step; on the board one that starts before the tick's write waits a
 * frame more: about 2.5 ms on average at 5 ms a step.) */
#include "hal/posix/outputs.h"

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

void host_outputs_init(host_outputs *o, uint32_t first_frame_us)
{
    for (uint8_t ch = 0; ch < BOARD_SERVO_COUNT; ch++) {
        o->servo_us[ch] = BOARD_SERVO_NEUTRAL_US;
    }
    memset(o->coil_q15, 0, sizeof o->coil_q15);
    servo_seq_init(&o->pins, first_frame_us);
}

void host_outputs_servo(host_outputs *o, uint8_t ch, uint16_t pulse_us)
{
    if (ch >= BOARD_SERVO_COUNT) {
        return;
    }
    if (pulse_us < BOARD_SERVO_MIN_US) {
        pulse_us = BOARD_SERVO_MIN_US;
    } else if (pulse_us > BOARD_SERVO_MAX_US) {
        pulse_us = BOARD_SERVO_MAX_US;
    }
    o->servo_us[ch] = pulse_us;
}

void host_outputs_coil(host_outputs *o, uint8_t ch, int16_t duty_q15)
{
    if (ch >= BOARD_COIL_COUNT) {
        return;
    }
    o->coil_q15[ch] = duty_q15 < -32767 ? -32767 : duty_q15;
}

const uint16_t *host_outputs_pins(host_outputs *o, uint32_t now_us)
{
    servo_seq_advance(&o->pins, now_us, o->servo_us);
    return o->pins.pin_us;
}

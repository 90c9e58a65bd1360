/* hal_posix.h: the native HAL's plumbing, for its main() and its tests
 * (hal/posix/ and tests/firmware/ only; the application sees hal.h). */
#ifndef HAL_POSIX_H
#define HAL_POSIX_H

#include <signal.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hal/posix/sensors.h"

/* The byte stream the UART reads (in_fd) and writes (out_fd): stdin and
 * stdout, or both a connected socket. Resets both rings, the counters and
 * the end-of-input state; call after hal_init(). */
void hal_posix_set_io(int in_fd, int out_fd);
/* The input reached its end (or failed) and every byte read was consumed. */
bool hal_posix_input_done(void);
/* A write failed for good (reader gone, or no room for 5 s): the session is over. */
bool hal_posix_output_failed(void);
/* A flag (set by a signal handler) that makes hal_idle return at once. */
void hal_posix_set_stop_flag(volatile sig_atomic_t *flag);
/* How long hal_idle polls (yielding the core each time) before it blocks,
 * on the wall clock; default 300 us, 0: block at once. */
void hal_posix_set_idle_spin_us(uint32_t us);

/* The sensor source (see sensors.h): a path, a FIFO or "fd:N". Without one
 * the sensors read zeros and hal_board_flags() says so. */
bool hal_posix_open_sensors(const char *spec, char *err, size_t err_len);
/* Closes the source and forgets its sample (back to placeholders). */
void hal_posix_close_sensors(void);
/* The virtual clock (docs/physical-loop.md): ACT lines go to spec (a path,
 * created or truncated, or "fd:N"), the sensor source takes TICK lines and
 * only they move hal_micros(). Call before hal_init(). */
bool hal_posix_open_readback(const char *spec, char *err, size_t err_len);
void hal_posix_close_readback(void);
bool hal_posix_virtual_clock(void);
/* A sample as if a SENS line had been read (tests). */
void hal_posix_inject_sample(const posix_sensor_sample *sample);

/* The actuators' last values (after clamping, as the AVR HAL applies them). */
uint16_t hal_posix_servo_us(uint8_t ch);
int16_t hal_posix_coil_duty(uint8_t ch);

#endif

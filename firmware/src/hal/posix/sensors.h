/* sensors.h: the native build's sensor source (hal/posix/ only).
 *
 * The host drives the virtual sensors with text lines on a file, a FIFO or
 * an inherited file descriptor:
 *     SENS,gx,gy,gz,ax,ay,az,temp_c
 * rates in rad/s, specific force in m/s^2, temperature in deg C, each a
 * finite decimal number (strtod syntax; spaces around fields allowed; CR
 * before LF ignored). The latest valid line read is what the sensors show;
 * a bad line is counted, reported on stderr (the first few) and ignored.
 *
 * With the virtual clock (main.c's --readback) the source takes TICK lines
 * instead, one at a time (docs/physical-loop.md):
 *     TICK,t_us,gx,gy,gz,ax,ay,az,temp_c[,bx,by,bz]
 * t_us a whole number of microseconds since the box started (0..2^32-1);
 * bx, by, bz (optional, all three or none) the magnetometer's field in
 * tesla, sensor axes: with them the virtual HMC5883L answers on the bus
 * (vbus.h), without them it does not (no magnetometer in this
 * configuration).
 * posix_sensors_poll() then stops after each TICK line and leaves the rest
 * of what it read for the next call, so each TICK gets its own answer.
 */
#ifndef POSIX_SENSORS_H
#define POSIX_SENSORS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef struct {
    float gyro_rad_s[3];
    float accel_m_s2[3];
    float temp_c;
    float mag_T[3];            /* the magnetometer's field (TICK's optional fields) */
    bool has_mag;              /* false: no magnetometer on the bus */
} posix_sensor_sample;

#define POSIX_SENSORS_LINE_MAX 256u

typedef struct {
    int fd;                    /* -1: no source */
    bool close_fd;             /* opened here (a path), not inherited */
    bool eof;                  /* the source ended or failed; nothing more to read */
    char line[POSIX_SENSORS_LINE_MAX];
    size_t len;
    bool overlong;             /* the line in progress passed the limit */
    unsigned lines_ok;
    unsigned lines_bad;
    bool have_sample;
    posix_sensor_sample latest;
    bool tick_mode;            /* TICK lines, one per poll (virtual clock) */
    bool tick_ready;           /* a TICK line was read and not yet taken */
    uint32_t tick_us;          /* its time */
    char backlog[512];         /* bytes read after that TICK line */
    size_t backlog_len, backlog_pos;
} posix_sensor_source;

/* Parses one line without its newline. Returns NULL on success, or a short
 * static text naming the problem. */
const char *posix_sensors_parse_line(const char *line, posix_sensor_sample *out);

/* Parses one TICK line without its newline (NULL on success, or the problem). */
const char *posix_sensors_parse_tick(const char *line, uint32_t *t_us, posix_sensor_sample *out);

/* spec: "fd:N" (an open descriptor, not closed here) or a path (a file or a
 * FIFO, opened non-blocking so a FIFO without a writer yet does not hang).
 * Returns false with a message in err when it cannot be used. */
bool posix_sensors_open(posix_sensor_source *s, const char *spec, char *err, size_t err_len);
/* The descriptor a spec names: "fd:N" (open already, not to be closed
 * here) or a path opened with path_flags (then *close_fd). False with a
 * message in err when it cannot be used. */
bool posix_open_spec(const char *spec, int path_flags, int *fd, bool *close_fd, char *err,
                     size_t err_len);
void posix_sensors_init_none(posix_sensor_source *s);
void posix_sensors_close(posix_sensor_source *s);
/* Reads whatever is available now, without blocking, and keeps the latest
 * valid line. */
void posix_sensors_poll(posix_sensor_source *s);
/* Tick mode: bytes already read wait in the backlog (poll again before
 * sleeping on the descriptor). */
bool posix_sensors_backlog(const posix_sensor_source *s);
/* The descriptor to poll() for, or -1 when there is nothing to wait for. */
int posix_sensors_fd(const posix_sensor_source *s);

#endif

/* sensors.c: the native build's sensor source (see sensors.h). */
#include "hal/posix/sensors.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define SENSORS_FIELDS 7
#define SENSORS_MAG_FIELDS 3    /* TICK only: the magnetometer's field, optional */
#define SENSORS_REPORT_MAX 5u   /* bad lines reported on stderr, then only counted */

static const char *sensors_parse_number(const char **p, float *out)
{
    char *end = NULL;
    errno = 0;
    double v = strtod(*p, &end);
    if (end == *p) {
        return "a field is not a number";
    }
    if (errno == ERANGE || !isfinite(v) || fabs(v) > 3.0e38) {
        return "a field is not a finite float";
    }
    while (*end == ' ' || *end == '\t') {
        end++;
    }
    *p = end;
    *out = (float)v;
    return NULL;
}

/* The seven sensor fields after the header, to the end of the line, and
 * with_mag: optionally three more, the magnetometer's (all three or none). */
static const char *sensors_parse_fields(const char *p, posix_sensor_sample *out, bool with_mag)
{
    float v[SENSORS_FIELDS + SENSORS_MAG_FIELDS];
    const int most = with_mag ? SENSORS_FIELDS + SENSORS_MAG_FIELDS : SENSORS_FIELDS;
    int n = 0;
    for (;;) {
        const char *problem = sensors_parse_number(&p, &v[n]);
        if (problem != NULL) {
            return problem;
        }
        n++;
        if (*p == '\0') {
            break;
        }
        if (*p != ',') {
            return "a field is not a number";
        }
        if (n == most) {
            return with_mag ? "more than 10 sensor fields" : "more than 7 fields";
        }
        p++;
    }
    if (n < SENSORS_FIELDS) {
        return "fewer than 7 fields";
    }
    if (n != SENSORS_FIELDS && n != most) {
        return "the magnetometer takes three fields (7 or 10 sensor fields)";
    }
    for (int i = 0; i < 3; i++) {
        out->gyro_rad_s[i] = v[i];
        out->accel_m_s2[i] = v[3 + i];
        out->mag_T[i] = n == most && with_mag ? v[SENSORS_FIELDS + i] : 0.0f;
    }
    out->temp_c = v[6];
    out->has_mag = with_mag && n == most;
    return NULL;
}

const char *posix_sensors_parse_line(const char *line, posix_sensor_sample *out)
{
    static const char header[] = "SENS,";
    if (strncmp(line, header, sizeof header - 1u) != 0) {
        return "the line does not start with SENS,";
    }
    return sensors_parse_fields(line + sizeof header - 1u, out, false);
}

const char *posix_sensors_parse_tick(const char *line, uint32_t *t_us, posix_sensor_sample *out)
{
    static const char header[] = "TICK,";
    if (strncmp(line, header, sizeof header - 1u) != 0) {
        return "the line does not start with TICK,";
    }
    const char *p = line + sizeof header - 1u;
    if (*p < '0' || *p > '9') {
        return "t_us is not a whole number";
    }
    char *end = NULL;
    errno = 0;
    unsigned long long t = strtoull(p, &end, 10);
    if (errno == ERANGE || t > UINT32_MAX) {
        return "t_us is out of 0..4294967295";
    }
    if (*end != ',') {
        return *end == '\0' ? "fewer than 8 fields" : "t_us is not a whole number";
    }
    const char *problem = sensors_parse_fields(end + 1, out, true);
    if (problem != NULL) {
        return strcmp(problem, "fewer than 7 fields") == 0          ? "fewer than 8 fields"
               : strcmp(problem, "more than 10 sensor fields") == 0 ? "more than 11 fields"
               : strcmp(problem, "the magnetometer takes three fields (7 or 10 sensor fields)") == 0
                   ? "9 or 10 fields: 8, or 11 with the magnetometer's three"
                   : problem;
    }
    *t_us = (uint32_t)t;
    return NULL;
}

void posix_sensors_init_none(posix_sensor_source *s)
{
    memset(s, 0, sizeof *s);
    s->fd = -1;
}

bool posix_open_spec(const char *spec, int path_flags, int *fd, bool *close_fd, char *err,
                     size_t err_len)
{
    *fd = -1;
    *close_fd = false;
    if (strncmp(spec, "fd:", 3) == 0) {
        char *end = NULL;
        errno = 0;
        long n = strtol(spec + 3, &end, 10);
        if (end == spec + 3 || *end != '\0' || errno != 0 || n < 0 || n > 65535) {
            snprintf(err, err_len, "'%s' is not fd:N with N a descriptor number", spec);
            return false;
        }
        if (fcntl((int)n, F_GETFD) < 0) {
            snprintf(err, err_len, "descriptor %ld is not open", n);
            return false;
        }
        *fd = (int)n;
        return true;
    }
    if (spec[0] == '\0') {
        snprintf(err, err_len, "empty path");
        return false;
    }
    *fd = open(spec, path_flags | O_CLOEXEC, 0644);
    if (*fd < 0) {
        snprintf(err, err_len, "cannot open '%s': %s", spec, strerror(errno));
        return false;
    }
    *close_fd = true;
    return true;
}

bool posix_sensors_open(posix_sensor_source *s, const char *spec, char *err, size_t err_len)
{
    posix_sensors_init_none(s);
    return posix_open_spec(spec, O_RDONLY | O_NONBLOCK, &s->fd, &s->close_fd, err, err_len);
}

void posix_sensors_close(posix_sensor_source *s)
{
    if (s->fd >= 0 && s->close_fd) {
        close(s->fd);
    }
    s->fd = -1;
    s->eof = true;
}

int posix_sensors_fd(const posix_sensor_source *s)
{
    return (s->fd >= 0 && !s->eof) ? s->fd : -1;
}

static void sensors_end_line(posix_sensor_source *s)
{
    const char *problem = NULL;
    if (s->overlong) {
        problem = "line too long";
    } else {
        if (s->len > 0 && s->line[s->len - 1u] == '\r') {
            s->len--;
        }
        s->line[s->len] = '\0';
        if (s->len == 0) {
            return; /* blank lines are allowed */
        }
        posix_sensor_sample sample;
        uint32_t t_us = 0;
        problem = s->tick_mode ? posix_sensors_parse_tick(s->line, &t_us, &sample)
                               : posix_sensors_parse_line(s->line, &sample);
        if (problem == NULL) {
            s->latest = sample;
            s->have_sample = true;
            s->lines_ok++;
            s->tick_ready = s->tick_mode;
            s->tick_us = t_us;
        }
    }
    if (problem != NULL) {
        s->lines_bad++;
        if (s->lines_bad <= SENSORS_REPORT_MAX) {
            fprintf(stderr, "blackbox: sensor line %u ignored: %s%s\n",
                    s->lines_ok + s->lines_bad, problem,
                    s->lines_bad == SENSORS_REPORT_MAX ? " (further bad lines only counted)" : "");
        }
    }
    s->len = 0;
    s->overlong = false;
}

/* Takes bytes up to the end of a TICK line (tick mode) or all of them;
 * returns how many it took. */
static size_t sensors_take(posix_sensor_source *s, const char *bytes, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        char c = bytes[i];
        if (c == '\n') {
            sensors_end_line(s);
            if (s->tick_ready) {
                return i + 1u;
            }
        } else if (s->len + 1u < sizeof s->line) {
            s->line[s->len++] = c;
        } else {
            s->overlong = true;
        }
    }
    return n;
}

bool posix_sensors_backlog(const posix_sensor_source *s)
{
    return s->backlog_pos < s->backlog_len;
}

/* Tick mode: what is left of the last read first. */
static void sensors_take_backlog(posix_sensor_source *s)
{
    if (posix_sensors_backlog(s)) {
        s->backlog_pos += sensors_take(s, s->backlog + s->backlog_pos,
                                       s->backlog_len - s->backlog_pos);
    }
}

void posix_sensors_poll(posix_sensor_source *s)
{
    if (s->tick_ready) {
        return; /* the TICK read last is not taken yet */
    }
    sensors_take_backlog(s);
    /* Bounded: at most this many reads per call, so a source that never
     * stops cannot hold the loop. */
    for (int reads = 0; reads < 64 && !s->tick_ready && !posix_sensors_backlog(s) &&
                        posix_sensors_fd(s) >= 0;
         reads++) {
        struct pollfd pfd = {.fd = s->fd, .events = POLLIN};
        int ready = poll(&pfd, 1, 0);
        if (ready < 0 && errno == EINTR) {
            continue;
        }
        if (ready <= 0) {
            return;
        }
        ssize_t got = read(s->fd, s->backlog, sizeof s->backlog);
        if (got > 0) {
            s->backlog_len = (size_t)got;
            s->backlog_pos = sensors_take(s, s->backlog, (size_t)got);
        } else if (got == 0 || (errno != EAGAIN && errno != EINTR)) {
            /* End of the source: a last line without its newline still counts. */
            if (s->len > 0) {
                sensors_end_line(s);
            }
            s->eof = true;
            return;
        }
    }
}

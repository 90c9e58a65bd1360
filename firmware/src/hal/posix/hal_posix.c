/* hal_posix.c: hal.h for the native SIL build.
 *
 * UART: bytes come from in_fd into the same RX ring as on the AVR (read only
 * as far as the ring has room, so nothing is lost: the rest waits in the
 * kernel); staged bytes go out to out_fd on commit, at once. The rings have
 * the AVR's sizes, so a reply that would not fit the board does not fit
 * here either. TWI: the virtual bus (vbus.c). Time: CLOCK_MONOTONIC, or
 * with a readback descriptor the virtual clock: only TICK lines on the
 * sensor source move it, each TICK's timer ticks run before the next one is
 * read, and each TICK is answered with an ACT line (docs/physical-loop.md).
 * hal_idle: poll() on the input and the sensor source.
 */
#include "hal/posix/hal_posix.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "board.h"
#include "hal/hal.h"
#include "hal/posix/outputs.h"
#include "hal/posix/vbus.h"
#include "hal/ring.h"

#define POSIX_WRITE_TIMEOUT_MS 5000
#define POSIX_TWI_MAX_LEN 32u

/* How long hal_idle polls without sleeping before it blocks, by default:
 * the host's next DATA usually comes within a simulator step (tens of
 * microseconds), and waking a sleeping process costs about as much again.
 * Where several boxes and hosts share the cores (a campaign's workers),
 * the spin only takes a core from another run: hal_posix_set_idle_spin_us(0). */
#define POSIX_SPIN_US 300u

static struct {
    struct timespec start;
    int in_fd, out_fd;
    bool in_eof;
    bool out_failed;
    volatile sig_atomic_t *stop;
    uint8_t rx_storage[BOARD_UART_RX_RING];
    uint8_t tx_storage[BOARD_UART_TX_RING];
    ring rx, tx;
    hal_uart_counters counters;
    posix_sensor_source sensors;
    posix_vbus bus;
    /* servos and coils as written; on the virtual clock the pulses as the
     * AVR's sequencer shows them (timer1.c) */
    host_outputs out;
    /* inner-loop timer */
    uint32_t tick_period_us;        /* 0: stopped */
    uint32_t tick_next_us;          /* when the next one is due */
    uint32_t ticks_owed;            /* virtual clock: due, not yet taken */
    /* virtual clock */
    int readback_fd;                /* -1: wall clock */
    bool readback_close;
    bool readback_failed;
    bool act_owed;                  /* a TICK waits for its ACT */
    uint32_t virtual_us;
    uint32_t spin_us;               /* hal_idle's poll before it blocks */
} hal = {.in_fd = -1, .out_fd = -1, .sensors = {.fd = -1}, .readback_fd = -1,
         .spin_us = POSIX_SPIN_US};

#define POSIX_WALL_TICKS_MAX 4u     /* wall clock: ticks run at once after a stall */
#define POSIX_SERVO_FIRST_FRAME_US 50u /* the AVR's first frame starts 50 us after start-up */

static void posix_count(uint16_t *counter, uint16_t n)
{
    *counter = (uint16_t)(*counter > UINT16_MAX - n ? UINT16_MAX : *counter + n);
}

/* ---- start-up, time, board ----------------------------------------------- */
void hal_init(void)
{
    clock_gettime(CLOCK_MONOTONIC, &hal.start);
    posix_vbus_reset(&hal.bus);
    if (hal.sensors.have_sample) {
        posix_vbus_set_sample(&hal.bus, &hal.sensors.latest);
    }
    host_outputs_init(&hal.out, POSIX_SERVO_FIRST_FRAME_US);
    hal.virtual_us = 0;
    hal.tick_period_us = 0;
    hal.ticks_owed = 0;
    hal.act_owed = false;
    hal_posix_set_io(hal.in_fd, hal.out_fd);
}

/* Wall-clock microseconds since hal_init (for waits that must end even
 * when the virtual clock stands still). */
static uint32_t posix_wall_us(void)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    int64_t us = (int64_t)(now.tv_sec - hal.start.tv_sec) * 1000000 +
                 (now.tv_nsec - hal.start.tv_nsec) / 1000;
    return (uint32_t)us; /* wraps at 2^32 like the AVR's */
}

uint32_t hal_micros(void)
{
    return hal.readback_fd >= 0 ? hal.virtual_us : posix_wall_us();
}

void hal_watchdog_kick(void)
{
}

uint8_t hal_board_flags(void)
{
    return hal.sensors.have_sample ? 0u : HAL_FLAG_SENSORS_PLACEHOLDER;
}

/* ---- plumbing ---------------------------------------------------------------- */
void hal_posix_set_io(int in_fd, int out_fd)
{
    hal.in_fd = in_fd;
    hal.out_fd = out_fd;
    hal.in_eof = in_fd < 0;
    hal.out_failed = false;
    ring_init(&hal.rx, hal.rx_storage, sizeof hal.rx_storage);
    ring_init(&hal.tx, hal.tx_storage, sizeof hal.tx_storage);
    memset(&hal.counters, 0, sizeof hal.counters);
}

bool hal_posix_input_done(void)
{
    return hal.in_eof && ring_count(&hal.rx) == 0u;
}

bool hal_posix_output_failed(void)
{
    return hal.out_failed;
}

void hal_posix_set_stop_flag(volatile sig_atomic_t *flag)
{
    hal.stop = flag;
}

static bool posix_stopping(void)
{
    return hal.stop != NULL && *hal.stop != 0;
}

bool hal_posix_open_sensors(const char *spec, char *err, size_t err_len)
{
    const bool tick_mode = hal.sensors.tick_mode;
    posix_sensors_close(&hal.sensors);
    const bool ok = posix_sensors_open(&hal.sensors, spec, err, err_len);
    hal.sensors.tick_mode = tick_mode;
    return ok;
}

void hal_posix_close_sensors(void)
{
    const bool tick_mode = hal.sensors.tick_mode;
    posix_sensors_close(&hal.sensors);
    posix_sensors_init_none(&hal.sensors); /* no source: placeholders again */
    hal.sensors.tick_mode = tick_mode;
}

bool hal_posix_open_readback(const char *spec, char *err, size_t err_len)
{
    hal_posix_close_readback();
    int fd = -1;
    bool close_fd = false;
    if (!posix_open_spec(spec, O_WRONLY | O_CREAT | O_TRUNC, &fd, &close_fd, err, err_len)) {
        return false;
    }
    hal.readback_fd = fd;
    hal.readback_close = close_fd;
    hal.readback_failed = false;
    hal.sensors.tick_mode = true;
    return true;
}

void hal_posix_close_readback(void)
{
    if (hal.readback_fd >= 0 && hal.readback_close) {
        close(hal.readback_fd);
    }
    hal.readback_fd = -1;
    hal.readback_close = false;
    hal.sensors.tick_mode = false;
    hal.act_owed = false;
}

bool hal_posix_virtual_clock(void)
{
    return hal.readback_fd >= 0;
}

void hal_posix_inject_sample(const posix_sensor_sample *sample)
{
    hal.sensors.latest = *sample;
    hal.sensors.have_sample = true;
    posix_vbus_set_sample(&hal.bus, sample);
}

static void posix_sensors_update(void)
{
    unsigned before = hal.sensors.lines_ok;
    posix_sensors_poll(&hal.sensors);
    if (hal.sensors.lines_ok != before) {
        posix_vbus_set_sample(&hal.bus, &hal.sensors.latest);
    }
}

/* ---- UART ---------------------------------------------------------------- */
/* Reads what is there now, as far as the RX ring has room; never blocks. */
static void posix_fill_rx(void)
{
    if (hal.in_eof) {
        return;
    }
    uint16_t room = ring_free(&hal.rx);
    if (room == 0u) {
        return;
    }
    struct pollfd pfd = {.fd = hal.in_fd, .events = POLLIN};
    if (poll(&pfd, 1, 0) <= 0) {
        return;
    }
    uint8_t chunk[BOARD_UART_RX_RING];
    ssize_t got = read(hal.in_fd, chunk, room < sizeof chunk ? room : sizeof chunk);
    if (got > 0) {
        for (ssize_t i = 0; i < got; i++) {
            (void)ring_put(&hal.rx, chunk[i]); /* room was checked */
        }
    } else if (got == 0 || (errno != EINTR && errno != EAGAIN)) {
        hal.in_eof = true; /* end of input, or a reset connection */
    }
}

int16_t hal_uart_read(void)
{
    if (ring_count(&hal.rx) == 0u) {
        posix_fill_rx();
    }
    return ring_get(&hal.rx);
}

uint8_t hal_uart_rx_peek(const uint8_t **bytes)
{
    if (ring_count(&hal.rx) == 0u) {
        posix_fill_rx();
    }
    const uint8_t tail = hal.rx.tail, head = hal.rx.head;
    *bytes = &hal.rx.buf[tail];
    return head >= tail ? (uint8_t)(head - tail) : (uint8_t)(hal.rx.mask + 1u - tail);
}

void hal_uart_rx_take(uint8_t n)
{
    hal.rx.tail = (uint8_t)((hal.rx.tail + n) & hal.rx.mask);
}

bool hal_uart_stage(uint8_t byte)
{
    if (ring_stage(&hal.tx, byte)) {
        return true;
    }
    posix_count(&hal.counters.tx_overruns, 1u);
    return false;
}

/* Writes all of buf, waiting for room at most POSIX_WRITE_TIMEOUT_MS in
 * all; on failure the rest is dropped and counted. */
static void posix_write_all(const uint8_t *buf, size_t n)
{
    size_t done = 0;
    int waited_ms = 0;
    while (done < n && !hal.out_failed) {
        struct pollfd pfd = {.fd = hal.out_fd, .events = POLLOUT};
        int ready = poll(&pfd, 1, 100);
        if (ready < 0 && errno != EINTR) {
            hal.out_failed = true;
            break;
        }
        if (ready <= 0) {
            waited_ms += 100;
            if (waited_ms >= POSIX_WRITE_TIMEOUT_MS) {
                fprintf(stderr, "blackbox: output blocked for %d ms; reply dropped\n", waited_ms);
                hal.out_failed = true;
            }
            continue;
        }
        ssize_t put = write(hal.out_fd, buf + done, n - done);
        if (put > 0) {
            done += (size_t)put;
        } else if (put < 0 && errno != EINTR && errno != EAGAIN) {
            hal.out_failed = true; /* EPIPE, ECONNRESET: the reader is gone */
        }
    }
    if (done < n) {
        posix_count(&hal.counters.tx_overruns, (uint16_t)(n - done > UINT16_MAX ? UINT16_MAX : n - done));
    }
}

void hal_uart_commit(void)
{
    ring_commit(&hal.tx);
    uint8_t out[BOARD_UART_TX_RING];
    size_t n = 0;
    for (int16_t b = ring_get(&hal.tx); b >= 0; b = ring_get(&hal.tx)) {
        out[n++] = (uint8_t)b;
    }
    if (n > 0 && hal.out_fd >= 0) {
        posix_write_all(out, n);
    }
}

void hal_uart_discard(void)
{
    ring_discard(&hal.tx);
}

bool hal_uart_rx_can_wait(uint16_t cycles)
{
    (void)cycles;
    return true; /* the pipe or socket buffers whatever arrives meanwhile */
}

uint16_t hal_uart_tx_free(void)
{
    return ring_free(&hal.tx);
}

void hal_uart_get_counters(hal_uart_counters *out)
{
    if (out != NULL) {
        *out = hal.counters;
    }
}

/* ---- idle -------------------------------------------------------------------- */
void hal_posix_set_idle_spin_us(uint32_t us)
{
    hal.spin_us = us;
}


void hal_idle(uint32_t timeout_us)
{
    if (ring_count(&hal.rx) != 0u || hal.in_eof || posix_stopping()) {
        return;
    }
    if (hal.readback_fd >= 0) {
        /* Virtual clock: a TICK already read, or bytes of one, come first. */
        if (hal.sensors.tick_ready || posix_sensors_backlog(&hal.sensors) || hal.ticks_owed ||
            hal.act_owed) {
            return;
        }
    } else if (hal.tick_period_us != 0u) {
        /* Wall clock: wake for the next tick. */
        const int32_t until = (int32_t)(hal.tick_next_us - posix_wall_us());
        const uint32_t wait = until > 0 ? (uint32_t)until : 0u;
        if (wait < timeout_us) {
            timeout_us = wait;
        }
    }
    struct pollfd pfd[2] = {
        {.fd = hal.in_fd, .events = POLLIN},
        {.fd = posix_sensors_fd(&hal.sensors), .events = POLLIN},
    };
    const nfds_t count = pfd[1].fd >= 0 ? 2 : 1;
    int ready = 0;
    /* On the virtual clock the next TICK comes only once the host has
     * integrated a physics step (hundreds of microseconds), and the runner
     * does that while the box runs its own step: spinning here would only
     * take a core from the host. */
    const uint32_t spin_cap = hal.readback_fd >= 0 ? 0u : hal.spin_us;
    const uint32_t spin_us = timeout_us < spin_cap ? timeout_us : spin_cap;
    for (uint32_t start = posix_wall_us(); ready == 0 && posix_wall_us() - start < spin_us;) {
        ready = poll(pfd, count, 0);
        if (ready == 0) {
            sched_yield(); /* a process waiting for this core goes first */
        }
    }
    /* Round up, so a short wait still waits; cap at 1 s so a stop flag set
     * by a signal that poll() did not see is still noticed. */
    uint32_t timeout_ms = (timeout_us + 999u) / 1000u;
    int ms = (int)(timeout_ms > 1000u ? 1000u : timeout_ms);
    if (ready == 0) {
        ready = poll(pfd, count, ms);
    }
    if (ready <= 0) {
        return; /* time-out or a signal */
    }
    if (pfd[1].fd >= 0 && pfd[1].revents != 0 && hal.readback_fd < 0) {
        posix_sensors_update(); /* virtual clock: hal_tick_take reads them */
    }
    if (pfd[0].revents != 0) {
        posix_fill_rx();
    }
}

/* ---- inner-loop timer ------------------------------------------------------- */
void hal_tick_start(uint32_t period_us)
{
    hal.tick_period_us = period_us;
    hal.tick_next_us = hal_micros() + period_us;
    hal.ticks_owed = 0;
}

/* Virtual clock: reads the next TICK line, if one is there, shows its
 * sample on the bus and moves the clock to its time, counting the ticks
 * due on the way. A TICK back in time only changes the sample. */
static void posix_take_tick_line(void)
{
    posix_sensors_poll(&hal.sensors);
    if (!hal.sensors.tick_ready) {
        return;
    }
    hal.sensors.tick_ready = false;
    posix_vbus_set_sample(&hal.bus, &hal.sensors.latest);
    const uint32_t t_us = hal.sensors.tick_us;
    if ((int32_t)(t_us - hal.virtual_us) > 0) {
        while (hal.tick_period_us != 0u && (int32_t)(t_us - hal.tick_next_us) >= 0) {
            hal.ticks_owed++;
            hal.tick_next_us += hal.tick_period_us;
        }
        hal.virtual_us = t_us;
    }
    hal.act_owed = true;
}

uint8_t hal_tick_take(void)
{
    if (hal.readback_fd >= 0) {
        if (hal.ticks_owed == 0u && !hal.act_owed) {
            /* Every protocol byte the host wrote before this TICK is served
             * first, so a CTRL always precedes the ACT of the TICK that
             * followed its DATA: the same answers at the same steps, run
             * after run, however the two pipes' reads interleave. */
            posix_fill_rx();
            if (ring_count(&hal.rx) != 0u) {
                return 0;
            }
            posix_take_tick_line();
        }
        const uint32_t n = hal.ticks_owed > UINT8_MAX ? UINT8_MAX : hal.ticks_owed;
        hal.ticks_owed -= n;
        return (uint8_t)n;
    }
    if (hal.tick_period_us == 0u) {
        return 0;
    }
    uint32_t n = 0;
    const uint32_t now = posix_wall_us();
    while ((int32_t)(now - hal.tick_next_us) >= 0 && n < POSIX_WALL_TICKS_MAX) {
        n++;
        hal.tick_next_us += hal.tick_period_us;
    }
    if ((int32_t)(now - hal.tick_next_us) >= 0) {
        hal.tick_next_us = now + hal.tick_period_us; /* stalled: skip, do not race */
    }
    return (uint8_t)n;
}

/* ACT,<t_us>,s0,s1,s2,s3,cx,cz */
static void posix_write_act(void)
{
    const uint16_t *pin = host_outputs_pins(&hal.out, hal.virtual_us);
    char line[128];
    int n = snprintf(line, sizeof line, "ACT,%lu,%u,%u,%u,%u,%.6f,%.6f\n",
                     (unsigned long)hal.virtual_us, pin[0], pin[1],
                     pin[2], pin[3], (double)hal.out.coil_q15[0] / 32767.0,
                     (double)hal.out.coil_q15[1] / 32767.0);
    for (int done = 0, tries = 0; done < n && !hal.readback_failed && tries < 1000; tries++) {
        ssize_t put = write(hal.readback_fd, line + done, (size_t)(n - done));
        if (put > 0) {
            done += (int)put;
        } else if (put < 0 && errno != EINTR && errno != EAGAIN) {
            hal.readback_failed = true;
            fprintf(stderr, "blackbox: readback: %s\n", strerror(errno));
        }
    }
}

void hal_tick_done(void)
{
    if (hal.readback_fd >= 0 && hal.act_owed && hal.ticks_owed == 0u) {
        hal.act_owed = false;
        posix_write_act();
    }
}

/* ---- TWI ------------------------------------------------------------------- */
hal_status hal_twi_read_registers(const hal_twi_dev *dev, uint8_t reg,
                                  uint8_t *buf, uint8_t len)
{
    if (dev == NULL || buf == NULL || len == 0u || len > POSIX_TWI_MAX_LEN || dev->address > 0x7Fu) {
        return HAL_ERR_ARG;
    }
    /* The latest line the host has written is what this read sees (on the
     * virtual clock: the TICK being run). */
    if (hal.readback_fd < 0) {
        posix_sensors_update();
    }
    return posix_vbus_read(&hal.bus, dev->address, reg, buf, len);
}

hal_status hal_twi_write_register(const hal_twi_dev *dev, uint8_t reg,
                                  uint8_t value)
{
    if (dev == NULL || dev->address > 0x7Fu) {
        return HAL_ERR_ARG;
    }
    return posix_vbus_write(&hal.bus, dev->address, reg, value);
}

/* ---- actuators (nothing to drive: keep the values) ------------------------ */
void hal_servo_write_us(uint8_t ch, uint16_t pulse_us)
{
    host_outputs_servo(&hal.out, ch, pulse_us);
}

void hal_coil_write(uint8_t ch, int16_t duty_q15)
{
    host_outputs_coil(&hal.out, ch, duty_q15);
}

uint16_t hal_posix_servo_us(uint8_t ch)
{
    return ch < BOARD_SERVO_COUNT ? hal.out.servo_us[ch] : 0u;
}

int16_t hal_posix_coil_duty(uint8_t ch)
{
    return ch < BOARD_COIL_COUNT ? hal.out.coil_q15[ch] : 0;
}

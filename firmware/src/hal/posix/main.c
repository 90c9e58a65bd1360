/* main.c: the native (SIL) black box, build/native/blackbox.
 *
 *   blackbox                    protocol on stdin, CTRL on stdout
 *   blackbox --tcp PORT         serve 127.0.0.1:PORT, one client at a time (the newest)
 *   blackbox --sensors SOURCE   SENS lines from a file, a FIFO or fd:N
 *   blackbox --sensors fd:N --readback fd:M   the virtual clock: TICK lines
 *                               in, ACT lines out (docs/physical-loop.md)
 *
 * Runs app_init() then app_poll() until the input ends (stdin mode) or a
 * SIGTERM/SIGINT arrives (both modes); exits 0. Bad arguments exit 2.
 */
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>
#include <arpa/inet.h>

#include "app/app.h"
#include "hal/hal.h"
#include "hal/posix/hal_posix.h"

#define MAIN_EXIT_USAGE 2

typedef struct {
    const char *tcp_port;   /* NULL: stdin/stdout */
    const char *sensors;    /* NULL: no sensor source */
    const char *readback;   /* NULL: wall clock */
    const char *terminator; /* NULL: newline unless stdout is a terminal */
    const char *spin_us;    /* NULL: hal_idle's default spin */
    bool pad;               /* pad replies to 512 bytes */
} main_options;

/* The block terminator for the app, from --terminator's name. */
static bool main_terminator(const char *name, uint8_t *out)
{
    static const struct {
        const char *name;
        uint8_t byte;
    } names[] = {{"nul", '\0'}, {"semicolon", ';'}, {"newline", '\n'}, {"cr", '\r'}};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        if (strcmp(name, names[i].name) == 0) {
            *out = names[i].byte;
            return true;
        }
    }
    return false;
}

static volatile sig_atomic_t main_stop;

static void main_on_signal(int sig)
{
    (void)sig;
    main_stop = 1;
}

static void main_usage(FILE *to)
{
    fputs("usage: blackbox [--tcp PORT] [--sensors PATH|fd:N] [--readback PATH|fd:N]\n"
          "                [--terminator T] [--pad] [--spin-us US]\n"
          "  The moonloop black box firmware, native build (software in the loop).\n"
          "  Without --tcp it reads Moon2.0 blocks on stdin and writes its replies on\n"
          "  stdout, one block per line unless stdout is a terminal, until stdin ends.\n"
          "  --tcp PORT       serve the protocol on 127.0.0.1:PORT instead (0: any free\n"
          "                   port, printed on stderr); one client at a time, each\n"
          "                   served from a fresh app_init() until it disconnects\n"
          "                   or another client connects (the newest wins);\n"
          "                   stops on SIGTERM or SIGINT\n"
          "  --sensors SRC    sensor samples, one line each, the latest wins:\n"
          "                   SENS,gx,gy,gz,ax,ay,az,temp_c  (rad/s, m/s^2, deg C)\n"
          "                   SRC: a file, a FIFO, or fd:N for an inherited descriptor;\n"
          "                   without it the sensors read zeros (DIAG flags it)\n"
          "  --readback DST   run on a virtual clock (needs --sensors): the sensor\n"
          "                   source then carries\n"
          "                   TICK,t_us,gx,gy,gz,ax,ay,az,temp_c[,bx,by,bz]\n"
          "                   lines (bx, by, bz: an HMC5883L's field in tesla, all\n"
          "                   three or none; without them no magnetometer answers),\n"
          "                   each moving the clock to t_us (whole us since\n"
          "                   start) and running the timer ticks due on the way with\n"
          "                   the sensors showing its values; after each TICK the box\n"
          "                   writes on DST (a path, or fd:N)\n"
          "                   ACT,t_us,s0,s1,s2,s3,cx,cz\n"
          "                   the four servo pulses (us) and the two coil duties\n"
          "                   (-1..1); without it: the wall clock and SENS lines\n"
          "  --terminator T   end each reply with nul (as Moon2.0 does), semicolon,\n"
          "                   newline or cr; default newline, or nul on a terminal\n"
          "  --pad            pad each reply to 512 bytes with 'A' after its terminator\n"
          "  --spin-us US     poll the input this long (0..100000 us, default 300,\n"
          "                   yielding the core each time) before sleeping on it;\n"
          "                   0 where boxes share the cores with other runs\n"
          "  --help           this text\n",
          to);
}

/* Returns 0, or MAIN_EXIT_USAGE after saying what is wrong. */
static int main_parse(int argc, char **argv, main_options *opt, bool *help)
{
    memset(opt, 0, sizeof *opt);
    *help = false;
    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i];
        const char **slot = NULL;
        if (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0) {
            *help = true;
            return 0;
        } else if (strcmp(arg, "--tcp") == 0) {
            slot = &opt->tcp_port;
        } else if (strcmp(arg, "--sensors") == 0) {
            slot = &opt->sensors;
        } else if (strcmp(arg, "--readback") == 0) {
            slot = &opt->readback;
        } else if (strcmp(arg, "--terminator") == 0) {
            slot = &opt->terminator;
        } else if (strcmp(arg, "--spin-us") == 0) {
            slot = &opt->spin_us;
        } else if (strcmp(arg, "--pad") == 0) {
            opt->pad = true;
            continue;
        } else {
            fprintf(stderr, "blackbox: unknown argument '%s' (try --help)\n", arg);
            return MAIN_EXIT_USAGE;
        }
        if (i + 1 >= argc) {
            fprintf(stderr, "blackbox: %s needs a value (try --help)\n", arg);
            return MAIN_EXIT_USAGE;
        }
        if (*slot != NULL) {
            fprintf(stderr, "blackbox: %s given twice\n", arg);
            return MAIN_EXIT_USAGE;
        }
        *slot = argv[++i];
    }
    return 0;
}

/* A whole decimal number 0..max, all of text. */
static bool main_uint(const char *text, long max, uint32_t *out)
{
    char *end = NULL;
    errno = 0;
    long v = strtol(text, &end, 10);
    if (end == text || *end != '\0' || errno != 0 || v < 0 || v > max) {
        return false;
    }
    *out = (uint32_t)v;
    return true;
}

static void main_install_signals(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = main_on_signal; /* no SA_RESTART: poll/accept return EINTR */
    sigemptyset(&sa.sa_mask);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);       /* a vanished reader is an error, not a death */
    hal_posix_set_stop_flag(&main_stop);
}

/* A client waits on the listener (-1: none to watch). */
static bool main_client_waiting(int listener)
{
    struct pollfd pfd = {.fd = listener, .events = POLLIN};
    return listener >= 0 && poll(&pfd, 1, 0) > 0 && (pfd.revents & POLLIN) != 0;
}

/* One session: a fresh application on these descriptors until the input
 * ends, the output fails, a stop is asked, or (TCP) another client
 * connects: the newest client wins, as a serial port reopened does, so an
 * idle or forgotten connection can never hold the box from the real run. */
static void main_serve(int in_fd, int out_fd, uint8_t terminator, bool pad, int listener)
{
    hal_posix_set_io(in_fd, out_fd);
    app_init();
    app_set_terminator(terminator);
    app_set_padding(pad);
    while (!main_stop && !hal_posix_input_done() && !hal_posix_output_failed()) {
        app_poll();
        if (main_client_waiting(listener)) {
            fputs("blackbox: another client connected: closing this one\n", stderr);
            break;
        }
    }
}

static int main_listen(uint16_t port)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) {
        fprintf(stderr, "blackbox: socket: %s\n", strerror(errno));
        return -1;
    }
    fcntl(fd, F_SETFD, FD_CLOEXEC);
    int one = 1;
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    struct sockaddr_in addr;
    memset(&addr, 0, sizeof addr);
    addr.sin_family = AF_INET;
    addr.sin_port = htons(port);
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (bind(fd, (struct sockaddr *)&addr, sizeof addr) < 0 || listen(fd, 1) < 0) {
        fprintf(stderr, "blackbox: cannot listen on 127.0.0.1:%u: %s\n", port, strerror(errno));
        close(fd);
        return -1;
    }
    socklen_t len = sizeof addr;
    getsockname(fd, (struct sockaddr *)&addr, &len);
    fprintf(stderr, "blackbox: listening on 127.0.0.1:%u\n", ntohs(addr.sin_port));
    return fd;
}

static int main_tcp(uint16_t port, uint8_t terminator, bool pad)
{
    int listener = main_listen(port);
    if (listener < 0) {
        return 1;
    }
    while (!main_stop) {
        /* Wake at least every second to see a stop that raced the poll. */
        struct pollfd pfd = {.fd = listener, .events = POLLIN};
        if (poll(&pfd, 1, 1000) <= 0) {
            continue;
        }
        int client = accept(listener, NULL, NULL);
        if (client < 0) {
            continue; /* EINTR, or a client that went away before accept */
        }
        main_serve(client, client, terminator, pad, listener);
        close(client);
    }
    close(listener);
    return 0;
}

int main(int argc, char **argv)
{
    main_install_signals(); /* first: a stop may come at any time */
    main_options opt;
    bool help;
    int rc = main_parse(argc, argv, &opt, &help);
    if (rc != 0) {
        return rc;
    }
    if (help) {
        main_usage(stdout);
        return 0;
    }
    uint32_t port = 0;
    if (opt.tcp_port != NULL && !main_uint(opt.tcp_port, 65535, &port)) {
        fprintf(stderr, "blackbox: --tcp: '%s' is not a port number (0..65535)\n", opt.tcp_port);
        return MAIN_EXIT_USAGE;
    }
    uint32_t spin_us = 0;
    if (opt.spin_us != NULL && !main_uint(opt.spin_us, 100000, &spin_us)) {
        fprintf(stderr, "blackbox: --spin-us: '%s' is not a whole number of us (0..100000)\n",
                opt.spin_us);
        return MAIN_EXIT_USAGE;
    }
    if (opt.readback != NULL) {
        char err[200];
        if (opt.sensors == NULL) {
            fprintf(stderr, "blackbox: --readback needs --sensors (the TICK lines come there)\n");
            return MAIN_EXIT_USAGE;
        }
        if (!hal_posix_open_readback(opt.readback, err, sizeof err)) {
            fprintf(stderr, "blackbox: --readback: %s\n", err);
            return MAIN_EXIT_USAGE;
        }
    }
    if (opt.sensors != NULL) {
        char err[200];
        if (!hal_posix_open_sensors(opt.sensors, err, sizeof err)) {
            fprintf(stderr, "blackbox: --sensors: %s\n", err);
            return MAIN_EXIT_USAGE;
        }
    }
    /* One block per line unless stdout is a terminal (or the user says). */
    uint8_t terminator = opt.tcp_port != NULL || !isatty(STDOUT_FILENO) ? '\n' : '\0';
    if (opt.terminator != NULL && !main_terminator(opt.terminator, &terminator)) {
        fprintf(stderr, "blackbox: --terminator: '%s' is not nul, semicolon, newline or cr\n",
                opt.terminator);
        return MAIN_EXIT_USAGE;
    }
    hal_init();
    if (opt.spin_us != NULL) {
        hal_posix_set_idle_spin_us(spin_us);
    }
    if (opt.tcp_port != NULL) {
        rc = main_tcp((uint16_t)port, terminator, opt.pad);
    } else {
        main_serve(STDIN_FILENO, STDOUT_FILENO, terminator, opt.pad, -1);
    }
    hal_posix_close_sensors();
    hal_posix_close_readback();
    return rc;
}

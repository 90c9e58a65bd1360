/* mb_lockstep.c: command parsing and the run-until-answered loop. */
#include "mb_lockstep.h"

#include <ctype.h>
#include <errno.h>
#include <inttypes.h>
#include <stdlib.h>
#include <string.h>

#include "mb_report.h"

#define MB_LINE_MAX 70000u          /* a few 512-byte blocks in hex */
#define MB_MAX_ARGS 16u  /* step with the magnetometer field takes 13 */
#define MB_MAX_RUN_SECONDS 600u     /* one command never runs longer (emulated) */

typedef struct {
    uint32_t replies_wanted;
} mb_xfer_goal;

/* A lockstep session: the board, and where the last `step` was meant to end,
 * so that steps keep exact time although the core stops only between
 * instructions (a few cycles past the target). */
typedef struct {
    mb_board *board;
    uint64_t step_end;   /* target cycle of the last step; 0: none since run/xfer/reset */
} mb_session;

static void mb_reply_error(FILE *out, const char *fmt, const char *arg)
{
    fputs("{\"ok\":false,\"error\":\"", out);
    char msg[256];
    snprintf(msg, sizeof msg, fmt, arg ? arg : "");
    for (const char *p = msg; *p; p++) {
        if (*p == '"' || *p == '\\')
            fputc('\\', out);
        fputc(isprint((unsigned char)*p) ? *p : '?', out);
    }
    fputs("\"}\n", out);
    fflush(out);
}

static void mb_reply_ok(mb_board *b, FILE *out)
{
    fputs("{\"ok\":true,", out);
    mb_report_state(b, out);
    fputs("}\n", out);
    fflush(out);
}

static bool mb_parse_double(const char *s, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end || errno)
        return false;
    *out = v;
    return true;
}

static bool mb_parse_u64(const char *s, uint64_t *out)
{
    char *end;
    errno = 0;
    if (!isdigit((unsigned char)*s))
        return false;
    unsigned long long v = strtoull(s, &end, 10);
    if (*end || errno)
        return false;
    *out = v;
    return true;
}

static int mb_hex_digit(char c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    c = (char)tolower((unsigned char)c);
    return c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
}

/* Decodes hex in place; "-" is the empty string. Returns the byte count
 * or -1 when the text is not whole bytes of hex. */
static long mb_unhex(char *text)
{
    if (strcmp(text, "-") == 0)
        return 0;
    size_t n = strlen(text);
    if (n % 2)
        return -1;
    uint8_t *bytes = (uint8_t *)text;
    for (size_t i = 0; i < n; i += 2) {
        int hi = mb_hex_digit(text[i]), lo = mb_hex_digit(text[i + 1]);
        if (hi < 0 || lo < 0)
            return -1;
        bytes[i / 2] = (uint8_t)(hi << 4 | lo);
    }
    return (long)(n / 2);
}

static bool mb_answered(const mb_board *b, void *ctx)
{
    const mb_xfer_goal *g = ctx;
    return b->uart.rxq_count == 0 && b->uart.terminators >= g->replies_wanted;
}

/* target: the cycle a step aimed at, reported by `step` only (NULL).
 * brief: only the readback after the stamps (`pstep` when no block ended). */
static void mb_reply_exchange_as(mb_board *b, FILE *out, bool answered, const uint64_t *target,
                                 bool brief)
{
    const mb_uart *u = &b->uart;
    fprintf(out, "{\"ok\":true,\"answered\":%s,\"out\":\"", answered ? "true" : "false");
    mb_report_hex(out, u->tx, u->tx_len);
    fprintf(out, "\",\"rx_first\":%" PRIu64 ",\"rx_last\":%" PRIu64 ",\"tx_first\":%" PRIu64
                 ",\"tx_last\":%" PRIu64 ",\"replies\":%" PRIu32 ",",
            u->rx_first, u->rx_last, u->tx_first, u->tx_last, u->terminators);
    if (target)
        fprintf(out, "\"target\":%" PRIu64 ",", *target);
    if (brief)
        mb_report_readback(b, out);
    else
        mb_report_state(b, out);
    fputs("}\n", out);
    fflush(out);
}

static void mb_reply_exchange(mb_board *b, FILE *out, bool answered, const uint64_t *target)
{
    mb_reply_exchange_as(b, out, answered, target, false);
}

static bool mb_check_cycles(mb_board *b, uint64_t cycles, FILE *out)
{
    uint64_t cap = (uint64_t)MB_MAX_RUN_SECONDS * b->avr->frequency;
    if (cycles == 0 || cycles > cap) {
        char text[32];
        snprintf(text, sizeof text, "%" PRIu64, cap);
        mb_reply_error(out, "cycle count must be 1..%s", text);
        return false;
    }
    return true;
}

/* xfer HEX MAX_CYCLES [REPLIES] */
static void mb_cmd_xfer(mb_board *b, char **argv, unsigned argc, FILE *out)
{
    uint64_t max_cycles, replies = 1;
    if (argc < 3 || argc > 4 || !mb_parse_u64(argv[2], &max_cycles) ||
        (argc == 4 && !mb_parse_u64(argv[3], &replies))) {
        mb_reply_error(out, "usage: xfer HEX|- MAX_CYCLES [REPLIES]", NULL);
        return;
    }
    if (!mb_check_cycles(b, max_cycles, out))
        return;
    long n = mb_unhex(argv[1]);
    if (n < 0) {
        mb_reply_error(out, "xfer: bytes must be hex digit pairs (or - for none)", NULL);
        return;
    }
    mb_uart_take(&b->uart);
    if (mb_uart_queue(&b->uart, (const uint8_t *)argv[1], (uint32_t)n) != (uint32_t)n) {
        mb_uart_flush_rx(&b->uart);
        mb_reply_error(out, "xfer: more bytes than the board's receive queue holds", NULL);
        return;
    }
    mb_xfer_goal goal = { .replies_wanted = (uint32_t)replies };
    bool alive = mb_board_run(b, b->avr->cycle + max_cycles, mb_answered, &goal);
    if (!alive) {
        mb_reply_error(out, "the MCU stopped (%s): see stderr", mb_board_state_name(b));
        return;
    }
    mb_reply_exchange(b, out, mb_answered(b, &goal), NULL);
}

/* run CYCLES */
static void mb_cmd_run(mb_board *b, char **argv, unsigned argc, FILE *out)
{
    uint64_t cycles;
    if (argc != 2 || !mb_parse_u64(argv[1], &cycles)) {
        mb_reply_error(out, "usage: run CYCLES", NULL);
        return;
    }
    if (!mb_check_cycles(b, cycles, out))
        return;
    mb_uart_take(&b->uart);
    if (!mb_board_run(b, b->avr->cycle + cycles, NULL, NULL)) {
        mb_reply_error(out, "the MCU stopped (%s): see stderr", mb_board_state_name(b));
        return;
    }
    mb_reply_exchange(b, out, b->uart.terminators > 0, NULL);
}

static bool mb_parse_values(char **argv, double *v, unsigned count, FILE *out, const char *cmd)
{
    for (unsigned i = 0; i < count; i++) {
        if (!mb_parse_double(argv[i], &v[i])) {
            char what[64];
            snprintf(what, sizeof what, "%s: '%%s' is not a number", cmd);
            mb_reply_error(out, what, argv[i]);
            return false;
        }
    }
    return true;
}

static bool mb_parse_sensor_values(char **argv, double v[7], FILE *out, const char *cmd)
{
    return mb_parse_values(argv, v, 7, out, cmd);
}

static bool mb_parse_mag_values(char **argv, double v[3], FILE *out, const char *cmd)
{
    return mb_parse_values(argv, v, 3, out, cmd);
}

/* v[7..9], the magnetometer's field, when with_mag; else no magnetometer. */
static void mb_set_parts(mb_board *b, const double v[10], bool with_mag)
{
    mb_itg3200_set(&b->gyro, v, v[6]);
    mb_lis331hh_set(&b->accel, v + 3);
    mb_hmc5883l_set(&b->mag, with_mag ? v + 7 : NULL);
}

/* The cycle a step of `cycles` ends at: the last step's target when the
 * core is still just past it (no other command ran time on), else now. */
static uint64_t mb_step_target(const mb_session *s, uint64_t cycles)
{
    uint64_t now = s->board->avr->cycle;
    uint64_t base = (s->step_end != 0 && s->step_end <= now) ? s->step_end : now;
    return base + cycles;
}

/* step CYCLES GX GY GZ AX AY AZ TEMP [BX BY BZ] HEX|-: one physics step in
 * one round trip. The parts show the values (BX BY BZ, tesla: the
 * magnetometer's field; without them it is off the bus), the bytes join the
 * receive queue (fed at the line rate, on across later steps if need be),
 * the core runs CYCLES.
 * pstep (brief): the same step; unless the firmware ended a block (sent a
 * terminator) during it, the answer stops after the readback (servo_us,
 * coil_duty, cycle, freq), a third of the full answer to write and parse. */
static void mb_cmd_step(mb_session *s, char **argv, unsigned argc, FILE *out, bool brief)
{
    mb_board *b = s->board;
    uint64_t cycles;
    double v[10];
    const bool with_mag = argc == 13;
    if ((argc != 10 && !with_mag) || !mb_parse_u64(argv[1], &cycles)) {
        mb_reply_error(out, brief ? "usage: pstep CYCLES GX GY GZ AX AY AZ TEMP [BX BY BZ] HEX|-"
                                  : "usage: step CYCLES GX GY GZ AX AY AZ TEMP [BX BY BZ] HEX|-", NULL);
        return;
    }
    if (!mb_check_cycles(b, cycles, out) || !mb_parse_sensor_values(argv + 2, v, out, argv[0]) ||
        (with_mag && !mb_parse_mag_values(argv + 9, v + 7, out, argv[0])))
        return;
    char *payload = argv[argc - 1];
    long n = mb_unhex(payload);
    if (n < 0) {
        mb_reply_error(out, "step: bytes must be hex digit pairs (or - for none)", NULL);
        return;
    }
    if ((uint32_t)n > mb_uart_room(&b->uart)) {
        mb_reply_error(out, "step: more bytes than the board's receive queue has room for", NULL);
        return;
    }
    mb_set_parts(b, v, with_mag);
    mb_uart_take(&b->uart);
    mb_uart_queue(&b->uart, (const uint8_t *)payload, (uint32_t)n);
    uint64_t target = mb_step_target(s, cycles);
    if (!mb_board_run(b, target, NULL, NULL)) {
        s->step_end = 0;
        mb_reply_error(out, "the MCU stopped (%s): see stderr", mb_board_state_name(b));
        return;
    }
    s->step_end = target;
    const bool answered = b->uart.terminators > 0;
    mb_reply_exchange_as(b, out, answered, &target, brief && !answered);
}

/* sensors GX GY GZ AX AY AZ TEMP [BX BY BZ]: rad/s, m/s^2, deg C, tesla */
static void mb_cmd_sensors(mb_board *b, char **argv, unsigned argc, FILE *out)
{
    double v[10];
    const bool with_mag = argc == 11;
    if (argc != 8 && !with_mag) {
        mb_reply_error(out, "usage: sensors GX GY GZ AX AY AZ TEMP [BX BY BZ] (rad/s, m/s^2, C, T)",
                       NULL);
        return;
    }
    if (!mb_parse_sensor_values(argv + 1, v, out, "sensors") ||
        (with_mag && !mb_parse_mag_values(argv + 8, v + 7, out, "sensors")))
        return;
    mb_set_parts(b, v, with_mag);
    mb_reply_ok(b, out);
}

/* stack ADDR: painted bytes from ADDR up (docs/hil.md) */
static void mb_cmd_stack(mb_board *b, char **argv, unsigned argc, FILE *out)
{
    char *end = NULL;
    const unsigned long from = argc == 2 ? strtoul(argv[1], &end, 0) : 0;
    if (argc != 2 || end == argv[1] || *end != '\0') {
        mb_reply_error(out, "usage: stack ADDR (the end of .bss, e.g. 0x3ef)", NULL);
        return;
    }
    fprintf(out, "{\"ok\":true,\"from\":%lu,\"untouched\":%" PRIu32 "}\n", from,
            mb_board_untouched_from(b, (uint32_t)from));
    fflush(out);
}

/* fault gyro|accel|mag none|absent|stuck|nack */
static void mb_cmd_fault(mb_board *b, char **argv, unsigned argc, FILE *out)
{
    mb_fault f;
    if (argc != 3 || !mb_fault_parse(argv[2], &f)) {
        mb_reply_error(out, "usage: fault gyro|accel|mag none|absent|stuck|nack", NULL);
        return;
    }
    if (strcmp(argv[1], "gyro") == 0)
        mb_itg3200_set_fault(&b->gyro, f);
    else if (strcmp(argv[1], "accel") == 0)
        mb_lis331hh_set_fault(&b->accel, f);
    else if (strcmp(argv[1], "mag") == 0)
        mb_hmc5883l_set_fault(&b->mag, f);
    else {
        mb_reply_error(out, "fault: no part '%s' (gyro, accel or mag)", argv[1]);
        return;
    }
    mb_reply_ok(b, out);
}

/* flip INDEX BIT: a frame with one data bit flipped on the line. */
static void mb_cmd_flip(mb_board *b, char **argv, unsigned argc, FILE *out)
{
    uint64_t index, bit;
    if (argc != 3 || !mb_parse_u64(argv[1], &index) || !mb_parse_u64(argv[2], &bit) ||
        index > MB_UART_RXQ || bit > 7u) {
        mb_reply_error(out, "usage: flip INDEX BIT (INDEX: bytes after those queued, "
                            "at most the queue's size; BIT: data bit 0..7)", NULL);
        return;
    }
    mb_uart_flip(&b->uart, (uint32_t)index, (uint8_t)bit);
    mb_reply_ok(b, out);
}

static unsigned mb_split(char *line, char **argv)
{
    unsigned argc = 0;
    for (char *tok = strtok(line, " \t\r\n"); tok && argc < MB_MAX_ARGS;
         tok = strtok(NULL, " \t\r\n"))
        argv[argc++] = tok;
    return argc;
}

/* Returns false on `quit`. */
static bool mb_dispatch(mb_session *s, char *line, FILE *out)
{
    mb_board *b = s->board;
    char *argv[MB_MAX_ARGS];
    unsigned argc = mb_split(line, argv);
    if (argc == 0)
        return true;
    const char *cmd = argv[0];
    if (strcmp(cmd, "step") == 0 || strcmp(cmd, "pstep") == 0) {
        mb_cmd_step(s, argv, argc, out, cmd[0] == 'p');
        return true;
    }
    if (strcmp(cmd, "xfer") == 0 || strcmp(cmd, "run") == 0 || strcmp(cmd, "reset") == 0)
        s->step_end = 0; /* time moved on (or restarted) outside the steps */
    if (strcmp(cmd, "xfer") == 0)
        mb_cmd_xfer(b, argv, argc, out);
    else if (strcmp(cmd, "run") == 0)
        mb_cmd_run(b, argv, argc, out);
    else if (strcmp(cmd, "sensors") == 0)
        mb_cmd_sensors(b, argv, argc, out);
    else if (strcmp(cmd, "fault") == 0)
        mb_cmd_fault(b, argv, argc, out);
    else if (strcmp(cmd, "flip") == 0)
        mb_cmd_flip(b, argv, argc, out);
    else if (strcmp(cmd, "stack") == 0)
        mb_cmd_stack(b, argv, argc, out);
    else if (strcmp(cmd, "state") == 0 || strcmp(cmd, "hello") == 0)
        mb_reply_ok(b, out);
    else if (strcmp(cmd, "reset") == 0) {
        mb_board_reset(b);
        mb_reply_ok(b, out);
    } else if (strcmp(cmd, "quit") == 0) {
        mb_reply_ok(b, out);
        return false;
    } else
        mb_reply_error(out, "unknown command '%s' (step pstep xfer run sensors fault flip stack state reset quit)", cmd);
    return true;
}

int mb_lockstep_serve(mb_board *b, FILE *in, FILE *out)
{
    static char line[MB_LINE_MAX];
    mb_session session = { .board = b, .step_end = 0 };
    while (fgets(line, sizeof line, in)) {
        size_t len = strlen(line);
        if (len == sizeof line - 1 && line[len - 1] != '\n') {
            int c;
            do
                c = fgetc(in);
            while (c != EOF && c != '\n');
            mb_reply_error(out, "line too long (limit %s characters)", "69999");
            continue;
        }
        if (!mb_dispatch(&session, line, out))
            return 0;
        if (!mb_board_alive(b))
            return 1;
    }
    return 0;
}

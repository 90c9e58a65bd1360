/* mb_report.c: actuators and counters in physical units, as JSON. */
#include "mb_report.h"

#include <inttypes.h>

void mb_report_hex(FILE *out, const uint8_t *bytes, size_t n)
{
    static const char digits[] = "0123456789abcdef";
    for (size_t i = 0; i < n; i++) {
        fputc(digits[bytes[i] >> 4], out);
        fputc(digits[bytes[i] & 15u], out);
    }
}

static void mb_report_servos(const mb_board *b, FILE *out)
{
    const mb_acts *a = &b->acts;
    /* servo_us: as scheduled in OCR1A (the truth: simavr's pin edges lag
     * after OCR1A writes); servo_pin_us: as measured on the pins. */
    fputs("\"servo_us\":[", out);
    for (unsigned ch = 0; ch < MB_SERVO_COUNT; ch++)
        fprintf(out, "%s%.4f", ch ? "," : "", mb_acts_servo_intended_us(a, ch));
    fputs("],\"servo_pin_us\":[", out);
    for (unsigned ch = 0; ch < MB_SERVO_COUNT; ch++)
        fprintf(out, "%s%.4f", ch ? "," : "", mb_acts_servo_us(a, ch));
    fputs("],\"servo_period_us\":[", out);
    for (unsigned ch = 0; ch < MB_SERVO_COUNT; ch++)
        fprintf(out, "%s%.4f", ch ? "," : "", mb_acts_servo_period_us(a, ch));
    fputs("],\"servo_pulses\":[", out);
    for (unsigned ch = 0; ch < MB_SERVO_COUNT; ch++)
        fprintf(out, "%s%" PRIu32, ch ? "," : "", a->servo[ch].pulses);
    fputs("],\"servo_changed\":[", out);
    for (unsigned ch = 0; ch < MB_SERVO_COUNT; ch++)
        fprintf(out, "%s%" PRIu64, ch ? "," : "", a->servo[ch].changed);
    fputs("]", out);
}

static void mb_report_coils(const mb_board *b, FILE *out)
{
    const mb_acts *a = &b->acts;
    fprintf(out, ",\"coil_duty\":[%.6f,%.6f],\"coil_changed\":[%" PRIu64 ",%" PRIu64 "]"
                 ",\"coil_period_us\":%.4f",
            mb_acts_coil_duty(a, 0), mb_acts_coil_duty(a, 1), a->coil[0].changed,
            a->coil[1].changed, mb_acts_coil_period_us(a));
}

static void mb_report_counters(const mb_board *b, FILE *out)
{
    const mb_uart *u = &b->uart;
    const mb_twi *t = &b->twi;
    fprintf(out,
            "\"counters\":{\"uart_rx\":%" PRIu64 ",\"uart_tx\":%" PRIu64
            ",\"uart_rx_pending\":%" PRIu32 ",\"uart_tx_lost\":%" PRIu32
            ",\"rxen_waits\":%" PRIu64 ",\"twi_starts\":%" PRIu32 ",\"twi_bytes\":%" PRIu32
            ",\"twi_status_fixed\":%" PRIu32 ",\"twi_bytes_retimed\":%" PRIu32
            ",\"gyro_transactions\":%" PRIu32 ",\"gyro_nacks\":%" PRIu32
            ",\"accel_transactions\":%" PRIu32 ",\"accel_nacks\":%" PRIu32
            ",\"mag_transactions\":%" PRIu32 ",\"mag_nacks\":%" PRIu32
            ",\"resets\":%" PRIu32 ",\"uart_flipped\":%" PRIu64
            ",\"uart_parity_flagged\":%" PRIu64 ",\"uart_rx_chip_overruns\":%" PRIu64 "}",
            u->rx_total, u->tx_total, u->rxq_count, u->tx_lost, u->rxen_waits, t->starts,
            t->bytes, t->status_fixed, t->bytes_retimed, b->gyro.bus.transactions,
            b->gyro.bus.nacks, b->accel.bus.transactions, b->accel.bus.nacks,
            b->mag.bus.transactions, b->mag.bus.nacks,
            b->watch.count, u->flipped, u->parity_flagged, u->rx_chip_overruns);
}

void mb_report_state(const mb_board *b, FILE *out)
{
    fputs("\"acts\":{", out);
    mb_report_servos(b, out);
    mb_report_coils(b, out);
    fputs("},", out);
    mb_report_counters(b, out);
    fprintf(out, ",\"state\":\"%s\",\"cycle\":%" PRIu64 ",\"freq\":%" PRIu32
                 ",\"frame_cycles\":%" PRIu32 ",\"baud\":%.1f,\"parity\":%s",
            mb_board_state_name(b), (uint64_t)b->avr->cycle, b->avr->frequency,
            mb_uart_frame_cycles(&b->uart), mb_uart_baud(&b->uart),
            mb_uart_parity_on(&b->uart) ? "true" : "false");
}

void mb_report_readback(const mb_board *b, FILE *out)
{
    const mb_acts *a = &b->acts;
    fputs("\"acts\":{\"servo_us\":[", out);
    for (unsigned ch = 0; ch < MB_SERVO_COUNT; ch++)
        fprintf(out, "%s%.4f", ch ? "," : "", mb_acts_servo_intended_us(a, ch));
    fprintf(out, "],\"coil_duty\":[%.6f,%.6f]},\"cycle\":%" PRIu64 ",\"freq\":%" PRIu32,
            mb_acts_coil_duty(a, 0), mb_acts_coil_duty(a, 1), (uint64_t)b->avr->cycle,
            b->avr->frequency);
}

/* test_posix_hal.c: the native HAL: virtual register maps and the chips'
 * conversions against the datasheet numbers (worked out by hand in the
 * comments), the drivers reading them back, the SENS line format and
 * source, the UART over pipes, flags and actuators, and the virtual clock
 * (TICK lines in, ACT lines out; docs/physical-loop.md). */
#include <fcntl.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <cmocka.h>

#include "board.h"
#include "drivers/hmc5883l.h"
#include "drivers/itg3200.h"
#include "drivers/lis331hh.h"
#include "hal/hal.h"
#include "hal/posix/hal_posix.h"
#include "hal/posix/sensors.h"
#include "hal/posix/vbus.h"

#define G0 9.80665f
#define DEG 0.017453292519943295f

static const hal_twi_dev itg = {BOARD_ITG3200_ADDR};
static const hal_twi_dev lis = {BOARD_LIS331HH_ADDR};

static int fresh_hal(void **state)
{
    (void)state;
    hal_posix_close_sensors();
    hal_posix_close_readback();
    hal_init();
    return 0;
}

static posix_sensor_sample sample_of(float gx, float gy, float gz, float ax, float ay, float az, float t)
{
    posix_sensor_sample s = {{gx, gy, gz}, {ax, ay, az}, t, {0.0f, 0.0f, 0.0f}, false};
    return s;
}

static uint8_t read1(const hal_twi_dev *dev, uint8_t reg)
{
    uint8_t v = 0xEE;
    assert_int_equal(hal_twi_read_registers(dev, reg, &v, 1), HAL_OK);
    return v;
}

/* ---- register maps ----------------------------------------------------------- */
static void test_who_am_i_values(void **state)
{
    (void)state;
    assert_int_equal(read1(&itg, 0x00), 0x68); /* bits 6:1 = 110100, bit 0 = 0 */
    assert_int_equal(read1(&lis, 0x0F), 0x32);
}

static void test_other_addresses_nack(void **state)
{
    (void)state;
    const uint8_t absent[] = {0x00, 0x19, 0x42, 0x68, 0x6A, 0x7F};
    for (size_t i = 0; i < sizeof absent; i++) {
        hal_twi_dev dev = {absent[i]};
        uint8_t v;
        assert_int_equal(hal_twi_read_registers(&dev, 0x0F, &v, 1), HAL_ERR_NACK_ADDR);
        assert_int_equal(hal_twi_write_register(&dev, 0x20, 0x27), HAL_ERR_NACK_ADDR);
    }
}

static void test_bad_arguments(void **state)
{
    (void)state;
    uint8_t buf[40];
    hal_twi_dev wide = {0x80};
    assert_int_equal(hal_twi_read_registers(NULL, 0, buf, 1), HAL_ERR_ARG);
    assert_int_equal(hal_twi_read_registers(&itg, 0, NULL, 1), HAL_ERR_ARG);
    assert_int_equal(hal_twi_read_registers(&itg, 0, buf, 0), HAL_ERR_ARG);
    assert_int_equal(hal_twi_read_registers(&itg, 0, buf, 33), HAL_ERR_ARG);
    assert_int_equal(hal_twi_read_registers(&wide, 0, buf, 1), HAL_ERR_ARG);
    assert_int_equal(hal_twi_write_register(NULL, 0, 0), HAL_ERR_ARG);
    assert_int_equal(hal_twi_read_registers(&itg, 0, buf, 32), HAL_OK);
}

static void test_itg_config_registers_are_writable(void **state)
{
    (void)state;
    assert_int_equal(hal_twi_write_register(&itg, 0x3E, 0x01), HAL_OK);
    assert_int_equal(hal_twi_write_register(&itg, 0x16, 0x1B), HAL_OK);
    assert_int_equal(read1(&itg, 0x3E), 0x01);
    assert_int_equal(read1(&itg, 0x16), 0x1B);
}

static void test_itg_data_big_endian_datasheet_scale(void **state)
{
    (void)state;
    /* x: 1000 deg/s * 14.375 = 14375 = 0x3827; y: -1000 deg/s = -14375 = 0xC7D9;
     * z: 0; temp 35 deg C = -13200 = 0xCC70 */
    posix_sensor_sample s = sample_of(1000.0f * DEG, -1000.0f * DEG, 0.0f, 0, 0, 0, 35.0f);
    hal_posix_inject_sample(&s);
    uint8_t burst[8];
    assert_int_equal(hal_twi_read_registers(&itg, 0x1B, burst, 8), HAL_OK);
    const uint8_t expected[8] = {0xCC, 0x70, 0x38, 0x27, 0xC7, 0xD9, 0x00, 0x00};
    assert_memory_equal(burst, expected, 8);
}

static void test_itg_conversions_and_saturation(void **state)
{
    (void)state;
    assert_int_equal(posix_itg3200_rate_raw(1.0f * DEG), 14);       /* 14.375 -> 14 */
    assert_int_equal(posix_itg3200_rate_raw(2.0f * DEG), 29);       /* 28.75 -> 29 */
    assert_int_equal(posix_itg3200_rate_raw(2000.0f * DEG), 28750);
    assert_int_equal(posix_itg3200_rate_raw(3000.0f * DEG), 32767);  /* 43125: clipped */
    assert_int_equal(posix_itg3200_rate_raw(-3000.0f * DEG), -32768);
    assert_int_equal(posix_itg3200_temp_raw(35.0f), -13200);
    assert_int_equal(posix_itg3200_temp_raw(36.0f), -12920);         /* +280 */
    assert_int_equal(posix_itg3200_temp_raw(-30.0f), -31400);        /* -13200 - 65 * 280 */
    assert_int_equal(posix_itg3200_temp_raw(200.0f), 32767);         /* 33000: clipped */
    assert_int_equal(posix_itg3200_temp_raw(-200.0f), -32768);       /* -78000: clipped */
}

static void test_itg_sleep_reads_zeros(void **state)
{
    (void)state;
    posix_sensor_sample s = sample_of(1.0f, 1.0f, 1.0f, 0, 0, 0, 20.0f);
    hal_posix_inject_sample(&s);
    assert_int_equal(hal_twi_write_register(&itg, 0x3E, 0x41), HAL_OK); /* SLEEP | PLL */
    uint8_t burst[8];
    assert_int_equal(hal_twi_read_registers(&itg, 0x1B, burst, 8), HAL_OK);
    const uint8_t zeros[8] = {0};
    assert_memory_equal(burst, zeros, 8);
}

static void lis_power_on(uint8_t ctrl4)
{
    assert_int_equal(hal_twi_write_register(&lis, 0x20, 0x27), HAL_OK);
    assert_int_equal(hal_twi_write_register(&lis, 0x23, ctrl4), HAL_OK);
}

static void test_lis_power_on_state_reads_zeros(void **state)
{
    (void)state;
    posix_sensor_sample s = sample_of(0, 0, 0, G0, G0, G0, 20.0f);
    hal_posix_inject_sample(&s);
    assert_int_equal(read1(&lis, 0x20), 0x07); /* power-down, axes on */
    uint8_t out[6];
    assert_int_equal(hal_twi_read_registers(&lis, 0xA8, out, 6), HAL_OK);
    const uint8_t zeros[6] = {0};
    assert_memory_equal(out, zeros, 6);
}

static void test_lis_little_endian_left_justified_each_range(void **state)
{
    (void)state;
    /* 1 g at 6 g: 1000 / 3 = 333.3 -> 333 digits -> 333 * 16 = 5328 = 0x14D0;
     * -1 g: -5328 = 0xEB30; 0 g: 0 */
    posix_sensor_sample s = sample_of(0, 0, 0, G0, -G0, 0.0f, 20.0f);
    hal_posix_inject_sample(&s);
    lis_power_on(0x80);
    uint8_t out[6];
    assert_int_equal(hal_twi_read_registers(&lis, 0xA8, out, 6), HAL_OK);
    const uint8_t at6g[6] = {0xD0, 0x14, 0x30, 0xEB, 0x00, 0x00};
    assert_memory_equal(out, at6g, 6);
    /* 1 g at 24 g: 1000 / 12 = 83.3 -> 83 digits -> 1328 = 0x0530 */
    lis_power_on(0xB0);
    assert_int_equal(hal_twi_read_registers(&lis, 0xA8, out, 2), HAL_OK);
    assert_int_equal(out[0], 0x30);
    assert_int_equal(out[1], 0x05);
    /* 1 g at 12 g: 166.7 -> 167 digits -> 2672 = 0x0A70 */
    lis_power_on(0x90);
    assert_int_equal(hal_twi_read_registers(&lis, 0xA8, out, 2), HAL_OK);
    assert_int_equal(out[0], 0x70);
    assert_int_equal(out[1], 0x0A);
}

static void test_lis_saturates_at_12_bits(void **state)
{
    (void)state;
    /* 10 g at 6 g: 3333 digits -> 2047 -> 0x7FF0; -10 g -> -2048 -> 0x8000 */
    assert_int_equal(posix_lis331hh_accel_raw(10.0f * G0, 0), 0x7FF0);
    assert_int_equal(posix_lis331hh_accel_raw(-10.0f * G0, 0), INT16_MIN);
    /* 6.141 g is exactly 2047 digits; 6.144 g would be 2048: clipped */
    assert_int_equal(posix_lis331hh_accel_raw(6.141f * G0, 0), 2047 * 16);
    assert_int_equal(posix_lis331hh_accel_raw(-6.144f * G0, 0), -2048 * 16);
    assert_int_equal(posix_lis331hh_accel_raw(30.0f * G0, 3), 2047 * 16);
}

static void test_lis_sub_address_bit_7_selects_auto_increment(void **state)
{
    (void)state;
    posix_sensor_sample s = sample_of(0, 0, 0, G0, -G0, 0.0f, 20.0f);
    hal_posix_inject_sample(&s);
    lis_power_on(0x80);
    uint8_t out[6];
    /* Without bit 7 the pointer stays: OUT_X_L six times. */
    assert_int_equal(hal_twi_read_registers(&lis, 0x28, out, 6), HAL_OK);
    const uint8_t same[6] = {0xD0, 0xD0, 0xD0, 0xD0, 0xD0, 0xD0};
    assert_memory_equal(out, same, 6);
}

static void test_lis_ble_swaps_bytes_and_disabled_axis_reads_zero(void **state)
{
    (void)state;
    posix_sensor_sample s = sample_of(0, 0, 0, G0, G0, G0, 20.0f);
    hal_posix_inject_sample(&s);
    assert_int_equal(hal_twi_write_register(&lis, 0x20, 0x25), HAL_OK); /* Y off */
    assert_int_equal(hal_twi_write_register(&lis, 0x23, 0xC0), HAL_OK); /* BDU | BLE */
    uint8_t out[6];
    assert_int_equal(hal_twi_read_registers(&lis, 0xA8, out, 6), HAL_OK);
    const uint8_t expected[6] = {0x14, 0xD0, 0x00, 0x00, 0x14, 0xD0};
    assert_memory_equal(out, expected, 6);
}

static void test_lis_who_am_i_is_read_only(void **state)
{
    (void)state;
    assert_int_equal(hal_twi_write_register(&lis, 0x0F, 0x00), HAL_OK);
    assert_int_equal(read1(&lis, 0x0F), 0x32);
}

/* ---- the drivers on the virtual bus: a second implementation each way ---- */
static void test_drivers_read_back_what_the_chips_convert(void **state)
{
    (void)state;
    posix_sensor_sample s = sample_of(0.5f, -1.25f, 3.0f, 1.5f, -9.80665f, 29.0f, 22.5f);
    hal_posix_inject_sample(&s);
    itg3200 g;
    lis331hh a;
    assert_int_equal(itg3200_init(&g, BOARD_ITG3200_ADDR), HAL_OK);
    assert_int_equal(lis331hh_init(&a, BOARD_LIS331HH_ADDR, LIS331HH_FS_6G), HAL_OK);
    itg3200_sample gs;
    lis331hh_sample as;
    assert_int_equal(itg3200_read(&g, &gs), HAL_OK);
    assert_int_equal(lis331hh_read(&a, &as), HAL_OK);
    /* Within half a step: gyro 1/14.375 deg/s, temperature 1/280 deg C,
     * accelerometer 3 mg. */
    for (int i = 0; i < 3; i++) {
        assert_float_equal(gs.rate_rad_s[i], s.gyro_rad_s[i], 0.5f * DEG / 14.375f + 1e-6f);
        assert_float_equal(as.accel_m_s2[i], s.accel_m_s2[i], 0.5f * 0.003f * G0 + 1e-5f);
    }
    assert_float_equal(gs.temperature_c, 22.5f, 0.5f / 280.0f + 1e-5f);
}

static void test_drivers_see_saturation_at_the_range(void **state)
{
    (void)state;
    posix_sensor_sample s = sample_of(100.0f, 0, 0, 100.0f, 0, 0, 20.0f);
    hal_posix_inject_sample(&s);
    lis331hh a;
    assert_int_equal(lis331hh_init(&a, BOARD_LIS331HH_ADDR, LIS331HH_FS_6G), HAL_OK);
    lis331hh_sample as;
    assert_int_equal(lis331hh_read(&a, &as), HAL_OK);
    /* 2047 digits * 3 mg = 6.141 g = 60.2226 m/s^2 */
    assert_float_equal(as.accel_m_s2[0], 60.2226f, 1e-3f);
}

/* ---- board flags ----------------------------------------------------------- */
static void test_flags_placeholder_until_a_sample(void **state)
{
    (void)state;
    assert_int_equal(hal_board_flags(), HAL_FLAG_SENSORS_PLACEHOLDER);
    uint8_t burst[8];
    assert_int_equal(hal_twi_read_registers(&itg, 0x1D, burst, 6), HAL_OK);
    const uint8_t zeros[6] = {0};
    assert_memory_equal(burst, zeros, 6);
    posix_sensor_sample s = sample_of(0, 0, 0, 0, 0, 0, 20.0f);
    hal_posix_inject_sample(&s);
    assert_int_equal(hal_board_flags(), 0);
}

/* ---- SENS lines ---------------------------------------------------------- */
static void test_sens_line_parses(void **state)
{
    (void)state;
    posix_sensor_sample s;
    assert_null(posix_sensors_parse_line("SENS,0.1,-0.2,3e-1, 0,0 ,9.80665,25", &s));
    assert_float_equal(s.gyro_rad_s[0], 0.1f, 0.0f);
    assert_float_equal(s.gyro_rad_s[1], -0.2f, 0.0f);
    assert_float_equal(s.gyro_rad_s[2], 0.3f, 1e-7f);
    assert_float_equal(s.accel_m_s2[2], 9.80665f, 0.0f);
    assert_float_equal(s.temp_c, 25.0f, 0.0f);
}

static void test_sens_bad_lines_name_the_problem(void **state)
{
    (void)state;
    posix_sensor_sample s;
    assert_string_equal(posix_sensors_parse_line("DATA,1,2,3,4,5,6,7", &s),
                        "the line does not start with SENS,");
    assert_string_equal(posix_sensors_parse_line("SENS,1,2,3,4,5,6", &s), "fewer than 7 fields");
    assert_string_equal(posix_sensors_parse_line("SENS,1,2,3,4,5,6,7,8", &s), "more than 7 fields");
    assert_string_equal(posix_sensors_parse_line("SENS,1,2,x,4,5,6,7", &s), "a field is not a number");
    assert_string_equal(posix_sensors_parse_line("SENS,1,2,3,4,5,6,7x", &s), "a field is not a number");
    assert_string_equal(posix_sensors_parse_line("SENS,1,2,3,4,5,,7", &s), "a field is not a number");
    assert_string_equal(posix_sensors_parse_line("SENS,nan,2,3,4,5,6,7", &s), "a field is not a finite float");
    assert_string_equal(posix_sensors_parse_line("SENS,1,inf,3,4,5,6,7", &s), "a field is not a finite float");
    assert_string_equal(posix_sensors_parse_line("SENS,1,2,3,4,5,6,1e39", &s), "a field is not a finite float");
}

static void write_str(int fd, const char *s)
{
    assert_int_equal(write(fd, s, strlen(s)), (ssize_t)strlen(s));
}

static void test_sens_source_keeps_the_latest_valid_line(void **state)
{
    (void)state;
    int p[2];
    assert_int_equal(pipe(p), 0);
    posix_sensor_source src;
    char spec[16], err[100];
    snprintf(spec, sizeof spec, "fd:%d", p[0]);
    assert_true(posix_sensors_open(&src, spec, err, sizeof err));
    write_str(p[1], "SENS,1,0,0,0,0,0,20\nSENS,2,0,0,0,0,0,21\r\nbad line\nSENS,3,0,0,0,0,0,2");
    posix_sensors_poll(&src);
    assert_true(src.have_sample);
    assert_float_equal(src.latest.gyro_rad_s[0], 2.0f, 0.0f); /* the third is incomplete */
    assert_int_equal(src.lines_ok, 2);
    assert_int_equal(src.lines_bad, 1);
    write_str(p[1], "2\n");
    posix_sensors_poll(&src);
    assert_float_equal(src.latest.temp_c, 22.0f, 0.0f);
    assert_float_equal(src.latest.gyro_rad_s[0], 3.0f, 0.0f);
    close(p[1]);
    posix_sensors_poll(&src);
    assert_true(src.eof);
    assert_int_equal(posix_sensors_fd(&src), -1);
    assert_float_equal(src.latest.gyro_rad_s[0], 3.0f, 0.0f); /* kept after the end */
    close(p[0]);
}

static void test_sens_overlong_line_is_rejected(void **state)
{
    (void)state;
    int p[2];
    assert_int_equal(pipe(p), 0);
    posix_sensor_source src;
    char spec[16], err[100];
    snprintf(spec, sizeof spec, "fd:%d", p[0]);
    assert_true(posix_sensors_open(&src, spec, err, sizeof err));
    char line[600];
    memset(line, '1', sizeof line);
    memcpy(line, "SENS,", 5);
    line[sizeof line - 1] = '\n';
    assert_int_equal(write(p[1], line, sizeof line), (ssize_t)sizeof line);
    write_str(p[1], "SENS,5,0,0,0,0,0,20\n");
    posix_sensors_poll(&src);
    assert_int_equal(src.lines_bad, 1);
    assert_float_equal(src.latest.gyro_rad_s[0], 5.0f, 0.0f);
    close(p[1]);
    close(p[0]);
}

static void test_sens_source_specs(void **state)
{
    (void)state;
    posix_sensor_source src;
    char err[200];
    assert_false(posix_sensors_open(&src, "fd:abc", err, sizeof err));
    assert_non_null(strstr(err, "fd:N"));
    assert_false(posix_sensors_open(&src, "fd:987", err, sizeof err));
    assert_non_null(strstr(err, "not open"));
    assert_false(posix_sensors_open(&src, "/nonexistent/sens", err, sizeof err));
    assert_non_null(strstr(err, "/nonexistent/sens"));
    assert_false(posix_sensors_open(&src, "", err, sizeof err));
}

static void test_sens_from_a_file_through_the_hal(void **state)
{
    (void)state;
    char path[] = "/tmp/moonloop-sens-XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    write_str(fd, "SENS,0,0,0,0,0,9.80665,30\n");
    close(fd);
    char err[200];
    assert_true(hal_posix_open_sensors(path, err, sizeof err));
    /* The TWI read polls the source first: its line is what the chips show. */
    assert_int_equal(hal_twi_write_register(&lis, 0x20, 0x27), HAL_OK);
    uint8_t out[6];
    assert_int_equal(hal_twi_read_registers(&lis, 0xA8, out, 6), HAL_OK);
    assert_int_equal(out[4], 0xD0);
    assert_int_equal(out[5], 0x14);
    assert_int_equal(hal_board_flags(), 0);
    hal_posix_close_sensors();
    unlink(path);
}

/* ---- UART over pipes ---------------------------------------------------------- */
typedef struct {
    int in[2], out[2];
} pipes;

static void pipes_open(pipes *p)
{
    assert_int_equal(pipe(p->in), 0);
    assert_int_equal(pipe(p->out), 0);
    fcntl(p->out[0], F_SETFL, O_NONBLOCK);
    hal_posix_set_io(p->in[0], p->out[1]);
}

static void pipes_close(pipes *p)
{
    close(p->in[0]);
    if (p->in[1] >= 0) {
        close(p->in[1]);
    }
    close(p->out[0]);
    close(p->out[1]);
}

static void test_uart_reads_input_in_order_then_ends(void **state)
{
    (void)state;
    pipes p;
    pipes_open(&p);
    assert_int_equal(hal_uart_read(), -1);
    assert_false(hal_posix_input_done());
    /* 200 bytes: more than the 64-byte ring, and nothing may be lost. */
    char msg[200];
    for (size_t i = 0; i < sizeof msg; i++) {
        msg[i] = (char)('A' + i % 26);
    }
    assert_int_equal(write(p.in[1], msg, sizeof msg), (ssize_t)sizeof msg);
    for (size_t i = 0; i < sizeof msg; i++) {
        assert_int_equal(hal_uart_read(), (uint8_t)msg[i]);
    }
    assert_int_equal(hal_uart_read(), -1);
    close(p.in[1]);
    p.in[1] = -1;
    assert_int_equal(hal_uart_read(), -1);
    assert_true(hal_posix_input_done());
    hal_uart_counters c;
    hal_uart_get_counters(&c);
    assert_int_equal(c.rx_overruns, 0);
    pipes_close(&p);
}

static void test_uart_stage_commit_discard(void **state)
{
    (void)state;
    pipes p;
    pipes_open(&p);
    assert_int_equal(hal_uart_tx_free(), BOARD_UART_TX_RING - 1u);
    for (const char *c = "CTRL,1\n"; *c; c++) {
        assert_true(hal_uart_stage((uint8_t)*c));
    }
    assert_int_equal(hal_uart_tx_free(), BOARD_UART_TX_RING - 1u - 7u);
    char got[64];
    assert_int_equal(read(p.out[0], got, sizeof got), -1); /* nothing before commit */
    hal_uart_commit();
    assert_int_equal(read(p.out[0], got, sizeof got), 7);
    assert_memory_equal(got, "CTRL,1\n", 7);
    assert_int_equal(hal_uart_tx_free(), BOARD_UART_TX_RING - 1u);
    for (const char *c = "junk"; *c; c++) {
        assert_true(hal_uart_stage((uint8_t)*c));
    }
    hal_uart_discard();
    hal_uart_commit();
    assert_int_equal(read(p.out[0], got, sizeof got), -1);
    pipes_close(&p);
}

static void test_uart_tx_ring_limit_is_the_avr_one(void **state)
{
    (void)state;
    pipes p;
    pipes_open(&p);
    unsigned staged = 0;
    while (hal_uart_stage('x')) {
        staged++;
        assert_true(staged < 1000u);
    }
    assert_int_equal(staged, BOARD_UART_TX_RING - 1u);
    assert_false(hal_uart_stage('y'));
    hal_uart_counters c;
    hal_uart_get_counters(&c);
    assert_int_equal(c.tx_overruns, 2);
    hal_uart_discard();
    pipes_close(&p);
}

static void test_uart_output_to_a_closed_reader_fails_cleanly(void **state)
{
    (void)state;
    signal(SIGPIPE, SIG_IGN);
    pipes p;
    pipes_open(&p);
    close(p.out[0]);
    p.out[0] = open("/dev/null", O_RDONLY);
    assert_true(hal_uart_stage('x'));
    hal_uart_commit();
    assert_true(hal_posix_output_failed());
    hal_uart_counters c;
    hal_uart_get_counters(&c);
    assert_int_equal(c.tx_overruns, 1);
    pipes_close(&p);
}

/* ---- idle and time ------------------------------------------------------------- */
static void test_idle_returns_on_input_and_times_out_without(void **state)
{
    (void)state;
    pipes p;
    pipes_open(&p);
    uint32_t t0 = hal_micros();
    hal_idle(30000);
    uint32_t waited = hal_micros() - t0;
    assert_true(waited >= 29000u); /* no input: the whole time-out (1 ms of rounding slack) */
    write_str(p.in[1], "D");
    hal_idle(10000000);            /* input waiting: returns, and the byte is there */
    assert_int_equal(hal_uart_read(), 'D');
    pipes_close(&p);
}

static void test_micros_follows_the_monotonic_clock(void **state)
{
    (void)state;
    uint32_t a = hal_micros();
    struct timespec ten_ms = {0, 10 * 1000 * 1000};
    nanosleep(&ten_ms, NULL);
    uint32_t b = hal_micros();
    assert_true(b - a >= 10000u);
}

/* ---- actuators ------------------------------------------------------------- */
static void test_servo_and_coil_values_kept_and_clamped(void **state)
{
    (void)state;
    for (uint8_t ch = 0; ch < BOARD_SERVO_COUNT; ch++) {
        assert_int_equal(hal_posix_servo_us(ch), BOARD_SERVO_NEUTRAL_US);
    }
    hal_servo_write_us(0, 1234);
    hal_servo_write_us(1, 10);
    hal_servo_write_us(2, 60000);
    hal_servo_write_us(9, 1500); /* no such channel: ignored */
    assert_int_equal(hal_posix_servo_us(0), 1234);
    assert_int_equal(hal_posix_servo_us(1), BOARD_SERVO_MIN_US);
    assert_int_equal(hal_posix_servo_us(2), BOARD_SERVO_MAX_US);
    hal_coil_write(0, -12000);
    hal_coil_write(1, INT16_MIN);
    hal_coil_write(2, 5);
    assert_int_equal(hal_posix_coil_duty(0), -12000);
    assert_int_equal(hal_posix_coil_duty(1), -32767);
}

/* ---- the virtual clock: TICK in, ACT out ------------------------------------ */
static void test_tick_line_parses(void **state)
{
    (void)state;
    posix_sensor_sample s;
    uint32_t t = 0;
    assert_null(posix_sensors_parse_tick("TICK,4294967295,1,2,3,4,5,6,7", &t, &s));
    assert_int_equal(t, 4294967295u);
    assert_float_equal(s.gyro_rad_s[2], 3.0f, 0.0f);
    assert_float_equal(s.accel_m_s2[0], 4.0f, 0.0f);
    assert_float_equal(s.temp_c, 7.0f, 0.0f);
    assert_string_equal(posix_sensors_parse_tick("SENS,1,2,3,4,5,6,7", &t, &s),
                        "the line does not start with TICK,");
    assert_string_equal(posix_sensors_parse_tick("TICK,-5,1,2,3,4,5,6,7", &t, &s),
                        "t_us is not a whole number");
    assert_string_equal(posix_sensors_parse_tick("TICK,1.5,1,2,3,4,5,6,7", &t, &s),
                        "t_us is not a whole number");
    assert_string_equal(posix_sensors_parse_tick("TICK,4294967296,1,2,3,4,5,6,7", &t, &s),
                        "t_us is out of 0..4294967295");
    assert_string_equal(posix_sensors_parse_tick("TICK,5,1,2,3,4,5,6", &t, &s),
                        "fewer than 8 fields");
    assert_string_equal(posix_sensors_parse_tick("TICK,5,1,2,3,4,5,6,7,8", &t, &s),
                        "9 or 10 fields: 8, or 11 with the magnetometer's three");
    assert_string_equal(posix_sensors_parse_tick("TICK,5", &t, &s), "fewer than 8 fields");
}

/* TICK's optional magnetometer field: three more numbers (tesla), all or
 * none; SENS lines never take it. */
static void test_tick_line_with_the_magnetometer_field(void **state)
{
    (void)state;
    posix_sensor_sample s;
    uint32_t t = 0;
    assert_null(posix_sensors_parse_tick("TICK,7,1,2,3,4,5,6,7,2e-5,-3.5e-5,1.25e-6", &t, &s));
    assert_int_equal(t, 7u);
    assert_true(s.has_mag);
    assert_float_equal(s.mag_T[0], 2e-5f, 0.0f);
    assert_float_equal(s.mag_T[1], -3.5e-5f, 0.0f);
    assert_float_equal(s.mag_T[2], 1.25e-6f, 0.0f);
    assert_float_equal(s.temp_c, 7.0f, 0.0f);
    assert_null(posix_sensors_parse_tick("TICK,8,1,2,3,4,5,6,7", &t, &s));
    assert_false(s.has_mag);
    assert_string_equal(posix_sensors_parse_tick("TICK,5,1,2,3,4,5,6,7,8,9", &t, &s),
                        "9 or 10 fields: 8, or 11 with the magnetometer's three");
    assert_string_equal(posix_sensors_parse_tick("TICK,5,1,2,3,4,5,6,7,8,9,10,11", &t, &s),
                        "more than 11 fields");
    assert_string_equal(posix_sensors_parse_tick("TICK,5,1,2,3,4,5,6,7,8,x,10", &t, &s),
                        "a field is not a number");
    assert_string_equal(posix_sensors_parse_line("SENS,1,2,3,4,5,6,7,8,9,10", &s),
                        "more than 7 fields");
}

/* The virtual HMC5883L (vbus.c, written from the datasheet, not from the
 * driver): absent without a field; with one the driver reads it within
 * half a count of 1/1370 gauss = 73 nT; configuration B's gain 7 gives
 * 230 LSb/Gauss; outside -2048..2047 the axis reads -4096. */
static void test_hmc_on_the_virtual_bus(void **state)
{
    (void)state;
    hal_twi_dev mag = {BOARD_HMC5883L_ADDR};
    uint8_t id[3];
    posix_sensor_sample s = sample_of(0, 0, 0, 0, 0, 0, 20.0f);
    hal_posix_inject_sample(&s);
    assert_int_equal(hal_twi_read_registers(&mag, 0x0A, id, 3), HAL_ERR_NACK_ADDR);
    s.has_mag = true;
    s.mag_T[0] = 2.6e-5f;
    s.mag_T[1] = -4.1e-5f;
    s.mag_T[2] = 1.2e-5f;
    hal_posix_inject_sample(&s);
    hmc5883l m;
    assert_int_equal(hmc5883l_init(&m, BOARD_HMC5883L_ADDR), HAL_OK);
    hmc5883l_sample ms;
    assert_int_equal(hmc5883l_read(&m, &ms), HAL_OK);
    for (int i = 0; i < 3; i++) {
        assert_float_equal(ms.field_T[i], s.mag_T[i], 0.5f * 1e-4f / 1370.0f + 1e-9f);
    }
    /* 0.41 G x 1370 = 561.7 -> 562 counts on Y, the last register pair */
    assert_int_equal(ms.raw[1], -562);
    assert_int_equal(hal_twi_write_register(&mag, 0x01, 0xE0), HAL_OK); /* GN = 7 */
    uint8_t d[6];
    assert_int_equal(hal_twi_read_registers(&mag, 0x03, d, 6), HAL_OK);
    assert_int_equal((int16_t)((d[0] << 8) | d[1]), 60);    /* 0.26 G x 230 = 59.8 -> 60 */
    s.mag_T[0] = 1.6e-4f;                                   /* 1.6 G x 1370 = 2192 > 2047 */
    hal_posix_inject_sample(&s);
    assert_int_equal(hal_twi_write_register(&mag, 0x01, 0x00), HAL_OK);
    assert_int_equal(hal_twi_read_registers(&mag, 0x03, d, 6), HAL_OK);
    assert_int_equal((int16_t)((d[0] << 8) | d[1]), -4096);
    assert_int_equal(hmc5883l_read(&m, &ms), HAL_ERR_DEVICE);
}

static void test_readback_specs(void **state)
{
    (void)state;
    char err[200];
    assert_false(hal_posix_open_readback("fd:x", err, sizeof err));
    assert_non_null(strstr(err, "is not fd:N"));
    assert_false(hal_posix_open_readback("fd:987", err, sizeof err));
    assert_non_null(strstr(err, "not open"));
    assert_false(hal_posix_open_readback("", err, sizeof err));
    assert_false(hal_posix_virtual_clock());
}

/* Reads one line (without its newline) from fd, at most n - 1 bytes. */
static void read_line(int fd, char *out, size_t n)
{
    size_t len = 0;
    while (len + 1 < n) {
        char c;
        assert_int_equal(read(fd, &c, 1), 1);
        if (c == '\n') {
            break;
        }
        out[len++] = c;
    }
    out[len] = '\0';
}

/* The protocol pipes of the virtual-clock tests (not the process's stdin). */
static int s_proto_in[2] = {-1, -1}, s_proto_out[2] = {-1, -1};

/* A virtual-clock HAL: *to_box takes TICK lines, *from_box gives ACT lines. */
static void open_virtual_clock(int *to_box, int *from_box, int *box_ends)
{
    int sens[2], act[2];
    assert_int_equal(pipe(sens), 0);
    assert_int_equal(pipe(act), 0);
    assert_int_equal(pipe(s_proto_in), 0);
    assert_int_equal(pipe(s_proto_out), 0);
    hal_posix_set_io(s_proto_in[0], s_proto_out[1]);
    char spec[32], err[200];
    snprintf(spec, sizeof spec, "fd:%d", act[1]);
    assert_true(hal_posix_open_readback(spec, err, sizeof err));
    snprintf(spec, sizeof spec, "fd:%d", sens[0]);
    assert_true(hal_posix_open_sensors(spec, err, sizeof err));
    hal_init();
    *to_box = sens[1];
    *from_box = act[0];
    box_ends[0] = sens[0];
    box_ends[1] = act[1];
}

static void close_virtual_clock(int to_box, int from_box, const int *box_ends)
{
    hal_posix_close_sensors();
    hal_posix_close_readback();
    close(to_box);
    close(from_box);
    close(box_ends[0]);
    close(box_ends[1]);
    for (int i = 0; i < 2; i++) {
        close(s_proto_in[i]);
        close(s_proto_out[i]);
    }
}

/* Protocol bytes written before a TICK are served before it is taken, so
 * a CTRL always leaves ahead of the ACT of the TICK after its DATA. */
static void test_virtual_clock_serves_earlier_bytes_first(void **state)
{
    (void)state;
    int to_box, from_box, ends[2];
    open_virtual_clock(&to_box, &from_box, ends);
    hal_tick_start(4000);
    assert_int_equal(write(s_proto_in[1], "DATA", 4), 4);
    const char tick[] = "TICK,5000,0,0,0,0,0,9.80665,25\n";
    assert_int_equal(write(to_box, tick, sizeof tick - 1), (ssize_t)(sizeof tick - 1));
    assert_int_equal(hal_tick_take(), 0);          /* the bytes first */
    for (const char *c = "DATA"; *c; c++) {
        assert_int_equal(hal_uart_read(), *c);
    }
    assert_int_equal(hal_tick_take(), 1);          /* then the TICK: 0..5000 us */
    assert_int_equal(hal_micros(), 5000u);
    hal_tick_done();
    char line[128];
    read_line(from_box, line, sizeof line);
    assert_true(strncmp(line, "ACT,5000,", 9) == 0);
    close_virtual_clock(to_box, from_box, ends);
}

static void test_virtual_clock_runs_the_ticks_due_and_answers_each_tick(void **state)
{
    (void)state;
    int to_box, from_box, ends[2];
    open_virtual_clock(&to_box, &from_box, ends);
    assert_true(hal_posix_virtual_clock());
    hal_tick_start(4000);
    hal_servo_write_us(1, 2000);
    hal_servo_write_us(2, 900);  /* clamped to 1000 as the AVR does */
    hal_coil_write(1, -32767);
    /* Two TICKs in one write: each is answered on its own. */
    const char ticks[] = "TICK,10000,0.5,-1.25,3,1.5,-9.80665,29,22.5\n"
                         "TICK,12000,0,0,0,0,0,9.80665,25\n";
    assert_int_equal(write(to_box, ticks, sizeof ticks - 1), (ssize_t)(sizeof ticks - 1));
    /* 0 to 10000 us passes the ticks due at 4000 and 8000 */
    assert_int_equal(hal_tick_take(), 2);
    assert_int_equal(hal_micros(), 10000u);
    assert_int_equal(hal_tick_take(), 0); /* nothing more until the ACT is out */
    itg3200 g;
    itg3200_sample gs;
    assert_int_equal(itg3200_init(&g, BOARD_ITG3200_ADDR), HAL_OK);
    assert_int_equal(itg3200_read(&g, &gs), HAL_OK);
    assert_float_equal(gs.rate_rad_s[1], -1.25f, 0.5f * DEG / 14.375f + 1e-6f);
    hal_tick_done();
    char line[128];
    read_line(from_box, line, sizeof line);
    assert_string_equal(line, "ACT,10000,1500,2000,1000,1500,0.000000,-1.000000");
    /* 10000 to 12000 passes the one due at 12000 */
    assert_int_equal(hal_tick_take(), 1);
    assert_int_equal(hal_micros(), 12000u);
    hal_tick_done();
    read_line(from_box, line, sizeof line);
    assert_string_equal(line, "ACT,12000,1500,2000,1000,1500,0.000000,-1.000000");
    close_virtual_clock(to_box, from_box, ends);
}

/* One TICK to t_us and its ACT line. */
static void tick_to(int to_box, int from_box, unsigned long t_us, char *line, size_t n)
{
    char tick[64];
    int len = snprintf(tick, sizeof tick, "TICK,%lu,0,0,0,0,0,9.80665,25\n", t_us);
    assert_int_equal(write(to_box, tick, (size_t)len), (ssize_t)len);
    for (int i = 0; i < 4 && hal_tick_take() != 0; i++) {
    }
    hal_tick_done();
    read_line(from_box, line, n);
}

/* The ACT line shows the pulses as the AVR's sequencer puts them on the
 * pins (hal/avr/timer1.c, docs/hardware.md): frames of 20 ms from 50 us,
 * channel k's pulse starting after the widths of channels 0..k-1, each
 * taking the width last written as it starts. The times below are worked
 * out by hand from that schedule. */
static void test_virtual_clock_shows_pulses_at_the_sequencers_slots(void **state)
{
    (void)state;
    int to_box, from_box, ends[2];
    char line[128];
    open_virtual_clock(&to_box, &from_box, ends);
    hal_servo_write_us(2, 2000);
    /* frame 0: ch0 at 50, ch1 at 1550, ch2 at 3050: not yet at 1000 us */
    tick_to(to_box, from_box, 1000, line, sizeof line);
    assert_string_equal(line, "ACT,1000,1500,1500,1500,1500,0.000000,0.000000");
    assert_int_equal(hal_posix_servo_us(2), 2000); /* what the law wrote */
    tick_to(to_box, from_box, 3049, line, sizeof line);
    assert_string_equal(line, "ACT,3049,1500,1500,1500,1500,0.000000,0.000000");
    tick_to(to_box, from_box, 3050, line, sizeof line);
    assert_string_equal(line, "ACT,3050,1500,1500,2000,1500,0.000000,0.000000");
    /* ch3 starts after ch2's 2000 us, at 5050; ch0 at the next frame, 20050 */
    hal_servo_write_us(0, 2000);
    hal_servo_write_us(3, 1000);
    tick_to(to_box, from_box, 5049, line, sizeof line);
    assert_string_equal(line, "ACT,5049,1500,1500,2000,1500,0.000000,0.000000");
    tick_to(to_box, from_box, 5050, line, sizeof line);
    assert_string_equal(line, "ACT,5050,1500,1500,2000,1000,0.000000,0.000000");
    tick_to(to_box, from_box, 20049, line, sizeof line);
    assert_string_equal(line, "ACT,20049,1500,1500,2000,1000,0.000000,0.000000");
    tick_to(to_box, from_box, 20050, line, sizeof line);
    assert_string_equal(line, "ACT,20050,2000,1500,2000,1000,0.000000,0.000000");
    /* frame 1: ch1 at 22050 (after ch0's new 2000 us) */
    hal_servo_write_us(1, 1000);
    tick_to(to_box, from_box, 22049, line, sizeof line);
    assert_string_equal(line, "ACT,22049,2000,1500,2000,1000,0.000000,0.000000");
    tick_to(to_box, from_box, 22050, line, sizeof line);
    assert_string_equal(line, "ACT,22050,2000,1000,2000,1000,0.000000,0.000000");
    /* many frames at once: every channel has taken its width, and the
     * schedule goes on from the frame in progress (the 5th, 100050) */
    hal_servo_write_us(0, 1000);
    hal_servo_write_us(3, 2000);
    tick_to(to_box, from_box, 100049, line, sizeof line);
    assert_string_equal(line, "ACT,100049,1000,1000,2000,2000,0.000000,0.000000");
    hal_servo_write_us(0, 1700);
    tick_to(to_box, from_box, 100050, line, sizeof line);
    assert_string_equal(line, "ACT,100050,1700,1000,2000,2000,0.000000,0.000000");
    close_virtual_clock(to_box, from_box, ends);
}

static void test_virtual_clock_stands_still_between_ticks(void **state)
{
    (void)state;
    int to_box, from_box, ends[2];
    open_virtual_clock(&to_box, &from_box, ends);
    hal_tick_start(4000);
    const struct timespec pause = {0, 5000000}; /* 5 ms of wall clock */
    nanosleep(&pause, NULL);
    assert_int_equal(hal_micros(), 0u);
    assert_int_equal(hal_tick_take(), 0);
    hal_tick_done(); /* no TICK: no ACT */
    const char tick[] = "TICK,3999,0,0,0,0,0,0,25\n";
    assert_int_equal(write(to_box, tick, sizeof tick - 1), (ssize_t)(sizeof tick - 1));
    assert_int_equal(hal_tick_take(), 0); /* the first tick is due at 4000 */
    assert_int_equal(hal_micros(), 3999u);
    hal_tick_done();
    char line[128];
    read_line(from_box, line, sizeof line);
    assert_string_equal(line, "ACT,3999,1500,1500,1500,1500,0.000000,0.000000");
    close_virtual_clock(to_box, from_box, ends);
}

int main(void)
{
#define T(name) cmocka_unit_test_setup(name, fresh_hal)
    const struct CMUnitTest tests[] = {
        T(test_who_am_i_values),
        T(test_other_addresses_nack),
        T(test_bad_arguments),
        T(test_itg_config_registers_are_writable),
        T(test_itg_data_big_endian_datasheet_scale),
        T(test_itg_conversions_and_saturation),
        T(test_itg_sleep_reads_zeros),
        T(test_lis_power_on_state_reads_zeros),
        T(test_lis_little_endian_left_justified_each_range),
        T(test_lis_saturates_at_12_bits),
        T(test_lis_sub_address_bit_7_selects_auto_increment),
        T(test_lis_ble_swaps_bytes_and_disabled_axis_reads_zero),
        T(test_lis_who_am_i_is_read_only),
        T(test_drivers_read_back_what_the_chips_convert),
        T(test_drivers_see_saturation_at_the_range),
        T(test_flags_placeholder_until_a_sample),
        T(test_sens_line_parses),
        T(test_sens_bad_lines_name_the_problem),
        T(test_sens_source_keeps_the_latest_valid_line),
        T(test_sens_overlong_line_is_rejected),
        T(test_sens_source_specs),
        T(test_sens_from_a_file_through_the_hal),
        T(test_uart_reads_input_in_order_then_ends),
        T(test_uart_stage_commit_discard),
        T(test_uart_tx_ring_limit_is_the_avr_one),
        T(test_uart_output_to_a_closed_reader_fails_cleanly),
        T(test_idle_returns_on_input_and_times_out_without),
        T(test_micros_follows_the_monotonic_clock),
        T(test_servo_and_coil_values_kept_and_clamped),
        T(test_tick_line_parses),
        T(test_tick_line_with_the_magnetometer_field),
        T(test_hmc_on_the_virtual_bus),
        T(test_readback_specs),
        T(test_virtual_clock_runs_the_ticks_due_and_answers_each_tick),
        T(test_virtual_clock_shows_pulses_at_the_sequencers_slots),
        T(test_virtual_clock_serves_earlier_bytes_first),
        T(test_virtual_clock_stands_still_between_ticks),
    };
#undef T
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* test_satellite_app.c: the shell as the satellite application builds it
 * (APP_WITH_MAG, APP_WITH_DATA_TIME; mk/firmware.mk), through the HAL mock
 * with every TWI transaction expected in order:
 *  - the HMC5883L is probed with the other parts and read only on the
 *    ticks the law asks for, each after a tick whose coil writes were 0;
 *  - DATA's T reaches the law as a number (the field model turns with the
 *    planet: the same position at another T gives other coil commands;
 *    the same T spelt differently gives the same). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "app/app.h"
#include "board.h"
#include "control/law_satellite.h"
#include "drivers/hmc5883l.h"
#include "drivers/itg3200.h"
#include "drivers/lis331hh.h"
#include "mock_hal.h"

#define GYRO 0x69u
#define ACCEL 0x18u
#define MAG 0x1Eu

static void expect_gyro_init(void)
{
    const uint8_t id[1] = {0x68};
    mock_hal_expect_twi_read(GYRO, 0x00, id, 1);
    mock_hal_expect_twi_write(GYRO, 0x3E, 0x01, HAL_OK);
    mock_hal_expect_twi_write(GYRO, 0x16, 0x1B, HAL_OK);
}

static void expect_accel_init(void)
{
    const uint8_t id[1] = {0x32};
    mock_hal_expect_twi_read(ACCEL, 0x0F, id, 1);
    mock_hal_expect_twi_write(ACCEL, 0x20, LIS331HH_CTRL_REG1_VALUE, HAL_OK);
    mock_hal_expect_twi_write(ACCEL, 0x23, LIS331HH_CTRL_REG4_BDU, HAL_OK); /* 6 g */
}

static void expect_mag_init(bool present)
{
    if (!present) {
        mock_hal_expect_twi_read_fail(MAG, 0x0A, 3, HAL_ERR_NACK_ADDR);
        return;
    }
    const uint8_t id[3] = {'H', '4', '3'};
    mock_hal_expect_twi_read(MAG, 0x0A, id, 3);
    mock_hal_expect_twi_write(MAG, 0x00, 0x18, HAL_OK);
    mock_hal_expect_twi_write(MAG, 0x01, 0x00, HAL_OK);
    mock_hal_expect_twi_write(MAG, 0x02, 0x00, HAL_OK);
}

/* A gyro burst of rate raw counts about x (14.375 LSB per deg/s), and an
 * accelerometer at rest in orbit (zero). */
static void expect_imu_reads(int16_t gx_raw)
{
    const uint8_t g[8] = {0, 0, (uint8_t)((uint16_t)gx_raw >> 8), (uint8_t)gx_raw, 0, 0, 0, 0};
    mock_hal_expect_twi_read(GYRO, 0x1B, g, 8);
    const uint8_t a[6] = {0};
    mock_hal_expect_twi_read(ACCEL, 0xA8, a, 6);
}

static void start(bool mag_present)
{
    mock_hal_reset();
    app_set_terminator('\0');
    expect_gyro_init();
    expect_accel_init();
    expect_mag_init(mag_present);
    app_init();
    assert_int_equal(mock_hal_tick_period(), 100000u); /* the law's 100 ms */
}

static void feed_block(const char *text)
{
    mock_hal_uart_feed(text, strlen(text) + 1); /* with its NUL */
    for (int i = 0; i < 100 && mock_hal_uart_input_left() > 0; i++) {
        app_poll();
    }
}

static const char k_init[] =
    "INIT, 1,2025-01-01,00:00:00, 0, 0, 400000, 7668, 90, 0, 0, 0, 0, 1, .02, 1, .02, .02, 0, 0, .02";

static void feed_data(const char *t)
{
    char block[400];
    /* 400 km up on the frame's +X, moving +Y (the vehicle's vector to the
     * centre is -X) */
    snprintf(block, sizeof block,
             "DATA,%s,.02,.02,.02,0,0,8.68,6778137,-6778137,0,0,400000,400000,7668,0,7668,0,"
             "7668,0,7668,0",
             t);
    feed_block(block);
}

static void one_tick(void)
{
    mock_hal_tick_add(1);
    app_poll();
}

static void test_the_magnetometer_is_read_only_when_due_and_after_the_coils_went_off(void **state)
{
    (void)state;
    start(true);
    feed_block(k_init);
    feed_data("0");
    /* 0.1 rad/s about x: 0.1 * 180/pi * 14.375 = 82.4 -> 82 counts */
    const int16_t raw = 82;
    int reads = 0;
    for (int t = 0; t < 32; t++) {
        expect_imu_reads(raw);
        const bool due = t % 10 == 1; /* the tick after the window */
        if (due) {
            /* 20 uT along y: 0.2 Ga x 1370 = 274 counts (the chip's X, Z, Y order) */
            const uint8_t field[6] = {0, 0, 0, (uint8_t)(t * 3), 0x01, 0x12};
            mock_hal_expect_twi_read(MAG, 0x03, field, 6);
            /* the coils have been off since the window's tick */
            assert_int_equal(mock_hal_coil_duty[0], 0);
            assert_int_equal(mock_hal_coil_duty[1], 0);
            reads++;
        }
        one_tick();
    }
    assert_int_equal(reads, 4);
    /* B-dot on: the field's z moved 30 counts a second */
    assert_true(mock_hal_coil_duty[1] != 0);
}

static void test_without_a_magnetometer_there_is_one_probe_read_then_none(void **state)
{
    (void)state;
    start(false);
    mock_hal_expect_twi_read_fail(MAG, 0x0A, 3, HAL_ERR_NACK_ADDR); /* INIT probes again */
    feed_block(k_init);
    feed_data("0");
    for (int t = 0; t < 25; t++) {
        expect_imu_reads(82);
        if (t == 1) {
            /* the first window: not there, so the driver tries to init it */
            mock_hal_expect_twi_read_fail(MAG, 0x0A, 3, HAL_ERR_NACK_ADDR);
        }
        one_tick();
    }
    /* the model's field drives the coils */
    assert_true(mock_hal_coil_duty[0] != 0 || mock_hal_coil_duty[1] != 0);
}

/* Runs 12 ticks at 0.1 rad/s about x after a DATA with time stamp t and
 * returns the last coil commands (model field, no magnetometer). */
static void coils_after(const char *t, int16_t out[2])
{
    start(false);
    mock_hal_expect_twi_read_fail(MAG, 0x0A, 3, HAL_ERR_NACK_ADDR); /* INIT probes again */
    feed_block(k_init);
    feed_data(t);
    for (int i = 0; i < 12; i++) {
        expect_imu_reads(82);
        if (i == 1) {
            mock_hal_expect_twi_read_fail(MAG, 0x0A, 3, HAL_ERR_NACK_ADDR);
        }
        one_tick();
    }
    out[0] = mock_hal_coil_duty[0];
    out[1] = mock_hal_coil_duty[1];
}

static void test_data_time_reaches_the_field_model(void **state)
{
    (void)state;
    int16_t a[2], b[2], c[2];
    coils_after("21600", a);
    coils_after(" 2.16E+04", b);
    coils_after("0", c);
    assert_int_equal(a[0], b[0]);
    assert_int_equal(a[1], b[1]);
    /* a quarter of a day later the planet (and its dipole) turned 90 deg */
    assert_true(a[0] != c[0] || a[1] != c[1]);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_magnetometer_is_read_only_when_due_and_after_the_coils_went_off),
        cmocka_unit_test(test_without_a_magnetometer_there_is_one_probe_read_then_none),
        cmocka_unit_test(test_data_time_reaches_the_field_model),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

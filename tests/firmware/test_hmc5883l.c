/* test_hmc5883l.c: HMC5883L driver traffic and conversions against the
 * datasheet (Honeywell HMC5883L, Rev E): 7-bit address 0x1E, identification
 * 'H' '4' '3' at 0x0A..0x0C, CRA 0x00 (MA bits 6:5, DO bits 4:2: 110 =
 * 75 Hz, MS bits 1:0), CRB 0x01 (GN bits 7:5: 000 = +-0.88 Ga at 1370
 * LSb/Gauss), mode 0x02 (00 continuous), data X, Z, Y MSB first at
 * 0x03..0x08, -2048..2047, -4096 on overflow. Expected values are worked
 * out by hand in the comments. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <string.h>

#include <cmocka.h>

#include "drivers/hmc5883l.h"
#include "mock_hal.h"
#include "near.h"

#define ADDR 0x1Eu

static int setup(void **state)
{
    (void)state;
    mock_hal_reset();
    return 0;
}

static void expect_init_traffic(void)
{
    const uint8_t id[3] = {'H', '4', '3'};
    mock_hal_expect_twi_read(ADDR, 0x0A, id, 3);
    mock_hal_expect_twi_write(ADDR, 0x00, 0x18, HAL_OK); /* 1 sample, 75 Hz (110 << 2), normal */
    mock_hal_expect_twi_write(ADDR, 0x01, 0x00, HAL_OK); /* GN = 000: 1370 LSb/Gauss */
    mock_hal_expect_twi_write(ADDR, 0x02, 0x00, HAL_OK); /* continuous measurement */
}

static void init_ok(hmc5883l *m)
{
    expect_init_traffic();
    assert_int_equal(hmc5883l_init(m, ADDR), HAL_OK);
    assert_true(m->ready);
}

static void test_init_checks_the_id_and_configures_continuous_75hz(void **state)
{
    (void)state;
    hmc5883l m;
    init_ok(&m);
    assert_int_equal(m.dev.address, 0x1E);
}

static void test_a_wrong_id_is_a_device_error_and_writes_nothing(void **state)
{
    (void)state;
    const uint8_t wrong[][3] = {{'H', '4', '4'}, {0, 0, 0}, {0xFF, 0xFF, 0xFF}, {'h', '4', '3'}};
    for (size_t i = 0; i < sizeof wrong / sizeof wrong[0]; i++) {
        hmc5883l m;
        mock_hal_expect_twi_read(ADDR, 0x0A, wrong[i], 3);
        assert_int_equal(hmc5883l_init(&m, ADDR), HAL_ERR_DEVICE);
        assert_false(m.ready);
    }
}

static void test_a_missing_part_propagates_nack(void **state)
{
    (void)state;
    hmc5883l m;
    mock_hal_expect_twi_read_fail(ADDR, 0x0A, 3, HAL_ERR_NACK_ADDR);
    assert_int_equal(hmc5883l_init(&m, ADDR), HAL_ERR_NACK_ADDR);
    assert_false(m.ready);
}

static void test_a_failed_configuration_write_stops_there(void **state)
{
    (void)state;
    hmc5883l m;
    const uint8_t id[3] = {'H', '4', '3'};
    mock_hal_expect_twi_read(ADDR, 0x0A, id, 3);
    mock_hal_expect_twi_write(ADDR, 0x00, 0x18, HAL_OK);
    mock_hal_expect_twi_write(ADDR, 0x01, 0x00, HAL_ERR_NACK_DATA);
    assert_int_equal(hmc5883l_init(&m, ADDR), HAL_ERR_NACK_DATA);
    assert_false(m.ready);
}

/* The registers come X, Z, Y: X = 0x01F4 = 500, Z = 0xFF38 = -200,
 * Y = 0x0064 = 100 counts; at 1370 LSb/Gauss and 1e-4 T/Gauss:
 * 500 -> 3.6496e-5 T, 100 -> 7.2993e-6 T, -200 -> -1.45985e-5 T. */
static void test_read_takes_x_z_y_msb_first_and_scales_to_tesla(void **state)
{
    (void)state;
    hmc5883l m;
    init_ok(&m);
    const uint8_t burst[6] = {0x01, 0xF4, 0xFF, 0x38, 0x00, 0x64};
    mock_hal_expect_twi_read(ADDR, 0x03, burst, 6);
    hmc5883l_sample s;
    assert_int_equal(hmc5883l_read(&m, &s), HAL_OK);
    assert_int_equal(s.raw[0], 500);
    assert_int_equal(s.raw[1], 100);
    assert_int_equal(s.raw[2], -200);
    assert_near(s.field_T[0], 500.0 / 1370.0 * 1e-4, 1e-11);
    assert_near(s.field_T[1], 100.0 / 1370.0 * 1e-4, 1e-11);
    assert_near(s.field_T[2], -200.0 / 1370.0 * 1e-4, 1e-11);
}

/* The ends of the range: 0x07FF = 2047 and 0xF800 = -2048 (0.149 Ga). */
static void test_read_takes_the_whole_output_range(void **state)
{
    (void)state;
    hmc5883l m;
    init_ok(&m);
    const uint8_t burst[6] = {0x07, 0xFF, 0xF8, 0x00, 0x00, 0x00};
    mock_hal_expect_twi_read(ADDR, 0x03, burst, 6);
    hmc5883l_sample s;
    assert_int_equal(hmc5883l_read(&m, &s), HAL_OK);
    assert_int_equal(s.raw[0], 2047);
    assert_int_equal(s.raw[2], -2048);
    assert_near(s.field_T[0], 2047.0 / 1370.0 * 1e-4, 1e-11);
}

/* -4096 (0xF000) on any axis: the ADC overflowed; the sample is refused
 * and the previous one kept. */
static void test_an_overflow_axis_refuses_the_sample(void **state)
{
    (void)state;
    hmc5883l m;
    init_ok(&m);
    hmc5883l_sample s;
    memset(&s, 0, sizeof s);
    s.raw[0] = 7;
    const uint8_t burst[6] = {0x00, 0x10, 0x00, 0x10, 0xF0, 0x00};
    mock_hal_expect_twi_read(ADDR, 0x03, burst, 6);
    assert_int_equal(hmc5883l_read(&m, &s), HAL_ERR_DEVICE);
    assert_int_equal(s.raw[0], 7);
    assert_true(m.ready); /* the part is fine: a stronger field than its range */
}

static void test_a_failed_read_marks_the_part_and_the_next_read_reinitialises(void **state)
{
    (void)state;
    hmc5883l m;
    init_ok(&m);
    hmc5883l_sample s;
    mock_hal_expect_twi_read_fail(ADDR, 0x03, 6, HAL_ERR_TIMEOUT);
    assert_int_equal(hmc5883l_read(&m, &s), HAL_ERR_TIMEOUT);
    assert_false(m.ready);
    expect_init_traffic();
    const uint8_t burst[6] = {0, 1, 0, 2, 0, 3};
    mock_hal_expect_twi_read(ADDR, 0x03, burst, 6);
    assert_int_equal(hmc5883l_read(&m, &s), HAL_OK);
    assert_int_equal(s.raw[0], 1);
    assert_int_equal(s.raw[1], 3);
    assert_int_equal(s.raw[2], 2);
}

/* Table of gains (LSb/Gauss) by GN code, from the datasheet. */
static void test_gain_table(void **state)
{
    (void)state;
    const float want[8] = {1370, 1090, 820, 660, 440, 390, 330, 230};
    for (uint8_t gn = 0; gn < 8u; gn++) {
        assert_near(hmc5883l_lsb_per_gauss(gn), want[gn], 0.0);
    }
    assert_near(hmc5883l_lsb_per_gauss(8), 0.0, 0.0);
}

static void test_null_arguments(void **state)
{
    (void)state;
    hmc5883l m;
    hmc5883l_sample s;
    assert_int_equal(hmc5883l_init(NULL, ADDR), HAL_ERR_ARG);
    init_ok(&m);
    assert_int_equal(hmc5883l_read(&m, NULL), HAL_ERR_ARG);
    assert_int_equal(hmc5883l_read(NULL, &s), HAL_ERR_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_init_checks_the_id_and_configures_continuous_75hz, setup),
        cmocka_unit_test_setup(test_a_wrong_id_is_a_device_error_and_writes_nothing, setup),
        cmocka_unit_test_setup(test_a_missing_part_propagates_nack, setup),
        cmocka_unit_test_setup(test_a_failed_configuration_write_stops_there, setup),
        cmocka_unit_test_setup(test_read_takes_x_z_y_msb_first_and_scales_to_tesla, setup),
        cmocka_unit_test_setup(test_read_takes_the_whole_output_range, setup),
        cmocka_unit_test_setup(test_an_overflow_axis_refuses_the_sample, setup),
        cmocka_unit_test_setup(test_a_failed_read_marks_the_part_and_the_next_read_reinitialises,
                               setup),
        cmocka_unit_test_setup(test_gain_table, setup),
        cmocka_unit_test_setup(test_null_arguments, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

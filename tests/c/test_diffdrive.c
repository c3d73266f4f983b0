/* Differential-drive odometry: exact poses for straight lines, rotations, arcs and counter wrap. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>

#include <cmocka.h>

#include "rangeslam/rs_diffdrive.h"

#define EPS 1e-12

/* r = 5 cm, half axle 20 cm, 1000 counts per revolution: one count = 0.1*pi mm of wheel arc. */
static rs_diffdrive_t make_dd(uint32_t bits)
{
    rs_diffdrive_config_t cfg = {0.05, 0.2, 1000.0, 0.0, bits};
    rs_diffdrive_t dd;
    rs_pose2_t start = {0.0, 0.0, 0.0};
    assert_int_equal(rs_diffdrive_init(&dd, &cfg, start), RS_OK);
    return dd;
}

static void test_first_reading_only_latches(void **state)
{
    (void)state;
    rs_diffdrive_t dd = make_dd(32);
    rs_pose2_t p = {9.0, 9.0, 9.0};
    assert_int_equal(rs_diffdrive_update(&dd, 123456, 987654, &p), 0);
    assert_true(p.x_m == 0.0 && p.y_m == 0.0 && p.yaw_rad == 0.0);
    assert_int_equal(dd.updates, 0);
}

static void test_straight_line_one_revolution(void **state)
{
    (void)state;
    rs_diffdrive_t dd = make_dd(32);
    rs_pose2_t p;
    rs_diffdrive_update(&dd, 100, 200, NULL);
    assert_int_equal(rs_diffdrive_update(&dd, 1100, 1200, &p), 1);
    assert_float_equal(p.x_m, 2.0 * M_PI * 0.05, EPS); /* one wheel circumference */
    assert_float_equal(p.y_m, 0.0, EPS);
    assert_float_equal(p.yaw_rad, 0.0, EPS);
    /* backwards half a revolution */
    rs_diffdrive_update(&dd, 600, 700, &p);
    assert_float_equal(p.x_m, M_PI * 0.05, EPS);
    assert_float_equal(dd.distance_m, 1.5 * 2.0 * M_PI * 0.05, EPS);
}

static void test_pure_rotation_turns_in_place(void **state)
{
    (void)state;
    rs_diffdrive_t dd = make_dd(32);
    rs_pose2_t p;
    rs_diffdrive_update(&dd, 10000, 10000, NULL);
    /* each wheel a quarter revolution in opposite directions: arc 0.025*pi, dtheta = 0.05*pi/0.4 */
    for (uint32_t i = 1; i <= 4; i++) {
        rs_diffdrive_update(&dd, 10000 - 250 * i, 10000 + 250 * i, &p);
        assert_float_equal(p.yaw_rad, (double)i * M_PI / 8.0, EPS);
        assert_float_equal(p.x_m, 0.0, EPS);
        assert_float_equal(p.y_m, 0.0, EPS);
    }
    assert_float_equal(dd.distance_m, 0.0, EPS);
    /* turning right past -pi wraps to the positive side */
    rs_diffdrive_t d2 = make_dd(32);
    rs_diffdrive_update(&d2, 0, 0, NULL);
    rs_diffdrive_update(&d2, 2250, (uint64_t)(uint32_t)-2250, &p); /* dtheta = -9*pi/8 */
    assert_float_equal(p.yaw_rad, 7.0 * M_PI / 8.0, EPS);
}

static void test_circle_arc_matches_inscribed_polygon(void **state)
{
    (void)state;
    rs_diffdrive_t dd = make_dd(32);
    rs_pose2_t p;
    rs_diffdrive_update(&dd, 0, 0, NULL);
    /* left 500, right 1000 counts per step: d = 0.075*pi, dtheta = pi/8 (true radius 0.6 m) */
    double d = 0.075 * M_PI, dth = M_PI / 8.0;
    double rho = d / (2.0 * sin(dth / 2.0)); /* circumradius of the midpoint polygon */
    for (uint32_t i = 1; i <= 4; i++) {
        rs_diffdrive_update(&dd, 500 * i, 1000 * i, &p);
        double th = dth * (double)i;
        assert_float_equal(p.x_m, rho * sin(th), EPS);
        assert_float_equal(p.y_m, rho * (1.0 - cos(th)), EPS);
        assert_float_equal(p.yaw_rad, th, EPS);
    }
    /* a quarter circle: the polygon's vertex sits 0.65 % outside the true 0.6 m arc at this step */
    assert_float_equal(p.x_m, 0.603873, 1e-6);
    assert_float_equal(p.y_m, 0.603873, 1e-6);
}

static void test_counter_wrap_forward_and_backward(void **state)
{
    (void)state;
    rs_diffdrive_t dd = make_dd(16);
    rs_pose2_t p;
    rs_diffdrive_update(&dd, 65500, 65500, NULL);
    rs_diffdrive_update(&dd, 40, 40, &p); /* +76 counts through the wrap */
    assert_float_equal(p.x_m, 76.0 * 2.0 * M_PI * 0.05 / 1000.0, EPS);
    rs_diffdrive_update(&dd, 65530, 65530, &p); /* -46 counts back through the wrap */
    assert_float_equal(p.x_m, 30.0 * 2.0 * M_PI * 0.05 / 1000.0, EPS);
    /* sign-extended readings of the 16-bit counter are the same counts */
    rs_diffdrive_update(&dd, (uint64_t)(int64_t)-6, (uint64_t)(int64_t)-6, &p); /* 65530 again */
    assert_float_equal(p.x_m, 30.0 * 2.0 * M_PI * 0.05 / 1000.0, EPS);
}

static void test_count_delta_edges(void **state)
{
    (void)state;
    assert_int_equal(rs_diffdrive_count_delta(65535, 0, 16), 1);
    assert_int_equal(rs_diffdrive_count_delta(0, 65535, 16), -1);
    assert_int_equal(rs_diffdrive_count_delta(0, 32767, 16), 32767);
    assert_int_equal(rs_diffdrive_count_delta(0, 32768, 16), -32768);
    assert_int_equal(rs_diffdrive_count_delta(UINT64_MAX, 1, 64), 2);
    assert_true(rs_diffdrive_count_delta(0, (uint64_t)1 << 63, 64) == INT64_MIN);
    assert_int_equal(rs_diffdrive_count_delta(0, 1, 1), -1);
    assert_int_equal(rs_diffdrive_count_delta(5, 3, 32), -2);
}

static void test_degrees_per_count_equals_counts_per_rev(void **state)
{
    (void)state;
    rs_diffdrive_config_t cfg = {0.05, 0.2, 0.0, 0.36, 0}; /* 0.36 deg = 1/1000 rev */
    rs_diffdrive_t dd;
    rs_pose2_t p, start = {1.0, 2.0, M_PI / 2.0};
    assert_int_equal(rs_diffdrive_init(&dd, &cfg, start), RS_OK);
    assert_int_equal(dd.cfg.counter_bits, 32);
    rs_diffdrive_update(&dd, 0, 0, NULL);
    rs_diffdrive_update(&dd, 1000, 1000, &p); /* heading +y */
    assert_float_equal(p.x_m, 1.0, EPS);
    assert_float_equal(p.y_m, 2.0 + 2.0 * M_PI * 0.05, EPS);
}

static void test_init_refuses_bad_config_and_keeps_state(void **state)
{
    (void)state;
    rs_pose2_t start = {0.0, 0.0, 0.0};
    rs_diffdrive_t dd = make_dd(32);
    dd.updates = 77;
    rs_diffdrive_config_t both = {0.05, 0.2, 1000.0, 0.36, 32};
    rs_diffdrive_config_t none = {0.05, 0.2, 0.0, 0.0, 32};
    rs_diffdrive_config_t radius = {0.0, 0.2, 1000.0, 0.0, 32};
    rs_diffdrive_config_t axle = {0.05, NAN, 1000.0, 0.0, 32};
    rs_diffdrive_config_t bits = {0.05, 0.2, 1000.0, 0.0, 65};
    rs_diffdrive_config_t neg = {0.05, 0.2, -1000.0, 0.0, 32};
    assert_int_equal(rs_diffdrive_init(&dd, &both, start), RS_ERR_INVALID_ARG);
    assert_int_equal(rs_diffdrive_init(&dd, &none, start), RS_ERR_INVALID_ARG);
    assert_int_equal(rs_diffdrive_init(&dd, &radius, start), RS_ERR_INVALID_ARG);
    assert_int_equal(rs_diffdrive_init(&dd, &axle, start), RS_ERR_INVALID_ARG);
    assert_int_equal(rs_diffdrive_init(&dd, &bits, start), RS_ERR_INVALID_ARG);
    assert_int_equal(rs_diffdrive_init(&dd, &neg, start), RS_ERR_INVALID_ARG);
    assert_int_equal(rs_diffdrive_init(NULL, &neg, start), RS_ERR_INVALID_ARG);
    assert_int_equal(dd.updates, 77);
    assert_int_equal(rs_diffdrive_update(NULL, 0, 0, NULL), RS_ERR_INVALID_ARG);
    assert_int_equal(rs_diffdrive_step_m(&dd, INFINITY, 0.0, NULL), RS_ERR_INVALID_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_first_reading_only_latches),
        cmocka_unit_test(test_straight_line_one_revolution),
        cmocka_unit_test(test_pure_rotation_turns_in_place),
        cmocka_unit_test(test_circle_arc_matches_inscribed_polygon),
        cmocka_unit_test(test_counter_wrap_forward_and_backward),
        cmocka_unit_test(test_count_delta_edges),
        cmocka_unit_test(test_degrees_per_count_equals_counts_per_rev),
        cmocka_unit_test(test_init_refuses_bad_config_and_keeps_state),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

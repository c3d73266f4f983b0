/* The on-device range filter: what counts as a hit, and in which units amplitudes are compared. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "internal/range_filter.h"

#define BEAMS 8u

typedef struct filter_fixture {
    uint8_t arena_bytes[16384];
    rs_arena_t arena;
    rs_range_filter_t filter;
    rs_point2f_t points[BEAMS];
    rs_filter_counts_t counts;
} filter_fixture_t;

static void make_filter(filter_fixture_t *f, const rs_range_filter_config_t *cfg)
{
    memset(f, 0, sizeof *f);
    rs_arena_init(&f->arena, f->arena_bytes, sizeof f->arena_bytes);
    assert_int_equal(rs_range_filter_init(&f->filter, cfg, BEAMS, &f->arena), RS_OK);
}

static rs_range_filter_config_t open_config(void)
{
    rs_range_filter_config_t c;
    memset(&c, 0, sizeof c);
    c.min_range_m = 0.02f;
    c.max_range_m = 30.0f;
    return c;
}

static void test_readings_at_or_beyond_the_declared_maximum_are_no_return(void **state)
{
    (void)state;
    filter_fixture_t f;
    rs_range_filter_config_t cfg = open_config();
    make_filter(&f, &cfg);
    /* A 12 m sensor that writes "no return" as 13 m (max + 1) and as 12 m (max), with real walls at
     * 11.99 m and closer; NaN, inf, 0 and negative are no return too. */
    const float r[BEAMS] = {13.0f, 12.0f, 11.99f, 3.0f, NAN, INFINITY, 0.0f, -1.0f};
    rs_scan_t scan = {0, BEAMS, 0.0f, 0.1f, r, NULL, NULL, 12.0f};
    rs_status_t n = rs_range_filter_apply(&f.filter, &scan, f.points, &f.counts);
    assert_int_equal(n, 2);
    assert_int_equal(f.counts.no_return, 2);
    assert_int_equal(f.counts.invalid, 4);
    assert_int_equal(f.counts.out_of_range, 0);
    assert_float_equal(hypotf(f.points[0].x_m, f.points[0].y_m), 11.99f, 1e-4);

    /* Nothing declared: the same 13 m reading is a wall within max_range (what the file asked for). */
    scan.max_range_m = 0.0f;
    memset(&f.counts, 0, sizeof f.counts);
    n = rs_range_filter_apply(&f.filter, &scan, f.points, &f.counts);
    assert_int_equal(n, 4);
    assert_int_equal(f.counts.no_return, 0);
}

static void test_amplitude_threshold_in_the_scan_units(void **state)
{
    (void)state;
    filter_fixture_t f;
    rs_range_filter_config_t cfg = open_config();
    cfg.min_amplitude = 0.042f; /* a real-valued remission, as a logger writes it */
    make_filter(&f, &cfg);
    const float r[BEAMS] = {1, 2, 3, 4, 5, 6, 7, 8};
    const float a[BEAMS] = {1.2f, 0.05f, 0.042f, 0.041f, 0.02f, NAN, 0.0f, 0.3f};
    rs_scan_t scan = {0, BEAMS, 0.0f, 0.1f, r, NULL, a, 0.0f};
    rs_status_t n = rs_range_filter_apply(&f.filter, &scan, f.points, &f.counts);
    assert_int_equal(n, 4); /* 1.2, 0.05, 0.042 (at the threshold), 0.3 */
    assert_int_equal(f.counts.low_amplitude, 4); /* 0.041, 0.02, NaN, 0 */

    /* Without amplitudes the threshold cannot apply: every beam is kept. */
    scan.amplitude = NULL;
    memset(&f.counts, 0, sizeof f.counts);
    assert_int_equal(rs_range_filter_apply(&f.filter, &scan, f.points, &f.counts), (rs_status_t)BEAMS);
}

static void test_no_return_neighbours_do_not_make_flying_pixels(void **state)
{
    (void)state;
    filter_fixture_t f;
    rs_range_filter_config_t cfg = open_config();
    cfg.flying_pixel_max_jump_m = 0.15f;
    make_filter(&f, &cfg);
    /* A wall at 2 m next to no-return codes (6 m on a 5 m sensor): the wall is no mixed pixel. */
    const float r[BEAMS] = {2.0f, 2.0f, 6.0f, 2.0f, 6.0f, 2.01f, 2.02f, 2.03f};
    rs_scan_t scan = {0, BEAMS, 0.0f, 0.01f, r, NULL, NULL, 5.0f};
    rs_status_t n = rs_range_filter_apply(&f.filter, &scan, f.points, &f.counts);
    assert_int_equal(f.counts.no_return, 2);
    assert_int_equal(f.counts.flying_pixel, 0);
    assert_int_equal(n, 6);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_readings_at_or_beyond_the_declared_maximum_are_no_return),
        cmocka_unit_test(test_amplitude_threshold_in_the_scan_units),
        cmocka_unit_test(test_no_return_neighbours_do_not_make_flying_pixels),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* Config schema: defaults validate, bounds are enforced, the key table is consistent. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "rangeslam/rs_config.h"

static void test_defaults_are_valid(void **state)
{
    (void)state;
    rs_config_t cfg;
    rs_config_default(&cfg);
    const char *bad = "x";
    assert_int_equal(rs_config_validate(&cfg, &bad), RS_OK);
    assert_null(bad);
    assert_float_equal(cfg.submaps.resolution_m, 0.05f, 1e-7);
    assert_float_equal(cfg.constraint_builder.min_score, 0.65f, 1e-7);
}

static void test_set_refuses_out_of_bounds_and_keeps_value(void **state)
{
    (void)state;
    rs_config_t cfg;
    rs_config_default(&cfg);
    assert_int_equal(rs_config_set(&cfg, "constraint_builder.min_score", 1.5), RS_ERR_BAD_CONFIG);
    assert_float_equal(cfg.constraint_builder.min_score, 0.65f, 1e-7);
    assert_int_equal(rs_config_set(&cfg, "submaps.num_range_data", 12.5), RS_ERR_BAD_CONFIG);
    assert_int_equal(rs_config_set(&cfg, "no.such.key", 1.0), RS_ERR_NOT_FOUND);
    assert_int_equal(rs_config_set(&cfg, "submaps.num_range_data", 77), RS_OK);
    assert_int_equal(cfg.submaps.num_range_data, 77);
}

static void test_validate_names_the_bad_key(void **state)
{
    (void)state;
    rs_config_t cfg;
    rs_config_default(&cfg);
    cfg.filter.min_range_m = 40.0f; /* above max_range */
    const char *bad = NULL;
    assert_int_equal(rs_config_validate(&cfg, &bad), RS_ERR_BAD_CONFIG);
    assert_string_equal(bad, "min_range");
}

static void test_key_ids_are_unique_and_sorted(void **state)
{
    (void)state;
    uint32_t n = 0;
    const rs_config_key_t *keys = rs_config_keys(&n);
    assert_true(n > 40);
    for (uint32_t i = 1; i < n; ++i) {
        assert_true(keys[i - 1].id < keys[i].id);
        assert_true(keys[i].default_value >= keys[i].min_value);
        assert_true(keys[i].default_value <= keys[i].max_value);
        assert_ptr_equal(rs_config_find(keys[i].name), &keys[i]);
        assert_ptr_equal(rs_config_find_id(keys[i].id), &keys[i]);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults_are_valid),
        cmocka_unit_test(test_set_refuses_out_of_bounds_and_keeps_value),
        cmocka_unit_test(test_validate_names_the_bad_key),
        cmocka_unit_test(test_key_ids_are_unique_and_sorted),
    };
    return cmocka_run_group_tests_name("config", tests, NULL, NULL);
}

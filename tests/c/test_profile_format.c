/* Binary profile format: round trips, and every way a profile can be refused with the config untouched. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "rangeslam/rs_config.h"
#include "rangeslam/rs_crc32.h"
#include "rangeslam/rs_profile.h"

/* Hand-built profile: header fields chosen by the test, TLVs appended, CRC fixed at the end. */
typedef struct raw {
    uint8_t b[RS_PROFILE_MAX_BYTES];
    size_t n;
    uint16_t header_bytes;
} raw_t;

static void raw_begin(raw_t *r, uint8_t major, uint8_t minor, uint16_t header_bytes, uint32_t sensor, uint32_t seq)
{
    memset(r, 0, sizeof *r);
    uint32_t magic = RS_PROFILE_MAGIC;
    memcpy(r->b, &magic, 4); /* tests run little-endian hosts */
    r->b[4] = major;
    r->b[5] = minor;
    memcpy(r->b + 6, &header_bytes, 2);
    memcpy(r->b + 8, &sensor, 4);
    memcpy(r->b + 12, &seq, 4);
    r->header_bytes = header_bytes;
    r->n = header_bytes;
}

static void raw_tlv(raw_t *r, uint16_t tag, uint8_t type, const void *value, uint8_t len)
{
    memcpy(r->b + r->n, &tag, 2);
    r->b[r->n + 2] = type;
    r->b[r->n + 3] = len;
    memcpy(r->b + r->n + 4, value, len);
    r->n += 4u + len;
}

static void raw_f32(raw_t *r, uint16_t tag, float v) { raw_tlv(r, tag, RS_CONFIG_F32, &v, 4); }
static void raw_u32(raw_t *r, uint16_t tag, uint32_t v) { raw_tlv(r, tag, RS_CONFIG_U32, &v, 4); }

static size_t raw_end(raw_t *r)
{
    uint16_t payload = (uint16_t)(r->n - r->header_bytes);
    memcpy(r->b + 16, &payload, 2);
    uint32_t crc = rs_crc32(0, r->b, r->n);
    memcpy(r->b + r->n, &crc, 4);
    r->n += 4;
    return r->n;
}

static void tuned(rs_config_t *cfg)
{
    rs_config_default(cfg);
    cfg->filter.max_range_m = 8.0f;
    cfg->constraint_builder.min_score = 0.62f;
    cfg->submaps.num_range_data = 90;
    cfg->optimization.optimize_every_n_nodes = 120;
}

static void test_crc32_matches_zlib_check_value(void **state)
{
    (void)state;
    assert_int_equal(rs_crc32(0, "123456789", 9), 0xCBF43926u);
    uint32_t part = rs_crc32(0, "1234", 4);
    assert_int_equal(rs_crc32(part, "56789", 5), 0xCBF43926u);
    assert_int_equal(rs_crc32(0, NULL, 0), 0u);
}

static void test_default_config_encodes_to_empty_payload(void **state)
{
    (void)state;
    rs_config_t cfg;
    rs_config_default(&cfg);
    uint8_t buf[RS_PROFILE_MAX_BYTES];
    rs_status_t n = rs_profile_encode(&cfg, RS_SENSOR_LD06, 3, 0, buf, sizeof buf);
    assert_int_equal(n, RS_PROFILE_HEADER_BYTES + RS_PROFILE_CRC_BYTES);
    rs_profile_header_t h;
    assert_int_equal(rs_profile_check(buf, (size_t)n, &h), n);
    assert_int_equal(h.sensor_id, RS_SENSOR_LD06);
    assert_int_equal(h.seq, 3);
    assert_int_equal(h.payload_bytes, 0);
}

static void test_delta_profile_round_trips_bit_exactly(void **state)
{
    (void)state;
    rs_config_t cfg;
    tuned(&cfg);
    uint8_t buf[RS_PROFILE_MAX_BYTES];
    rs_status_t n = rs_profile_encode(&cfg, RS_SENSOR_LD06, 7, 0, buf, sizeof buf);
    assert_int_equal(n, 20 + 4 * 8 + 4);
    rs_config_t out;
    rs_config_default(&out);
    rs_profile_info_t info;
    assert_int_equal(rs_profile_apply(buf, (size_t)n, RS_SENSOR_LD06, &out, &info), 4);
    assert_int_equal(info.header.seq, 7);
    assert_int_equal(info.fields_skipped, 0);
    assert_memory_equal(&out, &cfg, sizeof cfg);
}

static void test_all_keys_profile_has_every_key_and_round_trips(void **state)
{
    (void)state;
    rs_config_t cfg;
    tuned(&cfg);
    uint8_t buf[RS_PROFILE_MAX_BYTES];
    rs_status_t n = rs_profile_encode(&cfg, RS_SENSOR_LD06, 1, RS_PROFILE_FLAG_ALL_KEYS, buf, sizeof buf);
    uint32_t nkeys = 0;
    (void)rs_config_keys(&nkeys);
    assert_int_equal(n, (rs_status_t)rs_profile_max_encoded_bytes());
    assert_int_equal(n, 24 + 8 * (rs_status_t)nkeys);
    rs_config_t out;
    rs_config_default(&out);
    out.seed = 999; /* overwritten: an all-keys profile does not depend on the base */
    assert_int_equal(rs_profile_apply(buf, (size_t)n, RS_SENSOR_LD06, &out, NULL), (rs_status_t)nkeys);
    assert_memory_equal(&out, &cfg, sizeof cfg);
}

static void test_encode_refuses_invalid_config_small_buffer_and_sensor_zero(void **state)
{
    (void)state;
    rs_config_t cfg;
    tuned(&cfg);
    uint8_t buf[RS_PROFILE_MAX_BYTES];
    assert_int_equal(rs_profile_encode(&cfg, RS_SENSOR_LD06, 1, 0, buf, 55), RS_ERR_CAPACITY);
    assert_int_equal(rs_profile_encode(&cfg, RS_SENSOR_LD06, 1, 0, buf, 56), 56);
    assert_int_equal(rs_profile_encode(&cfg, RS_PROFILE_ANY_SENSOR, 1, 0, buf, sizeof buf), RS_ERR_INVALID_ARG);
    assert_int_equal(rs_profile_encode(&cfg, RS_SENSOR_LD06, 1, 0x8000, buf, sizeof buf), RS_ERR_INVALID_ARG);
    cfg.filter.min_range_m = 9.0f; /* above max_range 8 */
    assert_int_equal(rs_profile_encode(&cfg, RS_SENSOR_LD06, 1, 0, buf, sizeof buf), RS_ERR_BAD_CONFIG);
}

static size_t golden(uint8_t *buf)
{
    rs_config_t cfg;
    tuned(&cfg);
    return (size_t)rs_profile_encode(&cfg, RS_SENSOR_LD06, 11, 0, buf, RS_PROFILE_MAX_BYTES);
}

static void test_wrong_sensor_is_refused_and_config_untouched(void **state)
{
    (void)state;
    uint8_t buf[RS_PROFILE_MAX_BYTES];
    size_t n = golden(buf);
    rs_config_t cfg;
    rs_config_default(&cfg);
    cfg.seed = 42;
    rs_config_t before = cfg;
    rs_profile_info_t info;
    assert_int_equal(rs_profile_apply(buf, n, RS_SENSOR_RPLIDAR_A1, &cfg, &info), RS_ERR_WRONG_SENSOR);
    assert_int_equal(info.header.sensor_id, RS_SENSOR_LD06);
    assert_memory_equal(&cfg, &before, sizeof cfg);
    /* host tools may accept any sensor */
    assert_int_equal(rs_profile_apply(buf, n, RS_PROFILE_ANY_SENSOR, &cfg, NULL), 4);
}

static void test_every_bit_flip_is_refused_and_config_untouched(void **state)
{
    (void)state;
    uint8_t buf[RS_PROFILE_MAX_BYTES];
    size_t n = golden(buf);
    rs_config_t cfg;
    rs_config_default(&cfg);
    rs_config_t before = cfg;
    uint32_t crc_errors = 0;
    for (size_t i = 0; i < n; ++i) {
        for (uint32_t bit = 0; bit < 8; ++bit) {
            buf[i] ^= (uint8_t)(1u << bit);
            rs_status_t st = rs_profile_apply(buf, n, RS_SENSOR_LD06, &cfg, NULL);
            assert_true(st < 0);
            if (i >= 8) {
                /* past magic and version, a flip either breaks the declared lengths or the CRC */
                assert_true(st == RS_ERR_CRC || st == RS_ERR_TRUNCATED || st == RS_ERR_PARSE);
            }
            crc_errors += st == RS_ERR_CRC;
            buf[i] ^= (uint8_t)(1u << bit);
        }
    }
    assert_memory_equal(&cfg, &before, sizeof cfg);
    /* every flip in sensor id, seq, flags, TLVs and CRC is a CRC error: (n - 20 + 12 - 4) bytes' worth,
     * header_bytes/payload_bytes flips mostly truncate */
    assert_true(crc_errors >= (uint32_t)(8 * (n - 12)));
}

static void test_every_truncation_is_refused(void **state)
{
    (void)state;
    uint8_t buf[RS_PROFILE_MAX_BYTES];
    size_t n = golden(buf);
    rs_config_t cfg;
    rs_config_default(&cfg);
    rs_config_t before = cfg;
    for (size_t len = 0; len < n; ++len) {
        assert_int_equal(rs_profile_apply(buf, len, RS_SENSOR_LD06, &cfg, NULL), RS_ERR_TRUNCATED);
    }
    assert_memory_equal(&cfg, &before, sizeof cfg);
    /* trailing bytes (an erased flash slot) are not part of the profile */
    memset(buf + n, 0xFF, 100);
    assert_int_equal(rs_profile_check(buf, n + 100, NULL), (rs_status_t)n);
}

static void test_unknown_major_version_is_refused(void **state)
{
    (void)state;
    raw_t r;
    raw_begin(&r, 2, 0, 20, RS_SENSOR_LD06, 1);
    raw_f32(&r, 11, 8.0f);
    size_t n = raw_end(&r);
    rs_config_t cfg;
    rs_config_default(&cfg);
    assert_int_equal(rs_profile_apply(r.b, n, RS_SENSOR_LD06, &cfg, NULL), RS_ERR_VERSION);
    assert_float_equal(cfg.filter.max_range_m, 30.0f, 0.0f);
}

static void test_newer_minor_with_longer_header_and_unknown_tags_is_accepted(void **state)
{
    (void)state;
    raw_t r;
    raw_begin(&r, 1, 3, 28, RS_SENSOR_LD06, 1); /* 8 header bytes this decoder does not know */
    raw_f32(&r, 11, 8.0f);
    const uint8_t future[6] = {1, 2, 3, 4, 5, 6};
    raw_tlv(&r, 4000, 7, future, sizeof future); /* a tag from a later schema */
    raw_u32(&r, 31, 90);
    size_t n = raw_end(&r);
    rs_config_t cfg;
    rs_config_default(&cfg);
    rs_profile_info_t info;
    assert_int_equal(rs_profile_apply(r.b, n, RS_SENSOR_LD06, &cfg, &info), 2);
    assert_int_equal(info.fields_skipped, 1);
    assert_int_equal(info.header.version_minor, 3);
    assert_float_equal(cfg.filter.max_range_m, 8.0f, 0.0f);
    assert_int_equal(cfg.submaps.num_range_data, 90);
}

static void test_value_out_of_bounds_is_refused_with_its_key(void **state)
{
    (void)state;
    raw_t r;
    raw_begin(&r, 1, 0, 20, RS_SENSOR_LD06, 1);
    raw_f32(&r, 11, 8.0f); /* valid, but must not be applied either */
    raw_f32(&r, 52, 1.5f); /* constraint_builder.min_score is 0.1..0.99 */
    size_t n = raw_end(&r);
    rs_config_t cfg;
    rs_config_default(&cfg);
    rs_config_t before = cfg;
    rs_profile_info_t info;
    assert_int_equal(rs_profile_apply(r.b, n, RS_SENSOR_LD06, &cfg, &info), RS_ERR_BAD_CONFIG);
    assert_int_equal(info.bad_key_id, 52);
    assert_string_equal(info.bad_key, "constraint_builder.min_score");
    assert_memory_equal(&cfg, &before, sizeof cfg);

    raw_begin(&r, 1, 0, 20, RS_SENSOR_LD06, 1);
    raw_u32(&r, 1, 3); /* algorithm is 0..2 */
    n = raw_end(&r);
    assert_int_equal(rs_profile_apply(r.b, n, RS_SENSOR_LD06, &cfg, &info), RS_ERR_BAD_CONFIG);
    assert_int_equal(info.bad_key_id, 1);

    const float nan = __builtin_nanf("");
    raw_begin(&r, 1, 0, 20, RS_SENSOR_LD06, 1);
    raw_f32(&r, 10, nan);
    n = raw_end(&r);
    assert_int_equal(rs_profile_apply(r.b, n, RS_SENSOR_LD06, &cfg, &info), RS_ERR_BAD_CONFIG);
    assert_int_equal(info.bad_key_id, 10);
    assert_memory_equal(&cfg, &before, sizeof cfg);
}

static void test_cross_field_rule_is_refused(void **state)
{
    (void)state;
    raw_t r;
    raw_begin(&r, 1, 0, 20, RS_SENSOR_LD06, 1);
    raw_f32(&r, 10, 40.0f); /* min_range above the default max_range 30 */
    size_t n = raw_end(&r);
    rs_config_t cfg;
    rs_config_default(&cfg);
    rs_profile_info_t info;
    assert_int_equal(rs_profile_apply(r.b, n, RS_SENSOR_LD06, &cfg, &info), RS_ERR_BAD_CONFIG);
    assert_string_equal(info.bad_key, "min_range");
    assert_int_equal(info.bad_key_id, 10);
    assert_float_equal(cfg.filter.min_range_m, 0.02f, 0.0f);
}

static void test_malformed_fields_are_parse_errors(void **state)
{
    (void)state;
    rs_config_t cfg;
    rs_config_default(&cfg);
    rs_profile_info_t info;
    raw_t r;

    raw_begin(&r, 1, 0, 20, RS_SENSOR_LD06, 1);
    raw_u32(&r, 11, 8); /* max_range is f32 */
    size_t n = raw_end(&r);
    assert_int_equal(rs_profile_apply(r.b, n, RS_SENSOR_LD06, &cfg, &info), RS_ERR_PARSE);
    assert_int_equal(info.bad_key_id, 11);

    raw_begin(&r, 1, 0, 20, RS_SENSOR_LD06, 1);
    raw_f32(&r, 11, 8.0f);
    raw_f32(&r, 11, 9.0f); /* twice */
    n = raw_end(&r);
    assert_int_equal(rs_profile_apply(r.b, n, RS_SENSOR_LD06, &cfg, &info), RS_ERR_PARSE);
    assert_int_equal(info.bad_key_id, 11);

    raw_begin(&r, 1, 0, 20, RS_SENSOR_LD06, 1);
    raw_f32(&r, 11, 8.0f);
    r.b[r.n - 5] = 200; /* the TLV claims 200 bytes of value */
    n = raw_end(&r);
    assert_int_equal(rs_profile_apply(r.b, n, RS_SENSOR_LD06, &cfg, &info), RS_ERR_PARSE);

    raw_begin(&r, 1, 0, 20, RS_SENSOR_LD06, 1);
    r.b[20] = 0x0B; /* two stray bytes: shorter than a TLV header */
    r.n += 2;
    n = raw_end(&r);
    assert_int_equal(rs_profile_apply(r.b, n, RS_SENSOR_LD06, &cfg, &info), RS_ERR_PARSE);

    raw_begin(&r, 1, 0, 16, RS_SENSOR_LD06, 1); /* header shorter than 1.0's */
    n = raw_end(&r);
    assert_int_equal(rs_profile_check(r.b, n, NULL), RS_ERR_PARSE);
    r.b[0] ^= 1;
    assert_int_equal(rs_profile_check(r.b, n, NULL), RS_ERR_PARSE);
    assert_float_equal(cfg.filter.max_range_m, 30.0f, 0.0f);
}

static void test_sequence_numbers_compare_with_wrap_around(void **state)
{
    (void)state;
    assert_true(rs_profile_seq_newer(5, 4));
    assert_false(rs_profile_seq_newer(4, 5));
    assert_false(rs_profile_seq_newer(4, 4));
    assert_true(rs_profile_seq_newer(0, 0xFFFFFFFFu));
    assert_true(rs_profile_seq_newer(3, 0xFFFFFFF0u));
    assert_false(rs_profile_seq_newer(0xFFFFFFFFu, 0));
    /* exactly half the circle apart: neither is newer */
    assert_false(rs_profile_seq_newer(0x80000000u, 0));
    assert_false(rs_profile_seq_newer(0, 0x80000000u));
}

static void test_sensor_table_is_sorted_and_named(void **state)
{
    (void)state;
    uint32_t n = 0;
    const rs_sensor_name_t *s = rs_profile_sensors(&n);
    assert_true(n >= 10);
    for (uint32_t i = 1; i < n; ++i) {
        assert_true(s[i - 1].id < s[i].id);
        assert_non_null(s[i].name);
    }
    assert_int_equal(s[0].id, RS_SENSOR_SIM_LIDAR);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_crc32_matches_zlib_check_value),
        cmocka_unit_test(test_default_config_encodes_to_empty_payload),
        cmocka_unit_test(test_delta_profile_round_trips_bit_exactly),
        cmocka_unit_test(test_all_keys_profile_has_every_key_and_round_trips),
        cmocka_unit_test(test_encode_refuses_invalid_config_small_buffer_and_sensor_zero),
        cmocka_unit_test(test_wrong_sensor_is_refused_and_config_untouched),
        cmocka_unit_test(test_every_bit_flip_is_refused_and_config_untouched),
        cmocka_unit_test(test_every_truncation_is_refused),
        cmocka_unit_test(test_unknown_major_version_is_refused),
        cmocka_unit_test(test_newer_minor_with_longer_header_and_unknown_tags_is_accepted),
        cmocka_unit_test(test_value_out_of_bounds_is_refused_with_its_key),
        cmocka_unit_test(test_cross_field_rule_is_refused),
        cmocka_unit_test(test_malformed_fields_are_parse_errors),
        cmocka_unit_test(test_sequence_numbers_compare_with_wrap_around),
        cmocka_unit_test(test_sensor_table_is_sorted_and_named),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

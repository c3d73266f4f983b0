/* rshost/capture_source.h: a capture is read through the sensor's driver parser, fed by the loop
 * rangeslamd runs, so rs_run maps the scans the device maps; any other file goes to the log reader. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "rshost/capture_source.h"
#include "rsdrv/rs_capture.h"
#include "rsdrv/rs_sensor.h"
#include "rsdrv/rs_transport.h"

#define SCANS 6
#define BEAMS 360

typedef struct writer {
    FILE *f;
    uint64_t stamp_us;
} writer_t;

static rs_status_t write_record(void *ctx, rs_unit_t unit, const uint8_t *data, size_t len)
{
    writer_t *w = ctx;
    uint8_t rec[RS_CAPTURE_RECORD_HEADER + 64 + RS_CAPTURE_RECORD_TRAILER];
    rs_status_t n = rs_capture_encode_record(w->stamp_us, unit, RS_CAPTURE_RX, data, (uint32_t)len, rec, sizeof rec);
    if (n < 0) {
        return n;
    }
    w->stamp_us += 100; /* a record every 100 us */
    return fwrite(rec, 1, (size_t)n, w->f) == (size_t)n ? RS_OK : RS_ERR_IO;
}

/* SCANS turns of an LD06 in a 4 m circle of walls, as a capture at path. */
static void write_ld06_capture(const char *path)
{
    const rs_sensor_desc_t *d = rs_sensor_find("ld06");
    void *enc = calloc(1, d->enc_state_bytes);
    d->enc_init(enc, 10.0f);
    writer_t w = {fopen(path, "wb"), 1000};
    assert_non_null(w.f);
    uint8_t head[RS_CAPTURE_FILE_HEADER];
    rs_capture_file_header(head);
    fwrite(head, 1, sizeof head, w.f);
    float range[BEAMS], amp[BEAMS];
    for (int s = 0; s < SCANS; s++) {
        for (int i = 0; i < BEAMS; i++) {
            range[i] = 4.0f + 0.5f * sinf(0.1f * (float)(i + s));
            amp[i] = 100.0f + (float)i * 0.25f;
        }
        rs_scan_t scan = {0};
        scan.num_beams = BEAMS;
        scan.angle_min_rad = (float)-RS_PI;
        scan.angle_increment_rad = (float)(2.0 * RS_PI / BEAMS);
        scan.range_m = range;
        scan.amplitude = amp;
        assert_int_equal(d->encode(enc, &scan, write_record, &w), RS_OK);
    }
    fclose(w.f);
    free(enc);
}

typedef struct direct {
    uint32_t n;
    uint64_t stamp[SCANS + 1];
    uint32_t beams[SCANS + 1];
    float first_angle[SCANS + 1];
    float first_amp[SCANS + 1];
} direct_t;

static void keep(void *ctx, const rs_scan_t *scan)
{
    direct_t *d = ctx;
    if (d->n <= SCANS) {
        d->stamp[d->n] = scan->stamp_us;
        d->beams[d->n] = scan->num_beams;
        d->first_angle[d->n] = scan->angle_rad[0];
        d->first_amp[d->n] = scan->amplitude[0];
    }
    d->n++;
}

/* The parser fed directly from the capture's records, as rangeslamd feeds it. */
static void decode_directly(const char *path, direct_t *out)
{
    const rs_sensor_desc_t *d = rs_sensor_find("ld06");
    void *state = calloc(1, d->state_bytes);
    d->init(state);
    char url[300];
    snprintf(url, sizeof url, "replay://%s", path);
    rs_transport_t t;
    assert_int_equal(rs_transport_open(&t, url), RS_OK);
    uint8_t buf[4096];
    uint64_t stamp;
    rs_status_t n;
    memset(out, 0, sizeof *out);
    while ((n = rs_transport_read(&t, buf, sizeof buf, 0, &stamp)) > 0) {
        assert_int_equal(rs_sensor_feed_unit(d, state, d->unit, buf, (size_t)n, stamp, keep, out), RS_OK);
    }
    rs_transport_close(&t);
    free(state);
}

static void test_capture_yields_the_parsers_scans_with_per_beam_angles(void **state)
{
    (void)state;
    const char *path = "/tmp/rs_test_capture_source.cap";
    write_ld06_capture(path);
    direct_t want;
    decode_directly(path, &want);
    assert_true(want.n >= SCANS - 1); /* a turn closes when the next begins */
    assert_int_equal(rs_capture_probe(path), 1);

    rs_scan_source_t *src = NULL;
    rs_log_error_t err;
    assert_int_equal(rs_scan_source_open(&src, path, NULL, NULL, &err), RS_OK); /* sensor detected */
    assert_string_equal(rs_scan_source_sensor(src), "ld06");
    rs_log_stats_t st;
    rs_scan_source_get_stats(src, &st);
    assert_int_equal(st.scans, want.n);
    assert_int_equal(st.scans_without_odom, want.n);
    rs_log_scan_t ls;
    uint32_t k = 0;
    while (rs_scan_source_next(src, &ls) == 1) {
        assert_int_equal(ls.scan.stamp_us, want.stamp[k]);
        assert_int_equal(ls.scan.num_beams, want.beams[k]);
        assert_non_null(ls.scan.angle_rad);
        assert_non_null(ls.scan.amplitude);
        assert_memory_equal(&ls.scan.angle_rad[0], &want.first_angle[k], sizeof(float));
        assert_memory_equal(&ls.scan.amplitude[0], &want.first_amp[k], sizeof(float));
        assert_true(ls.scan.max_range_m == 0.0f); /* LD06 says no return with 0 mm */
        assert_int_equal(ls.has_odom, 0);
        k++;
    }
    assert_int_equal(k, want.n);
    rs_scan_source_close(src);

    rs_log_options_t lo;
    rs_log_options_default(&lo);
    lo.declared_max_range_m = 4.2f;
    lo.max_beams = 720;
    assert_int_equal(rs_scan_source_open(&src, path, "ld06", &lo, &err), RS_OK);
    assert_int_equal(rs_scan_source_next(src, &ls), 1);
    assert_true(ls.scan.max_range_m == 4.2f && ls.max_range_source == RS_LOG_RANGE_OPTION);
    rs_scan_source_get_stats(src, &st);
    assert_true(st.no_return_ranges > 0 && st.scans_range_declared == want.n);
    rs_scan_source_close(src);

    lo.max_beams = 100;
    assert_int_equal(rs_scan_source_open(&src, path, "ld06", &lo, &err), RS_ERR_CAPACITY);
    assert_null(src);
    assert_non_null(strstr(err.message, "more than max_beams = 100"));
    assert_int_equal(rs_scan_source_open(&src, path, "no-such-sensor", NULL, &err), RS_ERR_NOT_FOUND);
    assert_non_null(strstr(err.message, "unknown sensor 'no-such-sensor'"));
    assert_int_equal(rs_scan_source_open(&src, path, "canscan", NULL, &err), RS_ERR_UNSUPPORTED);
    remove(path);
}

static void test_other_files_go_to_the_log_reader(void **state)
{
    (void)state;
    const char *path = "/tmp/rs_test_capture_source.carmen";
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    for (int s = 0; s < 3; s++) {
        fprintf(f, "FLASER 4 1 1 1 1 0 0 0 %d 0 0 %d.5 host %d.5\n", s, s + 1, s + 1);
    }
    fclose(f);
    assert_int_equal(rs_capture_probe(path), 0);
    rs_scan_source_t *src = NULL;
    rs_log_options_t lo;
    rs_log_options_default(&lo);
    lo.quiet = 1;
    assert_int_equal(rs_scan_source_open(&src, path, "ld06", &lo, NULL), RS_OK);
    assert_string_equal(rs_scan_source_sensor(src), "");
    rs_log_scan_t ls;
    assert_int_equal(rs_scan_source_next(src, &ls), 1);
    assert_int_equal(ls.message, RS_LOG_MSG_FLASER);
    assert_null(ls.scan.angle_rad);
    assert_int_equal(ls.has_odom, 1);
    rs_scan_source_close(src);
    remove(path);
}

static void test_garbage_capture_names_no_parser(void **state)
{
    (void)state;
    const char *path = "/tmp/rs_test_capture_source_garbage.cap";
    FILE *f = fopen(path, "wb");
    uint8_t head[RS_CAPTURE_FILE_HEADER];
    rs_capture_file_header(head);
    fwrite(head, 1, sizeof head, f);
    uint8_t junk[40], rec[128];
    for (size_t i = 0; i < sizeof junk; i++) {
        junk[i] = (uint8_t)(i * 37u + 11u);
    }
    for (int r = 0; r < 20; r++) {
        rs_status_t n = rs_capture_encode_record((uint64_t)r, RS_UNIT_STREAM, RS_CAPTURE_RX, junk, sizeof junk, rec, sizeof rec);
        fwrite(rec, 1, (size_t)n, f);
    }
    fclose(f);
    rs_scan_source_t *src = NULL;
    rs_log_error_t err;
    assert_int_equal(rs_scan_source_open(&src, path, NULL, NULL, &err), RS_ERR_NOT_FOUND);
    assert_non_null(strstr(err.message, "no sensor parser decodes this capture"));
    remove(path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_capture_yields_the_parsers_scans_with_per_beam_angles),
        cmocka_unit_test(test_other_files_go_to_the_log_reader),
        cmocka_unit_test(test_garbage_capture_names_no_parser),
    };
    return cmocka_run_group_tests_name("capture source", tests, NULL, NULL);
}

/* Log reader: small CARMEN and Hokuyo logs written by the test itself into a temp directory. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>
#include <zlib.h>

#include "rshost/log_reader.h"

#define EPS 1e-9

static char g_dir[256];

typedef struct warn_log {
    uint32_t count;
    char last[2048];
} warn_log_t;

static void on_warn(void *ctx, const char *msg)
{
    warn_log_t *w = ctx;
    w->count++;
    snprintf(w->last, sizeof w->last, "%s", msg);
}

static const char *path_of(const char *name)
{
    static char p[512];
    snprintf(p, sizeof p, "%s/%s", g_dir, name);
    return p;
}

static const char *write_plain(const char *name, const char *text)
{
    const char *p = path_of(name);
    FILE *f = fopen(p, "wb");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    return p;
}

static const char *write_gz(const char *name, const char *text)
{
    const char *p = path_of(name);
    gzFile g = gzopen(p, "wb");
    assert_non_null(g);
    assert_true(gzputs(g, text) == (int)strlen(text));
    gzclose(g);
    return p;
}

/* FLASER with n beams of range r (metres), given pose fields and stamp. */
static void flaser(char *buf, size_t cap, uint32_t n, const char *range, double x, double y, double th,
                   double ox, double oy, double oth, double t)
{
    size_t w = (size_t)snprintf(buf, cap, "FLASER %u", n);
    for (uint32_t i = 0; i < n; i++) w += (size_t)snprintf(buf + w, cap - w, " %s", range);
    snprintf(buf + w, cap - w, " %.6f %.6f %.6f %.6f %.6f %.6f %.6f host %.6f\n", x, y, th, ox, oy, oth, t, t);
}

/* Options that send warnings to *w. The synthetic logs of the pairing tests declare no maximum
 * range; declared_max_range_m = -1 keeps its notice out of their warning counts. */
static rs_log_options_t opts_no_range(warn_log_t *w)
{
    rs_log_options_t o;
    rs_log_options_default(&o);
    o.warn = on_warn;
    o.warn_context = w;
    o.declared_max_range_m = -1.0f;
    return o;
}

/* Options that send warnings to *w, the file's maximum range honoured as by default. */
static rs_log_options_t opts_with(warn_log_t *w)
{
    rs_log_options_t o = opts_no_range(w);
    o.declared_max_range_m = 0.0f;
    return o;
}

static void test_odometry_interpolated_at_scan_stamps(void **state)
{
    (void)state;
    char text[8192] = "# a comment\nPARAM robot_use_laser on nohost 0\n"
                      "ODOM 0 0 0 0 0 0 1.0 host 1.0\n"
                      "ODOM 1 2 0.4 0 0 0 2.0 host 2.0\n";
    char line[2048];
    flaser(line, sizeof line, 180, "1.5", 99, 98, 0.5, 7, 7, 7, 1.5);
    strcat(text, line);
    strcat(text, "ODOM 1 2 3.0 0 0 0 3.0 host 3.0\nNEFF 30\nODOM 1 2 -2.9 0 0 0 4.0 host 4.0\n");
    flaser(line, sizeof line, 181, "2.0", 0, 0, 0, 7, 7, 7, 3.5);
    strcat(text, line);
    flaser(line, sizeof line, 360, "2.0", 0, 0, 0, 7, 7, 7, 4.0); /* exactly at the last ODOM */
    strcat(text, line);
    const char *p = write_plain("interp.log", text);
    warn_log_t w = {0};
    rs_log_options_t o = opts_no_range(&w);
    rs_log_t *log = NULL;
    assert_int_equal(rs_log_open(&log, p, &o, NULL), RS_OK);
    rs_log_stats_t st;
    rs_log_get_stats(log, &st);
    assert_int_equal(st.time_policy, RS_LOG_TIME_STAMPS);
    assert_int_equal(st.format, RS_LOG_FORMAT_CARMEN);
    assert_int_equal(st.scans, 3);
    assert_int_equal(st.odom_lines, 4);
    assert_int_equal(st.ignored_lines, 3);
    assert_int_equal(w.count, 0);

    rs_log_scan_t s;
    assert_int_equal(rs_log_next(log, &s), 1);
    assert_int_equal(s.scan.stamp_us, 1500000);
    assert_int_equal(s.line_number, 5);
    assert_int_equal(s.has_odom, 1);
    assert_float_equal(s.odom.x_m, 0.5, EPS);
    assert_float_equal(s.odom.y_m, 1.0, EPS);
    assert_float_equal(s.odom.yaw_rad, 0.2, EPS);
    assert_int_equal(s.scan.num_beams, 180);
    assert_float_equal(s.scan.angle_min_rad, -M_PI / 2, 1e-6);
    assert_float_equal(s.scan.angle_increment_rad, M_PI / 180, 1e-7);
    assert_float_equal(s.scan.range_m[179], 1.5f, 1e-7);
    assert_null(s.scan.amplitude);

    assert_int_equal(rs_log_next(log, &s), 1);
    /* theta 3.0 -> -2.9 the short way round (through pi), half way */
    double expect = 3.0 + 0.5 * (2.0 * M_PI - 5.9) - 2.0 * M_PI;
    assert_float_equal(s.odom.yaw_rad, expect, EPS);
    assert_float_equal(s.odom.x_m, 1.0, EPS);
    assert_float_equal(s.scan.angle_increment_rad, M_PI / 180, 1e-7); /* 181 beams: both ends */

    assert_int_equal(rs_log_next(log, &s), 1);
    assert_float_equal(s.odom.yaw_rad, -2.9, EPS);
    assert_float_equal(s.scan.angle_increment_rad, M_PI / 360, 1e-7);
    assert_int_equal(rs_log_next(log, &s), 0);

    assert_int_equal(rs_log_rewind(log), RS_OK);
    assert_int_equal(rs_log_next(log, &s), 1);
    assert_int_equal(s.scan_index, 0);
    assert_float_equal(s.odom.x_m, 0.5, EPS);
    rs_log_close(log);
}

static void test_backward_odom_stamps_fall_back_to_line_order_with_one_warning(void **state)
{
    (void)state;
    char text[8192] = "ODOM 0 0 0 0 0 0 1.0 host 1.0\n"
                      "ODOM 1 0 0 0 0 0 2.0 host 2.0\n";
    char line[2048];
    flaser(line, sizeof line, 180, "1.0", 50, 50, 1, 1.25, 0.5, 0.1, 2.0);
    strcat(text, line);
    strcat(text, "ODOM 2 0 0 0 0 0 0 host 0\n" /* missing stamp, as in GMapping output */
                 "ODOM 3 0 0 0 0 0 1.5 host 1.5\n"); /* going backwards */
    flaser(line, sizeof line, 180, "1.0", 50, 50, 1, 3.0, 0.25, 0.2, 3.0);
    strcat(text, line);
    const char *p = write_plain("backward.log", text);
    warn_log_t w = {0};
    rs_log_options_t o = opts_no_range(&w);
    rs_log_t *log = NULL;
    assert_int_equal(rs_log_open(&log, p, &o, NULL), RS_OK);
    rs_log_stats_t st;
    rs_log_get_stats(log, &st);
    assert_int_equal(st.time_policy, RS_LOG_TIME_LINE_ORDER);
    assert_int_equal(st.odom_stamps_bad, 2);
    assert_int_equal(w.count, 1);
    assert_non_null(strstr(w.last, "line order"));
    assert_non_null(strstr(w.last, "2 of 4 ODOM stamps"));
    assert_non_null(strstr(w.last, "first at line 4"));
    rs_log_scan_t s;
    assert_int_equal(rs_log_next(log, &s), 1);
    assert_float_equal(s.odom.x_m, 1.25, EPS); /* the FLASER's own odom fields */
    assert_float_equal(s.odom.y_m, 0.5, EPS);
    assert_int_equal(rs_log_next(log, &s), 1);
    assert_float_equal(s.odom.x_m, 3.0, EPS);
    assert_float_equal(s.odom.yaw_rad, 0.2, EPS);
    rs_log_close(log);

    /* forcing time stamps on this log is refused, naming the first bad line */
    o.time_policy = RS_LOG_TIME_STAMPS;
    rs_log_error_t err;
    assert_int_equal(rs_log_open(&log, p, &o, &err), RS_ERR_TIME);
    assert_null(log);
    assert_int_equal(err.line_number, 4);
}

static void test_flaser_takes_its_own_odom_fields(void **state)
{
    (void)state;
    /* Unusable ODOM stamps force line order: each FLASER takes its own odom fields, even when they
     * equal the ODOM line before it (they are that scan's odometry, whatever the lines around say). */
    char text[8192] = "ODOM 0 0 0 0 0 0 1.0 host 1.0\n"
                      "ODOM 0.5 0.1 0.05 0 0 0 2.0 host 2.0\n";
    char line[2048];
    flaser(line, sizeof line, 180, "1.0", 50, 50, 1, 0.5, 0.1, 0.05, 2.0); /* equal to the line before */
    strcat(text, line);
    strcat(text, "ODOM 0.7 0.12 0.09 0 0 0 0 host 0\n"
                 "ODOM 0.9 0.15 0.1 0 0 0 2.5 host 2.5\n");
    flaser(line, sizeof line, 180, "1.0", 50, 50, 1, 1.5, 0.2, 0.3, 3.0);
    strcat(text, line);
    const char *p = write_plain("own_odom.log", text);
    warn_log_t w = {0};
    rs_log_options_t o = opts_no_range(&w);
    rs_log_t *log = NULL;
    assert_int_equal(rs_log_open(&log, p, &o, NULL), RS_OK);
    rs_log_stats_t st;
    rs_log_get_stats(log, &st);
    assert_int_equal(st.time_policy, RS_LOG_TIME_LINE_ORDER);
    rs_log_scan_t s;
    assert_int_equal(rs_log_next(log, &s), 1);
    assert_float_equal(s.odom.x_m, 0.5, EPS);
    assert_float_equal(s.odom.y_m, 0.1, EPS);
    assert_float_equal(s.odom.yaw_rad, 0.05, EPS);
    assert_int_equal(rs_log_next(log, &s), 1);
    assert_float_equal(s.odom.x_m, 1.5, EPS);
    assert_int_equal(rs_log_next(log, &s), 0);
    rs_log_close(log);
}

static void test_robotlaser_takes_last_odom_before_it_and_remissions(void **state)
{
    (void)state;
    /* ROBOTLASER1 type start fov res maxrange acc mode n r.. m e.. laser(3) robot(3) tv rv fsd ssd turn ts h lts */
    const char *text =
        "ODOM 0.5 0 0 0 0 0 5.0 host 5.0\n"
        "ODOM 0.75 0.1 0.3 0 0 0 4.0 host 4.0\n"
        "ROBOTLASER1 0 -1.5 3.0 0.75 30.0 0.01 0 5 1 2 3 4 5 5 10 20.4 -3 70000 nan "
        "2.0877582562 1.0479425539 0.5 2 1 0.5 0 0 0 0 0 6.0 host 6.0\n"
        "ROBOTLASER1 0 -1.5 3.0 0.75 30.0 0.01 0 5 1 2 3 4 5 0 "
        "2.0 3.0 1.5707963267948966 2.0 2.0 1.5707963267948966 0 0 0 0 0 7.0 host 7.0\n";
    const char *p = write_plain("robotlaser.log", text);
    warn_log_t w = {0};
    rs_log_options_t o = opts_with(&w);
    o.remission_scale = 2.0f;
    rs_log_t *log = NULL;
    assert_int_equal(rs_log_open(&log, p, &o, NULL), RS_OK);
    assert_int_equal(w.count, 1); /* the ODOM stamps go backwards */
    rs_log_scan_t s;
    assert_int_equal(rs_log_next(log, &s), 1);
    assert_int_equal(s.message, RS_LOG_MSG_ROBOTLASER1);
    assert_float_equal(s.odom.x_m, 0.75, EPS);
    assert_float_equal(s.odom.yaw_rad, 0.3, EPS);
    assert_float_equal(s.reference_pose.x_m, 2.0, EPS);
    assert_float_equal(s.reference_pose.yaw_rad, 0.5, EPS);
    assert_float_equal(s.sensor_offset.x_m, 0.1, 1e-9); /* 10 cm ahead along the robot heading 0.5 */
    assert_float_equal(s.sensor_offset.y_m, 0.0, 1e-9);
    assert_float_equal(s.scan.angle_min_rad, -1.5f, 1e-7);
    assert_float_equal(s.scan.angle_increment_rad, 0.75f, 1e-7);
    assert_float_equal(s.max_range_m, 30.0f, 1e-6);
    assert_float_equal(s.scan.max_range_m, 30.0f, 1e-6);
    assert_int_equal(s.max_range_source, RS_LOG_RANGE_MESSAGE);
    assert_non_null(s.scan.amplitude);
    assert_float_equal(s.scan.amplitude[0], 20.0f, 1e-5);     /* 10 * 2 */
    assert_float_equal(s.scan.amplitude[1], 40.8f, 1e-5);     /* real-valued: not rounded */
    assert_float_equal(s.scan.amplitude[2], 0.0f, 0.0);       /* negative */
    assert_float_equal(s.scan.amplitude[3], 140000.0f, 1e-2); /* not clamped to 16 bits */
    assert_float_equal(s.scan.amplitude[4], 0.0f, 0.0);       /* NaN */
    assert_int_equal(rs_log_next(log, &s), 1);
    assert_null(s.scan.amplitude);
    /* laser 1 m ahead of a robot heading +y */
    assert_float_equal(s.sensor_offset.x_m, 1.0, 1e-12);
    assert_float_equal(s.sensor_offset.y_m, 0.0, 1e-12);
    rs_log_close(log);
}

static void test_gzip_and_plain_give_the_same_scans(void **state)
{
    (void)state;
    char text[8192] = "ODOM 0 0 0 0 0 0 1.0 host 1.0\nODOM 2 0 1 0 0 0 3.0 host 3.0\n";
    char line[2048];
    flaser(line, sizeof line, 180, "4.25", 9, 9, 9, 0, 0, 0, 1.5);
    strcat(text, line);
    const char *pp = write_plain("same.log", text);
    char plain[512];
    snprintf(plain, sizeof plain, "%s", pp);
    const char *pg = write_gz("same_gz.txt", text); /* no .gz suffix: detected by magic */
    rs_log_t *a = NULL, *b = NULL;
    assert_int_equal(rs_log_open(&a, plain, NULL, NULL), RS_OK);
    assert_int_equal(rs_log_open(&b, pg, NULL, NULL), RS_OK);
    rs_log_stats_t sa, sb;
    rs_log_get_stats(a, &sa);
    rs_log_get_stats(b, &sb);
    assert_int_equal(sa.compressed, 0);
    assert_int_equal(sb.compressed, 1);
    rs_log_scan_t x, y;
    assert_int_equal(rs_log_next(a, &x), 1);
    assert_int_equal(rs_log_next(b, &y), 1);
    assert_int_equal(x.scan.stamp_us, y.scan.stamp_us);
    assert_float_equal(y.odom.x_m, 0.5, EPS);
    assert_float_equal(y.odom.yaw_rad, 0.25, EPS);
    assert_memory_equal(x.scan.range_m, y.scan.range_m, 180 * sizeof(float));
    assert_float_equal(y.scan.range_m[17], 4.25f, 0);
    rs_log_close(a);
    rs_log_close(b);
}

static void test_garbage_truncated_and_invalid_ranges_are_counted_and_skipped(void **state)
{
    (void)state;
    char text[16384] = "";
    char line[4096];
    flaser(line, sizeof line, 180, "1.0", 0, 0, 0, 0, 0, 0, 1.0);
    strcat(text, line);                                    /* line 1: good */
    strcat(text, "hello world 1 2 3\n");                   /* line 2: garbage */
    strcat(text, "FLASER 180 1 2 3 4 5\n");                /* line 3: truncated */
    strcat(text, "FLASER 3 1 2 3 0 0 0 0 0 0 2.0 h 2.0 extra\n"); /* line 4: too many tokens */
    strcat(text, "FLASER 3 1 2 x 0 0 0 0 0 0 2.0 h 2.0\n");       /* line 5: not a number */
    strcat(text, "FLASER 3 nan -1 2.5 0 0 0 0 0 0 3.0 h 3.0\n");  /* line 6: NaN and negative kept */
    strcat(text, "ODOM 1 2\n");                            /* line 7: truncated ODOM */
    strcat(text, "WEIRDMSG 1 2 3\n");                      /* line 8: unknown type, ignored */
    strcat(text, "FLASER 3 1 2");                          /* line 9: cut at end of file */
    const char *p = write_plain("garbage.log", text);
    warn_log_t w = {0};
    rs_log_options_t o = opts_no_range(&w);
    rs_log_t *log = NULL;
    assert_int_equal(rs_log_open(&log, p, &o, NULL), RS_OK);
    rs_log_stats_t st;
    rs_log_get_stats(log, &st);
    assert_int_equal(st.lines, 9);
    assert_int_equal(st.scans, 2);
    assert_int_equal(st.garbage_lines, 2);
    assert_int_equal(st.truncated_lines, 3);
    assert_int_equal(st.beam_mismatch_lines, 1);
    assert_int_equal(st.unknown_type_lines, 1);
    assert_int_equal(st.invalid_ranges, 2);
    assert_int_equal(st.num_reported, 6);
    const uint32_t expect_lines[6] = {2, 3, 4, 5, 7, 9};
    assert_memory_equal(st.reported_lines, expect_lines, sizeof expect_lines);
    assert_int_equal(w.count, 1);
    assert_non_null(strstr(w.last, "skipped 6 of 9 lines"));
    assert_non_null(strstr(w.last, "line 2: garbage"));
    assert_non_null(strstr(w.last, "line 3: FLASER truncated"));
    assert_non_null(strstr(w.last, "2 NaN/negative ranges kept as no return (first at line 6)"));
    rs_log_scan_t s;
    assert_int_equal(rs_log_next(log, &s), 1);
    assert_int_equal(s.line_number, 1);
    assert_int_equal(rs_log_next(log, &s), 1);
    assert_int_equal(s.line_number, 6);
    assert_int_equal(s.scan.num_beams, 3);
    assert_true(isnan(s.scan.range_m[0]));
    assert_true(isnan(s.scan.range_m[1]));
    assert_float_equal(s.scan.range_m[2], 2.5f, 0);
    assert_int_equal(rs_log_next(log, &s), 0);
    rs_log_close(log);
}

static void test_scan_stamps_going_backwards_are_synthesised(void **state)
{
    (void)state;
    char text[16384] = "";
    char line[4096];
    const double t[5] = {1.0, 3.0, 2.0, 3.0, 4.0};
    for (int i = 0; i < 5; i++) {
        flaser(line, sizeof line, 180, "1.0", 0, 0, 0, (double)i, 0, 0, t[i]);
        strcat(text, line);
    }
    flaser(line, sizeof line, 180, "1.0", 0, 0, 0, 5, 0, 0, 0.0); /* missing stamp at the end */
    strcat(text, line);
    const char *p = write_plain("backtime.log", text);
    warn_log_t w = {0};
    rs_log_options_t o = opts_no_range(&w);
    rs_log_t *log = NULL;
    assert_int_equal(rs_log_open(&log, p, &o, NULL), RS_OK);
    rs_log_stats_t st;
    rs_log_get_stats(log, &st);
    assert_int_equal(st.scan_stamps_bad, 3);
    assert_int_equal(st.scan_stamps_synthesised, 3);
    assert_int_equal(w.count, 1);
    assert_non_null(strstr(w.last, "3 of 6 scan stamps"));
    /* kept 1, 3, 4 s (scans 0, 1, 4); the two between 3 and 4 s spread evenly; the last one mean
     * kept period (3 s / 4 scans) after 4 s */
    const uint64_t expect[6] = {1000000, 3000000, 3333333, 3666666, 4000000, 4750000};
    rs_log_scan_t s;
    for (int i = 0; i < 6; i++) {
        assert_int_equal(rs_log_next(log, &s), 1);
        assert_int_equal(s.scan.stamp_us, expect[i]);
        assert_int_equal(s.stamp_synthesised, i == 2 || i == 3 || i == 5);
        assert_float_equal(s.odom.x_m, (double)i, EPS);
    }
    assert_int_equal(s.source_stamp_us, 0);
    rs_log_close(log);
}

static void test_empty_and_missing_files_are_clear_errors(void **state)
{
    (void)state;
    rs_log_t *log = (rs_log_t *)0x1;
    rs_log_error_t err;
    const char *p = write_plain("empty.log", "");
    assert_int_equal(rs_log_open(&log, p, NULL, &err), RS_ERR_BAD_INPUT);
    assert_null(log);
    assert_non_null(strstr(err.message, "empty log"));
    p = write_plain("comments.log", "# nothing\n\n   \n");
    assert_int_equal(rs_log_open(&log, p, NULL, &err), RS_ERR_BAD_INPUT);
    assert_non_null(strstr(err.message, "empty log"));
    p = write_plain("odomonly.log", "ODOM 0 0 0 0 0 0 1 h 1\n");
    assert_int_equal(rs_log_open(&log, p, NULL, &err), RS_ERR_BAD_INPUT);
    assert_non_null(strstr(err.message, "no usable scan"));
    assert_int_equal(rs_log_open(&log, path_of("does-not-exist.log"), NULL, &err), RS_ERR_IO);
    assert_non_null(strstr(err.message, "cannot open"));
    p = write_plain("numbers.log", "1 2 3\n4 5 6\n");
    assert_int_equal(rs_log_open(&log, p, NULL, &err), RS_ERR_PARSE);
    assert_int_equal(rs_log_open(NULL, p, NULL, &err), RS_ERR_INVALID_ARG);
}

static void test_reference_pose_never_becomes_odometry(void **state)
{
    (void)state;
    /* no ODOM lines: FLASER keeps its own odom fields, ROBOTLASER1 has no odometry at all */
    char text[8192] = "";
    char line[2048];
    flaser(line, sizeof line, 180, "1.0", 11, 12, 1.3, 0.1, 0.2, 0.3, 1.0);
    strcat(text, line);
    strcat(text, "ROBOTLASER1 0 -1.5 3.0 0.75 30.0 0.01 0 5 1 2 3 4 5 0 "
                 "5 6 0.7 5 6 0.7 0 0 0 0 0 2.0 host 2.0\n");
    const char *p = write_plain("noodom.log", text);
    warn_log_t w = {0};
    rs_log_options_t o = opts_no_range(&w);
    rs_log_t *log = NULL;
    assert_int_equal(rs_log_open(&log, p, &o, NULL), RS_OK);
    rs_log_scan_t s;
    assert_int_equal(rs_log_next(log, &s), 1);
    assert_int_equal(s.has_reference, 1);
    assert_float_equal(s.reference_pose.x_m, 11.0, EPS);
    assert_float_equal(s.odom.x_m, 0.1, EPS);
    assert_float_equal(s.odom.yaw_rad, 0.3, EPS);
    assert_int_equal(rs_log_next(log, &s), 1);
    assert_int_equal(s.has_reference, 1);
    assert_int_equal(s.has_odom, 0);
    assert_float_equal(s.odom.x_m, 0.0, 0);
    assert_float_equal(s.odom.y_m, 0.0, 0);
    rs_log_stats_t st;
    rs_log_get_stats(log, &st);
    assert_int_equal(st.scans_without_odom, 1);
    assert_int_equal(w.count, 1);
    assert_non_null(strstr(w.last, "1 of 2 scans have no odometry (first at line 2)"));
    rs_log_close(log);
}

static void test_scan_longer_than_max_beams_names_the_line(void **state)
{
    (void)state;
    char text[8192] = "ODOM 0 0 0 0 0 0 1.0 host 1.0\n";
    char line[4096];
    flaser(line, sizeof line, 180, "1.0", 0, 0, 0, 0, 0, 0, 1.0);
    strcat(text, line);
    flaser(line, sizeof line, 361, "1.0", 0, 0, 0, 0, 0, 0, 2.0);
    strcat(text, line);
    const char *p = write_plain("long.log", text);
    rs_log_options_t o;
    rs_log_options_default(&o);
    o.max_beams = 360;
    o.quiet = 1;
    rs_log_t *log = NULL;
    rs_log_error_t err;
    assert_int_equal(rs_log_open(&log, p, &o, &err), RS_ERR_CAPACITY);
    assert_null(log);
    assert_int_equal(err.line_number, 3);
    assert_non_null(strstr(err.message, "line 3: scan has 361 beams, more than the maximum of 360"));
    o.max_beams = 361;
    assert_int_equal(rs_log_open(&log, p, &o, &err), RS_OK);
    rs_log_close(log);
}

static void test_hokuyo_log_through_diffdrive(void **state)
{
    (void)state;
    /* stamp_us, token 1, left, right, 20 other tokens, 682 ranges in mm, one trailing token */
    static char text[3 * 8192];
    text[0] = '\0';
    const long enc[3][2] = {{1000, 5000}, {3000, 7000}, {2000, 8000}};
    for (int l = 0; l < 3; l++) {
        size_t w = strlen(text);
        w += (size_t)snprintf(text + w, sizeof text - w, "%d 0 %ld %ld", 100000 * (l + 1), enc[l][0], enc[l][1]);
        for (int i = 0; i < 20; i++) w += (size_t)snprintf(text + w, sizeof text - w, " 0");
        for (int i = 0; i < 682; i++) w += (size_t)snprintf(text + w, sizeof text - w, " %d", i == 5 ? 0 : 1234);
        snprintf(text + w, sizeof text - w, " 0\n");
    }
    const char *p = write_plain("exp.dat", text);
    rs_log_t *log = NULL;
    assert_int_equal(rs_log_open(&log, p, NULL, NULL), RS_OK);
    rs_log_stats_t st;
    rs_log_get_stats(log, &st);
    assert_int_equal(st.format, RS_LOG_FORMAT_HOKUYO);
    assert_int_equal(st.scans, 3);
    rs_log_scan_t s;
    assert_int_equal(rs_log_next(log, &s), 1);
    assert_int_equal(s.scan.stamp_us, 100000);
    assert_int_equal(s.scan.num_beams, 682);
    assert_float_equal(s.scan.range_m[0], 1.234f, 1e-6);
    assert_float_equal(s.scan.range_m[5], 0.0f, 0);
    assert_float_equal(s.scan.angle_min_rad, -2.0 * M_PI / 3.0, 1e-6);
    assert_float_equal(s.scan.angle_increment_rad, (4.0 * M_PI / 3.0) / 681.0, 1e-7);
    assert_float_equal(s.odom.x_m, 0.0, 0);
    assert_int_equal(s.has_reference, 0);
    assert_float_equal(s.sensor_offset.x_m, 0.145, 1e-7);
    /* both wheels 2000 counts = one revolution: straight ahead by 2 pi r */
    assert_int_equal(rs_log_next(log, &s), 1);
    assert_float_equal(s.odom.x_m, 2.0 * M_PI * 0.077, 1e-12);
    assert_float_equal(s.odom.yaw_rad, 0.0, 1e-12);
    /* left -1000, right +1000 counts: turn in place by r * pi / b */
    assert_int_equal(rs_log_next(log, &s), 1);
    assert_float_equal(s.odom.x_m, 2.0 * M_PI * 0.077, 1e-12);
    assert_float_equal(s.odom.yaw_rad, 0.077 * M_PI / 0.165, 1e-12);
    rs_log_close(log);

    /* the same file forced as CARMEN is all garbage */
    rs_log_options_t o;
    rs_log_options_default(&o);
    o.format = RS_LOG_FORMAT_CARMEN;
    o.quiet = 1;
    rs_log_error_t err;
    assert_int_equal(rs_log_open(&log, p, &o, &err), RS_ERR_BAD_INPUT);
    assert_int_equal(err.line_number, 1);
}

static void test_truncated_gzip_keeps_the_lines_before(void **state)
{
    (void)state;
    static char text[200000];
    text[0] = '\0';
    char line[2048];
    size_t w = 0;
    for (int i = 0; i < 60; i++) {
        flaser(line, sizeof line, 180, "1.0", 0, 0, 0, i * 0.1, 0, 0, 1.0 + i);
        w += (size_t)snprintf(text + w, sizeof text - w, "%s", line);
    }
    const char *p = write_gz("cut.log.gz", text);
    FILE *f = fopen(p, "rb+");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    fclose(f);
    assert_int_equal(truncate(p, size / 2), 0);
    warn_log_t wl = {0};
    rs_log_options_t o = opts_no_range(&wl);
    rs_log_t *log = NULL;
    assert_int_equal(rs_log_open(&log, p, &o, NULL), RS_OK);
    rs_log_stats_t st;
    rs_log_get_stats(log, &st);
    assert_int_equal(st.stream_truncated, 1);
    assert_true(st.scans > 5 && st.scans < 60);
    assert_non_null(strstr(wl.last, "compressed data ends early"));
    rs_log_scan_t s;
    uint32_t n = 0;
    while (rs_log_next(log, &s) == 1) n++;
    assert_int_equal(n, st.scans);
    rs_log_close(log);
}

static void test_shared_radish_log_if_present(void **state)
{
    (void)state;
    const char *root = getenv("RANGESLAM_SHARED_DATA");
    char p[512];
    snprintf(p, sizeof p, "%s/radish/aces-noisy.log.gz", root ? root : "../shared/data");
    if (access(p, R_OK) != 0) {
        print_message("skipped: %s not present (set RANGESLAM_SHARED_DATA)\n", p);
        skip();
    }
    warn_log_t w = {0};
    rs_log_options_t o = opts_with(&w);
    rs_log_t *log = NULL;
    assert_int_equal(rs_log_open(&log, p, &o, NULL), RS_OK);
    rs_log_stats_t st;
    rs_log_get_stats(log, &st);
    assert_int_equal(st.scans, 440);
    assert_int_equal(st.odom_lines, 7814);
    assert_int_equal(st.time_policy, RS_LOG_TIME_LINE_ORDER);
    assert_int_equal(w.count, 2); /* the stamps, then the inferred no-return code */
    assert_non_null(strstr(w.last, "readings of exactly 50.000 m"));
    rs_log_scan_t s;
    assert_int_equal(rs_log_next(log, &s), 1);
    /* first FLASER of the log (line 145): its own odom fields 0.875141 -0.171104 -0.470114 (the same
     * values as the unstamped ODOM line 146 after it); corrected pose 0.89706 -0.180771 -0.454003. */
    assert_float_equal(s.odom.x_m, 0.875141, 1e-9);
    assert_float_equal(s.odom.y_m, -0.171104, 1e-9);
    assert_float_equal(s.odom.yaw_rad, -0.470114, 1e-9);
    assert_float_equal(s.reference_pose.y_m, -0.180771, 1e-9);
    assert_int_equal(s.scan.stamp_us, 21019900);
    /* aces declares no maximum range; its SICK writes no return as exactly 50 m */
    assert_float_equal(st.inferred_max_range_m, 50.0f, 1e-6);
    assert_float_equal(s.scan.max_range_m, 50.0f, 1e-6);
    assert_int_equal(s.max_range_source, RS_LOG_RANGE_INFERRED);
    rs_log_close(log);
}

/* ROBOTLASER1 line: n ranges given as text, m = n remissions, all at pose 0. */
static void robotlaser(char *buf, size_t cap, const char *max_range, uint32_t n, const char *range,
                       const char *remission, double stamp)
{
    int w = snprintf(buf, cap, "ROBOTLASER1 0 -1.5 3.0 0.01 %s 0.01 0 %u", max_range, n);
    for (uint32_t i = 0; i < n; i++) w += snprintf(buf + w, cap - (size_t)w, " %s", range);
    w += snprintf(buf + w, cap - (size_t)w, " %u", n);
    for (uint32_t i = 0; i < n; i++) w += snprintf(buf + w, cap - (size_t)w, " %s", remission);
    snprintf(buf + w, cap - (size_t)w, " 0 0 0 0 0 0 0 0 0 0 0 %.3f host %.3f\n", stamp, stamp);
}

/* Opens p (which must succeed) and FILLS *st with its stats. */
static rs_log_t *open_ok(const char *p, const rs_log_options_t *o, rs_log_stats_t *st)
{
    rs_log_t *log = NULL;
    assert_int_equal(rs_log_open(&log, p, o, NULL), RS_OK);
    rs_log_get_stats(log, st);
    return log;
}

static void test_declared_max_range_and_no_return(void **state)
{
    (void)state;
    /* A simulator that writes no return as maximum_range + 1 (13 m for a 12 m LiDAR), starting at
     * t = 0: the 0 s stamps of the first records are its epoch, not missing stamps. */
    char text[16384] = "PARAM robot_front_laser_max 12.0 sim 0\n"
                       "ODOM 0 0 0 0 0 0 0.0 sim 0.0\n";
    char line[4096];
    robotlaser(line, sizeof line, "12.00", 8, "13.000", "0.0", 0.0);
    strcat(text, line);
    strcat(text, "ODOM 0.1 0 0 0 0 0 0.1 sim 0.1\n");
    robotlaser(line, sizeof line, "12.00", 8, "4.25", "0.0731", 0.1);
    strcat(text, line);
    strcat(text, "ODOM 0.2 0 0 0 0 0 0.2 sim 0.2\n");
    const char *p = write_plain("declared.log", text);
    warn_log_t w = {0};
    rs_log_options_t o = opts_with(&w);
    rs_log_stats_t st;
    rs_log_t *log = open_ok(p, &o, &st);
    assert_int_equal(st.time_policy, RS_LOG_TIME_STAMPS); /* a 0 s epoch does not spoil the stamps */
    assert_int_equal(w.count, 0);
    assert_int_equal(st.scans_range_declared, 2);
    assert_float_equal(st.declared_max_range_max_m, 12.0f, 1e-6);
    assert_int_equal(st.no_return_ranges, 8);
    rs_log_scan_t s;
    assert_int_equal(rs_log_next(log, &s), 1);
    assert_float_equal(s.scan.max_range_m, 12.0f, 1e-6);
    assert_true(s.scan.range_m[0] >= s.scan.max_range_m); /* kept as written; the filter drops it */
    assert_int_equal(rs_log_next(log, &s), 1);
    assert_float_equal(s.scan.amplitude[3], 0.0731f, 1e-7);
    assert_float_equal(s.odom.x_m, 0.1, EPS);
    rs_log_close(log);

    /* the caller can override what the file declares */
    o.declared_max_range_m = 20.0f;
    log = open_ok(p, &o, &st);
    assert_int_equal(st.no_return_ranges, 0);
    assert_int_equal(rs_log_next(log, &s), 1);
    assert_int_equal(s.max_range_source, RS_LOG_RANGE_OPTION);
    rs_log_close(log);
}

static void test_flaser_max_range_from_param_or_inferred(void **state)
{
    (void)state;
    char text[65536] = "";
    char line[2048];
    /* no PARAM: twelve scans pile readings at exactly 81.91 m (a SICK's no-return code) */
    for (int i = 0; i < 12; i++) {
        flaser(line, sizeof line, 180, i % 2 ? "81.91" : "3.5", 0, 0, 0, 0.1 * i, 0, 0, 1.0 + i);
        strcat(text, line);
    }
    const char *p = write_plain("pile.log", text);
    warn_log_t w = {0};
    rs_log_options_t o = opts_with(&w);
    rs_log_stats_t st;
    rs_log_t *log = open_ok(p, &o, &st);
    assert_float_equal(st.inferred_max_range_m, 81.91f, 1e-5);
    assert_int_equal(st.no_return_ranges, 6 * 180);
    assert_non_null(strstr(w.last, "no-return code"));
    rs_log_close(log);

    /* the same scans after PARAM robot_front_laser_max: declared, nothing inferred, no warning */
    char text2[65536] = "PARAM robot_front_laser_max 50 host 0\n";
    strcat(text2, text);
    p = write_plain("param.log", text2);
    warn_log_t w2 = {0};
    o = opts_with(&w2);
    log = open_ok(p, &o, &st);
    assert_float_equal(st.inferred_max_range_m, 0.0f, 0.0);
    assert_int_equal(st.scans_range_declared, 12);
    assert_int_equal(w2.count, 0);
    rs_log_scan_t s;
    assert_int_equal(rs_log_next(log, &s), 1);
    assert_int_equal(s.max_range_source, RS_LOG_RANGE_PARAM);
    assert_float_equal(s.scan.max_range_m, 50.0f, 1e-6);
    rs_log_close(log);

    /* real far walls spread over values: no pile, nothing inferred, and the warning says so */
    char text3[65536] = "";
    for (int i = 0; i < 12; i++) {
        char r[16];
        snprintf(r, sizeof r, "%.3f", 20.0 + 0.011 * i);
        flaser(line, sizeof line, 180, r, 0, 0, 0, 0.1 * i, 0, 0, 1.0 + i);
        strcat(text3, line);
    }
    p = write_plain("spread.log", text3);
    warn_log_t w3 = {0};
    o = opts_with(&w3);
    log = open_ok(p, &o, &st);
    assert_float_equal(st.inferred_max_range_m, 0.0f, 0.0);
    assert_non_null(strstr(w3.last, "every finite range is taken as a hit"));
    rs_log_close(log);
}

static int setup(void **state)
{
    (void)state;
    snprintf(g_dir, sizeof g_dir, "/tmp/rs_log_test_XXXXXX");
    return mkdtemp(g_dir) == NULL ? -1 : 0;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_dir);
    return system(cmd) == 0 ? 0 : -1;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_odometry_interpolated_at_scan_stamps),
        cmocka_unit_test(test_backward_odom_stamps_fall_back_to_line_order_with_one_warning),
        cmocka_unit_test(test_flaser_takes_its_own_odom_fields),
        cmocka_unit_test(test_declared_max_range_and_no_return),
        cmocka_unit_test(test_flaser_max_range_from_param_or_inferred),
        cmocka_unit_test(test_robotlaser_takes_last_odom_before_it_and_remissions),
        cmocka_unit_test(test_gzip_and_plain_give_the_same_scans),
        cmocka_unit_test(test_garbage_truncated_and_invalid_ranges_are_counted_and_skipped),
        cmocka_unit_test(test_scan_stamps_going_backwards_are_synthesised),
        cmocka_unit_test(test_empty_and_missing_files_are_clear_errors),
        cmocka_unit_test(test_reference_pose_never_becomes_odometry),
        cmocka_unit_test(test_scan_longer_than_max_beams_names_the_line),
        cmocka_unit_test(test_hokuyo_log_through_diffdrive),
        cmocka_unit_test(test_truncated_gzip_keeps_the_lines_before),
        cmocka_unit_test(test_shared_radish_log_if_present),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}

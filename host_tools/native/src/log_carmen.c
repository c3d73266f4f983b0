/* Log reader, CARMEN: FLASER, ROBOTLASER1, RAWLASERn, ODOM and PARAM lines, and each scan's maximum
 * range (declared, or inferred from a no-return pile). See rshost/log_reader.h. */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "log_reader_internal.h"

static int parse_numbers(rs_log_t *log, uint32_t first, uint32_t n, double *v, rs_log_parsed_t *out)
{
    for (uint32_t i = 0; i < n; i++) {
        if (!rs_logr_parse_double(log->tok[first + i], &v[i])) {
            snprintf(out->why, sizeof out->why, "field %u '%.20s' is not a number", first + i,
                     log->tok[first + i]);
            return 0;
        }
    }
    return 1;
}

/* A stamp of exactly 0 s on the first record of a stream is a simulator's epoch, not a missing
 * stamp: it becomes 1 us (0 is the reader's "missing"). Later zeros stay missing. */
static uint64_t first_stamp(double s, uint32_t records_before)
{
    return (s == 0.0 && records_before == 0u) ? 1u : 0u;
}

/* CARMEN seconds -> us; 0 when missing, non-finite or not positive. */
static uint64_t stamp_from_seconds(double s)
{
    if (!isfinite(s) || s <= 0.0 || s > 1.0e12) {
        return 0;
    }
    return (uint64_t)llround(s * 1.0e6);
}

static int is_keyword(const char *s)
{
    if (!isupper((unsigned char)s[0])) {
        return 0;
    }
    for (const char *p = s; *p; p++) {
        if (!(isupper((unsigned char)*p) || isdigit((unsigned char)*p) || *p == '_')) {
            return 0;
        }
    }
    return 1;
}

static enum rs_log_kind parse_flaser(rs_log_t *log, uint32_t ntok, rs_log_parsed_t *out)
{
    uint32_t n;
    if (ntok < 2 || !rs_logr_parse_u32(log->tok[1], &n)) {
        snprintf(out->why, sizeof out->why, "FLASER without a beam count");
        return ntok < 2 ? K_TRUNCATED : K_GARBAGE;
    }
    if (n > ntok || ntok != n + 11u) {
        return rs_logr_count_check(ntok, n > ntok ? UINT32_MAX : n + 11u, "FLASER", out);
    }
    if (n == 0u || !rs_logr_ensure_beams(log, n)) {
        snprintf(out->why, sizeof out->why, n == 0u ? "FLASER with no beam" : "out of memory");
        return K_GARBAGE;
    }
    double f[7];
    if (!rs_logr_parse_ranges(log, 2, n, 1.0, out) || !parse_numbers(log, n + 2u, 6, f, out) ||
        !parse_numbers(log, n + 8u, 1, &f[6], out)) {
        return K_GARBAGE;
    }
    rs_log_scan_rec_t *s = &out->scan;
    s->message = RS_LOG_MSG_FLASER;
    s->beams = n;
    s->ref = (rs_pose2_t){f[0], f[1], f[2]};
    s->has_ref = 1;
    s->own_odom = (rs_pose2_t){f[3], f[4], f[5]};
    s->has_own_odom = 1;
    s->raw_stamp_us = stamp_from_seconds(f[6]) | first_stamp(f[6], log->num_scans);
    return K_SCAN;
}

/* RAWLASERn and ROBOTLASER1 share the leading laser block. */
static enum rs_log_kind parse_laser_block(rs_log_t *log, uint32_t ntok, int robot, rs_log_parsed_t *out)
{
    const char *what = robot ? "ROBOTLASER1" : "RAWLASER";
    uint32_t n, m;
    if (ntok < 10u) {
        snprintf(out->why, sizeof out->why, "%s truncated: %u tokens", what, ntok);
        return K_TRUNCATED;
    }
    if (!rs_logr_parse_u32(log->tok[8], &n)) {
        snprintf(out->why, sizeof out->why, "%s beam count '%.20s' is not a count", what, log->tok[8]);
        return K_GARBAGE;
    }
    if (n > ntok || ntok < n + 10u) {
        return rs_logr_count_check(ntok, n > ntok ? UINT32_MAX : n + 10u, what, out);
    }
    if (!rs_logr_parse_u32(log->tok[9u + n], &m)) {
        snprintf(out->why, sizeof out->why, "%s remission count '%.20s' is not a count", what,
                 log->tok[9u + n]);
        return K_GARBAGE;
    }
    if (m > ntok) {
        return rs_logr_count_check(ntok, UINT32_MAX, what, out);
    }
    uint32_t tail = robot ? 14u : 3u;
    uint32_t need = n + m + 10u + tail;
    if (ntok != need) {
        return rs_logr_count_check(ntok, need, what, out);
    }
    if (m != 0u && m != n) {
        snprintf(out->why, sizeof out->why, "%s has %u remissions for %u beams", what, m, n);
        return K_MISMATCH;
    }
    if (n == 0u || !rs_logr_ensure_beams(log, n)) {
        snprintf(out->why, sizeof out->why, n == 0u ? "%s with no beam" : "out of memory", what);
        return K_GARBAGE;
    }
    double cfg[6];
    if (!parse_numbers(log, 2, 4, cfg, out) || !rs_logr_parse_ranges(log, 9, n, 1.0, out)) {
        return K_GARBAGE;
    }
    for (uint32_t i = 0; i < m; i++) {
        double e;
        if (!rs_logr_parse_double(log->tok[10u + n + i], &e)) {
            snprintf(out->why, sizeof out->why, "remission %u is not a number", i);
            return K_GARBAGE;
        }
        /* kept in the log's own units: remissions are real numbers in many loggers */
        log->amps[i] = isfinite(e) && e > 0.0 ? (float)(e * (double)log->opts.remission_scale) : 0.0f;
    }
    rs_log_scan_rec_t *s = &out->scan;
    uint32_t at = 10u + n + m;
    if (robot) {
        double p[6];
        if (!parse_numbers(log, at, 6, p, out)) {
            return K_GARBAGE;
        }
        s->ref = (rs_pose2_t){p[3], p[4], p[5]};
        s->has_ref = 1;
        /* laser pose in the robot frame: R(-robot_theta) * (laser - robot) */
        double c = cos(p[5]), sn = sin(p[5]), dx = p[0] - p[3], dy = p[1] - p[4];
        s->offset = (rs_pose2_t){c * dx + sn * dy, -sn * dx + c * dy, rs_logr_wrap_angle(p[2] - p[5])};
    }
    double ts;
    if (!parse_numbers(log, ntok - 3u, 1, &ts, out)) {
        return K_GARBAGE;
    }
    s->message = robot ? RS_LOG_MSG_ROBOTLASER1 : RS_LOG_MSG_RAWLASER;
    s->beams = n;
    s->max_range_m = isfinite(cfg[3]) && cfg[3] > 0.0 ? (float)cfg[3] : 0.0f;
    s->max_range_source = s->max_range_m > 0.0f ? RS_LOG_RANGE_MESSAGE : RS_LOG_RANGE_NONE;
    s->raw_stamp_us = stamp_from_seconds(ts) | first_stamp(ts, log->num_scans);
    /* angle fields are kept on the record through the pass-2 parse; see fill_scan() */
    return K_SCAN;
}

static enum rs_log_kind parse_odom(rs_log_t *log, uint32_t ntok, rs_log_parsed_t *out)
{
    if (ntok != 10u) {
        if (ntok < 10u) {
            snprintf(out->why, sizeof out->why, "ODOM truncated: %u tokens, 10 needed", ntok);
            return K_TRUNCATED;
        }
        snprintf(out->why, sizeof out->why, "ODOM with %u tokens, 10 expected", ntok);
        return K_MISMATCH;
    }
    double f[7];
    if (!parse_numbers(log, 1, 6, f, out) || !parse_numbers(log, 7, 1, &f[6], out)) {
        return K_GARBAGE;
    }
    if (!isfinite(f[0]) || !isfinite(f[1]) || !isfinite(f[2])) {
        snprintf(out->why, sizeof out->why, "ODOM pose is not finite");
        return K_GARBAGE;
    }
    out->odom.pose = (rs_pose2_t){f[0], f[1], f[2]};
    out->odom.stamp_us = stamp_from_seconds(f[6]) | first_stamp(f[6], log->num_odom);
    return K_ODOM;
}

/* One CARMEN line, tokenised, whose first token kw is not a comment. */
enum rs_log_kind rs_logr_parse_carmen(rs_log_t *log, uint32_t ntok, const char *kw, rs_log_parsed_t *out)
{
    if (strcmp(kw, "FLASER") == 0) {
        return parse_flaser(log, ntok, out);
    }
    if (strcmp(kw, "ROBOTLASER1") == 0) {
        return parse_laser_block(log, ntok, 1, out);
    }
    if (strncmp(kw, "RAWLASER", 8) == 0 && kw[8] >= '1' && kw[8] <= '4' && kw[9] == '\0') {
        return parse_laser_block(log, ntok, 0, out);
    }
    if (strcmp(kw, "ODOM") == 0) {
        return parse_odom(log, ntok, out);
    }
    if (strcmp(kw, "PARAM") == 0 && ntok >= 3u && strcmp(log->tok[1], "robot_front_laser_max") == 0) {
        double v;
        if (rs_logr_parse_double(log->tok[2], &v) && isfinite(v) && v > 0.0) {
            out->param_max_range_m = (float)v;
            return K_PARAM;
        }
    }
    static const char *const ignored[] = {"PARAM", "SYNC", "NEFF", "TRUEPOS", "RLASER", "ROBOTLASER2",
                                          "LASER1", "LASER2", "LASER3", "LASER4", NULL};
    for (uint32_t i = 0; ignored[i] != NULL; i++) {
        if (strcmp(kw, ignored[i]) == 0) {
            return K_IGNORED;
        }
    }
    if (is_keyword(kw)) {
        return K_UNKNOWN_TYPE;
    }
    snprintf(out->why, sizeof out->why, "garbage: '%.24s' is not a message type", kw);
    return K_GARBAGE;
}

/* What the file says is the maximum range of this scan: its message's field, else the last PARAM
 * robot_front_laser_max, unless the caller overrides. Counts the ranges at or beyond it (no
 * return); scans that declare nothing feed the histogram rs_logr_infer_max_range() reads. 0 = no memory. */
int rs_logr_declare_max_range(rs_log_t *log, rs_log_scan_rec_t *rec)
{
    float forced = log->opts.declared_max_range_m;
    if (forced > 0.0f) {
        rec->max_range_m = forced;
        rec->max_range_source = RS_LOG_RANGE_OPTION;
    } else if (forced < 0.0f) {
        rec->max_range_m = 0.0f;
        rec->max_range_source = RS_LOG_RANGE_NONE;
    } else if (rec->max_range_m <= 0.0f && log->param_max_range_m > 0.0f) {
        rec->max_range_m = log->param_max_range_m;
        rec->max_range_source = RS_LOG_RANGE_PARAM;
    }
    rs_log_stats_t *st = &log->stats;
    if (rec->max_range_m > 0.0f) {
        st->scans_range_declared++;
        if (st->declared_max_range_min_m == 0.0f || rec->max_range_m < st->declared_max_range_min_m) {
            st->declared_max_range_min_m = rec->max_range_m;
        }
        if (rec->max_range_m > st->declared_max_range_max_m) st->declared_max_range_max_m = rec->max_range_m;
        for (uint32_t i = 0; i < rec->beams; i++) {
            if (log->ranges[i] >= rec->max_range_m) st->no_return_ranges++; /* NaN compares false */
        }
        return 1;
    }
    if (rec->message == RS_LOG_MSG_HOKUYO || forced < 0.0f) {
        return 1; /* its format's no return is 0; nothing to infer */
    }
    if (log->range_hist == NULL) {
        log->range_hist = calloc(RS_LOG_HIST_BINS, sizeof *log->range_hist);
        if (log->range_hist == NULL) return 0;
    }
    for (uint32_t i = 0; i < rec->beams; i++) {
        float r = log->ranges[i];
        if (!(r > 0.0f)) continue;
        double b = (double)r / RS_LOG_HIST_BIN_M;
        log->range_hist[b < (double)(RS_LOG_HIST_BINS - 1u) ? (uint32_t)b : RS_LOG_HIST_BINS - 1u]++;
        if (r > log->top_range_m) {
            log->top_range_m = r;
            log->top_range_count = 1;
        } else if (r == log->top_range_m) {
            log->top_range_count++;
        }
    }
    return 1;
}

/* Scans that declare no maximum range: many sensors write "no return" as one fixed value at the top
 * of their range (SICK LMS 81.91 m, a driver's max_range + 1). A largest value that repeats exactly,
 * at least RS_LOG_PILE_MIN times and more than twice as often as every range within 1 % below it,
 * is such a code, not a wall: it becomes those scans' maximum range, and a warning says so. */
#define RS_LOG_PILE_MIN 10u
void rs_logr_infer_max_range(rs_log_t *log)
{
    if (log->range_hist == NULL || log->top_range_count < RS_LOG_PILE_MIN) return;
    double top = (double)log->top_range_m;
    uint32_t hi = (uint32_t)fmin(top / RS_LOG_HIST_BIN_M, (double)(RS_LOG_HIST_BINS - 1u));
    uint32_t lo = (uint32_t)fmin(0.99 * top / RS_LOG_HIST_BIN_M, (double)hi);
    uint64_t below = 0;
    for (uint32_t b = lo; b <= hi; b++) below += log->range_hist[b];
    below -= log->top_range_count;
    if ((uint64_t)log->top_range_count <= 2u * below) return;
    rs_log_stats_t *st = &log->stats;
    st->inferred_max_range_m = log->top_range_m;
    st->no_return_ranges += log->top_range_count;
    for (uint32_t i = 0; i < log->num_scans; i++) {
        rs_log_scan_rec_t *rec = &log->scans[i];
        if (rec->max_range_m <= 0.0f && rec->message != RS_LOG_MSG_HOKUYO) {
            rec->max_range_m = log->top_range_m;
            rec->max_range_source = RS_LOG_RANGE_INFERRED;
        }
    }
}

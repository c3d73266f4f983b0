/* Log reader, Hokuyo: the BreezySLAM / Mines ParisTech rover lines (stamp, encoders, ranges in mm).
 * See rshost/log_reader.h. */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "log_reader_internal.h"

static int parse_i64(const char *s, int64_t *v)
{
    char *end = NULL;
    errno = 0;
    long long x = strtoll(s, &end, 10);
    if (end == s || *end != '\0' || errno != 0) {
        return 0;
    }
    *v = (int64_t)x;
    return 1;
}

enum rs_log_kind rs_logr_parse_hokuyo(rs_log_t *log, uint32_t ntok, rs_log_parsed_t *out)
{
    uint32_t n = log->opts.hokuyo_beams;
    if (ntok < 24u + n) {
        return rs_logr_count_check(ntok, 24u + n, "Hokuyo scan", out);
    }
    if (ntok > 25u + n) {
        return rs_logr_count_check(ntok, 24u + n, "Hokuyo scan", out);
    }
    int64_t stamp;
    if (!parse_i64(log->tok[0], &stamp) || stamp < 0 || !parse_i64(log->tok[2], &out->enc_left) ||
        !parse_i64(log->tok[3], &out->enc_right)) {
        snprintf(out->why, sizeof out->why, "Hokuyo stamp or encoder counts are not integers");
        return K_GARBAGE;
    }
    if (!rs_logr_ensure_beams(log, n) || !rs_logr_parse_ranges(log, 24, n, 0.001, out)) {
        return K_GARBAGE;
    }
    rs_log_scan_rec_t *s = &out->scan;
    s->message = RS_LOG_MSG_HOKUYO;
    s->beams = n;
    s->offset = (rs_pose2_t){(double)log->opts.hokuyo_laser_offset_m, 0.0, 0.0};
    s->raw_stamp_us = (uint64_t)stamp;
    return K_SCAN;
}

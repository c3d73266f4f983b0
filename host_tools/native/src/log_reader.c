/* Log reader: CARMEN and Hokuyo logs to rs_scan_t + odometry. Pass 1 (open) indexes and checks
 * every line and decides the time policy; pass 2 (next) streams the accepted scans. */
#include "rshost/log_reader.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <zlib.h>

#define RS_LOG_DETECT_LINES 100u
#define RS_LOG_REASONS_SHOWN 5u

typedef struct rs_log_scan_rec {
    uint32_t line;
    uint32_t beams;
    uint32_t odom_before; /* ODOM records that precede this scan in the file */
    uint64_t raw_stamp_us;
    uint64_t stamp_us;
    uint8_t synth;
    uint8_t has_own_odom;
    uint8_t has_ref;
    uint8_t has_odom;
    rs_log_message_t message;
    float max_range_m;       /* what the file declares for this scan, 0 = nothing */
    uint8_t max_range_source; /* rs_log_range_source_t */
    rs_pose2_t own_odom;
    rs_pose2_t ref;
    rs_pose2_t offset;
    rs_pose2_t odom;
} rs_log_scan_rec_t;

typedef struct rs_log_odom_rec {
    uint32_t line;
    uint64_t stamp_us; /* 0 = missing */
    rs_pose2_t pose;
} rs_log_odom_rec_t;

struct rs_log {
    char *path;
    gzFile gz;
    rs_log_options_t opts;
    rs_log_stats_t stats;
    rs_log_scan_rec_t *scans;
    uint32_t num_scans, cap_scans;
    rs_log_odom_rec_t *odom;
    uint32_t num_odom, cap_odom;
    char *line;
    size_t line_cap;
    char **tok;
    uint32_t tok_cap;
    float *ranges;
    float *amps;
    uint32_t beam_cap;
    uint32_t next_scan; /* pass 2 cursor */
    uint32_t cur_line;
    char reasons[RS_LOG_REASONS_SHOWN][200];
    uint32_t num_reasons;
    uint32_t first_invalid_range_line;
    float param_max_range_m;  /* latest PARAM robot_front_laser_max, 0 = none yet */
    uint32_t *range_hist;     /* RS_LOG_HIST_BINS bins of RS_LOG_HIST_BIN_M over every finite range */
    float top_range_m;        /* largest finite range of scans that declare no maximum */
    uint32_t top_range_count; /* how often exactly that value occurs */
    char last_error[320];
};

#define RS_LOG_HIST_BIN_M 0.01
#define RS_LOG_HIST_BINS 40000u /* 0 .. 400 m; farther ranges go to the last bin */

/* Result of classifying one line. */
enum rs_log_kind {
    K_SCAN,
    K_PARAM, /* a PARAM line that declares something the reader uses */
    K_ODOM,
    K_IGNORED,
    K_UNKNOWN_TYPE,
    K_GARBAGE,
    K_TRUNCATED,
    K_MISMATCH
};

typedef struct rs_log_parsed {
    rs_log_scan_rec_t scan;
    rs_log_odom_rec_t odom;
    uint32_t invalid_ranges;
    float param_max_range_m;
    int64_t enc_left, enc_right;
    char why[160];
} rs_log_parsed_t;

/* ---------------------------------------------------------------- small helpers */

static void set_err(rs_log_error_t *err, uint32_t line, const char *fmt, ...)
{
    if (err == NULL) {
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err->message, sizeof err->message, fmt, ap);
    va_end(ap);
    err->line_number = line;
}

static void emit_warning(rs_log_t *log, const char *msg)
{
    log->stats.warnings++;
    if (log->opts.quiet) {
        return;
    }
    if (log->opts.warn != NULL) {
        log->opts.warn(log->opts.warn_context, msg);
    } else {
        fprintf(stderr, "%s\n", msg);
    }
}

static int parse_double(const char *s, double *v)
{
    char *end = NULL;
    errno = 0;
    double d = strtod(s, &end);
    if (end == s || *end != '\0') {
        return 0;
    }
    *v = d;
    return 1;
}

static int parse_u32(const char *s, uint32_t *v)
{
    if (!isdigit((unsigned char)s[0])) {
        return 0;
    }
    char *end = NULL;
    errno = 0;
    unsigned long long u = strtoull(s, &end, 10);
    if (*end != '\0' || errno != 0 || u > UINT32_MAX) {
        return 0;
    }
    *v = (uint32_t)u;
    return 1;
}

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

/* CARMEN seconds -> us; 0 when missing, non-finite or not positive. */
/* A stamp of exactly 0 s on the first record of a stream is a simulator's epoch, not a missing
 * stamp: it becomes 1 us (0 is the reader's "missing"). Later zeros stay missing. */
static uint64_t first_stamp(double s, uint32_t records_before)
{
    return (s == 0.0 && records_before == 0u) ? 1u : 0u;
}

static uint64_t stamp_from_seconds(double s)
{
    if (!isfinite(s) || s <= 0.0 || s > 1.0e12) {
        return 0;
    }
    return (uint64_t)llround(s * 1.0e6);
}

static double wrap_angle(double a)
{
    while (a > RS_PI) a -= 2.0 * RS_PI;
    while (a < -RS_PI) a += 2.0 * RS_PI;
    return a;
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

static int grow(void **buf, uint32_t *cap, uint32_t need, size_t elem)
{
    if (need <= *cap) {
        return 1;
    }
    uint32_t n = *cap ? *cap : 64u;
    while (n < need) {
        n *= 2u;
    }
    void *p = realloc(*buf, (size_t)n * elem);
    if (p == NULL) {
        return 0;
    }
    *buf = p;
    *cap = n;
    return 1;
}

/* ---------------------------------------------------------------- reading lines */

/* 1: a line in log->line (newline and CR stripped), 0: end, -1: read error, -2: out of memory. */
static int read_line(rs_log_t *log)
{
    size_t len = 0;
    if (log->line_cap == 0) {
        log->line = malloc(4096);
        if (log->line == NULL) {
            return -2;
        }
        log->line_cap = 4096;
    }
    for (;;) {
        if (gzgets(log->gz, log->line + len, (int)(log->line_cap - len)) == NULL) {
            int errnum = Z_OK;
            gzerror(log->gz, &errnum);
            if (errnum != Z_OK && errnum != Z_STREAM_END) {
                return -1;
            }
            if (len == 0) {
                return 0;
            }
            break;
        }
        len += strlen(log->line + len);
        if (len > 0 && log->line[len - 1] == '\n') {
            break;
        }
        if (len + 1 < log->line_cap) {
            break; /* stopped short of the buffer without a newline: the last line of the file */
        }
        size_t ncap = log->line_cap * 2;
        char *p = realloc(log->line, ncap);
        if (p == NULL) {
            return -2;
        }
        log->line = p;
        log->line_cap = ncap;
    }
    while (len > 0 && (log->line[len - 1] == '\n' || log->line[len - 1] == '\r')) {
        log->line[--len] = '\0';
    }
    log->cur_line++;
    return 1;
}

/* Splits log->line in place; returns the token count or -1 when out of memory. */
static int64_t tokenize(rs_log_t *log)
{
    uint32_t n = 0;
    char *p = log->line;
    for (;;) {
        while (*p == ' ' || *p == '\t') p++;
        if (*p == '\0') {
            break;
        }
        if (!grow((void **)&log->tok, &log->tok_cap, n + 1u, sizeof(char *))) {
            return -1;
        }
        log->tok[n++] = p;
        while (*p != '\0' && *p != ' ' && *p != '\t') p++;
        if (*p == '\0') {
            break;
        }
        *p++ = '\0';
    }
    return n;
}

/* ---------------------------------------------------------------- parsing one line */

static int ensure_beams(rs_log_t *log, uint32_t n)
{
    if (n <= log->beam_cap) {
        return 1;
    }
    float *r = realloc(log->ranges, (size_t)n * sizeof(float));
    if (r == NULL) {
        return 0;
    }
    log->ranges = r;
    float *a = realloc(log->amps, (size_t)n * sizeof(float));
    if (a == NULL) {
        return 0;
    }
    log->amps = a;
    log->beam_cap = n;
    return 1;
}

/* Ranges from tokens tok[first..first+n) scaled by `scale` into log->ranges. */
static int parse_ranges(rs_log_t *log, uint32_t first, uint32_t n, double scale, rs_log_parsed_t *out)
{
    for (uint32_t i = 0; i < n; i++) {
        double v;
        if (!parse_double(log->tok[first + i], &v)) {
            snprintf(out->why, sizeof out->why, "range %u '%.20s' is not a number", i, log->tok[first + i]);
            return 0;
        }
        if (!isfinite(v) || v < 0.0) {
            out->invalid_ranges++;
            log->ranges[i] = NAN;
        } else {
            log->ranges[i] = (float)(v * scale);
        }
    }
    return 1;
}

static int parse_numbers(rs_log_t *log, uint32_t first, uint32_t n, double *v, rs_log_parsed_t *out)
{
    for (uint32_t i = 0; i < n; i++) {
        if (!parse_double(log->tok[first + i], &v[i])) {
            snprintf(out->why, sizeof out->why, "field %u '%.20s' is not a number", first + i,
                     log->tok[first + i]);
            return 0;
        }
    }
    return 1;
}

static enum rs_log_kind count_check(uint32_t ntok, uint32_t need, const char *what, rs_log_parsed_t *out)
{
    if (ntok < need) {
        snprintf(out->why, sizeof out->why, "%s truncated: %u tokens, %u needed", what, ntok, need);
        return K_TRUNCATED;
    }
    snprintf(out->why, sizeof out->why, "%s beam count does not match: %u tokens, %u expected", what,
             ntok, need);
    return K_MISMATCH;
}

static enum rs_log_kind parse_flaser(rs_log_t *log, uint32_t ntok, rs_log_parsed_t *out)
{
    uint32_t n;
    if (ntok < 2 || !parse_u32(log->tok[1], &n)) {
        snprintf(out->why, sizeof out->why, "FLASER without a beam count");
        return ntok < 2 ? K_TRUNCATED : K_GARBAGE;
    }
    if (n > ntok || ntok != n + 11u) {
        return count_check(ntok, n > ntok ? UINT32_MAX : n + 11u, "FLASER", out);
    }
    if (n == 0u || !ensure_beams(log, n)) {
        snprintf(out->why, sizeof out->why, n == 0u ? "FLASER with no beam" : "out of memory");
        return K_GARBAGE;
    }
    double f[7];
    if (!parse_ranges(log, 2, n, 1.0, out) || !parse_numbers(log, n + 2u, 6, f, out) ||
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
    if (!parse_u32(log->tok[8], &n)) {
        snprintf(out->why, sizeof out->why, "%s beam count '%.20s' is not a count", what, log->tok[8]);
        return K_GARBAGE;
    }
    if (n > ntok || ntok < n + 10u) {
        return count_check(ntok, n > ntok ? UINT32_MAX : n + 10u, what, out);
    }
    if (!parse_u32(log->tok[9u + n], &m)) {
        snprintf(out->why, sizeof out->why, "%s remission count '%.20s' is not a count", what,
                 log->tok[9u + n]);
        return K_GARBAGE;
    }
    if (m > ntok) {
        return count_check(ntok, UINT32_MAX, what, out);
    }
    uint32_t tail = robot ? 14u : 3u;
    uint32_t need = n + m + 10u + tail;
    if (ntok != need) {
        return count_check(ntok, need, what, out);
    }
    if (m != 0u && m != n) {
        snprintf(out->why, sizeof out->why, "%s has %u remissions for %u beams", what, m, n);
        return K_MISMATCH;
    }
    if (n == 0u || !ensure_beams(log, n)) {
        snprintf(out->why, sizeof out->why, n == 0u ? "%s with no beam" : "out of memory", what);
        return K_GARBAGE;
    }
    double cfg[6];
    if (!parse_numbers(log, 2, 4, cfg, out) || !parse_ranges(log, 9, n, 1.0, out)) {
        return K_GARBAGE;
    }
    for (uint32_t i = 0; i < m; i++) {
        double e;
        if (!parse_double(log->tok[10u + n + i], &e)) {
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
        s->offset = (rs_pose2_t){c * dx + sn * dy, -sn * dx + c * dy, wrap_angle(p[2] - p[5])};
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

static enum rs_log_kind parse_hokuyo(rs_log_t *log, uint32_t ntok, rs_log_parsed_t *out)
{
    uint32_t n = log->opts.hokuyo_beams;
    if (ntok < 24u + n) {
        return count_check(ntok, 24u + n, "Hokuyo scan", out);
    }
    if (ntok > 25u + n) {
        return count_check(ntok, 24u + n, "Hokuyo scan", out);
    }
    int64_t stamp;
    if (!parse_i64(log->tok[0], &stamp) || stamp < 0 || !parse_i64(log->tok[2], &out->enc_left) ||
        !parse_i64(log->tok[3], &out->enc_right)) {
        snprintf(out->why, sizeof out->why, "Hokuyo stamp or encoder counts are not integers");
        return K_GARBAGE;
    }
    if (!ensure_beams(log, n) || !parse_ranges(log, 24, n, 0.001, out)) {
        return K_GARBAGE;
    }
    rs_log_scan_rec_t *s = &out->scan;
    s->message = RS_LOG_MSG_HOKUYO;
    s->beams = n;
    s->offset = (rs_pose2_t){(double)log->opts.hokuyo_laser_offset_m, 0.0, 0.0};
    s->raw_stamp_us = (uint64_t)stamp;
    return K_SCAN;
}

static enum rs_log_kind parse_line(rs_log_t *log, rs_log_parsed_t *out, int *oom)
{
    memset(out, 0, sizeof *out);
    *oom = 0;
    int64_t nt = tokenize(log);
    if (nt < 0) {
        *oom = 1;
        return K_GARBAGE;
    }
    uint32_t ntok = (uint32_t)nt;
    if (ntok == 0u || log->tok[0][0] == '#') {
        return K_IGNORED;
    }
    const char *kw = log->tok[0];
    if (log->stats.format == RS_LOG_FORMAT_HOKUYO) {
        return parse_hokuyo(log, ntok, out);
    }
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
        if (parse_double(log->tok[2], &v) && isfinite(v) && v > 0.0) {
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

/* ---------------------------------------------------------------- opening */

static rs_status_t open_stream(rs_log_t *log, rs_log_error_t *err)
{
    FILE *f = fopen(log->path, "rb");
    if (f == NULL) {
        set_err(err, 0, "%s: cannot open: %s", log->path, strerror(errno));
        return RS_ERR_IO;
    }
    unsigned char magic[2] = {0, 0};
    size_t got = fread(magic, 1, 2, f);
    fclose(f);
    log->stats.compressed = got == 2 && magic[0] == 0x1f && magic[1] == 0x8b;
    /* gzopen reads plain files transparently; the magic decides what we report. */
    log->gz = gzopen(log->path, "rb");
    if (log->gz == NULL) {
        set_err(err, 0, "%s: cannot open", log->path);
        return RS_ERR_IO;
    }
    gzbuffer(log->gz, 1u << 16);
    log->cur_line = 0;
    return RS_OK;
}

static rs_status_t detect_format(rs_log_t *log, rs_log_error_t *err)
{
    uint32_t seen = 0;
    rs_log_format_t found = RS_LOG_FORMAT_AUTO;
    while (seen < RS_LOG_DETECT_LINES && found == RS_LOG_FORMAT_AUTO) {
        int r = read_line(log);
        if (r < 0) {
            break;
        }
        if (r == 0) {
            break;
        }
        int64_t nt = tokenize(log);
        if (nt <= 0 || log->tok[0][0] == '#') {
            continue;
        }
        seen++;
        if (isalpha((unsigned char)log->tok[0][0])) {
            found = RS_LOG_FORMAT_CARMEN;
        } else if (isdigit((unsigned char)log->tok[0][0]) && (uint32_t)nt >= 24u + log->opts.hokuyo_beams) {
            found = RS_LOG_FORMAT_HOKUYO;
        }
    }
    if (gzrewind(log->gz) != 0) {
        set_err(err, 0, "%s: cannot rewind", log->path);
        return RS_ERR_IO;
    }
    log->cur_line = 0;
    if (found == RS_LOG_FORMAT_AUTO) {
        if (seen == 0) {
            set_err(err, 0, "%s: empty log: no scan in the file", log->path);
            return RS_ERR_BAD_INPUT;
        }
        set_err(err, 0, "%s: neither a CARMEN nor a Hokuyo log (first %u lines checked); use --format",
                log->path, seen);
        return RS_ERR_PARSE;
    }
    log->stats.format = found;
    return RS_OK;
}

static void note_bad(rs_log_t *log, const rs_log_parsed_t *p)
{
    if (log->stats.num_reported < RS_LOG_MAX_REPORTED) {
        log->stats.reported_lines[log->stats.num_reported++] = log->cur_line;
    }
    if (log->num_reasons < RS_LOG_REASONS_SHOWN) {
        snprintf(log->reasons[log->num_reasons++], sizeof log->reasons[0], "line %u: %s", log->cur_line,
                 p->why);
    }
}

/* What the file says is the maximum range of this scan: its message's field, else the last PARAM
 * robot_front_laser_max, unless the caller overrides. Counts the ranges at or beyond it (no
 * return); scans that declare nothing feed the histogram infer_max_range() reads. 0 = no memory. */
static int declare_max_range(rs_log_t *log, rs_log_scan_rec_t *rec)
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
static void infer_max_range(rs_log_t *log)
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

static rs_status_t index_log(rs_log_t *log, rs_log_error_t *err)
{
    rs_diffdrive_t dd;
    if (log->stats.format == RS_LOG_FORMAT_HOKUYO) {
        rs_pose2_t zero = {0.0, 0.0, 0.0};
        if (rs_diffdrive_init(&dd, &log->opts.hokuyo_odometry, zero) != RS_OK) {
            set_err(err, 0, "%s: invalid Hokuyo odometry configuration", log->path);
            return RS_ERR_INVALID_ARG;
        }
    }
    rs_log_parsed_t p;
    for (;;) {
        int r = read_line(log);
        if (r == -2) {
            set_err(err, log->cur_line, "%s: out of memory", log->path);
            return RS_ERR_NO_MEMORY;
        }
        if (r == -1) {
            log->stats.stream_truncated = 1;
            break;
        }
        if (r == 0) {
            break;
        }
        log->stats.lines++;
        int oom;
        enum rs_log_kind k = parse_line(log, &p, &oom);
        if (oom) {
            set_err(err, log->cur_line, "%s: out of memory", log->path);
            return RS_ERR_NO_MEMORY;
        }
        switch (k) {
        case K_PARAM:
            log->param_max_range_m = p.param_max_range_m;
            log->stats.ignored_lines++;
            break;
        case K_IGNORED:
            log->stats.ignored_lines++;
            break;
        case K_UNKNOWN_TYPE:
            log->stats.unknown_type_lines++;
            log->stats.ignored_lines++;
            break;
        case K_GARBAGE:
            log->stats.garbage_lines++;
            note_bad(log, &p);
            break;
        case K_TRUNCATED:
            log->stats.truncated_lines++;
            note_bad(log, &p);
            break;
        case K_MISMATCH:
            log->stats.beam_mismatch_lines++;
            note_bad(log, &p);
            break;
        case K_ODOM:
            if (!grow((void **)&log->odom, &log->cap_odom, log->num_odom + 1u, sizeof *log->odom)) {
                set_err(err, log->cur_line, "%s: out of memory", log->path);
                return RS_ERR_NO_MEMORY;
            }
            p.odom.line = log->cur_line;
            log->odom[log->num_odom++] = p.odom;
            break;
        case K_SCAN:
            if (log->opts.max_beams != 0u && p.scan.beams > log->opts.max_beams) {
                set_err(err, log->cur_line, "%s: line %u: scan has %u beams, more than the maximum of %u",
                        log->path, log->cur_line, p.scan.beams, log->opts.max_beams);
                return RS_ERR_CAPACITY;
            }
            if (!grow((void **)&log->scans, &log->cap_scans, log->num_scans + 1u, sizeof *log->scans)) {
                set_err(err, log->cur_line, "%s: out of memory", log->path);
                return RS_ERR_NO_MEMORY;
            }
            if (p.invalid_ranges > 0u && log->stats.invalid_ranges == 0u) {
                log->first_invalid_range_line = log->cur_line;
            }
            log->stats.invalid_ranges += p.invalid_ranges;
            if (!declare_max_range(log, &p.scan)) {
                set_err(err, log->cur_line, "%s: out of memory", log->path);
                return RS_ERR_NO_MEMORY;
            }
            p.scan.line = log->cur_line;
            p.scan.odom_before = log->num_odom;
            if (p.scan.message == RS_LOG_MSG_HOKUYO) {
                rs_diffdrive_update(&dd, (uint64_t)p.enc_left, (uint64_t)p.enc_right, &p.scan.own_odom);
                p.scan.has_own_odom = 1;
            }
            if (p.scan.beams > log->stats.max_beams_seen) {
                log->stats.max_beams_seen = p.scan.beams;
            }
            log->scans[log->num_scans++] = p.scan;
            break;
        }
    }
    log->stats.scans = log->num_scans;
    log->stats.odom_lines = log->num_odom;
    infer_max_range(log);
    if (log->num_scans == 0u) {
        uint32_t bad = log->stats.garbage_lines + log->stats.truncated_lines + log->stats.beam_mismatch_lines;
        if (log->stats.lines == log->stats.ignored_lines && bad == 0u && log->num_odom == 0u) {
            set_err(err, 0, "%s: empty log: no scan in the file", log->path);
        } else {
            set_err(err, bad ? log->stats.reported_lines[0] : 0,
                    "%s: no usable scan in %u lines (%u malformed%s%s)", log->path, log->stats.lines, bad,
                    log->num_reasons ? "; " : "", log->num_reasons ? log->reasons[0] : "");
        }
        return RS_ERR_BAD_INPUT;
    }
    return RS_OK;
}

/* Output stamps: strictly increasing, see the header. */
static void repair_stamps(rs_log_t *log)
{
    uint32_t n = log->num_scans;
    rs_log_scan_rec_t *s = log->scans;
    uint64_t last = 0;
    uint32_t first_good = UINT32_MAX, last_good = UINT32_MAX, good = 0;
    for (uint32_t i = 0; i < n; i++) {
        int ok = s[i].raw_stamp_us > 0 && (good == 0 || s[i].raw_stamp_us > last);
        s[i].synth = !ok;
        if (ok) {
            last = s[i].raw_stamp_us;
            if (first_good == UINT32_MAX) first_good = i;
            last_good = i;
            good++;
            s[i].stamp_us = s[i].raw_stamp_us;
        } else {
            log->stats.scan_stamps_bad++;
        }
    }
    uint64_t period = log->opts.synth_period_us;
    if (good >= 2 && last_good > first_good) {
        uint64_t p = (s[last_good].stamp_us - s[first_good].stamp_us) / (last_good - first_good);
        period = p > 0 ? p : 1;
    }
    if (good == 0) {
        for (uint32_t i = 0; i < n; i++) s[i].stamp_us = (uint64_t)(i + 1u) * period;
    } else {
        /* before the first kept stamp: extrapolate backwards, never below 1 us */
        for (uint32_t i = 0; i < first_good; i++) {
            uint64_t back = (uint64_t)(first_good - i) * period;
            uint64_t t0 = s[first_good].stamp_us;
            s[i].stamp_us = t0 > back ? t0 - back : 1;
        }
        uint32_t a = first_good;
        for (uint32_t i = first_good + 1u; i < n; i++) {
            if (s[i].synth) continue;
            for (uint32_t k = a + 1u; k < i; k++) {
                s[k].stamp_us = s[a].stamp_us + (s[i].stamp_us - s[a].stamp_us) * (k - a) / (i - a);
            }
            a = i;
        }
        for (uint32_t k = a + 1u; k < n; k++) {
            s[k].stamp_us = s[a].stamp_us + (uint64_t)(k - a) * period;
        }
    }
    for (uint32_t i = 1; i < n; i++) {
        if (s[i].stamp_us <= s[i - 1].stamp_us) {
            s[i].stamp_us = s[i - 1].stamp_us + 1u;
        }
    }
    for (uint32_t i = 0; i < n; i++) {
        s[i].synth = s[i].stamp_us != s[i].raw_stamp_us;
        log->stats.scan_stamps_synthesised += s[i].synth;
    }
}

static rs_pose2_t interp_pose(const rs_log_odom_rec_t *a, const rs_log_odom_rec_t *b, uint64_t t)
{
    double alpha = (double)(t - a->stamp_us) / (double)(b->stamp_us - a->stamp_us);
    rs_pose2_t r = {a->pose.x_m + alpha * (b->pose.x_m - a->pose.x_m),
                    a->pose.y_m + alpha * (b->pose.y_m - a->pose.y_m),
                    wrap_angle(a->pose.yaw_rad + alpha * wrap_angle(b->pose.yaw_rad - a->pose.yaw_rad))};
    return r;
}

static void assign_by_stamps(rs_log_t *log)
{
    const rs_log_odom_rec_t *o = log->odom;
    uint32_t no = log->num_odom;
    uint32_t k = 0;
    for (uint32_t i = 0; i < log->num_scans; i++) {
        rs_log_scan_rec_t *s = &log->scans[i];
        uint64_t t = s->raw_stamp_us; /* all present and increasing in this mode */
        if (t <= o[0].stamp_us || t >= o[no - 1u].stamp_us) {
            const rs_log_odom_rec_t *e = t <= o[0].stamp_us ? &o[0] : &o[no - 1u];
            uint64_t gap = t > e->stamp_us ? t - e->stamp_us : e->stamp_us - t;
            if (gap <= log->opts.odom_hold_max_us) {
                s->odom = e->pose;
                s->has_odom = 1;
                log->stats.scans_odom_held += gap > 0;
            }
            continue;
        }
        while (k + 1u < no && o[k + 1u].stamp_us <= t) k++;
        s->odom = o[k].stamp_us == t ? o[k].pose : interp_pose(&o[k], &o[k + 1u], t);
        s->has_odom = 1;
    }
}

/* Line order: the scan's own odometry fields (FLASER odom_*, Hokuyo encoders), else the last ODOM
 * line before it. */
static void assign_by_line_order(rs_log_t *log)
{
    for (uint32_t i = 0; i < log->num_scans; i++) {
        rs_log_scan_rec_t *s = &log->scans[i];
        if (s->has_own_odom) {
            s->odom = s->own_odom;
            s->has_odom = 1;
        } else if (s->odom_before > 0u) {
            s->odom = log->odom[s->odom_before - 1u].pose;
            s->has_odom = 1;
        }
    }
}

static rs_status_t decide_time(rs_log_t *log, rs_log_error_t *err)
{
    if (log->stats.format == RS_LOG_FORMAT_HOKUYO || log->num_odom == 0u) {
        /* odometry is on each scan's own line */
        log->stats.time_policy = RS_LOG_TIME_LINE_ORDER;
        if (log->opts.time_policy == RS_LOG_TIME_STAMPS && log->stats.format != RS_LOG_FORMAT_HOKUYO) {
            set_err(err, 0, "%s: time stamps requested, but the log has no ODOM line", log->path);
            return RS_ERR_TIME;
        }
        assign_by_line_order(log);
        return RS_OK;
    }
    /* ODOM stamps: present and strictly increasing */
    uint32_t odom_bad = 0, first_bad_odom = 0;
    uint64_t maxt = 0;
    for (uint32_t i = 0; i < log->num_odom; i++) {
        uint64_t t = log->odom[i].stamp_us;
        if (t == 0 || (maxt != 0 && t <= maxt)) {
            if (odom_bad++ == 0) first_bad_odom = log->odom[i].line;
        }
        if (t > maxt) maxt = t;
    }
    log->stats.odom_stamps_bad = odom_bad;
    uint32_t first_bad_scan = 0;
    for (uint32_t i = 0; i < log->num_scans && log->stats.scan_stamps_bad; i++) {
        if (log->scans[i].raw_stamp_us == 0 || log->scans[i].stamp_us != log->scans[i].raw_stamp_us) {
            first_bad_scan = log->scans[i].line;
            break;
        }
    }
    uint32_t outside = 0, first_outside = 0;
    if (odom_bad == 0 && log->num_odom >= 2u) {
        uint64_t lo = log->odom[0].stamp_us, hi = log->odom[log->num_odom - 1u].stamp_us;
        uint64_t h = log->opts.odom_hold_max_us;
        for (uint32_t i = 0; i < log->num_scans; i++) {
            uint64_t t = log->scans[i].raw_stamp_us;
            if (t + h < lo || t > hi + h) {
                if (outside++ == 0) first_outside = log->scans[i].line;
            }
        }
    }
    int usable = odom_bad == 0 && log->stats.scan_stamps_bad == 0 && outside == 0 && log->num_odom >= 2u;
    char why[512];
    int w = 0;
    why[0] = '\0';
    if (odom_bad) {
        w += snprintf(why + w, sizeof why - (size_t)w,
                      "%u of %u ODOM stamps are missing, duplicated or go backwards (first at line %u)",
                      odom_bad, log->num_odom, first_bad_odom);
    }
    if (log->stats.scan_stamps_bad) {
        w += snprintf(why + w, sizeof why - (size_t)w,
                      "%s%u of %u scan stamps are missing, duplicated or go backwards (first at line %u)",
                      w ? "; " : "", log->stats.scan_stamps_bad, log->num_scans, first_bad_scan);
    }
    if (outside) {
        w += snprintf(why + w, sizeof why - (size_t)w,
                      "%s%u scans lie outside the ODOM time span (first at line %u)", w ? "; " : "", outside,
                      first_outside);
    }
    if (log->num_odom < 2u) {
        w += snprintf(why + w, sizeof why - (size_t)w, "%sonly one ODOM line", w ? "; " : "");
    }
    if (log->opts.time_policy == RS_LOG_TIME_STAMPS && !usable) {
        set_err(err, first_bad_odom ? first_bad_odom : first_bad_scan,
                "%s: time stamps requested but unusable: %s", log->path, why);
        return RS_ERR_TIME;
    }
    if (log->opts.time_policy == RS_LOG_TIME_LINE_ORDER || !usable) {
        log->stats.time_policy = RS_LOG_TIME_LINE_ORDER;
        assign_by_line_order(log);
        if (log->opts.time_policy == RS_LOG_TIME_AUTO) {
            char msg[1024];
            snprintf(msg, sizeof msg,
                     "warning: %s: odometry paired with scans by line order, not by time stamp: %s. Each "
                     "scan takes its own line's odometry fields (FLASER odom_x/odom_y/odom_theta) or else "
                     "the last ODOM line before it; %u scan stamps were synthesised to keep time increasing.",
                     log->path, why, log->stats.scan_stamps_synthesised);
            emit_warning(log, msg);
        }
    } else {
        log->stats.time_policy = RS_LOG_TIME_STAMPS;
        assign_by_stamps(log);
    }
    return RS_OK;
}

static void summary_warnings(rs_log_t *log, int timing_warned)
{
    const rs_log_stats_t *st = &log->stats;
    uint32_t bad = st->garbage_lines + st->truncated_lines + st->beam_mismatch_lines;
    char msg[1400];
    if (bad || st->invalid_ranges || st->unknown_type_lines || st->stream_truncated) {
        int w = snprintf(msg, sizeof msg,
                         "warning: %s: skipped %u of %u lines (%u garbage, %u truncated, %u beam count "
                         "mismatch)",
                         log->path, bad, st->lines, st->garbage_lines, st->truncated_lines,
                         st->beam_mismatch_lines);
        for (uint32_t i = 0; i < log->num_reasons && w < (int)sizeof msg; i++) {
            w += snprintf(msg + w, sizeof msg - (size_t)w, "%s%s", i ? "; " : ": ", log->reasons[i]);
        }
        if (bad > log->num_reasons && w < (int)sizeof msg) {
            w += snprintf(msg + w, sizeof msg - (size_t)w, "; ...");
        }
        if (st->invalid_ranges && w < (int)sizeof msg) {
            w += snprintf(msg + w, sizeof msg - (size_t)w,
                          "; %u NaN/negative ranges kept as no return (first at line %u)", st->invalid_ranges,
                          log->first_invalid_range_line);
        }
        if (st->unknown_type_lines && w < (int)sizeof msg) {
            w += snprintf(msg + w, sizeof msg - (size_t)w, "; %u lines of unknown message types ignored",
                          st->unknown_type_lines);
        }
        if (st->stream_truncated && w < (int)sizeof msg) {
            snprintf(msg + w, sizeof msg - (size_t)w, "; compressed data ends early after line %u",
                     st->lines);
        }
        emit_warning(log, msg);
    }
    uint32_t undeclared = 0, inferred = 0;
    for (uint32_t i = 0; i < log->num_scans; i++) {
        const rs_log_scan_rec_t *rec = &log->scans[i];
        if (rec->max_range_source == RS_LOG_RANGE_INFERRED) inferred++;
        if (rec->max_range_source == RS_LOG_RANGE_NONE && rec->message != RS_LOG_MSG_HOKUYO &&
            log->opts.declared_max_range_m == 0.0f) {
            undeclared++;
        }
    }
    if (inferred) {
        snprintf(msg, sizeof msg,
                 "warning: %s: %u of %u scans declare no maximum range (no maximum_range field, no PARAM "
                 "robot_front_laser_max); %u readings of exactly %.3f m, their largest value, are taken as "
                 "the sensor's no-return code, not as walls (--declared-max-range M overrides, -1 keeps them)",
                 log->path, inferred, st->scans, log->top_range_count, (double)st->inferred_max_range_m);
        emit_warning(log, msg);
    } else if (undeclared) {
        snprintf(msg, sizeof msg,
                 "warning: %s: %u of %u scans declare no maximum range (no maximum_range field, no PARAM "
                 "robot_front_laser_max) and show no no-return code: every finite range is taken as a hit "
                 "(--declared-max-range M if the sensor writes no return as a fixed value)",
                 log->path, undeclared, st->scans);
        emit_warning(log, msg);
    }
    if (!timing_warned && st->scan_stamps_synthesised) {
        snprintf(msg, sizeof msg,
                 "warning: %s: %u of %u scan stamps are missing, duplicated or go backwards; synthesised "
                 "to keep time increasing",
                 log->path, st->scan_stamps_synthesised, st->scans);
        emit_warning(log, msg);
    }
    uint32_t without = 0, first = 0;
    for (uint32_t i = 0; i < log->num_scans; i++) {
        if (!log->scans[i].has_odom && without++ == 0) first = log->scans[i].line;
    }
    log->stats.scans_without_odom = without;
    if (without) {
        snprintf(msg, sizeof msg, "warning: %s: %u of %u scans have no odometry (first at line %u)", log->path,
                 without, st->scans, first);
        emit_warning(log, msg);
    }
}

static rs_status_t resolve_options(rs_log_options_t *o, const rs_log_options_t *in)
{
    if (in != NULL) {
        *o = *in;
    } else {
        rs_log_options_default(o);
    }
    if (o->flaser_fov_deg == 0.0f) o->flaser_fov_deg = 180.0f;
    if (o->remission_scale == 0.0f) o->remission_scale = 1.0f;
    if (o->odom_hold_max_us == 0u) o->odom_hold_max_us = 1000000u;
    if (o->synth_period_us == 0u) o->synth_period_us = 100000u;
    if (o->hokuyo_beams == 0u) o->hokuyo_beams = 682u;
    if (o->hokuyo_fov_deg == 0.0f) o->hokuyo_fov_deg = 240.0f;
    /* the rover's URG-04LX sits 145 mm ahead of the wheel axle (BreezySLAM's MinesLaser) */
    if (o->hokuyo_laser_offset_m == 0.0f) o->hokuyo_laser_offset_m = 0.145f;
    if (o->hokuyo_laser_offset_m < 0.0f) o->hokuyo_laser_offset_m = 0.0f;
    const rs_diffdrive_config_t *h = &o->hokuyo_odometry;
    if (h->wheel_radius_m == 0.0 && h->half_axle_m == 0.0 && h->counts_per_rev == 0.0 &&
        h->deg_per_count == 0.0 && h->counter_bits == 0u) {
        rs_diffdrive_config_t rover = {0.077, 0.165, 2000.0, 0.0, 32u};
        o->hokuyo_odometry = rover;
    }
    RS_VERIFY(o->format <= RS_LOG_FORMAT_HOKUYO && o->time_policy <= RS_LOG_TIME_LINE_ORDER,
              RS_ERR_INVALID_ARG);
    RS_VERIFY(isfinite(o->flaser_fov_deg) && o->flaser_fov_deg > 0.0f && o->flaser_fov_deg <= 360.0f,
              RS_ERR_INVALID_ARG);
    RS_VERIFY(isfinite(o->hokuyo_fov_deg) && o->hokuyo_fov_deg > 0.0f && o->hokuyo_fov_deg <= 360.0f,
              RS_ERR_INVALID_ARG);
    RS_VERIFY(isfinite(o->remission_scale) && o->remission_scale > 0.0f, RS_ERR_INVALID_ARG);
    RS_VERIFY(isfinite(o->declared_max_range_m), RS_ERR_INVALID_ARG);
    RS_VERIFY(o->hokuyo_beams >= 2u && o->hokuyo_beams <= 100000u, RS_ERR_INVALID_ARG);
    return RS_OK;
}

void rs_log_options_default(rs_log_options_t *opts)
{
    if (opts != NULL) {
        memset(opts, 0, sizeof *opts);
    }
}

rs_status_t rs_log_open(rs_log_t **out, const char *path, const rs_log_options_t *opts, rs_log_error_t *err)
{
    if (err != NULL) {
        err->line_number = 0;
        err->message[0] = '\0';
    }
    if (out == NULL || path == NULL) {
        set_err(err, 0, "rs_log_open: NULL argument");
        return RS_ERR_INVALID_ARG;
    }
    *out = NULL;
    rs_log_t *log = calloc(1, sizeof *log);
    if (log == NULL) {
        set_err(err, 0, "%s: out of memory", path);
        return RS_ERR_NO_MEMORY;
    }
    rs_status_t st = resolve_options(&log->opts, opts);
    if (st != RS_OK) {
        set_err(err, 0, "%s: invalid reader options", path);
        rs_log_close(log);
        return st;
    }
    log->path = strdup(path);
    if (log->path == NULL) {
        rs_log_close(log);
        set_err(err, 0, "%s: out of memory", path);
        return RS_ERR_NO_MEMORY;
    }
    st = open_stream(log, err);
    if (st == RS_OK) {
        if (log->opts.format == RS_LOG_FORMAT_AUTO) {
            st = detect_format(log, err);
        } else {
            log->stats.format = log->opts.format;
        }
    }
    if (st == RS_OK) st = index_log(log, err);
    if (st == RS_OK) {
        repair_stamps(log);
        uint32_t before = log->stats.warnings;
        st = decide_time(log, err);
        if (st == RS_OK) summary_warnings(log, log->stats.warnings > before);
    }
    if (st == RS_OK && gzrewind(log->gz) != 0) {
        set_err(err, 0, "%s: cannot rewind", path);
        st = RS_ERR_IO;
    }
    if (st != RS_OK) {
        rs_log_close(log);
        return st;
    }
    log->cur_line = 0;
    log->next_scan = 0;
    *out = log;
    return RS_OK;
}

/* ---------------------------------------------------------------- streaming */

static void scan_geometry(const rs_log_t *log, const rs_log_scan_rec_t *rec, rs_scan_t *scan)
{
    uint32_t n = rec->beams;
    if (rec->message == RS_LOG_MSG_FLASER) {
        double fov = (double)log->opts.flaser_fov_deg * (RS_PI / 180.0);
        double steps = (n % 2u == 0u) ? (double)n : (double)(n - 1u);
        scan->angle_min_rad = (float)(-0.5 * fov);
        scan->angle_increment_rad = (float)(fov / (steps > 0.0 ? steps : 1.0));
    } else if (rec->message == RS_LOG_MSG_HOKUYO) {
        double fov = (double)log->opts.hokuyo_fov_deg * (RS_PI / 180.0);
        scan->angle_min_rad = (float)(-0.5 * fov);
        scan->angle_increment_rad = (float)(fov / (double)(n - 1u));
    } else {
        /* RAWLASER / ROBOTLASER1: start_angle and angular_resolution fields (tokens 2 and 4) */
        double a0 = 0.0, inc = 0.0;
        parse_double(log->tok[2], &a0);
        parse_double(log->tok[4], &inc);
        scan->angle_min_rad = (float)a0;
        scan->angle_increment_rad = (float)inc;
    }
}

rs_status_t rs_log_next(rs_log_t *log, rs_log_scan_t *out)
{
    RS_VERIFY(log != NULL && out != NULL, RS_ERR_INVALID_ARG);
    log->last_error[0] = '\0';
    if (log->next_scan >= log->num_scans) {
        return 0;
    }
    const rs_log_scan_rec_t *rec = &log->scans[log->next_scan];
    rs_log_parsed_t p;
    while (log->cur_line < rec->line) {
        int r = read_line(log);
        if (r <= 0) {
            snprintf(log->last_error, sizeof log->last_error, "%s: ends before line %u (changed since open?)",
                     log->path, rec->line);
            return RS_ERR_IO;
        }
    }
    int oom;
    enum rs_log_kind k = parse_line(log, &p, &oom);
    if (k != K_SCAN || p.scan.beams != rec->beams) {
        snprintf(log->last_error, sizeof log->last_error, "%s: line %u %s since open", log->path, rec->line,
                 oom ? "could not be parsed (out of memory)" : "changed");
        return oom ? RS_ERR_NO_MEMORY : RS_ERR_IO;
    }
    memset(out, 0, sizeof *out);
    out->scan.stamp_us = rec->stamp_us;
    out->scan.num_beams = rec->beams;
    scan_geometry(log, rec, &out->scan);
    out->scan.range_m = log->ranges;
    out->scan.angle_rad = NULL;
    int has_amp = rec->message == RS_LOG_MSG_ROBOTLASER1 || rec->message == RS_LOG_MSG_RAWLASER;
    if (has_amp) {
        uint32_t m = 0;
        parse_u32(log->tok[9u + rec->beams], &m);
        has_amp = m == rec->beams;
    }
    out->scan.amplitude = has_amp ? log->amps : NULL;
    out->scan.max_range_m = rec->max_range_m;
    out->odom = rec->odom;
    out->has_odom = rec->has_odom;
    out->reference_pose = rec->ref;
    out->has_reference = rec->has_ref;
    out->sensor_offset = rec->offset;
    out->max_range_m = rec->max_range_m;
    out->max_range_source = (rs_log_range_source_t)rec->max_range_source;
    out->message = rec->message;
    out->line_number = rec->line;
    out->scan_index = log->next_scan;
    out->source_stamp_us = rec->raw_stamp_us;
    out->stamp_synthesised = rec->synth;
    log->next_scan++;
    return 1;
}

rs_status_t rs_log_rewind(rs_log_t *log)
{
    RS_VERIFY(log != NULL, RS_ERR_INVALID_ARG);
    if (gzrewind(log->gz) != 0) {
        snprintf(log->last_error, sizeof log->last_error, "%s: cannot rewind", log->path);
        return RS_ERR_IO;
    }
    log->cur_line = 0;
    log->next_scan = 0;
    return RS_OK;
}

void rs_log_get_stats(const rs_log_t *log, rs_log_stats_t *stats)
{
    if (log != NULL && stats != NULL) {
        *stats = log->stats;
    }
}

const char *rs_log_last_error(const rs_log_t *log)
{
    return log != NULL ? log->last_error : "";
}

const char *rs_log_format_name(rs_log_format_t format)
{
    switch (format) {
    case RS_LOG_FORMAT_CARMEN:
        return "carmen";
    case RS_LOG_FORMAT_HOKUYO:
        return "hokuyo";
    default:
        return "auto";
    }
}

rs_status_t rs_log_format_from_name(const char *name, rs_log_format_t *format)
{
    RS_VERIFY(name != NULL && format != NULL, RS_ERR_INVALID_ARG);
    static const char *const names[] = {"auto", "carmen", "hokuyo"};
    for (uint32_t i = 0; i < 3u; i++) {
        if (strcmp(name, names[i]) == 0) {
            *format = (rs_log_format_t)i;
            return RS_OK;
        }
    }
    return RS_ERR_INVALID_ARG;
}

rs_status_t rs_log_time_policy_from_name(const char *name, rs_log_time_policy_t *policy)
{
    RS_VERIFY(name != NULL && policy != NULL, RS_ERR_INVALID_ARG);
    static const char *const names[] = {"auto", "stamps", "line-order"};
    for (uint32_t i = 0; i < 3u; i++) {
        if (strcmp(name, names[i]) == 0) {
            *policy = (rs_log_time_policy_t)i;
            return RS_OK;
        }
    }
    return RS_ERR_INVALID_ARG;
}

void rs_log_close(rs_log_t *log)
{
    if (log == NULL) {
        return;
    }
    if (log->gz != NULL) {
        gzclose(log->gz);
    }
    free(log->path);
    free(log->scans);
    free(log->odom);
    free(log->line);
    free(log->tok);
    free(log->ranges);
    free(log->amps);
    free(log->range_hist);
    free(log);
}

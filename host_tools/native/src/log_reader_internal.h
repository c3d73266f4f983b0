/* The log reader's private state and the functions its files share (log_reader.c: the two passes
 * and the public API; log_io.c; log_carmen.c; log_hokuyo.c; log_time.c). Not installed: the
 * contract is rshost/log_reader.h. */
#ifndef RSHOST_LOG_READER_INTERNAL_H
#define RSHOST_LOG_READER_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include <zlib.h>

#include "rshost/log_reader.h"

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

/* ---- shared between the reader's files (log_io.c unless named) ---- */

/* FILLS *err (may be NULL) with a printf-formatted message about line (0: not about one line). */
void rs_logr_set_err(rs_log_error_t *err, uint32_t line, const char *fmt, ...);
/* Counts a warning and hands it to options.warn, or stderr, unless quiet. */
void rs_logr_emit_warning(rs_log_t *log, const char *msg);
/* 1 and *v when the whole of s is a number / an unsigned 32-bit count; 0 otherwise. */
int rs_logr_parse_double(const char *s, double *v);
int rs_logr_parse_u32(const char *s, uint32_t *v);
/* a wrapped into [-pi, pi]. */
double rs_logr_wrap_angle(double a);
/* Grows *buf (elements of elem bytes) to hold need; 0 when out of memory. */
int rs_logr_grow(void **buf, uint32_t *cap, uint32_t need, size_t elem);
/* 1: a line in log->line (newline and CR stripped), 0: end, -1: read error, -2: out of memory. */
int rs_logr_read_line(rs_log_t *log);
/* Splits log->line in place into log->tok; the token count or -1 when out of memory. */
int64_t rs_logr_tokenize(rs_log_t *log);
/* Room for n beams in log->ranges / log->amps; 0 when out of memory. */
int rs_logr_ensure_beams(rs_log_t *log, uint32_t n);
/* Ranges from tokens tok[first..first+n) scaled by `scale` into log->ranges; 0 (out->why) on garbage. */
int rs_logr_parse_ranges(rs_log_t *log, uint32_t first, uint32_t n, double scale, rs_log_parsed_t *out);
/* K_TRUNCATED or K_MISMATCH with out->why, for a line of ntok tokens that needed `need`. */
enum rs_log_kind rs_logr_count_check(uint32_t ntok, uint32_t need, const char *what, rs_log_parsed_t *out);
/* Opens log->path (gzip or plain) and notes whether it is compressed. */
rs_status_t rs_logr_open_stream(rs_log_t *log, rs_log_error_t *err);

/* log_carmen.c: one tokenised CARMEN line whose first token kw is not a comment. */
enum rs_log_kind rs_logr_parse_carmen(rs_log_t *log, uint32_t ntok, const char *kw, rs_log_parsed_t *out);
/* log_carmen.c: the scan's maximum range (see the header); 0 when out of memory. */
int rs_logr_declare_max_range(rs_log_t *log, rs_log_scan_rec_t *rec);
/* log_carmen.c: the no-return code of scans that declare nothing, after the whole file was read. */
void rs_logr_infer_max_range(rs_log_t *log);
/* log_hokuyo.c: one tokenised Hokuyo rover line. */
enum rs_log_kind rs_logr_parse_hokuyo(rs_log_t *log, uint32_t ntok, rs_log_parsed_t *out);
/* log_time.c: strictly increasing output stamps. */
void rs_logr_repair_stamps(rs_log_t *log);
/* log_time.c: the time policy and each scan's odometry. */
rs_status_t rs_logr_decide_time(rs_log_t *log, rs_log_error_t *err);

#endif /* RSHOST_LOG_READER_INTERNAL_H */

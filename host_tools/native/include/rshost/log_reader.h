/*
 * rshost — reading recorded laser logs into rs_scan_t plus the odometry at each scan's stamp.
 *
 * Host code (uses the heap and stdio). Formats, chosen by rs_log_options_t.format:
 *
 *  CARMEN (plain text or gzip; gzip is recognised by its magic bytes, not by the file name).
 *  One message per line; every message ends with `ipc_timestamp ipc_hostname logger_timestamp`, and
 *  ipc_timestamp (seconds) is the stamp used.
 *   FLASER n r_1..r_n x y theta odom_x odom_y odom_theta ts host logger_ts
 *       Ranges in metres over options.flaser_fov_deg (default 180): angle_min = -fov/2 and the
 *       increment is fov/n for an even n (180, 360: 1 deg, 0.5 deg, the last beam one step short of
 *       +fov/2) and fov/(n-1) for an odd n (181, 361: both ends included). `x y theta` (the corrected
 *       laser pose in GMapping output) becomes reference_pose and is NEVER used as odometry;
 *       `odom_x odom_y odom_theta` is the odometry at that scan.
 *   ROBOTLASER1 laser_type start_angle fov angular_resolution max_range accuracy remission_mode
 *       n r_1..r_n m e_1..e_m laser_x laser_y laser_theta robot_x robot_y robot_theta
 *       laser_tv laser_rv forward_safety_dist side_safety_dist turn_axis ts host logger_ts
 *       Angles in radians; beam i at start_angle + i * angular_resolution. robot_x/y/theta becomes
 *       reference_pose (never odometry); the laser pose relative to the robot pose becomes
 *       sensor_offset. m is 0 (no remissions) or n.
 *   RAWLASER1..4 laser_type start_angle fov angular_resolution max_range accuracy remission_mode
 *       n r_1..r_n m e_1..e_m ts host logger_ts            (no pose fields)
 *   ODOM x y theta tv rv accel ts host logger_ts         (the odometry stream)
 *   Ignored: PARAM, SYNC, NEFF, TRUEPOS, RLASER, other upper-case message types (counted), `#`
 *   comments and blank lines.
 *   Remissions become scan.amplitude = e * options.remission_scale as real numbers in the log's own
 *   units (default scale 1; loggers write raw counts or real-valued amplitudes alike); NaN or
 *   negative -> 0.
 *
 * Maximum range and "no return" (scan.max_range_m; the range filter drops ranges at or beyond it
 * as no return, never as walls):
 *  - ROBOTLASER1 / RAWLASER: the message's maximum_range field, when positive;
 *  - else (FLASER, or a field of 0) the last `PARAM robot_front_laser_max V` before the scan;
 *  - else, for scans that declare nothing, the data is asked: a largest range value that repeats
 *    exactly (>= 10 times, and more than twice as often as all ranges within 1 % below it) is the
 *    sensor's no-return code (SICK 81.91 m, a driver's max_range + 1) and becomes their maximum,
 *    with a warning; without such a pile a warning says every finite range is taken as a hit;
 *  - options.declared_max_range_m > 0 overrides all of this, < 0 declares nothing and infers nothing;
 *  - Hokuyo logs: 0 mm is their no return; nothing is declared.
 *  stats say what was declared, inferred and how many readings are no return.
 *
 *  HOKUYO (the BreezySLAM / Mines ParisTech rover logs, exp1.dat): one scan per line,
 *   token 0 timestamp_us, tokens 2 and 3 left and right wheel encoder counts, tokens 24.. the
 *   options.hokuyo_beams (682) ranges in millimetres (0 = no return, kept as 0 m), over
 *   options.hokuyo_fov_deg (240) from -fov/2 counter-clockwise, increment fov/(n-1); one extra
 *   trailing token after the ranges is allowed and ignored. The laser sits hokuyo_laser_offset_m
 *   (145 mm) ahead of the axle (sensor_offset). The encoder counts go through
 *   rs_diffdrive (options.hokuyo_odometry). Default rover: wheel radius 77 mm, half axle 165 mm,
 *   2000 counts per wheel revolution. Note: the source describes the counts as "degrees = counts x
 *   180 / 2000", but its own integration omits the 1/2 of d = r (phi_l + phi_r) / 2 and of
 *   dtheta = r (phi_r - phi_l) / (2 b); with the standard formulas in rs_diffdrive the same motion
 *   needs 2000 counts per revolution, and scan-to-scan alignment of exp1.dat confirms that scale.
 *
 * Odometry at each scan (options.time_policy):
 *  - STAMPS: the ODOM stream is interpolated at the scan's stamp, linear in x and y, shortest-way
 *    in theta. A scan outside the ODOM stream's time span takes the nearest ODOM pose when it lies
 *    within options.odom_hold_max_us of it (counted in stats.scans_odom_held), else has_odom = 0.
 *  - LINE_ORDER: a scan takes the odometry fields of its own line when the format has them
 *    (FLASER odom_*, Hokuyo encoders), else the last ODOM line before it; none before it ->
 *    has_odom = 0.
 *  - AUTO (default): STAMPS when every ODOM stamp is present and strictly increasing, every scan
 *    stamp is present and strictly increasing, and every scan lies within the ODOM span (plus
 *    odom_hold_max_us); otherwise LINE_ORDER, and ONE warning says so, why, and how many lines.
 *    A log without ODOM lines always uses the scan's own odometry fields.
 *  Forcing STAMPS on a log whose stamps fail those checks makes rs_log_open() fail with RS_ERR_TIME.
 *
 * Scan stamps (scan.stamp_us) are always strictly increasing. The stamp written in the log is kept
 * when it is present (> 0) and greater than the last kept one; the others are synthesised: a run of
 * rejected stamps between two kept ones is spread evenly between them, a run before the first kept
 * stamp or after the last one is extrapolated with the mean scan period of the kept stamps
 * (options.synth_period_us when fewer than two are kept), and finally each stamp is raised to at
 * least its predecessor + 1 us. source_stamp_us and stamp_synthesised tell which stamps were kept.
 *
 * Bad input is never fatal per line: garbage lines (unparsable numbers, unknown keywords), lines with
 * fewer tokens than their declared beam count needs (truncated) or more (beam count mismatch) are
 * skipped and counted, with their line numbers in ONE warning summary; NaN, infinite or negative
 * ranges are kept as NaN (no return) and counted. Fatal: an unreadable file, no scan at all
 * (RS_ERR_BAD_INPUT), a scan with more beams than options.max_beams (RS_ERR_CAPACITY, naming the
 * line), an undetectable format (RS_ERR_PARSE).
 *
 * Cost: rs_log_open() reads the whole log once (O(lines) time, O(scans + ODOM lines) memory, no
 * range data kept); rs_log_next() then streams the scans from a second read, O(beams) per scan.
 */
#ifndef RSHOST_LOG_READER_H
#define RSHOST_LOG_READER_H

#include <stdint.h>

#include "rangeslam/rs_diffdrive.h"
#include "rangeslam/rs_types.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum rs_log_format {
    RS_LOG_FORMAT_AUTO = 0, /* CARMEN when the first message starts with a keyword, HOKUYO when it
                               starts with an integer stamp followed by enough numeric tokens */
    RS_LOG_FORMAT_CARMEN = 1,
    RS_LOG_FORMAT_HOKUYO = 2
} rs_log_format_t;

typedef enum rs_log_time_policy {
    RS_LOG_TIME_AUTO = 0,
    RS_LOG_TIME_STAMPS = 1,
    RS_LOG_TIME_LINE_ORDER = 2
} rs_log_time_policy_t;

/* Where a scan's maximum range comes from. */
typedef enum rs_log_range_source {
    RS_LOG_RANGE_NONE = 0,     /* nothing declared: every finite positive range is a hit */
    RS_LOG_RANGE_MESSAGE = 1,  /* the message's own maximum_range field */
    RS_LOG_RANGE_PARAM = 2,    /* PARAM robot_front_laser_max */
    RS_LOG_RANGE_INFERRED = 3, /* the no-return code found in the data (see above) */
    RS_LOG_RANGE_OPTION = 4    /* options.declared_max_range_m */
} rs_log_range_source_t;

typedef enum rs_log_message {
    RS_LOG_MSG_FLASER = 1,
    RS_LOG_MSG_ROBOTLASER1 = 2,
    RS_LOG_MSG_RAWLASER = 3,
    RS_LOG_MSG_HOKUYO = 4
} rs_log_message_t;

/* Receives one complete warning (no trailing newline). Called only from rs_log_open(). */
typedef void (*rs_log_warn_fn)(void *context, const char *message);

typedef struct rs_log_options {
    rs_log_format_t format;
    rs_log_time_policy_t time_policy;
    uint32_t max_beams;          /* 0 = no limit; a longer scan fails rs_log_open() */
    float flaser_fov_deg;        /* 0 -> 180 */
    float remission_scale;       /* 0 -> 1 */
    uint64_t odom_hold_max_us;   /* 0 -> 1 s */
    uint64_t synth_period_us;    /* 0 -> 100 ms */
    uint32_t hokuyo_beams;       /* 0 -> 682 */
    float hokuyo_fov_deg;        /* 0 -> 240 */
    rs_diffdrive_config_t hokuyo_odometry; /* all zero -> the rover above */
    float hokuyo_laser_offset_m; /* laser ahead of the axle midpoint; 0 -> 0.145 (the rover's); < 0 -> 0 */
    rs_log_warn_fn warn;         /* NULL -> one line on stderr per warning */
    void *warn_context;          /* passed to warn, BORROWED for the duration of rs_log_open() */
    uint32_t quiet;              /* non-zero: no warnings at all (stats still count) */
    float declared_max_range_m;  /* 0: what the file declares (see above); > 0 overrides it for every
                                    scan; < 0: nothing declared, nothing inferred */
} rs_log_options_t;

/* One scan as read. Everything is FILLED by rs_log_next(); the arrays are LENT (see below). */
typedef struct rs_log_scan {
    rs_scan_t scan;              /* range_m / amplitude: LENT until the next rs_log_next(),
                                    rs_log_rewind() or rs_log_close(); angle_rad is NULL */
    rs_pose2_t odom;             /* odometry at scan.stamp_us (see the policy above) */
    uint32_t has_odom;
    rs_pose2_t reference_pose;   /* pose fields in the log (corrected / ground truth): NEVER input */
    uint32_t has_reference;
    rs_pose2_t sensor_offset;    /* laser pose in the robot frame: ROBOTLASER1 laser vs robot pose,
                                    HOKUYO (hokuyo_laser_offset_m, 0, 0), else identity */
    float max_range_m;           /* the scan's maximum range (also in scan.max_range_m), 0 = none */
    rs_log_range_source_t max_range_source;
    rs_log_message_t message;
    uint32_t line_number;        /* 1-based line of the scan in the file */
    uint32_t scan_index;         /* 0-based index among the accepted scans */
    uint64_t source_stamp_us;    /* stamp as written in the log, 0 when missing or unusable */
    uint32_t stamp_synthesised;  /* 1 when scan.stamp_us is not source_stamp_us */
} rs_log_scan_t;

#define RS_LOG_MAX_REPORTED 16u

typedef struct rs_log_stats {
    rs_log_format_t format;           /* the detected format */
    rs_log_time_policy_t time_policy; /* STAMPS or LINE_ORDER: the one applied */
    uint32_t compressed;              /* 1 for gzip */
    uint32_t lines;
    uint32_t scans;                   /* accepted scans: what rs_log_next() yields */
    uint32_t odom_lines;              /* accepted ODOM lines */
    uint32_t ignored_lines;           /* comments, blanks, PARAM/NEFF/SYNC/... */
    uint32_t unknown_type_lines;      /* upper-case message types this reader does not know */
    uint32_t garbage_lines;
    uint32_t truncated_lines;
    uint32_t beam_mismatch_lines;
    uint32_t invalid_ranges;          /* NaN, infinite or negative ranges, kept as NaN */
    uint32_t odom_stamps_bad;         /* ODOM stamps missing, duplicated or going backwards */
    uint32_t scan_stamps_bad;         /* scan stamps missing, duplicated or going backwards */
    uint32_t scan_stamps_synthesised;
    uint32_t scans_without_odom;
    uint32_t scans_odom_held;         /* STAMPS: outside the ODOM span, nearest pose taken */
    uint32_t max_beams_seen;
    uint32_t scans_range_declared;    /* scans whose maximum range the file (or the option) declares */
    float declared_max_range_min_m;   /* over those scans; 0 when none */
    float declared_max_range_max_m;
    float inferred_max_range_m;       /* the no-return code found in undeclared scans, 0 = none */
    uint32_t no_return_ranges;        /* readings at or beyond their scan's maximum range */
    uint32_t stream_truncated;        /* 1 when compressed data ended early: lines before it are used */
    uint32_t warnings;                /* warnings emitted by rs_log_open() */
    uint32_t num_reported;            /* skipped lines listed below (the first RS_LOG_MAX_REPORTED) */
    uint32_t reported_lines[RS_LOG_MAX_REPORTED];
} rs_log_stats_t;

typedef struct rs_log rs_log_t;

/* Why rs_log_open() failed: a message naming the file and, where it applies, the line. */
typedef struct rs_log_error {
    uint32_t line_number; /* 0 when the error is not about one line */
    char message[320];
} rs_log_error_t;

/* FILLS *opts with the defaults (all zero fields, i.e. the defaults documented above). */
void rs_log_options_default(rs_log_options_t *opts);

/*
 * Opens and indexes a log. opts may be NULL (defaults); err may be NULL, else it is FILLED on failure.
 * On success *log is an object owned by the caller until rs_log_close(); warnings have been emitted.
 * Returns RS_OK; RS_ERR_INVALID_ARG (NULL log/path, bad option); RS_ERR_IO (cannot open or read);
 * RS_ERR_PARSE (format not detectable); RS_ERR_BAD_INPUT (no scan); RS_ERR_CAPACITY (a scan longer
 * than max_beams); RS_ERR_TIME (STAMPS forced on unusable stamps); RS_ERR_NO_MEMORY. On failure
 * *log is NULL and nothing stays allocated. Cost: one full read of the file.
 */
rs_status_t rs_log_open(rs_log_t **log, const char *path, const rs_log_options_t *opts,
                        rs_log_error_t *err);

/*
 * FILLS *out with the next scan. Returns 1 (a scan), 0 (end of log) or a negative error: RS_ERR_IO
 * when the file changed or became unreadable since rs_log_open() (rs_log_last_error() says where).
 * Cost: O(length of the lines read).
 */
rs_status_t rs_log_next(rs_log_t *log, rs_log_scan_t *out);

/* Restarts the scan stream at the first scan. Returns RS_OK or RS_ERR_IO. */
rs_status_t rs_log_rewind(rs_log_t *log);

/* FILLS *stats (counts from rs_log_open(); they do not change while streaming). */
void rs_log_get_stats(const rs_log_t *log, rs_log_stats_t *stats);

/* The last error of rs_log_next()/rs_log_rewind() as text ("" when none); LENT until the next call. */
const char *rs_log_last_error(const rs_log_t *log);

/* "carmen", "hokuyo" or "auto". */
const char *rs_log_format_name(rs_log_format_t format);

/* Parses "carmen" | "hokuyo" | "auto" (a --format argument) into *format.
 * Returns RS_OK or RS_ERR_INVALID_ARG (*format untouched). */
rs_status_t rs_log_format_from_name(const char *name, rs_log_format_t *format);

/* Parses "auto" | "stamps" | "line-order" into *policy. Returns RS_OK or RS_ERR_INVALID_ARG. */
rs_status_t rs_log_time_policy_from_name(const char *name, rs_log_time_policy_t *policy);

/* Frees everything; log may be NULL. */
void rs_log_close(rs_log_t *log);

#ifdef __cplusplus
}
#endif

#endif /* RSHOST_LOG_READER_H */

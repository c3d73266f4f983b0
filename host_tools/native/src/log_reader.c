/* Log reader: CARMEN and Hokuyo logs to rs_scan_t + odometry. Pass 1 (open) indexes and checks
 * every line and decides the time policy; pass 2 (next) streams the accepted scans. This file
 * holds the passes and the public API; lines are read in log_io.c, parsed in log_carmen.c and
 * log_hokuyo.c, and paired with odometry in log_time.c (shared state: log_reader_internal.h). */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "log_reader_internal.h"

static enum rs_log_kind parse_line(rs_log_t *log, rs_log_parsed_t *out, int *oom)
{
    memset(out, 0, sizeof *out);
    *oom = 0;
    int64_t nt = rs_logr_tokenize(log);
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
        return rs_logr_parse_hokuyo(log, ntok, out);
    }
    return rs_logr_parse_carmen(log, ntok, kw, out);
}

static rs_status_t detect_format(rs_log_t *log, rs_log_error_t *err)
{
    uint32_t seen = 0;
    rs_log_format_t found = RS_LOG_FORMAT_AUTO;
    while (seen < RS_LOG_DETECT_LINES && found == RS_LOG_FORMAT_AUTO) {
        int r = rs_logr_read_line(log);
        if (r < 0) {
            break;
        }
        if (r == 0) {
            break;
        }
        int64_t nt = rs_logr_tokenize(log);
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
        rs_logr_set_err(err, 0, "%s: cannot rewind", log->path);
        return RS_ERR_IO;
    }
    log->cur_line = 0;
    if (found == RS_LOG_FORMAT_AUTO) {
        if (seen == 0) {
            rs_logr_set_err(err, 0, "%s: empty log: no scan in the file", log->path);
            return RS_ERR_BAD_INPUT;
        }
        rs_logr_set_err(err, 0, "%s: neither a CARMEN nor a Hokuyo log (first %u lines checked); use --format",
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

static rs_status_t index_log(rs_log_t *log, rs_log_error_t *err)
{
    rs_diffdrive_t dd;
    if (log->stats.format == RS_LOG_FORMAT_HOKUYO) {
        rs_pose2_t zero = {0.0, 0.0, 0.0};
        if (rs_diffdrive_init(&dd, &log->opts.hokuyo_odometry, zero) != RS_OK) {
            rs_logr_set_err(err, 0, "%s: invalid Hokuyo odometry configuration", log->path);
            return RS_ERR_INVALID_ARG;
        }
    }
    rs_log_parsed_t p;
    for (;;) {
        int r = rs_logr_read_line(log);
        if (r == -2) {
            rs_logr_set_err(err, log->cur_line, "%s: out of memory", log->path);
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
            rs_logr_set_err(err, log->cur_line, "%s: out of memory", log->path);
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
            if (!rs_logr_grow((void **)&log->odom, &log->cap_odom, log->num_odom + 1u, sizeof *log->odom)) {
                rs_logr_set_err(err, log->cur_line, "%s: out of memory", log->path);
                return RS_ERR_NO_MEMORY;
            }
            p.odom.line = log->cur_line;
            log->odom[log->num_odom++] = p.odom;
            break;
        case K_SCAN:
            if (log->opts.max_beams != 0u && p.scan.beams > log->opts.max_beams) {
                rs_logr_set_err(err, log->cur_line, "%s: line %u: scan has %u beams, more than the maximum of %u",
                        log->path, log->cur_line, p.scan.beams, log->opts.max_beams);
                return RS_ERR_CAPACITY;
            }
            if (!rs_logr_grow((void **)&log->scans, &log->cap_scans, log->num_scans + 1u, sizeof *log->scans)) {
                rs_logr_set_err(err, log->cur_line, "%s: out of memory", log->path);
                return RS_ERR_NO_MEMORY;
            }
            if (p.invalid_ranges > 0u && log->stats.invalid_ranges == 0u) {
                log->first_invalid_range_line = log->cur_line;
            }
            log->stats.invalid_ranges += p.invalid_ranges;
            if (!rs_logr_declare_max_range(log, &p.scan)) {
                rs_logr_set_err(err, log->cur_line, "%s: out of memory", log->path);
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
    rs_logr_infer_max_range(log);
    if (log->num_scans == 0u) {
        uint32_t bad = log->stats.garbage_lines + log->stats.truncated_lines + log->stats.beam_mismatch_lines;
        if (log->stats.lines == log->stats.ignored_lines && bad == 0u && log->num_odom == 0u) {
            rs_logr_set_err(err, 0, "%s: empty log: no scan in the file", log->path);
        } else {
            rs_logr_set_err(err, bad ? log->stats.reported_lines[0] : 0,
                    "%s: no usable scan in %u lines (%u malformed%s%s)", log->path, log->stats.lines, bad,
                    log->num_reasons ? "; " : "", log->num_reasons ? log->reasons[0] : "");
        }
        return RS_ERR_BAD_INPUT;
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
        rs_logr_emit_warning(log, msg);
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
        rs_logr_emit_warning(log, msg);
    } else if (undeclared) {
        snprintf(msg, sizeof msg,
                 "warning: %s: %u of %u scans declare no maximum range (no maximum_range field, no PARAM "
                 "robot_front_laser_max) and show no no-return code: every finite range is taken as a hit "
                 "(--declared-max-range M if the sensor writes no return as a fixed value)",
                 log->path, undeclared, st->scans);
        rs_logr_emit_warning(log, msg);
    }
    if (!timing_warned && st->scan_stamps_synthesised) {
        snprintf(msg, sizeof msg,
                 "warning: %s: %u of %u scan stamps are missing, duplicated or go backwards; synthesised "
                 "to keep time increasing",
                 log->path, st->scan_stamps_synthesised, st->scans);
        rs_logr_emit_warning(log, msg);
    }
    uint32_t without = 0, first = 0;
    for (uint32_t i = 0; i < log->num_scans; i++) {
        if (!log->scans[i].has_odom && without++ == 0) first = log->scans[i].line;
    }
    log->stats.scans_without_odom = without;
    if (without) {
        snprintf(msg, sizeof msg, "warning: %s: %u of %u scans have no odometry (first at line %u)", log->path,
                 without, st->scans, first);
        rs_logr_emit_warning(log, msg);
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
        rs_logr_set_err(err, 0, "rs_log_open: NULL argument");
        return RS_ERR_INVALID_ARG;
    }
    *out = NULL;
    rs_log_t *log = calloc(1, sizeof *log);
    if (log == NULL) {
        rs_logr_set_err(err, 0, "%s: out of memory", path);
        return RS_ERR_NO_MEMORY;
    }
    rs_status_t st = resolve_options(&log->opts, opts);
    if (st != RS_OK) {
        rs_logr_set_err(err, 0, "%s: invalid reader options", path);
        rs_log_close(log);
        return st;
    }
    log->path = strdup(path);
    if (log->path == NULL) {
        rs_log_close(log);
        rs_logr_set_err(err, 0, "%s: out of memory", path);
        return RS_ERR_NO_MEMORY;
    }
    st = rs_logr_open_stream(log, err);
    if (st == RS_OK) {
        if (log->opts.format == RS_LOG_FORMAT_AUTO) {
            st = detect_format(log, err);
        } else {
            log->stats.format = log->opts.format;
        }
    }
    if (st == RS_OK) st = index_log(log, err);
    if (st == RS_OK) {
        rs_logr_repair_stamps(log);
        uint32_t before = log->stats.warnings;
        st = rs_logr_decide_time(log, err);
        if (st == RS_OK) summary_warnings(log, log->stats.warnings > before);
    }
    if (st == RS_OK && gzrewind(log->gz) != 0) {
        rs_logr_set_err(err, 0, "%s: cannot rewind", path);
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
        rs_logr_parse_double(log->tok[2], &a0);
        rs_logr_parse_double(log->tok[4], &inc);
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
        int r = rs_logr_read_line(log);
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
        rs_logr_parse_u32(log->tok[9u + rec->beams], &m);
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

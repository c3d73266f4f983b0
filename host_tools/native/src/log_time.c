/* Log reader, time pairing: strictly increasing scan stamps and the odometry of each scan, by
 * time stamp or by line order. See rshost/log_reader.h. */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "log_reader_internal.h"

/* Output stamps: strictly increasing, see the header. */
void rs_logr_repair_stamps(rs_log_t *log)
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
                    rs_logr_wrap_angle(a->pose.yaw_rad + alpha * rs_logr_wrap_angle(b->pose.yaw_rad - a->pose.yaw_rad))};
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

rs_status_t rs_logr_decide_time(rs_log_t *log, rs_log_error_t *err)
{
    if (log->stats.format == RS_LOG_FORMAT_HOKUYO || log->num_odom == 0u) {
        /* odometry is on each scan's own line */
        log->stats.time_policy = RS_LOG_TIME_LINE_ORDER;
        if (log->opts.time_policy == RS_LOG_TIME_STAMPS && log->stats.format != RS_LOG_FORMAT_HOKUYO) {
            rs_logr_set_err(err, 0, "%s: time stamps requested, but the log has no ODOM line", log->path);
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
        rs_logr_set_err(err, first_bad_odom ? first_bad_odom : first_bad_scan,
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
            rs_logr_emit_warning(log, msg);
        }
    } else {
        log->stats.time_policy = RS_LOG_TIME_STAMPS;
        assign_by_stamps(log);
    }
    return RS_OK;
}

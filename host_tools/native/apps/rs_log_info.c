/* rs_log_info: what the log reader makes of a log (counts, policy, warnings), optionally one line
 * per scan: `index line stamp_s odom_x odom_y odom_theta has_odom ref_x ref_y ref_theta beams`. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rshost/log_reader.h"

static int usage(void)
{
    fprintf(stderr,
            "usage: rs_log_info [--format carmen|hokuyo|auto] [--time auto|stamps|line-order]\n"
            "                   [--max-beams N] [--scans] LOG\n"
            "example: rs_log_info --scans ../shared/data/radish/intel-noisy.log.gz | head\n");
    return 2;
}

int main(int argc, char **argv)
{
    rs_log_options_t opts;
    rs_log_options_default(&opts);
    const char *path = NULL;
    int scans = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--format") == 0 && i + 1 < argc) {
            if (rs_log_format_from_name(argv[++i], &opts.format) != RS_OK) return usage();
        } else if (strcmp(argv[i], "--time") == 0 && i + 1 < argc) {
            if (rs_log_time_policy_from_name(argv[++i], &opts.time_policy) != RS_OK) return usage();
        } else if (strcmp(argv[i], "--max-beams") == 0 && i + 1 < argc) {
            opts.max_beams = (uint32_t)strtoul(argv[++i], NULL, 10);
        } else if (strcmp(argv[i], "--scans") == 0) {
            scans = 1;
        } else if (argv[i][0] == '-' || path != NULL) {
            return usage();
        } else {
            path = argv[i];
        }
    }
    if (path == NULL) return usage();
    rs_log_t *log = NULL;
    rs_log_error_t err;
    rs_status_t st = rs_log_open(&log, path, &opts, &err);
    if (st != RS_OK) {
        fprintf(stderr, "rs_log_info: error: %s\n", err.message);
        return 1;
    }
    rs_log_stats_t s;
    rs_log_get_stats(log, &s);
    printf("# format %s%s, time %s, lines %u, scans %u, odom %u, skipped %u, invalid ranges %u, "
           "synthesised stamps %u, without odometry %u, max beams %u\n",
           rs_log_format_name(s.format), s.compressed ? " (gzip)" : "",
           s.time_policy == RS_LOG_TIME_STAMPS ? "stamps" : "line-order", s.lines, s.scans, s.odom_lines,
           s.garbage_lines + s.truncated_lines + s.beam_mismatch_lines, s.invalid_ranges,
           s.scan_stamps_synthesised, s.scans_without_odom, s.max_beams_seen);
    rs_log_scan_t sc;
    while (scans && (st = rs_log_next(log, &sc)) == 1) {
        printf("%u %u %.6f %.6f %.6f %.6f %u %.6f %.6f %.6f %u\n", sc.scan_index, sc.line_number,
               (double)sc.scan.stamp_us * 1e-6, sc.odom.x_m, sc.odom.y_m, sc.odom.yaw_rad, sc.has_odom,
               sc.reference_pose.x_m, sc.reference_pose.y_m, sc.reference_pose.yaw_rad, sc.scan.num_beams);
    }
    if (st < 0) fprintf(stderr, "rs_log_info: error: %s\n", rs_log_last_error(log));
    rs_log_close(log);
    return st < 0 ? 1 : 0;
}

/* rs_log_info: what the log reader makes of a log (counts, policy, warnings), optionally one line
 * per scan: `index line stamp_s odom_x odom_y odom_theta has_odom ref_x ref_y ref_theta beams`,
 * or (--json) the figures a user needs to set thresholds: beams, field of view, declared range,
 * range and amplitude distributions, no-return counts, scan and odometry rates, stamp problems. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rshost/log_reader.h"

static int usage(void)
{
    fprintf(stderr,
            "usage: rs_log_info [--format carmen|hokuyo|auto] [--time auto|stamps|line-order]\n"
            "                   [--max-beams N] [--declared-max-range M] [--scans | --json] LOG\n"
            "example: rs_log_info --scans ../shared/data/radish/intel-noisy.log.gz | head\n");
    return 2;
}

typedef struct samples {
    float *v;
    size_t n, cap;
} samples_t;

static int push(samples_t *s, float x)
{
    if (s->n == s->cap) {
        size_t cap = s->cap ? 2 * s->cap : 4096;
        float *v = realloc(s->v, cap * sizeof *v);
        if (v == NULL) return 0;
        s->v = v;
        s->cap = cap;
    }
    s->v[s->n++] = x;
    return 1;
}

static int cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

/* Prints "name": {"n": N, "min": .., "p01": .., ..., "max": ..} of the sorted samples. */
static void print_distribution(const char *name, samples_t *s, int last)
{
    static const double q[] = {0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99};
    static const char *const qn[] = {"p01", "p05", "p25", "p50", "p75", "p95", "p99"};
    printf("  \"%s\": {\"n\": %zu", name, s->n);
    if (s->n > 0) {
        qsort(s->v, s->n, sizeof *s->v, cmp_float);
        printf(", \"min\": %.6g", (double)s->v[0]);
        for (size_t i = 0; i < sizeof q / sizeof q[0]; i++) {
            printf(", \"%s\": %.6g", qn[i], (double)s->v[(size_t)(q[i] * (double)(s->n - 1))]);
        }
        printf(", \"max\": %.6g", (double)s->v[s->n - 1]);
    }
    printf("}%s\n", last ? "" : ",");
}

static int print_json(rs_log_t *log, const rs_log_stats_t *s)
{
    samples_t ranges = {0}, amps = {0}, periods = {0};
    uint32_t scans_with_amp = 0, min_beams = UINT32_MAX, max_beams = 0, sources[5] = {0};
    uint64_t no_return = 0, invalid = 0, beams = 0, zero_amp_hits = 0;
    double fov_min = INFINITY, fov_max = 0.0, first_t = 0.0, last_t = 0.0;
    rs_log_scan_t sc;
    rs_status_t st;
    while ((st = rs_log_next(log, &sc)) == 1) {
        const rs_scan_t *scan = &sc.scan;
        uint32_t n = scan->num_beams;
        double fov = fabs((double)scan->angle_increment_rad) * (double)(n > 1 ? n - 1 : 1);
        if (fov < fov_min) fov_min = fov;
        if (fov > fov_max) fov_max = fov;
        if (n < min_beams) min_beams = n;
        if (n > max_beams) max_beams = n;
        sources[sc.max_range_source < 5 ? sc.max_range_source : 0]++;
        double t = (double)scan->stamp_us * 1e-6;
        if (sc.scan_index > 0 && !sc.stamp_synthesised && !push(&periods, (float)(t - last_t))) return 1;
        if (sc.scan_index == 0) first_t = t;
        last_t = t;
        if (scan->amplitude) scans_with_amp++;
        for (uint32_t i = 0; i < n; i++) {
            float r = scan->range_m[i];
            beams++;
            if (!(isfinite(r) && r > 0.0f)) {
                invalid++;
                continue;
            }
            if (scan->max_range_m > 0.0f && r >= scan->max_range_m) {
                no_return++;
                continue;
            }
            if (!push(&ranges, r)) return 1;
            if (scan->amplitude) {
                if (!push(&amps, scan->amplitude[i])) return 1;
                if (scan->amplitude[i] == 0.0f) zero_amp_hits++;
            }
        }
    }
    if (st < 0) {
        fprintf(stderr, "rs_log_info: error: %s\n", rs_log_last_error(log));
        return 1;
    }
    double span = last_t - first_t;
    printf("{\n  \"format\": \"%s\", \"compressed\": %u, \"time_policy\": \"%s\",\n", rs_log_format_name(s->format),
           s->compressed, s->time_policy == RS_LOG_TIME_STAMPS ? "stamps" : "line-order");
    printf("  \"lines\": %u, \"scans\": %u, \"odom_lines\": %u, \"skipped_lines\": %u, \"unknown_type_lines\": %u,\n",
           s->lines, s->scans, s->odom_lines, s->garbage_lines + s->truncated_lines + s->beam_mismatch_lines,
           s->unknown_type_lines);
    printf("  \"beams_min\": %u, \"beams_max\": %u, \"fov_deg_min\": %.4f, \"fov_deg_max\": %.4f,\n",
           min_beams == UINT32_MAX ? 0u : min_beams, max_beams, fov_min * 180.0 / RS_PI, fov_max * 180.0 / RS_PI);
    printf("  \"max_range_sources\": {\"none\": %u, \"message\": %u, \"param\": %u, \"inferred\": %u, \"option\": %u},\n",
           sources[0], sources[1], sources[2], sources[3], sources[4]);
    printf("  \"declared_max_range_m\": [%.6g, %.6g], \"inferred_max_range_m\": %.6g,\n",
           (double)s->declared_max_range_min_m, (double)s->declared_max_range_max_m, (double)s->inferred_max_range_m);
    printf("  \"beams_total\": %llu, \"no_return\": %llu, \"invalid\": %llu, \"scans_with_amplitude\": %u, "
           "\"zero_amplitude_hits\": %llu,\n",
           (unsigned long long)beams, (unsigned long long)no_return, (unsigned long long)invalid, scans_with_amp,
           (unsigned long long)zero_amp_hits);
    printf("  \"duration_s\": %.6f, \"odom_rate_hz\": %.4f,\n", span,
           span > 0.0 ? (double)s->odom_lines / span : 0.0);
    printf("  \"odom_stamps_bad\": %u, \"scan_stamps_bad\": %u, \"scan_stamps_synthesised\": %u, "
           "\"scans_without_odom\": %u, \"scans_odom_held\": %u, \"stream_truncated\": %u,\n",
           s->odom_stamps_bad, s->scan_stamps_bad, s->scan_stamps_synthesised, s->scans_without_odom,
           s->scans_odom_held, s->stream_truncated);
    print_distribution("scan_period_s", &periods, 0);
    print_distribution("range_m", &ranges, 0);
    print_distribution("amplitude", &amps, 1);
    printf("}\n");
    free(ranges.v);
    free(amps.v);
    free(periods.v);
    return 0;
}

int main(int argc, char **argv)
{
    rs_log_options_t opts;
    rs_log_options_default(&opts);
    const char *path = NULL;
    int scans = 0, json = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--format") == 0 && i + 1 < argc) {
            if (rs_log_format_from_name(argv[++i], &opts.format) != RS_OK) return usage();
        } else if (strcmp(argv[i], "--time") == 0 && i + 1 < argc) {
            if (rs_log_time_policy_from_name(argv[++i], &opts.time_policy) != RS_OK) return usage();
        } else if (strcmp(argv[i], "--max-beams") == 0 && i + 1 < argc) {
            opts.max_beams = (uint32_t)strtoul(argv[++i], NULL, 10);
        } else if (strcmp(argv[i], "--declared-max-range") == 0 && i + 1 < argc) {
            char *end = NULL;
            opts.declared_max_range_m = strtof(argv[++i], &end);
            if (*end != '\0' || !isfinite(opts.declared_max_range_m)) return usage();
        } else if (strcmp(argv[i], "--scans") == 0) {
            scans = 1;
        } else if (strcmp(argv[i], "--json") == 0) {
            json = 1;
        } else if (argv[i][0] == '-' || path != NULL) {
            return usage();
        } else {
            path = argv[i];
        }
    }
    if (path == NULL || (scans && json)) return usage();
    rs_log_t *log = NULL;
    rs_log_error_t err;
    rs_status_t st = rs_log_open(&log, path, &opts, &err);
    if (st != RS_OK) {
        fprintf(stderr, "rs_log_info: error: %s\n", err.message);
        return 1;
    }
    rs_log_stats_t s;
    rs_log_get_stats(log, &s);
    if (json) {
        int rc = print_json(log, &s);
        rs_log_close(log);
        return rc;
    }
    printf("# format %s%s, time %s, lines %u, scans %u, odom %u, skipped %u, invalid ranges %u, "
           "synthesised stamps %u, without odometry %u, max beams %u, no return %u\n",
           rs_log_format_name(s.format), s.compressed ? " (gzip)" : "",
           s.time_policy == RS_LOG_TIME_STAMPS ? "stamps" : "line-order", s.lines, s.scans, s.odom_lines,
           s.garbage_lines + s.truncated_lines + s.beam_mismatch_lines, s.invalid_ranges,
           s.scan_stamps_synthesised, s.scans_without_odom, s.max_beams_seen, s.no_return_ranges);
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

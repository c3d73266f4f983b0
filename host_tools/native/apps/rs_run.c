/*
 * rs_run — runs the rangeslam core on a recorded log and writes the map, the trajectory and the
 * figures. The `rangeslam run` command wraps this program (and turns a profile YAML into --set).
 *
 *   rs_run --log LOG [--set KEY=VALUE]... --map-out MAP.pgm [--traj-out TRAJ.txt] [--json FILE]
 *          [--format auto|carmen|hokuyo] [--resolution M] [--repeat N] [--no-odom] [--quiet]
 *          [--declared-max-range M] [--size-for-log] [--sensor NAME] [--progress-fd FD]
 *          [--live-dir DIR [--live-period S]] [--pace F]
 *   rs_run --list-keys
 *
 * LOG is a CARMEN or Hokuyo log (rshost/log_reader.h) or a capture (.cap), which is read through
 * the sensor's driver parser exactly as rangeslamd reads it (rshost/capture_source.h), or a plain
 * byte dump of a serial port given as raw://FILE.
 *
 * Exit status: 0; 1 an error (unreadable log, unwritable output); 2 bad arguments; 3 scans were
 * refused because a capacity ran out (the message names the key, its value and what would fit).
 */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rangeslam/rs_config.h"
#include "rangeslam/rs_slam.h"
#include "rshost/capture_source.h"
#include "rshost/log_reader.h"

typedef struct loaded_scan {
    rs_scan_t scan;
    rs_pose2_t odom;
    uint32_t has_odom;
} loaded_scan_t;

typedef struct options {
    const char *log;
    const char *sensor; /* driver parser for a capture; NULL: detected */
    const char *map_out;
    const char *traj_out;
    const char *json_out;
    rs_log_format_t format;
    float resolution_m;
    uint32_t repeat;
    uint32_t no_odom;
    uint32_t quiet;
    uint32_t size_for_log;
    float declared_max_range_m;
    int progress_fd; /* -1: none */
    const char *live_dir; /* snapshots for a live view; NULL: none */
    double live_period_s;
    double pace;          /* 0: as fast as possible; F: F times the log's own speed */
} options_t;

static void usage(FILE *f)
{
    fprintf(f,
            "usage: rs_run --log LOG [--set KEY=VALUE]... --map-out MAP.pgm [--traj-out TRAJ.txt]\n"
            "              [--json FILE] [--format auto|carmen|hokuyo] [--resolution M] [--repeat N]\n"
            "              [--no-odom] [--quiet] [--declared-max-range M] [--size-for-log]\n"
            "  --declared-max-range M  readings at or beyond M are no return (overrides the log; -1: none)\n"
            "  --size-for-log          size capacity.* from a pre-pass over the log, then map with them\n"
            "  --sensor NAME           driver parser of a capture LOG (default: the one that decodes it)\n"
            "  --progress-fd FD        write `DONE TOTAL` scan counts to FD while mapping (a progress bar's feed)\n"
            "  --live-dir DIR          every --live-period S (default 0.5) while mapping, and once at the end,\n"
            "                          write DIR/map.pgm and DIR/state.json (counters, nodes, loop closures)\n"
            "  --pace F                map at F times the log's own speed (default 0: as fast as possible)\n"
            "exit status: 0 ok, 1 error, 2 bad arguments, 3 scans refused for capacity\n"
            "       rs_run --list-keys      print the parameter schema (id name type min max default doc)\n");
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* At most five lines a second, and the last one always: enough for a bar, nothing for the timing. */
static void progress(int fd, uint32_t done, uint32_t total, double *last_s)
{
    if (fd < 0) return;
    double t = now_s();
    if (done < total && t - *last_s < 0.2) return;
    *last_s = t;
    dprintf(fd, "%u %u\n", done, total);
}

static int list_keys(void)
{
    uint32_t n = 0;
    const rs_config_key_t *k = rs_config_keys(&n);
    for (uint32_t i = 0; i < n; ++i) {
        printf("%u\t%s\t%s\t%.17g\t%.17g\t%.17g\t%s\n", (unsigned)k[i].id, k[i].name,
               k[i].type == RS_CONFIG_F32 ? "f32" : "u32", k[i].min_value, k[i].max_value,
               k[i].default_value, k[i].doc);
    }
    return 0;
}

static int apply_set(rs_config_t *cfg, const char *arg)
{
    char key[160];
    const char *eq = strchr(arg, '=');
    if (eq == NULL || (size_t)(eq - arg) >= sizeof key) {
        fprintf(stderr, "rs_run: --set expects KEY=VALUE, got '%s'\n", arg);
        return -1;
    }
    memcpy(key, arg, (size_t)(eq - arg));
    key[eq - arg] = '\0';
    char *end = NULL;
    errno = 0;
    double v = strtod(eq + 1, &end);
    if (errno != 0 || end == eq + 1 || *end != '\0') {
        fprintf(stderr, "rs_run: value of '%s' is not a number: '%s'\n", key, eq + 1);
        return -1;
    }
    rs_status_t st = rs_config_set(cfg, key, v);
    if (st == RS_ERR_NOT_FOUND) {
        fprintf(stderr, "rs_run: unknown parameter '%s' (rs_run --list-keys lists them)\n", key);
        return -1;
    }
    if (st != RS_OK) {
        const rs_config_key_t *k = rs_config_find(key);
        fprintf(stderr, "rs_run: %s = %s is outside [%g, %g]%s\n", key, eq + 1, k->min_value, k->max_value,
                k->type == RS_CONFIG_U32 ? " or not an integer" : "");
        return -1;
    }
    return 0;
}

/* Reads the whole log into memory so the timed loop measures the core alone. */
static int load_log(const options_t *o, uint32_t max_beams, loaded_scan_t **out, uint32_t *count,
                    rs_log_stats_t *stats)
{
    rs_log_options_t lo;
    rs_log_options_default(&lo);
    lo.format = o->format;
    lo.max_beams = max_beams;
    lo.quiet = o->quiet;
    lo.declared_max_range_m = o->declared_max_range_m;
    rs_scan_source_t *log = NULL; /* a log, or a capture through the device's parser */
    rs_log_error_t err;
    memset(&err, 0, sizeof err);
    rs_status_t st = rs_scan_source_open(&log, o->log, o->sensor, &lo, &err);
    if (st != RS_OK) {
        fprintf(stderr, "rs_run: %s\n", err.message[0] ? err.message : rs_strerror(st));
        return -1;
    }
    rs_scan_source_get_stats(log, stats);
    uint32_t cap = stats->scans, n = 0;
    loaded_scan_t *scans = calloc(cap ? cap : 1, sizeof *scans);
    if (scans == NULL) {
        rs_scan_source_close(log);
        return -1;
    }
    rs_log_scan_t ls;
    while ((st = rs_scan_source_next(log, &ls)) == 1 && n < cap) {
        loaded_scan_t *d = &scans[n];
        d->scan = ls.scan;
        size_t nb = ls.scan.num_beams;
        float *r = malloc(sizeof(float) * (nb ? nb : 1));
        float *a = ls.scan.amplitude ? malloc(sizeof(float) * (nb ? nb : 1)) : NULL;
        float *g = ls.scan.angle_rad ? malloc(sizeof(float) * (nb ? nb : 1)) : NULL; /* a capture's */
        if (r == NULL || (ls.scan.amplitude && a == NULL) || (ls.scan.angle_rad && g == NULL)) {
            fprintf(stderr, "rs_run: out of memory\n");
            rs_scan_source_close(log);
            return -1;
        }
        memcpy(r, ls.scan.range_m, sizeof(float) * nb);
        if (a) memcpy(a, ls.scan.amplitude, sizeof(float) * nb);
        if (g) memcpy(g, ls.scan.angle_rad, sizeof(float) * nb);
        d->scan.range_m = r;
        d->scan.amplitude = a;
        d->scan.angle_rad = g;
        /* Odometry of the sensor: the core tracks the laser frame. */
        rs_pose2_t off = ls.sensor_offset;
        double c = cos(ls.odom.yaw_rad), s = sin(ls.odom.yaw_rad);
        d->odom.x_m = ls.odom.x_m + c * off.x_m - s * off.y_m;
        d->odom.y_m = ls.odom.y_m + s * off.x_m + c * off.y_m;
        d->odom.yaw_rad = ls.odom.yaw_rad + off.yaw_rad;
        d->has_odom = ls.has_odom && !o->no_odom;
        ++n;
    }
    if (st < 0) {
        fprintf(stderr, "rs_run: %s\n", rs_scan_source_last_error(log));
        rs_scan_source_close(log);
        return -1;
    }
    rs_scan_source_close(log);
    *out = scans;
    *count = n;
    return 0;
}

/* What a run reports while it maps (only the first of --repeat runs): a progress bar's counts and
 * a live view's snapshots. */
typedef struct run_feed {
    int progress_fd;      /* -1: none */
    const char *live_dir; /* NULL: none */
    double live_period_s;
    double pace;
    float resolution_m;
    uint32_t live_seq;
    double last_progress_s, last_live_s;
} run_feed_t;

static const char *health_name(uint32_t h);

/* Writes path.tmp and renames it: a reader never sees half a file. */
static FILE *open_tmp(char *tmp, size_t cap, const char *dir, const char *name)
{
    if ((size_t)snprintf(tmp, cap, "%s/%s.tmp", dir, name) >= cap) return NULL;
    return fopen(tmp, "wb");
}

static void commit_tmp(const char *tmp)
{
    char final[4096];
    size_t n = strlen(tmp) - 4; /* drop ".tmp" */
    memcpy(final, tmp, n);
    final[n] = '\0';
    rename(tmp, final);
}

/* One live snapshot: DIR/map.pgm (the map so far, as --map-out writes it) and DIR/state.json.
 * Failures are skipped: a live view must not stop the run. */
static void write_live(run_feed_t *feed, const rs_slam_t *slam, uint32_t done, uint32_t total, int finished)
{
    rs_slam_stats_t s;
    rs_slam_get_stats(slam, &s);
    rs_map_raster_t r;
    memset(&r, 0, sizeof r);
    int have_map = rs_slam_map_bounds(slam, feed->resolution_m, RS_MAP_MARGIN_CELLS, &r) == RS_OK;
    char tmp[4096];
    if (have_map) {
        r.cells = malloc((size_t)r.width * r.height);
        r.scratch = malloc(sizeof(int16_t) * (size_t)r.width * r.height);
        FILE *f = r.cells && r.scratch ? open_tmp(tmp, sizeof tmp, feed->live_dir, "map.pgm") : NULL;
        if (f != NULL) {
            rs_slam_render_map(slam, &r);
            fprintf(f, "P5\n# rangeslam live map\n%u %u\n255\n", r.width, r.height);
            fwrite(r.cells, 1, (size_t)r.width * r.height, f);
            fclose(f);
            commit_tmp(tmp);
        } else {
            have_map = 0;
        }
        free(r.cells);
        free(r.scratch);
    }
    FILE *f = open_tmp(tmp, sizeof tmp, feed->live_dir, "state.json");
    if (f == NULL) return;
    fprintf(f, "{\"seq\": %u, \"done\": %u, \"total\": %u, \"finished\": %s, \"nodes\": %u, \"submaps\": %u, "
               "\"loop_closures\": %u, \"optimizations\": %u, \"scans_rejected\": %llu, \"health\": \"%s\", "
               "\"low_score_nodes\": %u, \"scored_nodes\": %u, \"odom_disagreements\": %u, \"odom_steps\": %u, "
               "\"loop_closures_strained\": %u",
            ++feed->live_seq, done, total, finished ? "true" : "false", s.nodes, s.submaps, s.loop_closures,
            s.optimizations, (unsigned long long)s.scans_rejected, health_name(s.health), s.low_score_nodes,
            s.scored_nodes, s.odom_disagreements, s.odom_steps, s.loop_closures_strained);
    if (have_map) {
        fprintf(f, ", \"map\": {\"width\": %u, \"height\": %u, \"resolution\": %.6f, \"origin\": [%.6f, %.6f]}",
                r.width, r.height, (double)feed->resolution_m, r.origin_x_m, r.origin_y_m);
    }
    fprintf(f, ", \"trajectory\": [");
    uint32_t nn = rs_slam_num_nodes(slam);
    for (uint32_t i = 0; i < nn; ++i) {
        rs_pose2_t p;
        if (rs_slam_node(slam, i, NULL, &p) == RS_OK)
            fprintf(f, "%s[%.4f, %.4f, %.4f]", i ? ", " : "", p.x_m, p.y_m, p.yaw_rad);
    }
    fprintf(f, "], \"loops\": [");
    uint32_t nl = rs_slam_num_loop_closures(slam);
    for (uint32_t i = 0; i < nl; ++i) {
        rs_loop_closure_t lc;
        if (rs_slam_loop_closure(slam, i, &lc) == RS_OK)
            fprintf(f, "%s[%u, %u, %u]", i ? ", " : "", lc.from_node, lc.to_node, lc.active);
    }
    fprintf(f, "]}\n");
    fclose(f);
    commit_tmp(tmp);
}

/* Sleeps until scan i is due at the feed's pace (its stamp after the first, divided by pace). */
static void pace_scan(const run_feed_t *feed, double t0, uint64_t first_us, uint64_t stamp_us)
{
    if (feed == NULL || feed->pace <= 0.0 || stamp_us < first_us) return;
    double due = t0 + (double)(stamp_us - first_us) * 1e-6 / feed->pace;
    double wait = due - now_s();
    if (wait > 0.0) {
        struct timespec ts = {(time_t)wait, (long)((wait - floor(wait)) * 1e9)};
        nanosleep(&ts, NULL);
    }
}

#define GROWTH_SAMPLES 256u

typedef struct run_output {
    rs_slam_stats_t stats;
    double seconds;
    uint32_t errors;
    uint32_t first_error_scan;
    rs_status_t first_error;
    /* What the graph keeps as the log plays: every GROWTH_EVERY scans, [scan, nodes, stored points,
     * constraints, nodes retired]. */
    uint32_t growth[GROWTH_SAMPLES][5];
    uint32_t growth_count;
} run_output_t;

static int run_once(const rs_config_t *cfg, void *arena, size_t bytes, const loaded_scan_t *scans, uint32_t n,
                    rs_scan_result_t *results, rs_status_t *status, rs_slam_t **out_slam, run_output_t *ro,
                    run_feed_t *feed)
{
    rs_slam_t *slam = NULL;
    rs_status_t st = rs_slam_init(&slam, cfg, arena, bytes);
    if (st != RS_OK) {
        fprintf(stderr, "rs_run: init failed: %s\n", rs_strerror(st));
        return -1;
    }
    memset(ro, 0, sizeof *ro);
    const uint32_t growth_every = n / (GROWTH_SAMPLES - 1u) + 1u;
    double t0 = now_s();
    int progress_fd = feed ? feed->progress_fd : -1;
    if (feed) progress(progress_fd, 0, n, &feed->last_progress_s);
    for (uint32_t i = 0; i < n; ++i) {
        pace_scan(feed, t0, scans[0].scan.stamp_us, scans[i].scan.stamp_us);
        status[i] = rs_slam_add_scan(slam, &scans[i].scan, scans[i].has_odom ? &scans[i].odom : NULL, &results[i]);
        if (status[i] >= 0 && results[i].retired) {
            /* A redundant node was retired: re-anchor the scans that hang on it (the newest ones). */
            for (uint32_t j = i; j-- > 0;) {
                if (status[j] < 0) continue;
                if (results[j].node_index < results[i].retired_index) break;
                rs_scan_result_reanchor(&results[i], &results[j]);
            }
        }
        if ((i + 1u) % growth_every == 0u || i + 1u == n) {
            rs_slam_stats_t gs;
            rs_slam_get_stats(slam, &gs);
            if (ro->growth_count < GROWTH_SAMPLES) {
                uint32_t *row = ro->growth[ro->growth_count++];
                row[0] = i + 1u;
                row[1] = gs.nodes;
                row[2] = (uint32_t)gs.stored_points;
                row[3] = gs.constraints;
                row[4] = gs.nodes_retired;
            }
        }
        if (feed) {
            progress(progress_fd, i + 1, n, &feed->last_progress_s);
            if (feed->live_dir && now_s() - feed->last_live_s >= feed->live_period_s) {
                write_live(feed, slam, i + 1, n, 0);
                feed->last_live_s = now_s();
            }
        }
        if (status[i] < 0) {
            if (ro->errors++ == 0) {
                ro->first_error = status[i];
                ro->first_error_scan = i;
            }
        }
    }
    st = rs_slam_finish(slam);
    ro->seconds = now_s() - t0;
    if (feed && feed->live_dir) write_live(feed, slam, n, n, 1); /* after the final optimisation: the report's figures */
    if (st != RS_OK) {
        fprintf(stderr, "rs_run: final optimisation failed: %s\n", rs_strerror(st));
    }
    rs_slam_get_stats(slam, &ro->stats);
    *out_slam = slam;
    return 0;
}

static uint32_t clamp_key(const char *key, double v)
{
    const rs_config_key_t *k = rs_config_find(key);
    if (v < k->min_value) v = k->min_value;
    if (v > k->max_value) v = k->max_value;
    return (uint32_t)ceil(v);
}

/* Names the capacity that refused scans, its value and a value that fits this log: for nodes and
 * points an upper bound (every remaining scan a node keeping all its beams), for constraints twice
 * the rate so far (closures per node are not bounded by the log). */
static void report_capacity(const rs_config_t *cfg, const run_output_t *ro, const loaded_scan_t *scans, uint32_t n)
{
    const rs_slam_stats_t *s = &ro->stats;
    uint32_t first = ro->first_error_scan;
    double beams_left = 0.0;
    for (uint32_t i = first; i < n; ++i) beams_left += scans[i].scan.num_beams;
    const char *key = "capacity.max_nodes";
    double value = cfg->max_nodes, fit = (double)s->nodes + (double)(n - first) + 1.0;
    if (cfg->algorithm == RS_ALGORITHM_GRAPH && s->stored_points + cfg->max_beams > cfg->max_stored_points) {
        key = "capacity.max_stored_points";
        value = cfg->max_stored_points;
        fit = (double)s->stored_points + beams_left;
    } else if (cfg->algorithm == RS_ALGORITHM_GRAPH && s->constraints + 2u > cfg->max_constraints) {
        key = "capacity.max_constraints";
        value = cfg->max_constraints;
        fit = 2.0 * (double)s->constraints * (double)n / (double)(first > 0 ? first : 1);
    }
    uint32_t v = clamp_key(key, fit);
    fprintf(stderr,
            "rs_run: error: %u of %u scans refused from scan %u on: %s = %.0f ran out; %s=%u fits this log "
            "(--set %s=%u, or --size-for-log to size every capacity from a pre-pass)\n",
            ro->errors, n, first, key, value, key, v, key, v);
}

/* Pre-pass: maps the log with the capacities opened to what it could need, then sets each
 * capacity to what was used plus a margin. Returns 0, or -1 when even the pre-pass is refused. */
static int size_for_log(rs_config_t *cfg, const loaded_scan_t *scans, uint32_t n, int quiet)
{
    rs_config_t big = *cfg;
    uint64_t beams = 0;
    for (uint32_t i = 0; i < n; ++i) beams += scans[i].scan.num_beams;
    big.max_nodes = clamp_key("capacity.max_nodes", fmax((double)cfg->max_nodes, (double)n + 16.0));
    big.max_stored_points =
        clamp_key("capacity.max_stored_points", fmax((double)cfg->max_stored_points, (double)beams));
    big.max_constraints =
        clamp_key("capacity.max_constraints", fmax((double)cfg->max_constraints, 16.0 * ((double)n + 16.0)));
    size_t bytes = rs_slam_mem_required(&big);
    void *arena = malloc(bytes);
    rs_scan_result_t *results = calloc(n ? n : 1, sizeof *results);
    rs_status_t *status = calloc(n ? n : 1, sizeof *status);
    rs_slam_t *slam = NULL;
    run_output_t ro;
    int rc = -1;
    if (arena && results && status && run_once(&big, arena, bytes, scans, n, results, status, &slam, &ro, NULL) == 0) {
        if (ro.stats.capacity_errors == 0) {
            cfg->max_nodes = clamp_key("capacity.max_nodes", 1.1 * (double)ro.stats.nodes + 16.0);
            if (cfg->algorithm == RS_ALGORITHM_GRAPH) {
                cfg->max_stored_points = clamp_key("capacity.max_stored_points",
                                                   1.1 * (double)ro.stats.stored_points + (double)cfg->max_beams);
                cfg->max_constraints =
                    clamp_key("capacity.max_constraints", 1.25 * (double)ro.stats.constraints + 64.0);
            }
            if (!quiet) {
                fprintf(stderr,
                        "rs_run: sized for this log: --set capacity.max_nodes=%u --set capacity.max_stored_points=%u "
                        "--set capacity.max_constraints=%u (arena %zu bytes)\n",
                        cfg->max_nodes, cfg->max_stored_points, cfg->max_constraints, rs_slam_mem_required(cfg));
            }
            rc = 0;
        } else {
            report_capacity(&big, &ro, scans, n);
        }
    } else {
        fprintf(stderr, "rs_run: --size-for-log: cannot allocate the %zu-byte pre-pass arena\n", bytes);
    }
    free(arena);
    free(results);
    free(status);
    return rc;
}

/* An amplitude threshold that drops most returns is almost always in another sensor's units (raw
 * counts against a logger's real-valued remissions): say so, with the units this log has. */
static void check_amplitude_units(const rs_config_t *cfg, const loaded_scan_t *scans, uint32_t n)
{
    const rs_range_filter_config_t *f = &cfg->filter;
    if (f->min_amplitude <= 0.0f) return;
    /* counted over the log itself: when every scan is refused, the core's counters stay at zero */
    uint64_t returns = 0, below = 0;
    float lo = INFINITY, hi = -INFINITY;
    for (uint32_t i = 0; i < n; ++i) {
        const rs_scan_t *sc = &scans[i].scan;
        for (uint32_t k = 0; sc->amplitude && k < sc->num_beams; ++k) {
            float r = sc->range_m[k], a = sc->amplitude[k];
            if (!(r >= f->min_range_m && r <= f->max_range_m) || (sc->max_range_m > 0.0f && r >= sc->max_range_m)) {
                continue;
            }
            returns++;
            below += !(a >= f->min_amplitude);
            if (a > 0.0f && a < lo) lo = a;
            if (a > hi) hi = a;
        }
    }
    if (returns == 0 || 2u * below <= returns) return;
    fprintf(stderr,
            "rs_run: warning: filter.min_amplitude = %g drops %llu of %llu returns (%.0f %%); this log's "
            "amplitudes span %g to %g in its own units: is the threshold in another sensor's units? "
            "(rangeslam log-info LOG shows their distribution)\n",
            (double)f->min_amplitude, (unsigned long long)below, (unsigned long long)returns,
            100.0 * (double)below / (double)returns, isfinite(lo) ? (double)lo : 0.0, isfinite(hi) ? (double)hi : 0.0);
}

static int write_map(const rs_slam_t *slam, const char *pgm_path, float res, const rs_slam_stats_t *stats)
{
    rs_map_raster_t r;
    memset(&r, 0, sizeof r);
    rs_status_t st = rs_slam_map_bounds(slam, res, RS_MAP_MARGIN_CELLS, &r);
    if (st != RS_OK) {
        /* say why in the run's own terms, not the library's state code */
        fprintf(stderr, "rs_run: no map to write: no scan was mapped (%llu of %llu refused, %llu without a usable return)\n",
                (unsigned long long)stats->scans_rejected, (unsigned long long)stats->scans_in,
                (unsigned long long)stats->scans_odometry_only);
        return -1;
    }
    r.cells = malloc((size_t)r.width * r.height);
    r.scratch = malloc(sizeof(int16_t) * (size_t)r.width * r.height);
    if (r.cells == NULL || r.scratch == NULL) {
        fprintf(stderr, "rs_run: map of %ux%u cells does not fit in memory\n", r.width, r.height);
        return -1;
    }
    rs_slam_render_map(slam, &r);
    FILE *f = fopen(pgm_path, "wb");
    if (f == NULL) {
        fprintf(stderr, "rs_run: cannot write %s: %s\n", pgm_path, strerror(errno));
        return -1;
    }
    fprintf(f, "P5\n# rangeslam map\n%u %u\n255\n", r.width, r.height);
    fwrite(r.cells, 1, (size_t)r.width * r.height, f);
    fclose(f);
    /* YAML beside it, same stem. */
    char yaml[4096];
    const char *dot = strrchr(pgm_path, '.');
    size_t stem = dot && strchr(dot, '/') == NULL ? (size_t)(dot - pgm_path) : strlen(pgm_path);
    if (stem + 6 >= sizeof yaml) return -1;
    memcpy(yaml, pgm_path, stem);
    strcpy(yaml + stem, ".yaml");
    const char *base = strrchr(pgm_path, '/');
    base = base ? base + 1 : pgm_path;
    f = fopen(yaml, "w");
    if (f == NULL) {
        fprintf(stderr, "rs_run: cannot write %s: %s\n", yaml, strerror(errno));
        return -1;
    }
    fprintf(f, "image: %s\nresolution: %.6f\norigin: [%.6f, %.6f, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            base, (double)res, r.origin_x_m, r.origin_y_m);
    fclose(f);
    free(r.cells);
    free(r.scratch);
    return 0;
}

static int write_trajectory(const rs_slam_t *slam, const char *path, const loaded_scan_t *scans,
                            const rs_scan_result_t *results, const rs_status_t *status, uint32_t n)
{
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        fprintf(stderr, "rs_run: cannot write %s: %s\n", path, strerror(errno));
        return -1;
    }
    for (uint32_t i = 0; i < n; ++i) {
        if (status[i] < 0) continue; /* refused scans have no pose */
        rs_pose2_t node;
        rs_slam_node(slam, results[i].node_index, NULL, &node);
        rs_pose2_t d = results[i].pose_in_node;
        double c = cos(node.yaw_rad), s = sin(node.yaw_rad);
        double yaw = atan2(sin(node.yaw_rad + d.yaw_rad), cos(node.yaw_rad + d.yaw_rad));
        fprintf(f, "%.6f %.6f %.6f %.6f\n", (double)scans[i].scan.stamp_us * 1e-6, node.x_m + c * d.x_m - s * d.y_m,
                node.y_m + s * d.x_m + c * d.y_m, yaw);
    }
    fclose(f);
    return 0;
}

static const char *health_name(uint32_t h)
{
    return h == RS_HEALTH_BROKEN ? "broken" : h == RS_HEALTH_SUSPECT ? "suspect" : "ok";
}

static double rate(uint32_t k, uint32_t n) { return n > 0 ? (double)k / n : 0.0; }

/* The map-health verdict and its evidence (thresholds: the health.* keys, docs/core.md). */
static void print_health(const rs_slam_stats_t *s)
{
    printf("loop checks    %u refused by the prediction gate (%u more accepted by consensus), %u switched off "
           "after optimisation\n", s->loop_closures_rejected, s->loop_closures_consensus, s->loop_closures_switched_off);
    printf("loop residuals rms %.3f m, max %.3f m, max chi2 %.1f; %u strained\n", (double)s->loop_residual_rms_m,
           (double)s->loop_residual_max_m, (double)s->loop_chi2_max, s->loop_closures_strained);
    printf("health         %s%s%s%s%s%s (low-score matches %u/%u, odometry disagreements %u/%u)\n",
           health_name(s->health), (s->health_flags & RS_HEALTH_LOOPS) ? " [strained loop closures]" : "",
           (s->health_flags & RS_HEALTH_LOW_SCORE) ? " [low-score matches]" : "",
           (s->health_flags & RS_HEALTH_ODOMETRY) ? " [odometry disagrees]" : "",
           (s->health_flags & RS_HEALTH_DISPUTED) ? " [closures disputed]" : "",
           (s->health_flags & RS_HEALTH_UNCHECKED) ? " [no loop closure: unchecked]" : "", s->low_score_nodes, s->scored_nodes,
           s->odom_disagreements, s->odom_steps);
    if (s->filter_updates > 0u) {
        printf("particles      %s%u of %u updates with a collapsed effective sample size (smallest %.2f)\n",
               (s->health_flags & RS_HEALTH_PARTICLES) ? "[collapsed] " : "", s->neff_collapses, s->filter_updates,
               (double)s->neff_min);
    }
}

/* The same as JSON fields (after a comma), and every accepted loop closure as
 * [from, to, score, residual_m, residual_rad, chi2, active]. */
static void print_health_json(FILE *f, const rs_slam_t *slam, const rs_slam_stats_t *s)
{
    fprintf(f,
            ", \"health\": \"%s\", \"health_flags\": %u, \"loop_closures_rejected\": %u, "
            "\"loop_closures_switched_off\": %u, \"loop_closures_strained\": %u, \"loop_residual_rms_m\": %.6g, "
            "\"loop_residual_max_m\": %.6g, \"loop_chi2_max\": %.6g, \"low_score_nodes\": %u, \"scored_nodes\": %u, "
            "\"low_score_rate\": %.6g, \"odom_disagreements\": %u, \"odom_steps\": %u, \"odom_disagreement_rate\": %.6g, "
            "\"strained_loop_rate\": %.6g, \"loop_closures_consensus\": %u, \"disputed_loop_rate\": %.6g, "
            "\"filter_updates\": %u, \"neff_collapses\": %u, \"neff_collapse_rate\": %.6g, \"neff_min\": %.6g, "
            "\"loop_closure_log\": [",
            health_name(s->health), s->health_flags, s->loop_closures_rejected, s->loop_closures_switched_off,
            s->loop_closures_strained, (double)s->loop_residual_rms_m, (double)s->loop_residual_max_m,
            (double)s->loop_chi2_max, s->low_score_nodes, s->scored_nodes, rate(s->low_score_nodes, s->scored_nodes),
            s->odom_disagreements, s->odom_steps, rate(s->odom_disagreements, s->odom_steps),
            rate(s->loop_closures_strained, s->loop_closures), s->loop_closures_consensus,
            rate(s->loop_closures_rejected + s->loop_closures_switched_off, s->loop_closures + s->loop_closures_rejected),
            s->filter_updates, s->neff_collapses, rate(s->neff_collapses, s->filter_updates), (double)s->neff_min);
    uint32_t nl = rs_slam_num_loop_closures(slam);
    for (uint32_t i = 0; i < nl; ++i) {
        rs_loop_closure_t lc;
        if (rs_slam_loop_closure(slam, i, &lc) != RS_OK) break;
        fprintf(f, "%s[%u, %u, %.4f, %.5f, %.6f, %.4g, %u]", i ? ", " : "", lc.from_node, lc.to_node, (double)lc.score,
                (double)lc.residual_m, (double)lc.residual_rad, (double)lc.chi2, lc.active);
    }
    fprintf(f, "]");
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    options_t o;
    memset(&o, 0, sizeof o);
    o.repeat = 1;
    o.progress_fd = -1;
    o.live_period_s = 0.5;
    rs_config_t cfg;
    rs_config_default(&cfg);
    for (int i = 1; i < argc; ++i) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--list-keys")) return list_keys();
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        }
        if (!strcmp(a, "--no-odom")) { o.no_odom = 1; continue; }
        if (!strcmp(a, "--quiet")) { o.quiet = 1; continue; }
        if (!strcmp(a, "--size-for-log")) { o.size_for_log = 1; continue; }
        if (v == NULL) {
            fprintf(stderr, "rs_run: %s needs a value\n", a);
            return 2;
        }
        ++i;
        if (!strcmp(a, "--log")) o.log = v;
        else if (!strcmp(a, "--sensor")) o.sensor = v;
        else if (!strcmp(a, "--map-out")) o.map_out = v;
        else if (!strcmp(a, "--traj-out")) o.traj_out = v;
        else if (!strcmp(a, "--json")) o.json_out = v;
        else if (!strcmp(a, "--resolution")) o.resolution_m = strtof(v, NULL);
        else if (!strcmp(a, "--repeat")) o.repeat = (uint32_t)strtoul(v, NULL, 10);
        else if (!strcmp(a, "--live-dir")) o.live_dir = v;
        else if (!strcmp(a, "--live-period") || !strcmp(a, "--pace")) {
            char *end = NULL;
            double x = strtod(v, &end);
            if (end == v || *end != '\0' || !isfinite(x) || x < 0.0 || (x == 0.0 && a[2] == 'l')) {
                fprintf(stderr, "rs_run: %s expects a %s number, got '%s'\n", a, a[2] == 'l' ? "positive" : "non-negative", v);
                return 2;
            }
            if (a[2] == 'l') o.live_period_s = x;
            else o.pace = x;
        }
        else if (!strcmp(a, "--progress-fd")) {
            char *end = NULL;
            long fd = strtol(v, &end, 10);
            if (end == v || *end != '\0' || fd < 0 || fd > 1023) {
                fprintf(stderr, "rs_run: --progress-fd expects a file descriptor number, got '%s'\n", v);
                return 2;
            }
            o.progress_fd = (int)fd;
        }
        else if (!strcmp(a, "--declared-max-range")) {
            char *end = NULL;
            o.declared_max_range_m = strtof(v, &end);
            if (end == v || *end != '\0' || !isfinite(o.declared_max_range_m)) {
                fprintf(stderr, "rs_run: --declared-max-range expects metres (or -1 for none), got '%s'\n", v);
                return 2;
            }
        }
        else if (!strcmp(a, "--set")) {
            if (apply_set(&cfg, v) != 0) return 2;
        } else if (!strcmp(a, "--format")) {
            if (!strcmp(v, "auto")) o.format = RS_LOG_FORMAT_AUTO;
            else if (!strcmp(v, "carmen")) o.format = RS_LOG_FORMAT_CARMEN;
            else if (!strcmp(v, "hokuyo")) o.format = RS_LOG_FORMAT_HOKUYO;
            else {
                fprintf(stderr, "rs_run: unknown --format '%s' (auto, carmen, hokuyo)\n", v);
                return 2;
            }
        } else {
            fprintf(stderr, "rs_run: unknown option %s\n", a);
            usage(stderr);
            return 2;
        }
    }
    if (o.log == NULL) {
        usage(stderr);
        return 2;
    }
    if (o.repeat == 0) o.repeat = 1;
    const char *bad = NULL;
    if (rs_config_validate(&cfg, &bad) != RS_OK) {
        fprintf(stderr, "rs_run: invalid configuration at '%s'\n", bad ? bad : "?");
        return 2;
    }
    if (o.resolution_m <= 0.0f) o.resolution_m = cfg.submaps.resolution_m;

    loaded_scan_t *scans = NULL;
    uint32_t n = 0;
    rs_log_stats_t ls;
    if (load_log(&o, cfg.max_beams, &scans, &n, &ls) != 0) return 1;
    check_amplitude_units(&cfg, scans, n); /* before the run: a wrong unit is the likeliest cause of what follows */
    if (o.size_for_log && size_for_log(&cfg, scans, n, (int)o.quiet) != 0) return 3;

    size_t bytes = rs_slam_mem_required(&cfg);
    void *arena = malloc(bytes);
    rs_scan_result_t *results = calloc(n ? n : 1, sizeof *results);
    rs_status_t *status = calloc(n ? n : 1, sizeof *status);
    double *times = calloc(o.repeat, sizeof *times);
    if (arena == NULL || results == NULL || status == NULL || times == NULL) {
        fprintf(stderr, "rs_run: cannot allocate the %zu-byte arena\n", bytes);
        return 1;
    }
    rs_slam_t *slam = NULL;
    run_output_t ro;
    run_feed_t feed = {.progress_fd = o.progress_fd, .live_dir = o.live_dir, .live_period_s = o.live_period_s,
                       .pace = o.pace, .resolution_m = o.resolution_m};
    for (uint32_t r = 0; r < o.repeat; ++r) {
        /* only the first repeat feeds the bar and the live view: the others time the same work */
        if (run_once(&cfg, arena, bytes, scans, n, results, status, &slam, &ro, r == 0 ? &feed : NULL) != 0)
            return 1;
        times[r] = ro.seconds;
    }
    qsort(times, o.repeat, sizeof *times, cmp_double);
    double median = times[o.repeat / 2];
    int rc = 0;
    if (ro.stats.capacity_errors > 0) {
        report_capacity(&cfg, &ro, scans, n); /* an error, even with --quiet: the map is missing scans */
        rc = 3;
    } else if (ro.errors > 0 && !o.quiet) {
        fprintf(stderr, "rs_run: %u scan(s) refused; first at scan %u: %s\n", ro.errors, ro.first_error_scan,
                rs_strerror(ro.first_error));
    }
    if (o.map_out && write_map(slam, o.map_out, o.resolution_m, &ro.stats) != 0) rc = 1;
    if (o.traj_out && write_trajectory(slam, o.traj_out, scans, results, status, n) != 0) rc = 1;
    const rs_slam_stats_t *s = &ro.stats;
    double sps = median > 0 ? (double)n / median : 0.0;
    if (!o.quiet) {
        printf("scans          %u (refused %u, motion-filtered %llu, no usable return %llu: posed by odometry)\n", n,
               ro.errors, (unsigned long long)s->scans_motion_filtered, (unsigned long long)s->scans_odometry_only);
        printf("nodes          %u\nsubmaps        %u\nloop closures  %u (searches %u)\noptimizations  %u\n",
               s->nodes, s->submaps, s->loop_closures, s->loop_searches, s->optimizations);
        if (s->nodes_retired > 0u)
            printf("retired        %u redundant nodes (their scans re-anchored), %u of their closures dropped; "
                   "stored points %llu, constraints %u\n",
                   s->nodes_retired, s->loop_closures_dropped, (unsigned long long)s->stored_points, s->constraints);
        printf("beams dropped  invalid %llu, no return %llu, range %llu, amplitude %llu, flying %llu, voxel %llu\n",
               (unsigned long long)s->beams_invalid, (unsigned long long)s->beams_no_return,
               (unsigned long long)s->beams_out_of_range,
               (unsigned long long)s->beams_low_amplitude, (unsigned long long)s->beams_flying_pixel,
               (unsigned long long)s->beams_voxel_merged);
        if (s->map_tiles > 0u) {
            printf("map tiles      %u, peak %u in use; particles collapsed %u\n", s->map_tiles,
                   s->map_tiles_peak, s->particles_collapsed);
            printf("shared history first %u of %u nodes (one ancestor's: no loop can re-weigh them)\n",
                   s->shared_history_nodes, s->nodes);
        }
        printf("wall time      %.3f s (median of %u)\nscans/s        %.1f\narena bytes    %zu (used %llu)\n", median,
               o.repeat, sps, bytes, (unsigned long long)s->arena_used_bytes);
        print_health(s);
    }
    if (o.json_out) {
        FILE *f = fopen(o.json_out, "w");
        if (f == NULL) {
            fprintf(stderr, "rs_run: cannot write %s\n", o.json_out);
            return 1;
        }
        fprintf(f,
                "{\"scans\": %u, \"refused\": %u, \"motion_filtered\": %llu, \"nodes\": %u, \"submaps\": %u, "
                "\"loop_closures\": %u, \"loop_searches\": %u, \"optimizations\": %u, \"wall_time_s\": %.6f, "
                "\"wall_times_s\": [",
                n, ro.errors, (unsigned long long)s->scans_motion_filtered, s->nodes, s->submaps, s->loop_closures,
                s->loop_searches, s->optimizations, median);
        for (uint32_t r = 0; r < o.repeat; ++r) fprintf(f, "%s%.6f", r ? ", " : "", times[r]);
        fprintf(f,
                "], \"scans_per_s\": %.3f, \"arena_bytes\": %zu, \"beams_in\": %llu, \"beams_invalid\": %llu, "
                "\"beams_no_return\": %llu, "
                "\"beams_out_of_range\": %llu, \"beams_low_amplitude\": %llu, \"beams_flying_pixel\": %llu, "
                "\"capacity_errors\": %u, \"map_tiles\": %u, \"map_tiles_peak\": %u, \"particles_collapsed\": %u, "
                "\"shared_history_nodes\": %u, "
                "\"time_policy\": \"%s\", \"scans_without_odom\": %u, \"stored_points\": %llu, "
                "\"constraints\": %u, \"scans_odometry_only\": %llu, \"scans_range_declared\": %u, \"declared_max_range_m\": [%.6g, %.6g], "
                "\"inferred_max_range_m\": %.6g, \"no_return_ranges\": %u, \"nodes_retired\": %u, "
                "\"loop_closures_dropped\": %u",
                sps, bytes, (unsigned long long)s->beams_in, (unsigned long long)s->beams_invalid,
                (unsigned long long)s->beams_no_return,
                (unsigned long long)s->beams_out_of_range, (unsigned long long)s->beams_low_amplitude,
                (unsigned long long)s->beams_flying_pixel, s->capacity_errors, s->map_tiles,
                s->map_tiles_peak, s->particles_collapsed, s->shared_history_nodes, ls.time_policy == RS_LOG_TIME_STAMPS ? "stamps" : "line_order", ls.scans_without_odom,
                (unsigned long long)s->stored_points, s->constraints, (unsigned long long)s->scans_odometry_only, ls.scans_range_declared,
                (double)ls.declared_max_range_min_m, (double)ls.declared_max_range_max_m,
                (double)ls.inferred_max_range_m, ls.no_return_ranges, s->nodes_retired, s->loop_closures_dropped);
        print_health_json(f, slam, s);
        fprintf(f, ", \"growth\": [");
        for (uint32_t g = 0; g < ro.growth_count; ++g)
            fprintf(f, "%s[%u, %u, %u, %u, %u]", g ? ", " : "", ro.growth[g][0], ro.growth[g][1], ro.growth[g][2],
                    ro.growth[g][3], ro.growth[g][4]);
        fprintf(f, "]}\n");
        fclose(f);
    }
    return rc;
}

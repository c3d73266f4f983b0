/*
 * rangeslamd — the device runtime on Linux boards: sensor in, SLAM core, profile link on the
 * control port, pose and map out. Built per board (the board file becomes rs_board.h).
 *
 * Reports are JSON lines on stdout (one object per line: "start", "control", "scan", "switch",
 * "map", "done") so tests and supervisors can follow it; diagnostics go to stderr.
 */
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "rangeslam/rs_config.h"
#include "rangeslam/rs_profile.h"
#include "rangeslam/rs_slam.h"
#include "rs_board.h"
#include "rsdrv/rs_device.h"
#include "rsdrv/rs_sensor.h"
#include "rsdrv/rs_transport.h"
#include "rsrt/blockdev.h"
#include "rsrt/ctl_port.h"
#include "rshost/sim_world.h"

static const char k_usage[] =
    "usage: rangeslamd [options]\n"
    "  --sensor URL       sim://apartment?hz=10&laps=2&pace=1 (simulated " RS_BOARD_SENSOR_PROTOCOL " stream),\n"
    "                     or a transport URL (serial://, replay://...) carrying the board's sensor protocol\n"
    "                     (default " RS_BOARD_SENSOR_URL ")\n"
    "  --control URL      pty://, stdio://, serial://..., can://can0?rxid=0x7E0&txid=0x7E8 (kernel\n"
    "                     ISO-TP on SocketCAN); ?framing=can for CAN frames as text lines on a pty\n"
    "                     (default " RS_BOARD_CONTROL_URL ")\n"
    "  --state-dir DIR    where the A/B profile slots file lives (default .)\n"
    "  --no-store         keep profiles in RAM only\n"
    "  --map-out PREFIX   write PREFIX.gen<N>.pgm/.yaml when a core instance ends (profile switch, exit)\n"
    "  --wait-profile-at N  after N scans, stop the sensor and serve the control port until a profile\n"
    "                     is committed (or --wait-timeout-ms passes), then go on\n"
    "  --wait-timeout-ms MS (default 30000)\n"
    "  --grace-ms MS      keep serving the control port this long after a commit before the sensor\n"
    "                     goes on, so the host can read INFO / GET back (default 300)\n"
    "  --max-scans N      stop after N scans (default: when the sensor ends)\n"
    "  --status-every N   a \"scan\" report every N scans (default 50)\n"
    "example:\n"
    "  rangeslamd --sensor 'sim://apartment?hz=10&laps=1&pace=0' --control pty:// --map-out out/map\n"
    "board: " RS_BOARD_NAME ", sensor " RS_BOARD_SENSOR_NAME "\n";

typedef struct daemon_opts {
    const char *sensor_url;
    const char *control_url;
    const char *state_dir;
    const char *map_out;
    int no_store;
    long wait_at;
    long wait_timeout_ms;
    long grace_ms;
    long max_scans;
    long status_every;
} daemon_opts_t;

typedef struct board_param {
    const char *name;
    double value;
} board_param_t;

static volatile sig_atomic_t g_stop;

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

static int die(const char *what, rs_status_t st)
{
    fprintf(stderr, "rangeslamd: %s: %s\n", what, rs_strerror(st));
    return 1;
}

static rs_status_t board_default(rs_config_t *cfg)
{
    static const board_param_t params[] = RS_BOARD_DEFAULT_PROFILE;
    rs_config_default(cfg);
    for (const board_param_t *p = params; p->name != NULL; ++p) {
        rs_status_t st = rs_config_set(cfg, p->name, p->value);
        if (st < 0) {
            fprintf(stderr, "rangeslamd: board profile %s = %g: %s\n", p->name, p->value, rs_strerror(st));
            return st;
        }
    }
    return rs_config_validate(cfg, NULL);
}

/* Writes the current instance's map; prints a "map" report. */
static void write_map(const rs_device_t *dev, const char *prefix)
{
    rs_device_status_t st;
    rs_device_get_status(dev, &st);
    rs_map_raster_t r;
    memset(&r, 0, sizeof r);
    float res = dev->active.submaps.resolution_m;
    uint32_t known = 0;
    uint32_t occupied = 0;
    rs_status_t ok = rs_slam_map_bounds(dev->slam, res, RS_MAP_MARGIN_CELLS, &r);
    char path[512] = "";
    if (ok == RS_OK && r.width > 0 && r.height > 0 && (uint64_t)r.width * r.height < (1u << 28)) {
        r.cells = malloc((size_t)r.width * r.height);
        r.scratch = malloc((size_t)r.width * r.height * sizeof(int16_t));
        if (r.cells != NULL && r.scratch != NULL && rs_slam_render_map(dev->slam, &r) == RS_OK) {
            for (size_t i = 0; i < (size_t)r.width * r.height; ++i) {
                known += r.cells[i] != 205;
                occupied += r.cells[i] == 0;
            }
            if (prefix != NULL) {
                snprintf(path, sizeof path, "%s.gen%u.pgm", prefix, st.generation);
                FILE *f = fopen(path, "wb");
                if (f != NULL) {
                    fprintf(f, "P5\n%u %u\n255\n", r.width, r.height);
                    fwrite(r.cells, 1, (size_t)r.width * r.height, f);
                    fclose(f);
                }
                char ypath[520];
                snprintf(ypath, sizeof ypath, "%s.gen%u.yaml", prefix, st.generation);
                f = fopen(ypath, "w");
                if (f != NULL) {
                    const char *base = strrchr(path, '/');
                    fprintf(f, "image: %s\nresolution: %.6f\norigin: [%.6f, %.6f, 0.0]\nnegate: 0\n"
                               "occupied_thresh: 0.65\nfree_thresh: 0.196\n",
                            base != NULL ? base + 1 : path, (double)r.resolution_m, r.origin_x_m, r.origin_y_m);
                    fclose(f);
                }
            }
        }
        free(r.cells);
        free(r.scratch);
    }
    printf("{\"event\":\"map\",\"generation\":%u,\"active_seq\":%u,\"path\":\"%s\",\"width\":%u,\"height\":%u,"
           "\"known_cells\":%u,\"occupied_cells\":%u,\"nodes\":%u,\"beams_in\":%llu,\"beams_out_of_range\":%llu,"
           "\"max_range\":%.3f,\"resolution\":%.4f}\n",
           st.generation, st.active_seq, path, r.width, r.height, known, occupied, st.nodes,
           (unsigned long long)st.slam.beams_in, (unsigned long long)st.slam.beams_out_of_range,
           (double)dev->active.filter.max_range_m, (double)res);
    fflush(stdout);
}

typedef struct runtime {
    rs_device_t *dev;
    rs_ctl_port_t ctl;
    daemon_opts_t opt;
    const rs_sensor_desc_t *sensor;
    void *parser;
    void *enc;
    rs_pose2_t truth_prev;
    rs_pose2_t truth_cur;
    int has_truth;
    uint64_t scans;
    int committed;
} runtime_t;

static rs_status_t handle(void *ctx, const uint8_t *req, size_t len, uint64_t now_us, uint8_t *rsp, size_t cap)
{
    runtime_t *rt = (runtime_t *)ctx;
    uint64_t before = rt->dev->link.stats.commits;
    rs_status_t n = rs_device_handle(rt->dev, req, len, now_us, rsp, cap);
    if (rt->dev->link.stats.commits != before) {
        rt->committed = 1;
        printf("{\"event\":\"commit\",\"seq\":%u}\n", rt->dev->pending_seq);
        fflush(stdout);
    }
    return n;
}

static void serve(runtime_t *rt, int32_t timeout_ms)
{
    rs_status_t st = rs_ctl_poll(&rt->ctl, timeout_ms, handle, rt);
    if (st == RS_ERR_IO && rt->ctl.in_fd == 0) {
        g_stop = 1; /* stdin closed */
    }
}

static int scans_done(const runtime_t *rt)
{
    return rt->opt.max_scans >= 0 && rt->scans >= (uint64_t)rt->opt.max_scans;
}

/* One parsed scan: switch profile if pending (map of the old instance first), then the core. */
static void on_scan(runtime_t *rt, const rs_scan_t *scan)
{
    rs_device_t *dev = rt->dev;
    if (scans_done(rt)) {
        return;
    }
    if (dev->pending) {
        write_map(dev, rt->opt.map_out);
    }
    uint32_t gen = dev->generation;
    rs_pose2_t pose;
    const rs_pose2_t *odom = rt->has_truth ? &rt->truth_prev : NULL;
    rs_status_t st = rs_device_add_scan(dev, scan, odom, &pose);
    rt->scans++;
    if (dev->generation != gen) {
        printf("{\"event\":\"switch\",\"scan\":%llu,\"active_seq\":%u,\"generation\":%u}\n",
               (unsigned long long)rt->scans, dev->active_seq, dev->generation);
    }
    if (st < 0 && st != RS_ERR_BAD_INPUT) {
        fprintf(stderr, "rangeslamd: scan %llu: %s\n", (unsigned long long)rt->scans, rs_strerror(st));
    }
    if (rt->opt.status_every > 0 && rt->scans % (uint64_t)rt->opt.status_every == 0u) {
        double ex = pose.x_m - rt->truth_prev.x_m;
        double ey = pose.y_m - rt->truth_prev.y_m;
        printf("{\"event\":\"scan\",\"scan\":%llu,\"active_seq\":%u,\"x\":%.4f,\"y\":%.4f,\"yaw\":%.4f,"
               "\"nodes\":%u}\n",
               (unsigned long long)rt->scans, dev->active_seq, pose.x_m, pose.y_m, pose.yaw_rad,
               rs_slam_num_nodes(dev->slam));
        (void)ex;
        (void)ey;
    }
    fflush(stdout);
}

static void on_parsed(void *ctx, const rs_scan_t *scan) { on_scan((runtime_t *)ctx, scan); }

static rs_status_t feed_bytes(runtime_t *rt, const uint8_t *data, size_t len, uint64_t stamp_us)
{
    return rs_sensor_feed_unit(rt->sensor, rt->parser, rt->sensor->unit, data, len, stamp_us, on_parsed, rt);
}

typedef struct emit_ctx {
    runtime_t *rt;
    uint64_t stamp_us;
} emit_ctx_t;

static rs_status_t on_emit(void *ctx, rs_unit_t unit, const uint8_t *data, size_t len)
{
    emit_ctx_t *e = (emit_ctx_t *)ctx;
    (void)unit;
    return feed_bytes(e->rt, data, len, e->stamp_us);
}

static void maybe_wait_for_profile(runtime_t *rt)
{
    if (rt->opt.wait_at < 0 || rt->scans < (uint64_t)rt->opt.wait_at) {
        return;
    }
    rt->opt.wait_at = -1;
    printf("{\"event\":\"waiting\",\"scan\":%llu}\n", (unsigned long long)rt->scans);
    fflush(stdout);
    uint64_t until = rs_ctl_now_us() + (uint64_t)rt->opt.wait_timeout_ms * 1000u;
    while (!g_stop && !rt->committed && rs_ctl_now_us() < until) {
        serve(rt, 20);
    }
    /* a short grace so the host can read INFO / GET after its COMMIT_R */
    uint64_t grace = rs_ctl_now_us() + (rt->opt.grace_ms > 0 ? (uint64_t)rt->opt.grace_ms * 1000u : 0u);
    while (!g_stop && rs_ctl_now_us() < grace) {
        serve(rt, 20);
    }
}

static int run_sim(runtime_t *rt, const rs_url_t *u)
{
    uint32_t hz = 10;
    uint32_t laps = 1;
    uint32_t pace = 1;
    uint32_t seed = 1;
    if (rs_url_param_u32(u, "hz", 10, &hz) < 0 || rs_url_param_u32(u, "laps", 1, &laps) < 0 ||
        rs_url_param_u32(u, "pace", 1, &pace) < 0 || rs_url_param_u32(u, "seed", 1, &seed) < 0 || hz == 0) {
        fprintf(stderr, "rangeslamd: bad sim:// parameters\n");
        return 1;
    }
    static rs_sim_t sim;
    rs_sim_init(&sim, (double)hz, laps, seed);
    rt->sensor->enc_init(rt->enc, (float)hz);
    rt->has_truth = 1;
    uint64_t t0 = rs_ctl_now_us();
    rs_scan_t scan;
    rs_pose2_t truth;
    while (!g_stop && !scans_done(rt) && rs_sim_next(&sim, &scan, &truth)) {
        rt->truth_prev = rt->truth_cur; /* the parser completes a turn one turn late */
        rt->truth_cur = truth;
        emit_ctx_t e = {rt, scan.stamp_us};
        rs_status_t st = rt->sensor->encode(rt->enc, &scan, on_emit, &e);
        if (st < 0) {
            return die("sensor emulation", st);
        }
        maybe_wait_for_profile(rt);
        uint64_t due = t0 + scan.stamp_us;
        do {
            uint64_t now = rs_ctl_now_us();
            int32_t wait_ms = pace && due > now ? (int32_t)((due - now) / 1000u) : 0;
            serve(rt, wait_ms);
        } while (pace && !g_stop && rs_ctl_now_us() < due);
    }
    return 0;
}

static int run_transport(runtime_t *rt, const char *url)
{
    rs_transport_t t;
    rs_status_t st = rs_transport_open(&t, url);
    if (st < 0) {
        return die(url, st);
    }
    uint8_t buf[4096];
    uint64_t bytes = 0;
    while (!g_stop && !scans_done(rt)) {
        uint64_t stamp = 0;
        rs_status_t n = rs_transport_read(&t, buf, sizeof buf, 5, &stamp);
        if (n == 0) {
            break;
        }
        if (n > 0) {
            bytes += (uint64_t)n;
            feed_bytes(rt, buf, (size_t)n, stamp);
            maybe_wait_for_profile(rt);
        } else if (n != RS_ERR_TIMEOUT) {
            rs_transport_close(&t);
            return die("sensor read", n);
        }
        serve(rt, 0);
    }
    rs_transport_close(&t);
    if (!g_stop && rt->scans == 0) { /* an empty, damaged or foreign stream is an input error, not a run */
        fprintf(stderr, "rangeslamd: %s: the stream ended after %llu bytes without one %s scan (empty, damaged, "
                        "or not a capture of this sensor)\n", url, (unsigned long long)bytes, RS_BOARD_SENSOR_PROTOCOL);
        return 1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    daemon_opts_t o = {RS_BOARD_SENSOR_URL, RS_BOARD_CONTROL_URL, ".", NULL, 0, -1, 30000, 300, -1, 50};
    for (int i = 1; i < argc; ++i) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            fputs(k_usage, stdout);
            return 0;
        }
        if (strcmp(a, "--no-store") == 0) {
            o.no_store = 1;
            continue;
        }
        if (v == NULL) {
            fprintf(stderr, "rangeslamd: %s needs a value\n%s", a, k_usage);
            return 2;
        }
        if (strcmp(a, "--sensor") == 0) o.sensor_url = v;
        else if (strcmp(a, "--control") == 0) o.control_url = v;
        else if (strcmp(a, "--state-dir") == 0) o.state_dir = v;
        else if (strcmp(a, "--map-out") == 0) o.map_out = v;
        else if (strcmp(a, "--wait-profile-at") == 0 || strcmp(a, "--wait-timeout-ms") == 0 ||
                 strcmp(a, "--grace-ms") == 0 || strcmp(a, "--max-scans") == 0 ||
                 strcmp(a, "--status-every") == 0) {
            char *end = NULL;
            long n = strtol(v, &end, 10);
            if (end == v || *end != '\0' || n < 0) {
                fprintf(stderr, "rangeslamd: %s expects a whole number of 0 or more, got '%s'\n", a, v);
                return 2;
            }
            if (strcmp(a, "--wait-profile-at") == 0) o.wait_at = n;
            else if (strcmp(a, "--wait-timeout-ms") == 0) o.wait_timeout_ms = n;
            else if (strcmp(a, "--grace-ms") == 0) o.grace_ms = n;
            else if (strcmp(a, "--max-scans") == 0) o.max_scans = n;
            else o.status_every = n;
        } else {
            fprintf(stderr, "rangeslamd: unknown option %s\n%s", a, k_usage);
            return 2;
        }
        ++i;
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);

    static rs_device_config_t dc;
    rs_status_t st = board_default(&dc.board_default);
    if (st < 0) {
        return die("board default profile", st);
    }
    dc.sensor_id = RS_BOARD_SENSOR_ID;
    dc.arena_bytes = RS_BOARD_ARENA_BYTES;
    dc.arena = malloc(dc.arena_bytes);
    if (dc.arena == NULL) {
        return die("arena", RS_ERR_NO_MEMORY);
    }
    static rs_blockdev_file_t flash;
    if (!o.no_store) {
        char path[512];
        const char *store = RS_BOARD_STORE_URL;
        const char *file = strncmp(store, "file://", 7) == 0 ? store + 7 : "profile_slots.bin";
        if (file[0] == '/') {
            snprintf(path, sizeof path, "%s", file);
        } else {
            snprintf(path, sizeof path, "%s/%s", o.state_dir, file);
        }
        /* A and B slots, then the profile-signing key (rs_device.h). */
        st = rs_blockdev_file_open(&flash, path, RS_BOARD_STORE_BLOCK_BYTES, 3);
        if (st < 0) {
            fprintf(stderr, "rangeslamd: profile slots %s: %s\n", path, rs_strerror(st));
            return 1;
        }
        dc.flash = &flash.dev;
    }
    static rs_device_t dev;
    st = rs_device_init(&dev, &dc);
    if (st < 0) {
        return die("device init", st);
    }
    static runtime_t rt;
    rt.dev = &dev;
    rt.opt = o;
    rt.sensor = rs_sensor_find(RS_BOARD_SENSOR_PROTOCOL);
    if (rt.sensor == NULL) {
        return die("sensor protocol " RS_BOARD_SENSOR_PROTOCOL, RS_ERR_NOT_FOUND);
    }
    rt.parser = calloc(1, rt.sensor->state_bytes);
    rt.enc = calloc(1, rt.sensor->enc_state_bytes > 0 ? rt.sensor->enc_state_bytes : 1);
    if (rt.parser == NULL || rt.enc == NULL) {
        return die("parser", RS_ERR_NO_MEMORY);
    }
    rt.sensor->init(rt.parser);
    st = rs_ctl_open(&rt.ctl, o.control_url);
    if (st < 0) {
        fprintf(stderr, "rangeslamd: control port %s: %s\n", o.control_url, rs_strerror(st));
        return 1;
    }
    rs_device_status_t ds;
    rs_device_get_status(&dev, &ds);
    printf("{\"event\":\"start\",\"board\":\"%s\",\"sensor_id\":%u,\"running_seq\":%u,\"source\":%u,"
           "\"arena_bytes\":%zu,\"arena_used\":%llu,\"stored_rejected\":%u}\n",
           RS_BOARD_NAME, dc.sensor_id, ds.running_seq, ds.source, dc.arena_bytes,
           (unsigned long long)ds.slam.arena_used_bytes, dev.stored_profile_rejected);
    printf("{\"event\":\"control\",\"url\":\"%s\",\"pty\":\"%s\"}\n", o.control_url, rt.ctl.pty_path);
    fflush(stdout);

    rs_url_t u;
    int rc;
    if (rs_url_parse(o.sensor_url, &u) == RS_OK && strcmp(u.scheme, "sim") == 0) {
        rc = run_sim(&rt, &u);
    } else {
        rc = run_transport(&rt, o.sensor_url);
    }
    if (dev.pending) { /* committed after the last scan: report it ran nowhere */
        fprintf(stderr, "rangeslamd: profile %u committed after the last scan\n", dev.pending_seq);
    }
    (void)rs_slam_finish(dev.slam);
    write_map(&dev, o.map_out);
    printf("{\"event\":\"done\",\"scans\":%llu,\"generation\":%u,\"active_seq\":%u,\"link_requests\":%llu,"
           "\"link_nacks\":%llu,\"bad_frames\":%llu}\n",
           (unsigned long long)rt.scans, dev.generation, dev.active_seq,
           (unsigned long long)dev.link.stats.requests, (unsigned long long)dev.link.stats.nacks,
           (unsigned long long)(rt.ctl.deframer.stats.frames_bad_crc + rt.ctl.deframer.stats.frames_bad_cobs));
    fflush(stdout);
    rs_ctl_close(&rt.ctl);
    if (!o.no_store) {
        rs_blockdev_file_close(&flash);
    }
    return rc;
}

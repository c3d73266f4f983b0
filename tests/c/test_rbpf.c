/* RBPF front-end through the internal contract: tracking on a synthetic loop with drifting
 * odometry, the improved proposal's spread, selective resampling, seeded determinism, no heap after
 * init, arena/time/capacity refusals, anchoring of motion-filtered scans, odometry errors beyond the
 * hill climbing's reach, stale odometry samples. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "fe_world.h"
#include "internal/rbpf.h"

/* Heap calls are counted while g_counting is set (linked with --wrap=malloc,...). */
static uint32_t g_counting, g_heap_calls;
void *__real_malloc(size_t size);
void *__real_calloc(size_t n, size_t size);
void *__real_realloc(void *p, size_t size);
void __real_free(void *p);
void *__wrap_malloc(size_t size) { g_heap_calls += g_counting; return __real_malloc(size); }
void *__wrap_calloc(size_t n, size_t size) { g_heap_calls += g_counting; return __real_calloc(n, size); }
void *__wrap_realloc(void *p, size_t size) { g_heap_calls += g_counting; return __real_realloc(p, size); }
void __wrap_free(void *p) { g_heap_calls += g_counting && p != NULL; __real_free(p); }

#define LOOP_FRAMES 216u /* one loop (about 21.6 m) at 10 cm per scan */
static fe_frame_t g_frames[LOOP_FRAMES];

typedef struct rbpf_run {
    void *buf;
    rs_arena_t arena;
    rs_rbpf_t *f;
} rbpf_run_t;

static rs_config_t test_config(uint32_t particles, uint32_t seed)
{
    rs_config_t cfg;
    rs_config_default(&cfg);
    cfg.algorithm = RS_ALGORITHM_RBPF;
    cfg.seed = seed;
    cfg.rbpf.particles = particles;
    cfg.rbpf.map_size_cells = 400; /* 20 m at 5 cm: the 14 x 10 m room around the start */
    cfg.rbpf.map_pool = (float)(particles > 2u ? particles : 2u); /* never short: as dense grids */
    cfg.rbpf.linear_update_m = 0.5f;
    cfg.max_beams = FE_BEAMS;
    cfg.max_nodes = 512;
    return cfg;
}

static void run_open(rbpf_run_t *r, const rs_config_t *cfg)
{
    size_t need = rs_rbpf_mem_required(cfg);
    assert_true(need > 0);
    r->buf = aligned_alloc(RS_ARENA_ALIGN, (need + RS_ARENA_ALIGN - 1) / RS_ARENA_ALIGN * RS_ARENA_ALIGN);
    assert_non_null(r->buf);
    rs_arena_init(&r->arena, r->buf, need);
    assert_int_equal(rs_rbpf_init(&r->f, cfg, &r->arena), RS_OK);
    assert_int_equal(r->arena.used, need);
}

static void run_close(rbpf_run_t *r) { free(r->buf); }

/* Adds frame k; returns 1 when it became a node, 0 when it was motion-filtered. */
static rs_status_t add_frame(rbpf_run_t *r, uint32_t k, uint32_t with_odom, rs_scan_result_t *res)
{
    rs_frontend_input_t in = fe_input(&g_frames[k], with_odom);
    rs_status_t st = rs_rbpf_add(r->f, &in, res);
    assert_true(st == 0 || st == 1);
    return st;
}

/* Feeds frames [from, to); returns the number inserted as nodes. */
static uint32_t feed(rbpf_run_t *r, uint32_t from, uint32_t to, uint32_t with_odom)
{
    uint32_t nodes = 0;
    for (uint32_t k = from; k < to; ++k) {
        rs_scan_result_t res;
        nodes += (uint32_t)add_frame(r, k, with_odom, &res);
        /* Every scan is anchored: node pose (best particle) composed with pose_in_node. */
        rs_pose2_t node;
        assert_int_equal(rs_rbpf_node(r->f, res.node_index, NULL, &node), RS_OK);
        rs_pose2_t back = rs_pose_compose(node, res.pose_in_node);
        assert_true(fabs(back.x_m - res.pose.x_m) < 1e-9 && fabs(back.y_m - res.pose.y_m) < 1e-9);
    }
    return nodes;
}

static void node_errors(const rbpf_run_t *r, double *max_pos, double *mean_pos)
{
    uint32_t n = rs_rbpf_num_nodes(r->f);
    double sum = 0.0;
    *max_pos = 0.0;
    for (uint32_t i = 0; i < n; ++i) {
        uint64_t stamp;
        rs_pose2_t p;
        assert_int_equal(rs_rbpf_node(r->f, i, &stamp, &p), RS_OK);
        const rs_pose2_t t = g_frames[stamp / 100000u].truth;
        double e = hypot(p.x_m - t.x_m, p.y_m - t.y_m);
        sum += e;
        if (e > *max_pos) *max_pos = e;
    }
    *mean_pos = sum / n;
}

static void test_rbpf_tracks_loop_with_drifting_odometry(void **state)
{
    (void)state;
    fe_make_run(g_frames, LOOP_FRAMES, 0.1, 1, 0.03);
    assert_true(fe_odom_max_error(g_frames, LOOP_FRAMES) > 1.0);
    rs_config_t cfg = test_config(15, 1);
    rbpf_run_t r;
    run_open(&r, &cfg);
    uint32_t nodes = feed(&r, 0, LOOP_FRAMES, 1);
    /* About 21.6 m of travel at one update per 0.5 m (or per 0.5 rad of turn). */
    assert_true(nodes >= 38 && nodes <= 48);
    assert_int_equal(rs_rbpf_num_nodes(r.f), nodes);
    double max_pos, mean_pos;
    node_errors(&r, &max_pos, &mean_pos);
    /* Odometry is off by over a metre. The symmetric match kernel (rbpf.c, evaluate) pins these
     * thin walls less sharply than gmapping's front-surface test did: over seeds 1-10 the worst
     * node is 8-15 cm off and the mean 4-7 cm (with that test: 4-9 and 2-4 cm). */
    assert_true(max_pos < 0.15);
    assert_true(mean_pos < 0.075);
    rs_slam_stats_t st;
    memset(&st, 0, sizeof st);
    rs_rbpf_fill_stats(r.f, &st);
    assert_int_equal(st.nodes, nodes);
    assert_true(rs_rbpf_neff(r.f) >= 1.0 && rs_rbpf_neff(r.f) <= 15.0);
    run_close(&r);
}

/* Two parallel walls 2 m apart, 8 m long, seen from (x, 0) out to +-range_m along the corridor. */
static uint32_t corridor_scan(rs_point2f_t *pts, double range_m)
{
    uint32_t n = 0;
    for (double x = -range_m; x <= range_m + 1e-9; x += 0.05) {
        pts[n++] = (rs_point2f_t){(float)x, 1.025f};
        pts[n++] = (rs_point2f_t){(float)x, -0.975f};
    }
    return n;
}

/* The improved proposal: in a corridor the scan pins y and yaw, not x, so after an update the
 * particles spread along the corridor as the motion prior does and stay tight across it. */
static void test_rbpf_proposal_spreads_along_a_corridor_only(void **state)
{
    (void)state;
    enum { N = 400 };
    rs_config_t cfg = test_config(N, 9);
    cfg.rbpf.map_size_cells = 256;
    cfg.rbpf.linear_update_m = 0.5f;
    cfg.rbpf.map_pool = N; /* after the draw every particle writes its own corridor */
    cfg.max_nodes = 16;
    rbpf_run_t r;
    run_open(&r, &cfg);
    static rs_point2f_t pts[FE_BEAMS];
    const uint32_t first = corridor_scan(pts, 4.0);
    rs_frontend_input_t in = {0, pts, first, {0.0, 0.0, 0.0}, 1};
    rs_scan_result_t res;
    assert_int_equal(rs_rbpf_add(r.f, &in, &res), 1);
    /* 1 m ahead by the odometry; the robot sees the same walls, shorter: x is ambiguous. */
    in.stamp_us = 1000;
    in.odom.x_m = 1.0;
    in.num_points = corridor_scan(pts, 3.0);
    assert_int_equal(rs_rbpf_add(r.f, &in, &res), 1);
    double sx = 0, sy = 0, st = 0, sxx = 0, syy = 0, stt = 0;
    for (uint32_t i = 0; i < N; ++i) {
        rs_pose2_t p;
        assert_int_equal(rs_rbpf_particle_pose(r.f, i, &p), RS_OK);
        sx += p.x_m; sy += p.y_m; st += p.yaw_rad;
        sxx += p.x_m * p.x_m; syy += p.y_m * p.y_m; stt += p.yaw_rad * p.yaw_rad;
    }
    double mx = sx / N, my = sy / N, mt = st / N;
    double dx = sqrt(sxx / N - mx * mx), dy = sqrt(syy / N - my * my), dt = sqrt(stt / N - mt * mt);
    assert_true(fabs(mx - 1.0) < 0.03 && fabs(my) < 0.005 && fabs(mt) < 0.003);
    /* Along: the prior's 5 cm on the proposal's +-5 cm grid; across and in yaw: the walls (the
     * motion prior alone would leave 0.0074 rad in yaw on the proposal's +-0.01 rad grid). */
    assert_true(dx > 0.025 && dx < 0.06);
    assert_true(dy < dx / 4.0);
    assert_true(dt < 0.006);
    assert_int_equal(rs_rbpf_particle_pose(r.f, N, &(rs_pose2_t){0}), RS_ERR_INVALID_ARG);
    run_close(&r);
}

static void test_rbpf_resamples_only_below_threshold(void **state)
{
    (void)state;
    enum { N = 60 };
    fe_make_run(g_frames, N, 0.1, 2, 0.03);
    rs_config_t cfg = test_config(8, 3);
    cfg.rbpf.resample_threshold = 0.0f;
    rbpf_run_t r;
    run_open(&r, &cfg);
    uint32_t nodes = feed(&r, 0, N, 1);
    assert_true(nodes > 8);
    assert_int_equal(rs_rbpf_resamples(r.f), 0);
    run_close(&r);

    /* Neff < N after every update with distinct weights: all but the first, whose particles are
     * still one (same pose, same map: equal weights). */
    cfg.rbpf.resample_threshold = 1.0f;
    run_open(&r, &cfg);
    assert_int_equal(feed(&r, 0, N, 1), nodes);
    assert_int_equal(rs_rbpf_resamples(r.f), nodes - 2u);
    run_close(&r);
}

static void collect_nodes(const rbpf_run_t *r, rs_pose2_t *out, uint32_t n)
{
    assert_int_equal(rs_rbpf_num_nodes(r->f), n);
    for (uint32_t i = 0; i < n; ++i) {
        assert_int_equal(rs_rbpf_node(r->f, i, NULL, &out[i]), RS_OK);
    }
}

static void test_rbpf_seed_decides_poses(void **state)
{
    (void)state;
    enum { N = 80 };
    fe_make_run(g_frames, N, 0.1, 3, 0.03);
    static rs_pose2_t a[N], b[N], c[N];
    uint32_t nodes = 0;
    const uint32_t seeds[3] = {11, 11, 12};
    rs_pose2_t *outs[3] = {a, b, c};
    for (int pass = 0; pass < 3; ++pass) {
        rs_config_t cfg = test_config(8, seeds[pass]);
        rbpf_run_t r;
        run_open(&r, &cfg);
        uint32_t got = feed(&r, 0, N, 1);
        if (pass == 0) nodes = got;
        assert_int_equal(got, nodes);
        collect_nodes(&r, outs[pass], nodes);
        run_close(&r);
    }
    assert_memory_equal(a, b, sizeof(rs_pose2_t) * nodes);
    assert_memory_not_equal(a, c, sizeof(rs_pose2_t) * nodes);
}

static void test_rbpf_does_not_allocate_after_init(void **state)
{
    (void)state;
    enum { N = 60 };
    fe_make_run(g_frames, N, 0.1, 4, 0.03);
    rs_config_t cfg = test_config(8, 5);
    cfg.rbpf.resample_threshold = 1.0f; /* exercise the copies too */
    rbpf_run_t r;
    run_open(&r, &cfg);
    rs_map_raster_t ras;
    memset(&ras, 0, sizeof ras);
    g_heap_calls = 0;
    g_counting = 1;
    uint32_t ok = 0;
    for (uint32_t k = 0; k < N; ++k) {
        rs_frontend_input_t in = fe_input(&g_frames[k], 1);
        rs_scan_result_t res;
        rs_status_t st = rs_rbpf_add(r.f, &in, &res);
        ok += st == 0 || st == 1;
    }
    ok += rs_rbpf_finish(r.f) == RS_OK;
    ok += rs_rbpf_map_bounds(r.f, 0.05f, 2, &ras) == RS_OK;
    g_counting = 0;
    assert_int_equal(ok, N + 2);
    assert_int_equal(g_heap_calls, 0);
    assert_true(rs_rbpf_resamples(r.f) > 0);
    run_close(&r);
}

static void test_rbpf_memory_grows_per_particle_and_refuses_short_arena(void **state)
{
    (void)state;
    rs_config_t cfg = test_config(10, 1);
    size_t ten = rs_rbpf_mem_required(&cfg);
    cfg.rbpf.particles = 20;
    size_t twenty = rs_rbpf_mem_required(&cfg);
    /* Per particle: the tile table of a 400 x 400 map (13 x 13 tiles of 32 x 32 cells) and 512
     * node poses, plus its share of the small per-particle arrays (weights, counts, the particle
     * record), each 16-byte aligned. The maps' cells are in the shared pool. */
    size_t per_particle = 13u * 13u * sizeof(uint32_t) + 512u * sizeof(rs_pose2_t);
    assert_true(twenty - ten >= 10u * per_particle);
    assert_true(twenty - ten <= 10u * (per_particle + 32u + 128u) + 48u);
    /* The pool grows with rbpf.map_pool alone: one more full map is 169 tiles of 1 KiB plus a
     * reference count and a free-list entry each. */
    const float pool = cfg.rbpf.map_pool;
    cfg.rbpf.map_pool = pool + 1.0f;
    size_t more_pool = rs_rbpf_mem_required(&cfg);
    assert_true(more_pool - twenty + 16u >= 169u * (1024u + 8u)); /* the arrays' alignment */
    assert_true(more_pool - twenty <= 169u * (1024u + 8u) + 3u * 16u);
    cfg.rbpf.map_pool = 1.5f; /* below two full maps the best particle's insert is not assured */
    assert_int_equal(rs_rbpf_mem_required(&cfg), 0);
    cfg.rbpf.map_pool = pool;

    void *buf = aligned_alloc(RS_ARENA_ALIGN, (twenty + RS_ARENA_ALIGN) / RS_ARENA_ALIGN * RS_ARENA_ALIGN);
    rs_arena_t a;
    rs_rbpf_t *f = (rs_rbpf_t *)buf;
    rs_arena_init(&a, buf, twenty - 1);
    assert_int_equal(rs_rbpf_init(&f, &cfg, &a), RS_ERR_NO_MEMORY);
    assert_null(f);
    assert_int_equal(a.used, 0);
    rs_arena_init(&a, buf, twenty);
    assert_int_equal(rs_rbpf_init(&f, &cfg, &a), RS_OK);
    assert_int_equal(a.used, twenty);
    cfg.rbpf.particles = 0;
    assert_int_equal(rs_rbpf_mem_required(&cfg), 0);
    free(buf);
}

/* Copy-on-write map tiles: with as many tiles as dense grids would take the particles use
 * less than half and never run short; at the smallest pool
 * (two full maps) the weakest are replaced by copies of the best, deterministically, and the
 * filter still tracks the loop. */
static void test_rbpf_shares_map_tiles_and_degrades_on_a_small_pool(void **state)
{
    (void)state;
    fe_make_run(g_frames, LOOP_FRAMES, 0.1, 1, 0.03);
    rs_config_t cfg = test_config(15, 1); /* a pool of 15 full maps: what dense grids would take */
    rbpf_run_t r;
    run_open(&r, &cfg);
    feed(&r, 0, LOOP_FRAMES, 1);
    uint32_t capacity, peak, collapsed;
    rs_rbpf_pool_counts(r.f, &capacity, &peak, &collapsed);
    assert_int_equal(capacity, (uint32_t)(15u * 169u));
    assert_int_equal(collapsed, 0);
    /* 15 particles in less than half the 15 full maps dense grids would take (measured: 5.6;
     * 360-degree scans of a small room, so every update writes most of each particle's map). */
    assert_true(peak > 169u && peak < 7u * 169u);
    run_close(&r);

    static rs_pose2_t a[LOOP_FRAMES], b[LOOP_FRAMES];
    rs_pose2_t *outs[2] = {a, b};
    uint32_t nodes[2];
    cfg.rbpf.map_pool = 2.0f;
    for (int pass = 0; pass < 2; ++pass) {
        run_open(&r, &cfg);
        nodes[pass] = feed(&r, 0, LOOP_FRAMES, 1);
        rs_rbpf_pool_counts(r.f, &capacity, &peak, &collapsed);
        assert_int_equal(capacity, 2u * 169u);
        assert_true(collapsed > 0u);
        assert_true(peak <= capacity);
        collect_nodes(&r, outs[pass], nodes[pass]);
        if (pass == 0) {
            double max_pos, mean_pos;
            node_errors(&r, &max_pos, &mean_pos);
            assert_true(max_pos < 0.3);
        }
        rs_slam_stats_t st;
        memset(&st, 0, sizeof st);
        rs_rbpf_fill_stats(r.f, &st);
        assert_int_equal(st.particles_collapsed, collapsed);
        assert_int_equal(st.map_tiles, capacity);
        run_close(&r);
    }
    assert_int_equal(nodes[0], nodes[1]);
    assert_memory_equal(a, b, sizeof(rs_pose2_t) * nodes[0]);
}

/* Leading nodes every particle's history shares, recounted from the histories themselves. */
static uint32_t recount_shared_nodes(const rbpf_run_t *r, uint32_t particles)
{
    const uint32_t n = rs_rbpf_num_nodes(r->f);
    for (uint32_t k = 0; k < n; ++k) {
        rs_pose2_t a;
        assert_int_equal(rs_rbpf_particle_node(r->f, 0, k, &a), RS_OK);
        for (uint32_t i = 1; i < particles; ++i) {
            rs_pose2_t b;
            assert_int_equal(rs_rbpf_particle_node(r->f, i, k, &b), RS_OK);
            if (memcmp(&a, &b, sizeof a) != 0) return k;
        }
    }
    return n;
}

/* The shared-history count equals a recount after every scan. Never resampling, the particles
 * share only the start; resampling at every update on sharp weights, few parents survive each
 * time, so most of the run soon descends from one particle, though never its last nodes (each
 * update's draws differ). */
static void test_rbpf_counts_the_history_all_particles_share(void **state)
{
    (void)state;
    fe_make_run(g_frames, LOOP_FRAMES, 0.1, 1, 0.03);
    const float thresholds[2] = {0.0f, 1.0f};
    uint32_t shared_end[2], nodes_end[2];
    for (int pass = 0; pass < 2; ++pass) {
        rs_config_t cfg = test_config(8, 1);
        cfg.rbpf.resample_threshold = thresholds[pass];
        cfg.rbpf.ogain = pass == 1 ? 0.01f : cfg.rbpf.ogain; /* sharp weights: few parents survive */
        rbpf_run_t r;
        run_open(&r, &cfg);
        uint32_t last = 0;
        for (uint32_t k = 0; k < LOOP_FRAMES; ++k) {
            rs_scan_result_t res;
            add_frame(&r, k, 1, &res);
            rs_slam_stats_t st;
            memset(&st, 0, sizeof st);
            rs_rbpf_fill_stats(r.f, &st);
            assert_int_equal(st.shared_history_nodes, recount_shared_nodes(&r, 8));
            assert_true(st.shared_history_nodes >= last); /* it never shrinks */
            last = st.shared_history_nodes;
        }
        assert_int_equal(rs_rbpf_resamples(r.f) > 0u, pass == 1);
        shared_end[pass] = last;
        const uint32_t nodes = rs_rbpf_num_nodes(r.f);
        nodes_end[pass] = nodes;
        assert_true(last < nodes);
        rs_pose2_t p;
        assert_int_equal(rs_rbpf_particle_node(r.f, 0, nodes, &p), RS_ERR_INVALID_ARG);
        assert_int_equal(rs_rbpf_particle_node(r.f, 8, 0, &p), RS_ERR_INVALID_ARG);
        run_close(&r);
    }
    assert_int_equal(shared_end[0], 1); /* the start pose */
    assert_true(2u * shared_end[1] > nodes_end[1]); /* measured: 36 of 39 */
}

/* rbpf.trajectory changes what is reported, not the filter: both settings leave the same particle
 * histories. The best setting reports the best particle's history; the mean (the default) a pose
 * inside the particles' spread at every node, their common pose where they share one, and with
 * one particle exactly its history. Scans stay anchored to their nodes (feed checks). */
static void test_rbpf_reports_the_best_or_the_mean_history(void **state)
{
    (void)state;
    fe_make_run(g_frames, LOOP_FRAMES, 0.1, 1, 0.03);
    enum { P = 15 };
    static rs_pose2_t hist[2][P][LOOP_FRAMES];
    double err[2];
    uint32_t nodes = 0;
    for (uint32_t mode = 0; mode < 2u; ++mode) {
        rs_config_t cfg = test_config(P, 1);
        assert_int_equal(cfg.rbpf.trajectory, RS_RBPF_TRAJECTORY_MEAN); /* the default */
        cfg.rbpf.trajectory = mode;
        rbpf_run_t r;
        run_open(&r, &cfg);
        feed(&r, 0, LOOP_FRAMES, 1);
        nodes = rs_rbpf_num_nodes(r.f);
        for (uint32_t i = 0; i < P; ++i) {
            for (uint32_t k = 0; k < nodes; ++k) {
                assert_int_equal(rs_rbpf_particle_node(r.f, i, k, &hist[mode][i][k]), RS_OK);
            }
        }
        rs_slam_stats_t st;
        memset(&st, 0, sizeof st);
        rs_rbpf_fill_stats(r.f, &st);
        for (uint32_t k = 0; k < nodes; ++k) {
            rs_pose2_t node;
            assert_int_equal(rs_rbpf_node(r.f, k, NULL, &node), RS_OK);
            if (mode == RS_RBPF_TRAJECTORY_BEST) {
                assert_memory_equal(&node, &hist[mode][rs_rbpf_best(r.f)][k], sizeof node);
                continue;
            }
            double lo_x = INFINITY, hi_x = -INFINITY, lo_y = INFINITY, hi_y = -INFINITY, yaw_off = 0.0;
            for (uint32_t i = 0; i < P; ++i) {
                const rs_pose2_t q = hist[mode][i][k];
                lo_x = fmin(lo_x, q.x_m);
                hi_x = fmax(hi_x, q.x_m);
                lo_y = fmin(lo_y, q.y_m);
                hi_y = fmax(hi_y, q.y_m);
                yaw_off = fmax(yaw_off, fabs(rs_wrap_angle(q.yaw_rad - node.yaw_rad)));
            }
            assert_true(node.x_m >= lo_x - 1e-9 && node.x_m <= hi_x + 1e-9);
            assert_true(node.y_m >= lo_y - 1e-9 && node.y_m <= hi_y + 1e-9);
            assert_true(yaw_off < 0.05); /* the particles agree in yaw to a few degrees here */
            if (k < st.shared_history_nodes) {
                const rs_pose2_t q = hist[mode][0][k];
                assert_true(fabs(node.x_m - q.x_m) < 1e-9 && fabs(node.y_m - q.y_m) < 1e-9 &&
                            fabs(rs_wrap_angle(node.yaw_rad - q.yaw_rad)) < 1e-9);
            }
        }
        double mean_pos;
        node_errors(&r, &err[mode], &mean_pos);
        run_close(&r);
    }
    assert_memory_equal(hist[0], hist[1], sizeof hist[0]);
    assert_true(err[RS_RBPF_TRAJECTORY_MEAN] < 0.3 && err[RS_RBPF_TRAJECTORY_BEST] < 0.3);

    rs_config_t one = test_config(1, 1);
    rbpf_run_t r;
    run_open(&r, &one);
    feed(&r, 0, 60, 1);
    for (uint32_t k = 0; k < rs_rbpf_num_nodes(r.f); ++k) {
        rs_pose2_t node, q;
        assert_int_equal(rs_rbpf_node(r.f, k, NULL, &node), RS_OK);
        assert_int_equal(rs_rbpf_particle_node(r.f, 0, k, &q), RS_OK);
        assert_true(fabs(node.x_m - q.x_m) < 1e-12 && fabs(node.y_m - q.y_m) < 1e-12 &&
                    fabs(rs_wrap_angle(node.yaw_rad - q.yaw_rad)) < 1e-12);
    }
    run_close(&r);
}

static void test_rbpf_refuses_time_going_backwards_and_keeps_state(void **state)
{
    (void)state;
    enum { N = 50 };
    fe_make_run(g_frames, N, 0.1, 5, 0.03);
    rs_config_t cfg = test_config(8, 7);
    static rs_pose2_t ref[N], got[N];
    rbpf_run_t r;
    run_open(&r, &cfg);
    uint32_t nodes = feed(&r, 0, N, 1);
    collect_nodes(&r, ref, nodes);
    run_close(&r);

    run_open(&r, &cfg);
    feed(&r, 0, 23, 1);
    uint32_t before = rs_rbpf_num_nodes(r.f);
    rs_frontend_input_t bad = fe_input(&g_frames[30], 1);
    bad.stamp_us = g_frames[22].stamp_us - 1;
    rs_scan_result_t res;
    assert_int_equal(rs_rbpf_add(r.f, &bad, &res), RS_ERR_TIME);
    rs_frontend_input_t empty = fe_input(&g_frames[23], 1);
    empty.num_points = 0;
    assert_int_equal(rs_rbpf_add(r.f, &empty, &res), RS_ERR_BAD_INPUT);
    assert_int_equal(rs_rbpf_num_nodes(r.f), before);
    feed(&r, 23, N, 1);
    collect_nodes(&r, got, nodes);
    assert_memory_equal(ref, got, sizeof(rs_pose2_t) * nodes);
    run_close(&r);
}

static void test_rbpf_refuses_updates_when_node_pool_full(void **state)
{
    (void)state;
    fe_make_run(g_frames, 20, 0.1, 6, 0.03);
    rs_config_t cfg = test_config(4, 1);
    cfg.max_nodes = 16;
    rbpf_run_t r;
    run_open(&r, &cfg);
    /* Without odometry every scan is a filter update. */
    assert_int_equal(feed(&r, 0, 16, 0), 16);
    rs_frontend_input_t in = fe_input(&g_frames[16], 0);
    rs_scan_result_t res;
    assert_int_equal(rs_rbpf_add(r.f, &in, &res), RS_ERR_CAPACITY);
    assert_int_equal(rs_rbpf_num_nodes(r.f), 16);
    run_close(&r);
}

/* Scans 0.8 m apart whose odometry steps are off by 0.6 m and 40 degrees every sixth scan (a
 * mis-paired odometry sample): far beyond the hill climbing's basin, within the wide prior's
 * windows. Every scan's pose stays within the drift of the travel; the jumps go to the wide
 * prior's match. */
static void test_rbpf_pre_search_absorbs_large_odometry_errors(void **state)
{
    (void)state;
    enum { N = 30 };
    fe_make_run(g_frames, N, 0.8, 8, 0.0);
    const rs_pose2_t jump = {0.5, -0.3, 40.0 * RS_PI / 180.0};
    rs_pose2_t odom = g_frames[0].odom, prev = g_frames[0].odom;
    for (uint32_t k = 1; k < N; ++k) {
        rs_pose2_t step = rs_pose_between(prev, g_frames[k].odom);
        prev = g_frames[k].odom;
        odom = rs_pose_compose(odom, k % 6u == 3u ? rs_pose_compose(step, jump) : step);
        g_frames[k].odom = odom;
    }
    assert_true(fe_odom_max_error(g_frames, N) > 2.0);
    rs_config_t cfg = test_config(10, 2);
    rbpf_run_t r;
    run_open(&r, &cfg);
    double worst_m = 0.0, worst_rad = 0.0;
    for (uint32_t k = 0; k < N; ++k) {
        rs_scan_result_t res;
        (void)add_frame(&r, k, 1, &res);
        const rs_pose2_t t = g_frames[k].truth;
        worst_m = fmax(worst_m, hypot(res.pose.x_m - t.x_m, res.pose.y_m - t.y_m));
        worst_rad = fmax(worst_rad, fabs(rs_wrap_angle(res.pose.yaw_rad - t.yaw_rad)));
    }
    /* The worst is the drift of 24 m of travel (12 cm at the end), not a jump. */
    assert_true(worst_m < 0.15);
    assert_true(worst_rad < 0.03);
    uint32_t searches, matched, splits;
    rs_rbpf_search_counts(r.f, &searches, &matched, &splits);
    assert_int_equal(searches, N - 1u); /* every scan after the first */
    assert_true(matched >= N - 1u - 5u); /* all but the five jumps under the odometry's prior */
    assert_true(splits >= 5u);
    run_close(&r);
}

/* Every fifth scan's odometry is stale (a repeat of the previous sample) while the robot moved
 * 0.3 m: the odometry's prior holds the match near the prediction, the wide one finds the truth.
 * The tracked pose of such a motion-filtered scan must follow the wide match (kept on the
 * odometry's match, every one is about 0.3 m off). */
static void test_rbpf_stale_odometry_scan_follows_the_wide_match(void **state)
{
    (void)state;
    enum { N = 40 };
    fe_make_run(g_frames, N, 0.3, 5, 0.0);
    for (uint32_t k = 2; k < N; k += 5u) {
        g_frames[k].odom = g_frames[k - 1u].odom; /* the next scan's odometry catches up */
    }
    rs_config_t cfg = test_config(10, 3);
    rbpf_run_t r;
    run_open(&r, &cfg);
    double worst_stale_m = 0.0;
    uint32_t stale_filtered = 0, stale_close = 0;
    for (uint32_t k = 0; k < N; ++k) {
        rs_scan_result_t res;
        rs_status_t st = add_frame(&r, k, 1, &res);
        if (k % 5u == 2u && st == 0) {
            const rs_pose2_t t = g_frames[k].truth;
            const double e = hypot(res.pose.x_m - t.x_m, res.pose.y_m - t.y_m);
            worst_stale_m = fmax(worst_stale_m, e);
            stale_filtered++;
            stale_close += e < 0.08;
        }
    }
    assert_true(stale_filtered >= 5u);
    assert_true(2u * stale_close >= stale_filtered); /* the map of the first scans is thin */
    assert_true(worst_stale_m < 0.35);
    uint32_t splits;
    rs_rbpf_search_counts(r.f, NULL, NULL, &splits);
    assert_true(splits >= stale_close);
    run_close(&r);
}

/* The map-health verdict from the RBPF's own evidence (rs_slam_get_stats): a clean run is ok, with
 * every update counted and no collapse; slipping odometry (the pre-search corrects it, so the tracked
 * pose and the odometry disagree) or a mirrored scanner turns it bad; seeded input gives the same stats. */
static rs_health_t rbpf_verdict(const rs_config_t *cfg, rs_slam_stats_t *st)
{
    memset(st, 0, sizeof *st);
    void *buf = fe_slam_run(cfg, g_frames, LOOP_FRAMES, st);
    assert_non_null(buf);
    free(buf);
    assert_true(st->nodes > 20u);
    return (rs_health_t)st->health;
}

static void test_rbpf_health_ok_on_a_clean_run(void **state)
{
    (void)state;
    fe_make_run(g_frames, LOOP_FRAMES, 0.1, 1, 0.03);
    rs_config_t cfg = test_config(10, 3);
    rs_slam_stats_t st, again;
    assert_int_equal(rbpf_verdict(&cfg, &st), RS_HEALTH_OK);
    assert_int_equal(st.health_flags, 0);
    assert_int_equal(st.filter_updates, st.nodes - 1u);
    assert_int_equal(st.scored_nodes, st.filter_updates);
    assert_int_equal(st.neff_collapses, 0);
    assert_true(st.odom_steps >= 20u);
    assert_int_equal(rbpf_verdict(&cfg, &again), RS_HEALTH_OK);
    assert_memory_equal(&st, &again, sizeof st);
    /* The collapse rule is wired: at a threshold of every particle, each update collapses. */
    cfg.health.neff_collapse = 1.0f;
    assert_int_equal(rbpf_verdict(&cfg, &again), RS_HEALTH_BROKEN);
    assert_int_equal(again.health_flags, RS_HEALTH_PARTICLES);
}

static void test_rbpf_health_flags_slipping_odometry(void **state)
{
    (void)state;
    fe_make_run(g_frames, LOOP_FRAMES, 0.1, 1, 0.03);
    const rs_pose2_t slip = {0.25, 0.15, 0.1}; /* chi^2 28 in the default odometry weights */
    fe_add_odom_slips(g_frames, LOOP_FRAMES, 5u, slip);
    rs_config_t cfg = test_config(10, 3);
    rs_slam_stats_t st;
    assert_int_not_equal(rbpf_verdict(&cfg, &st), RS_HEALTH_OK);
    assert_true(st.health_flags & RS_HEALTH_ODOMETRY);
}

static void test_rbpf_health_flags_a_mirrored_scanner(void **state)
{
    (void)state;
    fe_make_run(g_frames, LOOP_FRAMES, 0.1, 1, 0.03);
    fe_mirror_scans(g_frames, LOOP_FRAMES, LOOP_FRAMES / 3u);
    rs_config_t cfg = test_config(10, 3);
    rs_slam_stats_t st;
    assert_int_not_equal(rbpf_verdict(&cfg, &st), RS_HEALTH_OK);
    assert_true(st.health_flags & (RS_HEALTH_LOW_SCORE | RS_HEALTH_ODOMETRY));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rbpf_tracks_loop_with_drifting_odometry),
        cmocka_unit_test(test_rbpf_proposal_spreads_along_a_corridor_only),
        cmocka_unit_test(test_rbpf_resamples_only_below_threshold),
        cmocka_unit_test(test_rbpf_seed_decides_poses),
        cmocka_unit_test(test_rbpf_does_not_allocate_after_init),
        cmocka_unit_test(test_rbpf_memory_grows_per_particle_and_refuses_short_arena),
        cmocka_unit_test(test_rbpf_shares_map_tiles_and_degrades_on_a_small_pool),
        cmocka_unit_test(test_rbpf_counts_the_history_all_particles_share),
        cmocka_unit_test(test_rbpf_reports_the_best_or_the_mean_history),
        cmocka_unit_test(test_rbpf_refuses_time_going_backwards_and_keeps_state),
        cmocka_unit_test(test_rbpf_refuses_updates_when_node_pool_full),
        cmocka_unit_test(test_rbpf_pre_search_absorbs_large_odometry_errors),
        cmocka_unit_test(test_rbpf_stale_odometry_scan_follows_the_wide_match),
        cmocka_unit_test(test_rbpf_health_ok_on_a_clean_run),
        cmocka_unit_test(test_rbpf_health_flags_slipping_odometry),
        cmocka_unit_test(test_rbpf_health_flags_a_mirrored_scanner),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

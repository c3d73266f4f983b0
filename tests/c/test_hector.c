/* Hector front-end through the internal contract: tracking on a synthetic loop with drifting
 * odometry, determinism, no heap after init, arena/time/capacity refusals, map update rule. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "fe_world.h"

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

#define LOOP_FRAMES 430u /* one loop (about 21.6 m) at 5 cm per scan */
static fe_frame_t g_frames[LOOP_FRAMES];
static rs_pose2_t g_poses[LOOP_FRAMES];

typedef struct hector_run {
    void *buf;
    rs_arena_t arena;
    rs_hector_t *h;
} hector_run_t;

static rs_config_t test_config(void)
{
    rs_config_t cfg;
    rs_config_default(&cfg);
    cfg.algorithm = RS_ALGORITHM_HECTOR;
    cfg.hector.map_size_cells = 1024; /* 25.6 m at 2.5 cm: the 14 x 10 m room around the start */
    cfg.max_beams = FE_BEAMS;
    cfg.max_nodes = 1024;
    return cfg;
}

static void run_open(hector_run_t *r, const rs_config_t *cfg)
{
    size_t need = rs_hector_mem_required(cfg);
    assert_true(need > 0);
    r->buf = aligned_alloc(RS_ARENA_ALIGN, (need + RS_ARENA_ALIGN - 1) / RS_ARENA_ALIGN * RS_ARENA_ALIGN);
    assert_non_null(r->buf);
    rs_arena_init(&r->arena, r->buf, need);
    assert_int_equal(rs_hector_init(&r->h, cfg, &r->arena), RS_OK);
    assert_int_equal(r->arena.used, need);
}

static void run_close(hector_run_t *r) { free(r->buf); }

/* Feeds frames [from, to) and stores the returned poses; all must become nodes. */
static void feed(hector_run_t *r, uint32_t from, uint32_t to, uint32_t with_odom)
{
    for (uint32_t k = from; k < to; ++k) {
        rs_frontend_input_t in = fe_input(&g_frames[k], with_odom);
        rs_scan_result_t res;
        assert_int_equal(rs_hector_add(r->h, &in, &res), 1);
        assert_int_equal(res.node_index, k);
        g_poses[k] = res.pose;
    }
}

static void errors(uint32_t n, double *max_pos, double *max_yaw)
{
    *max_pos = *max_yaw = 0.0;
    for (uint32_t k = 0; k < n; ++k) {
        double e = hypot(g_poses[k].x_m - g_frames[k].truth.x_m, g_poses[k].y_m - g_frames[k].truth.y_m);
        double a = fabs(rs_wrap_angle(g_poses[k].yaw_rad - g_frames[k].truth.yaw_rad));
        if (e > *max_pos) *max_pos = e;
        if (a > *max_yaw) *max_yaw = a;
    }
}

static void test_hector_tracks_loop_with_drifting_odometry(void **state)
{
    (void)state;
    fe_make_run(g_frames, LOOP_FRAMES, 0.05, 1, 0.03);
    assert_true(fe_odom_max_error(g_frames, LOOP_FRAMES) > 0.5);
    rs_config_t cfg = test_config();
    hector_run_t r;
    run_open(&r, &cfg);
    feed(&r, 0, LOOP_FRAMES, 1);
    double max_pos, max_yaw;
    errors(LOOP_FRAMES, &max_pos, &max_yaw);
    assert_true(max_pos < 0.04);
    assert_true(max_yaw < 0.02);
    assert_int_equal(rs_hector_num_nodes(r.h), LOOP_FRAMES);
    uint64_t stamp;
    rs_pose2_t node;
    assert_int_equal(rs_hector_node(r.h, 200, &stamp, &node), RS_OK);
    assert_int_equal(stamp, g_frames[200].stamp_us);
    assert_memory_equal(&node, &g_poses[200], sizeof node);
    assert_int_equal(rs_hector_node(r.h, LOOP_FRAMES, &stamp, &node), RS_ERR_INVALID_ARG);
    rs_slam_stats_t st;
    memset(&st, 0, sizeof st);
    rs_hector_fill_stats(r.h, &st);
    assert_int_equal(st.nodes, LOOP_FRAMES);
    assert_int_equal(st.points_outside_submap, 0);
    run_close(&r);
}

static void test_hector_tracks_without_odometry(void **state)
{
    (void)state;
    fe_make_run(g_frames, LOOP_FRAMES, 0.05, 2, 0.03);
    rs_config_t cfg = test_config();
    hector_run_t r;
    run_open(&r, &cfg);
    feed(&r, 0, LOOP_FRAMES, 0);
    /* Without odometry the map frame is the first scan's pose: compare relative to it. */
    double worst = 0.0;
    for (uint32_t k = 0; k < LOOP_FRAMES; ++k) {
        rs_pose2_t t = rs_pose_between(g_frames[0].truth, g_frames[k].truth);
        double e = hypot(g_poses[k].x_m - t.x_m, g_poses[k].y_m - t.y_m);
        if (e > worst) worst = e;
    }
    assert_true(worst < 0.06);
    run_close(&r);
}

static void test_hector_same_input_gives_identical_poses(void **state)
{
    (void)state;
    enum { N = 120 };
    fe_make_run(g_frames, N, 0.05, 3, 0.03);
    rs_config_t cfg = test_config();
    static rs_pose2_t first[N];
    for (int pass = 0; pass < 2; ++pass) {
        hector_run_t r;
        run_open(&r, &cfg);
        feed(&r, 0, N, 1);
        if (pass == 0) {
            memcpy(first, g_poses, sizeof first);
        } else {
            assert_memory_equal(first, g_poses, sizeof first);
        }
        run_close(&r);
    }
}

static void test_hector_does_not_allocate_after_init(void **state)
{
    (void)state;
    enum { N = 100 };
    fe_make_run(g_frames, N, 0.05, 4, 0.03);
    rs_config_t cfg = test_config();
    hector_run_t r;
    run_open(&r, &cfg);
    rs_map_raster_t ras;
    memset(&ras, 0, sizeof ras);
    g_heap_calls = 0;
    g_counting = 1;
    uint32_t ok = 0;
    for (uint32_t k = 0; k < N; ++k) {
        rs_frontend_input_t in = fe_input(&g_frames[k], 1);
        rs_scan_result_t res;
        ok += rs_hector_add(r.h, &in, &res) == 1;
    }
    ok += rs_hector_finish(r.h) == RS_OK;
    ok += rs_hector_map_bounds(r.h, 0.05f, 2, &ras) == RS_OK;
    g_counting = 0;
    assert_int_equal(ok, N + 2);
    assert_int_equal(g_heap_calls, 0);
    run_close(&r);
}

static void test_hector_refuses_arena_one_byte_short(void **state)
{
    (void)state;
    rs_config_t cfg = test_config();
    size_t need = rs_hector_mem_required(&cfg);
    /* Three 2-byte levels of 1024, 512, 256 cells plus bitmap, scan and node arrays. */
    assert_true(need > (1024u * 1024u + 512u * 512u + 256u * 256u) * 2u);
    void *buf = aligned_alloc(RS_ARENA_ALIGN, need + RS_ARENA_ALIGN);
    rs_arena_t a;
    rs_arena_init(&a, buf, need - 1);
    rs_hector_t *h = (rs_hector_t *)buf;
    assert_int_equal(rs_hector_init(&h, &cfg, &a), RS_ERR_NO_MEMORY);
    assert_null(h);
    assert_int_equal(a.used, 0);
    rs_arena_init(&a, buf, need);
    assert_int_equal(rs_hector_init(&h, &cfg, &a), RS_OK);
    assert_non_null(h);
    cfg.hector.levels = 7;
    assert_int_equal(rs_hector_mem_required(&cfg), 0);
    free(buf);
}

static void test_hector_refuses_time_going_backwards_and_keeps_state(void **state)
{
    (void)state;
    enum { N = 40 };
    fe_make_run(g_frames, N, 0.05, 5, 0.03);
    rs_config_t cfg = test_config();
    static rs_pose2_t ref[N];
    hector_run_t r;
    run_open(&r, &cfg);
    feed(&r, 0, N, 1);
    memcpy(ref, g_poses, sizeof ref);
    run_close(&r);

    run_open(&r, &cfg);
    feed(&r, 0, 20, 1);
    rs_frontend_input_t bad = fe_input(&g_frames[25], 1);
    bad.stamp_us = g_frames[19].stamp_us - 1;
    rs_scan_result_t res;
    assert_int_equal(rs_hector_add(r.h, &bad, &res), RS_ERR_TIME);
    assert_int_equal(rs_hector_num_nodes(r.h), 20);
    rs_frontend_input_t empty = fe_input(&g_frames[20], 1);
    empty.num_points = 0;
    assert_int_equal(rs_hector_add(r.h, &empty, &res), RS_ERR_BAD_INPUT);
    feed(&r, 20, N, 1);
    assert_memory_equal(ref, g_poses, sizeof ref);
    run_close(&r);
}

static void test_hector_refuses_scans_when_node_pool_full(void **state)
{
    (void)state;
    fe_make_run(g_frames, 20, 0.05, 6, 0.03);
    rs_config_t cfg = test_config();
    cfg.max_nodes = 16;
    hector_run_t r;
    run_open(&r, &cfg);
    feed(&r, 0, 16, 1);
    rs_frontend_input_t in = fe_input(&g_frames[16], 1);
    rs_scan_result_t res;
    assert_int_equal(rs_hector_add(r.h, &in, &res), RS_ERR_CAPACITY);
    assert_int_equal(rs_hector_num_nodes(r.h), 16);
    run_close(&r);
}

/* The cell of raster r at world (x, y). */
static uint8_t raster_at(const rs_map_raster_t *r, double x, double y)
{
    uint32_t rx = (uint32_t)floor((x - r->origin_x_m) / r->resolution_m);
    uint32_t ry = (uint32_t)floor((y - r->origin_y_m) / r->resolution_m);
    assert_true(rx < r->width && ry < r->height);
    return r->cells[(size_t)(r->height - 1u - ry) * r->width + rx];
}

/* Renders the map and reads the west face of the central box (x = 6, hidden from the start at
 * x = 11 behind the box), free space on the loop, and a point outside the room. */
static void render_probe(hector_run_t *r, uint8_t *hidden_face, uint8_t *loop, uint8_t *outside)
{
    rs_map_raster_t ras;
    memset(&ras, 0, sizeof ras);
    assert_int_equal(rs_hector_map_bounds(r->h, 0.05f, 4, &ras), RS_OK);
    ras.cells = malloc((size_t)ras.width * ras.height);
    ras.scratch = malloc(sizeof(int16_t) * ras.width * ras.height);
    assert_int_equal(rs_hector_render_map(r->h, &ras), RS_OK);
    *hidden_face = raster_at(&ras, 5.99, 5.0);
    *loop = raster_at(&ras, 7.0, 7.8);
    *outside = raster_at(&ras, 14.15, 5.0);
    free(ras.cells);
    free(ras.scratch);
}

static void test_hector_updates_map_only_after_threshold_motion(void **state)
{
    (void)state;
    fe_make_run(g_frames, LOOP_FRAMES, 0.05, 7, 0.0);
    uint8_t face, loop, outside;
    rs_config_t cfg = test_config();
    hector_run_t r;
    run_open(&r, &cfg);
    feed(&r, 0, LOOP_FRAMES / 2, 1);
    render_probe(&r, &face, &loop, &outside);
    assert_int_equal(face, 0);
    assert_int_equal(loop, 254);
    assert_int_equal(outside, 205);
    run_close(&r);

    /* Thresholds beyond the whole run: only the first scan is ever written. */
    cfg.hector.map_update_distance_m = 10.0f;
    cfg.hector.map_update_angle_rad = 6.3f;
    run_open(&r, &cfg);
    feed(&r, 0, 60, 1);
    render_probe(&r, &face, &loop, &outside);
    assert_int_equal(face, 205);
    run_close(&r);
}

/* The map-health verdict from Hector's own evidence (rs_slam_get_stats): a clean run is ok; odometry
 * that slips (the matcher corrects it, so the two disagree; or it cannot, and the scans stop fitting),
 * or a scanner that mirrors its scans, turns it bad; the same input gives the same stats. */
static rs_health_t hector_verdict(rs_slam_stats_t *st)
{
    rs_config_t cfg = test_config();
    memset(st, 0, sizeof *st);
    void *buf = fe_slam_run(&cfg, g_frames, LOOP_FRAMES, st);
    assert_non_null(buf);
    free(buf);
    assert_int_equal(st->nodes, LOOP_FRAMES);
    return (rs_health_t)st->health;
}

static void test_hector_health_ok_on_a_clean_run(void **state)
{
    (void)state;
    fe_make_run(g_frames, LOOP_FRAMES, 0.05, 1, 0.03);
    rs_slam_stats_t st, again;
    assert_int_equal(hector_verdict(&st), RS_HEALTH_OK);
    assert_int_equal(st.health_flags, 0);
    assert_true(st.scored_nodes == LOOP_FRAMES - 1u);
    assert_true(st.odom_steps >= 20u); /* enough steps for the rate to count */
    assert_int_equal(hector_verdict(&again), RS_HEALTH_OK);
    assert_memory_equal(&st, &again, sizeof st);
}

static void test_hector_health_flags_slipping_odometry(void **state)
{
    (void)state;
    fe_make_run(g_frames, LOOP_FRAMES, 0.05, 1, 0.03);
    const rs_pose2_t slip = {0.1, 0.05, 0.08}; /* chi^2 14 in the default odometry weights */
    fe_add_odom_slips(g_frames, LOOP_FRAMES, 8u, slip);
    rs_slam_stats_t st;
    assert_int_not_equal(hector_verdict(&st), RS_HEALTH_OK);
    assert_true(st.health_flags & RS_HEALTH_ODOMETRY);
    /* Slips beyond the matcher's reach: Hector follows the odometry, and the scans no longer fit
     * the map they smear. */
    fe_make_run(g_frames, LOOP_FRAMES, 0.05, 1, 0.03);
    const rs_pose2_t big = {0.3, 0.2, 0.12};
    fe_add_odom_slips(g_frames, LOOP_FRAMES, 8u, big);
    assert_int_equal(hector_verdict(&st), RS_HEALTH_BROKEN);
    assert_true(st.health_flags & RS_HEALTH_LOW_SCORE);
}

static void test_hector_health_flags_a_mirrored_scanner(void **state)
{
    (void)state;
    fe_make_run(g_frames, LOOP_FRAMES, 0.05, 1, 0.03);
    fe_mirror_scans(g_frames, LOOP_FRAMES, LOOP_FRAMES / 3u);
    rs_slam_stats_t st;
    assert_int_not_equal(hector_verdict(&st), RS_HEALTH_OK);
    assert_true(st.health_flags & (RS_HEALTH_LOW_SCORE | RS_HEALTH_ODOMETRY));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hector_tracks_loop_with_drifting_odometry),
        cmocka_unit_test(test_hector_tracks_without_odometry),
        cmocka_unit_test(test_hector_same_input_gives_identical_poses),
        cmocka_unit_test(test_hector_does_not_allocate_after_init),
        cmocka_unit_test(test_hector_refuses_arena_one_byte_short),
        cmocka_unit_test(test_hector_refuses_time_going_backwards_and_keeps_state),
        cmocka_unit_test(test_hector_refuses_scans_when_node_pool_full),
        cmocka_unit_test(test_hector_updates_map_only_after_threshold_motion),
        cmocka_unit_test(test_hector_health_ok_on_a_clean_run),
        cmocka_unit_test(test_hector_health_flags_slipping_odometry),
        cmocka_unit_test(test_hector_health_flags_a_mirrored_scanner),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

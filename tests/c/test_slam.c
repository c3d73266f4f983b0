/* The graph SLAM core end to end on a synthetic floor: accuracy, determinism, no heap after init,
 * and bad input (every refusal leaves the instance as it was). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "rangeslam/rs_slam.h"
#include "support/synth_world.h"

#define RUN_SCANS 260u /* 65 m: more than one lap, so the loop closes */

/* Counting wrappers (linked with -Wl,--wrap=malloc,...): the core must make no call. */
void *__real_malloc(size_t size);
void __real_free(void *p);
void *__real_calloc(size_t n, size_t size);
void *__real_realloc(void *p, size_t size);
static int g_counting;
static long g_heap_calls;
void *__wrap_malloc(size_t size) { g_heap_calls += g_counting; return __real_malloc(size); }
void __wrap_free(void *p) { g_heap_calls += g_counting && p != NULL; __real_free(p); }
void *__wrap_calloc(size_t n, size_t size) { g_heap_calls += g_counting; return __real_calloc(n, size); }
void *__wrap_realloc(void *p, size_t size) { g_heap_calls += g_counting; return __real_realloc(p, size); }

static synth_scan_t *g_scans;

static int setup(void **state)
{
    (void)state;
    g_scans = __real_calloc(RUN_SCANS, sizeof *g_scans);
    synth_make_run(g_scans, RUN_SCANS, 7, 0.02);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    __real_free(g_scans);
    return 0;
}


typedef struct run {
    void *arena;
    rs_slam_t *slam;
} run_t;

static void run_all(run_t *r, const rs_config_t *cfg, const synth_scan_t *scans, uint32_t n)
{
    size_t need = rs_slam_mem_required(cfg);
    assert_true(need > 0);
    r->arena = __real_malloc(need);
    assert_int_equal(rs_slam_init(&r->slam, cfg, r->arena, need), RS_OK);
    for (uint32_t i = 0; i < n; ++i) {
        rs_scan_result_t res;
        rs_status_t st = rs_slam_add_scan(r->slam, &scans[i].scan, &scans[i].odom, &res);
        assert_true(st == 0 || st == 1);
    }
    assert_int_equal(rs_slam_finish(r->slam), RS_OK);
}

static uint64_t fnv(uint64_t h, const void *data, size_t len)
{
    const uint8_t *p = data;
    for (size_t i = 0; i < len; ++i) h = (h ^ p[i]) * 1099511628211ull;
    return h;
}

static uint64_t hash_output(const rs_slam_t *slam)
{
    uint64_t h = 1469598103934665603ull;
    for (uint32_t i = 0; i < rs_slam_num_nodes(slam); ++i) {
        rs_pose2_t p;
        uint64_t stamp;
        rs_slam_node(slam, i, &stamp, &p);
        h = fnv(h, &p, sizeof p);
        h = fnv(h, &stamp, sizeof stamp);
    }
    rs_map_raster_t m;
    memset(&m, 0, sizeof m);
    assert_int_equal(rs_slam_map_bounds(slam, 0.05f, 4, &m), RS_OK);
    m.cells = __real_malloc((size_t)m.width * m.height);
    m.scratch = __real_malloc(sizeof(int16_t) * (size_t)m.width * m.height);
    assert_int_equal(rs_slam_render_map(slam, &m), RS_OK);
    h = fnv(h, m.cells, (size_t)m.width * m.height);
    __real_free(m.cells);
    __real_free(m.scratch);
    return h;
}

/* ATE of the nodes against the truth after the best rigid 2D fit (as `rangeslam eval-traj`):
 * FILLS *rmse and *worst in metres. */
static void node_ate(const rs_slam_t *slam, const synth_scan_t *scans, double *rmse, double *worst)
{
    uint32_t n = rs_slam_num_nodes(slam), k = 0;
    double *est = __real_malloc(sizeof(double) * 2 * n), *ref = __real_malloc(sizeof(double) * 2 * n);
    double me[2] = {0, 0}, mr[2] = {0, 0};
    for (uint32_t i = 0; i < n; ++i) {
        rs_pose2_t p;
        uint64_t stamp;
        rs_slam_node(slam, i, &stamp, &p);
        while (k < RUN_SCANS && scans[k].scan.stamp_us != stamp) ++k;
        assert_true(k < RUN_SCANS);
        est[2 * i] = p.x_m;
        est[2 * i + 1] = p.y_m;
        ref[2 * i] = scans[k].truth.x_m;
        ref[2 * i + 1] = scans[k].truth.y_m;
        me[0] += est[2 * i] / n; me[1] += est[2 * i + 1] / n;
        mr[0] += ref[2 * i] / n; mr[1] += ref[2 * i + 1] / n;
    }
    double sxx = 0, sxy = 0;
    for (uint32_t i = 0; i < n; ++i) {
        double ex = est[2 * i] - me[0], ey = est[2 * i + 1] - me[1];
        double rx = ref[2 * i] - mr[0], ry = ref[2 * i + 1] - mr[1];
        sxx += ex * rx + ey * ry;
        sxy += ex * ry - ey * rx;
    }
    double th = atan2(sxy, sxx), c = cos(th), s = sin(th), sum = 0;
    *worst = 0;
    for (uint32_t i = 0; i < n; ++i) {
        double ex = est[2 * i] - me[0], ey = est[2 * i + 1] - me[1];
        double x = c * ex - s * ey + mr[0], y = s * ex + c * ey + mr[1];
        double e = hypot(x - ref[2 * i], y - ref[2 * i + 1]);
        sum += e * e;
        if (e > *worst) *worst = e;
    }
    *rmse = sqrt(sum / n);
    __real_free(est);
    __real_free(ref);
}

static void test_maps_synthetic_loop_within_3cm_rmse(void **state)
{
    (void)state;
    rs_config_t cfg;
    synth_small_config(&cfg);
    run_t r;
    run_all(&r, &cfg, g_scans, RUN_SCANS);
    rs_slam_stats_t st;
    rs_slam_get_stats(r.slam, &st);
    assert_true(st.nodes > 200);
    assert_true(st.submaps >= 8);
    assert_true(st.loop_closures > 0);
    double rmse, worst;
    node_ate(r.slam, g_scans, &rmse, &worst);
    print_message("nodes %u submaps %u loop closures %u, ATE rmse %.4f m, max %.4f m\n", st.nodes, st.submaps,
                  st.loop_closures, rmse, worst);
    assert_true(rmse < 0.03);
    assert_true(worst < 0.08);
    __real_free(r.arena);
}

static void test_odometry_alone_is_worse_than_slam(void **state)
{
    (void)state;
    /* The check above could pass with trivially good odometry; make sure it is not. */
    rs_pose2_t t0 = g_scans[0].truth;
    double c = cos(t0.yaw_rad), s = sin(t0.yaw_rad), worst = 0.0;
    for (uint32_t k = 0; k < RUN_SCANS; ++k) {
        rs_pose2_t p = g_scans[k].odom;
        double x = t0.x_m + c * p.x_m - s * p.y_m, y = t0.y_m + s * p.x_m + c * p.y_m;
        double e = hypot(x - g_scans[k].truth.x_m, y - g_scans[k].truth.y_m);
        if (e > worst) worst = e;
    }
    assert_true(worst > 0.3);
}

static void test_rerun_is_bit_identical_and_input_changes_output(void **state)
{
    (void)state;
    rs_config_t cfg;
    synth_small_config(&cfg);
    run_t a, b, c;
    run_all(&a, &cfg, g_scans, RUN_SCANS);
    run_all(&b, &cfg, g_scans, RUN_SCANS);
    uint64_t ha = hash_output(a.slam), hb = hash_output(b.slam);
    assert_true(ha == hb);
    synth_scan_t *other = __real_calloc(RUN_SCANS, sizeof *other);
    synth_make_run(other, RUN_SCANS, 8, 0.02);
    run_all(&c, &cfg, other, RUN_SCANS);
    assert_true(hash_output(c.slam) != ha);
    __real_free(other);
    __real_free(a.arena);
    __real_free(b.arena);
    __real_free(c.arena);
}

/* A full run (scans, finish, map render) with cfg makes no heap call after init. */
static void assert_heap_free_run(const rs_config_t *cfg_in)
{
    rs_config_t cfg = *cfg_in;
    size_t need = rs_slam_mem_required(&cfg);
    void *arena = __real_malloc(need);
    rs_slam_t *slam = NULL;
    assert_int_equal(rs_slam_init(&slam, &cfg, arena, need), RS_OK);
    static uint8_t cells[400 * 400];
    static int16_t scratch[400 * 400];
    g_heap_calls = 0;
    g_counting = 1;
    for (uint32_t i = 0; i < RUN_SCANS; ++i) {
        rs_scan_result_t res;
        rs_slam_add_scan(slam, &g_scans[i].scan, &g_scans[i].odom, &res);
    }
    rs_slam_finish(slam);
    rs_map_raster_t m;
    memset(&m, 0, sizeof m);
    rs_slam_map_bounds(slam, 0.1f, 2, &m);
    if ((size_t)m.width * m.height <= sizeof cells) {
        m.cells = cells;
        m.scratch = scratch;
        rs_slam_render_map(slam, &m);
    }
    g_counting = 0;
    assert_int_equal(g_heap_calls, 0);
    __real_free(arena);
}

static void test_no_heap_calls_after_init(void **state)
{
    (void)state;
    rs_config_t cfg;
    synth_small_config(&cfg);
    assert_heap_free_run(&cfg);
}

/* The likelihood-field local search (recent_scans > 0) with the final sweep, as the public logs'
 * profile runs it. */
static void field_config(rs_config_t *cfg)
{
    synth_small_config(cfg);
    cfg->local.recent_scans = 10;
    cfg->local.linear_search_window_m = 0.6f;
    cfg->local.angular_search_window_rad = 0.7f;
    cfg->local.translation_delta_cost_weight = 1.0f;
    cfg->local.rotation_delta_cost_weight = 0.0f;
    cfg->constraint_builder.final_sweep = 1;
    cfg->optimization.odometry_translation_weight = 25.0f; /* odometry that can be this wrong is weak */
    cfg->optimization.odometry_rotation_weight = 44.0f;
}

/* Odometry with a heading jump of `jump` rad at each of `at`: everything after pivots there,
 * like the public logs' worst steps (up to about 40 degrees in one scan). */
static void inject_heading_jumps(synth_scan_t *scans, uint32_t n, const uint32_t *at, uint32_t nat, double jump)
{
    for (uint32_t j = 0; j < nat; ++j) {
        const rs_pose2_t pivot = scans[at[j]].odom;
        const double c = cos(jump), s = sin(jump);
        for (uint32_t k = at[j]; k < n; ++k) {
            /* odom' = pivot * R(jump) * (pivot^-1 * odom) */
            double dx = scans[k].odom.x_m - pivot.x_m, dy = scans[k].odom.y_m - pivot.y_m;
            scans[k].odom.x_m = pivot.x_m + c * dx - s * dy;
            scans[k].odom.y_m = pivot.y_m + s * dx + c * dy;
            scans[k].odom.yaw_rad = atan2(sin(scans[k].odom.yaw_rad + jump), cos(scans[k].odom.yaw_rad + jump));
        }
    }
}

static void test_public_log_settings_survive_odometry_heading_jumps(void **state)
{
    (void)state;
    synth_scan_t *bad = __real_calloc(RUN_SCANS, sizeof *bad);
    memcpy(bad, g_scans, sizeof *bad * RUN_SCANS);
    const uint32_t at[] = {40, 110, 180};
    inject_heading_jumps(bad, RUN_SCANS, at, 3, 0.45); /* 26 degrees, beyond the submap search's 17 */
    rs_config_t cfg;
    field_config(&cfg);
    run_t r, dflt, plain;
    run_all(&r, &cfg, bad, RUN_SCANS);
    double rmse, worst;
    node_ate(r.slam, bad, &rmse, &worst);
    /* The defaults: narrow windows on the submap, but a jump wider than the window is a sparse
     * step, searched on the field of the last nodes. */
    synth_small_config(&cfg);
    run_all(&dflt, &cfg, bad, RUN_SCANS);
    double rmse_dflt, worst_dflt;
    node_ate(dflt.slam, bad, &rmse_dflt, &worst_dflt);
    cfg.local.sparse_recent_scans = 0; /* every scan on the submap */
    run_all(&plain, &cfg, bad, RUN_SCANS);
    double rmse_plain, worst_plain;
    node_ate(plain.slam, bad, &rmse_plain, &worst_plain);
    print_message("heading jumps: field search ATE %.4f m (max %.4f), defaults %.4f m (max %.4f), "
                  "submap only %.4f m (max %.4f)\n", rmse, worst, rmse_dflt, worst_dflt, rmse_plain, worst_plain);
    assert_true(rmse < 0.06);
    assert_true(worst < 0.15);
    assert_true(rmse_dflt < 0.06);
    assert_true(worst_dflt < 0.15);
    assert_true(rmse_plain > 3.0 * rmse); /* the jumps are a real test, not a free pass */
    assert_true(rmse_plain > 3.0 * rmse_dflt);
    __real_free(plain.arena);
    __real_free(dflt.arena);
    __real_free(r.arena);
    __real_free(bad);
}

static void test_field_search_is_bit_identical_and_heap_free(void **state)
{
    (void)state;
    rs_config_t cfg;
    field_config(&cfg);
    assert_heap_free_run(&cfg);
    run_t a, b;
    run_all(&a, &cfg, g_scans, RUN_SCANS);
    run_all(&b, &cfg, g_scans, RUN_SCANS);
    assert_true(hash_output(a.slam) == hash_output(b.slam));
    __real_free(a.arena);
    __real_free(b.arena);
}

static void test_arena_one_byte_short_is_refused(void **state)
{
    (void)state;
    rs_config_t cfg;
    synth_small_config(&cfg);
    size_t need = rs_slam_mem_required(&cfg);
    void *arena = __real_malloc(need);
    rs_slam_t *slam = (rs_slam_t *)0x1;
    assert_int_equal(rs_slam_init(&slam, &cfg, arena, need - 1), RS_ERR_NO_MEMORY);
    assert_null(slam);
    cfg.filter.min_range_m = 50.0f;
    assert_int_equal(rs_slam_mem_required(&cfg), 0);
    assert_int_equal(rs_slam_init(&slam, &cfg, arena, need), RS_ERR_BAD_CONFIG);
    __real_free(arena);
}

static void test_bad_scans_are_refused_or_counted_without_changing_state(void **state)
{
    (void)state;
    rs_config_t cfg;
    synth_small_config(&cfg);
    run_t clean, dirty;
    const uint32_t n = 80;
    run_all(&clean, &cfg, g_scans, n);
    size_t need = rs_slam_mem_required(&cfg);
    dirty.arena = __real_malloc(need);
    assert_int_equal(rs_slam_init(&dirty.slam, &cfg, dirty.arena, need), RS_OK);
    float junk[SYNTH_BEAMS];
    for (uint32_t b = 0; b < SYNTH_BEAMS; ++b) junk[b] = (b % 3 == 0) ? NAN : (b % 3 == 1 ? -1.0f : 0.0f);
    rs_scan_result_t res;
    for (uint32_t i = 0; i < n; ++i) {
        assert_true(rs_slam_add_scan(dirty.slam, &g_scans[i].scan, &g_scans[i].odom, &res) >= 0);
        if (i == 40) {
            rs_scan_t bad = g_scans[i].scan;
            bad.stamp_us -= 1; /* time going backwards */
            assert_int_equal(rs_slam_add_scan(dirty.slam, &bad, &g_scans[i].odom, &res), RS_ERR_TIME);
            bad = g_scans[i].scan;
            bad.range_m = junk; /* NaN, negative and zero ranges only: no return at all */
            assert_int_equal(rs_slam_add_scan(dirty.slam, &bad, &g_scans[i].odom, &res), 0);
            assert_int_equal(res.inserted, 0); /* posed by odometry, nothing inserted */
            assert_int_equal(rs_slam_add_scan(dirty.slam, &bad, NULL, &res), RS_ERR_BAD_INPUT);
            bad.num_beams = 0; /* empty */
            assert_int_equal(rs_slam_add_scan(dirty.slam, &bad, &g_scans[i].odom, &res), RS_ERR_BAD_INPUT);
            bad = g_scans[i].scan;
            bad.num_beams = cfg.max_beams + 1;
            assert_int_equal(rs_slam_add_scan(dirty.slam, &bad, &g_scans[i].odom, &res), RS_ERR_BAD_INPUT);
            rs_pose2_t nan_odom = {NAN, 0, 0};
            assert_int_equal(rs_slam_add_scan(dirty.slam, &g_scans[i].scan, &nan_odom, &res), RS_ERR_BAD_INPUT);
        }
    }
    assert_int_equal(rs_slam_finish(dirty.slam), RS_OK);
    rs_slam_stats_t st;
    rs_slam_get_stats(dirty.slam, &st);
    assert_int_equal(st.scans_rejected, 5);
    assert_int_equal(st.scans_odometry_only, 1);
    assert_true(hash_output(clean.slam) == hash_output(dirty.slam));
    __real_free(clean.arena);
    __real_free(dirty.arena);
}

static void test_invalid_beams_inside_a_scan_are_dropped_and_counted(void **state)
{
    (void)state;
    rs_config_t cfg;
    synth_small_config(&cfg);
    size_t need = rs_slam_mem_required(&cfg);
    void *arena = __real_malloc(need);
    rs_slam_t *slam;
    assert_int_equal(rs_slam_init(&slam, &cfg, arena, need), RS_OK);
    synth_scan_t sc = g_scans[0];
    sc.scan.range_m = sc.ranges;
    sc.ranges[0] = NAN;
    sc.ranges[1] = -2.0f;
    sc.ranges[2] = INFINITY;
    sc.ranges[3] = 50.0f; /* beyond max_range */
    assert_int_equal(rs_slam_add_scan(slam, &sc.scan, &sc.odom, NULL), 1);
    rs_slam_stats_t st;
    rs_slam_get_stats(slam, &st);
    assert_int_equal(st.beams_in, SYNTH_BEAMS);
    assert_true(st.beams_invalid >= 3);
    assert_true(st.beams_out_of_range >= 1);
    __real_free(arena);
}

static void test_full_node_pool_refuses_scans_and_keeps_map(void **state)
{
    (void)state;
    rs_config_t cfg;
    synth_small_config(&cfg);
    cfg.max_nodes = 30;
    cfg.pruning.redundant_distance_m = 0.0f; /* nothing retired: the pool really runs out */
    size_t need = rs_slam_mem_required(&cfg);
    void *arena = __real_malloc(need);
    rs_slam_t *slam;
    assert_int_equal(rs_slam_init(&slam, &cfg, arena, need), RS_OK);
    uint32_t refused = 0;
    for (uint32_t i = 0; i < 60; ++i) {
        rs_status_t st = rs_slam_add_scan(slam, &g_scans[i].scan, &g_scans[i].odom, NULL);
        if (st == RS_ERR_CAPACITY) refused++;
    }
    assert_int_equal(rs_slam_num_nodes(slam), 30);
    assert_int_equal(refused, 30);
    rs_slam_stats_t st;
    rs_slam_get_stats(slam, &st);
    assert_int_equal(st.capacity_errors, 30);
    __real_free(arena);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_maps_synthetic_loop_within_3cm_rmse),
        cmocka_unit_test(test_odometry_alone_is_worse_than_slam),
        cmocka_unit_test(test_rerun_is_bit_identical_and_input_changes_output),
        cmocka_unit_test(test_no_heap_calls_after_init),
        cmocka_unit_test(test_public_log_settings_survive_odometry_heading_jumps),
        cmocka_unit_test(test_field_search_is_bit_identical_and_heap_free),
        cmocka_unit_test(test_arena_one_byte_short_is_refused),
        cmocka_unit_test(test_bad_scans_are_refused_or_counted_without_changing_state),
        cmocka_unit_test(test_invalid_beams_inside_a_scan_are_dropped_and_counted),
        cmocka_unit_test(test_full_node_pool_refuses_scans_and_keeps_map),
    };
    return cmocka_run_group_tests_name("slam", tests, setup, teardown);
}

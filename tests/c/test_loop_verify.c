/* Loop-closure verification and the map-health verdict of the graph front-end: a closure that
 * disagrees with the graph's prediction is refused, a true one accepted; a false one let past the
 * gate is switched off by the optimised graph; and the verdict turns bad when wrong closures are
 * trusted. Closures are offered through the same verification path the matcher uses. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "internal/frontend.h"
#include "internal/math2d.h"
#include "rangeslam/rs_slam.h"
#include "support/synth_world.h"

#define RUN_SCANS 260u /* more than one lap of the synthetic floor */

static synth_scan_t *g_scans;

static int setup(void **state)
{
    (void)state;
    g_scans = calloc(RUN_SCANS, sizeof *g_scans);
    synth_make_run(g_scans, RUN_SCANS, 7, 0.02);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    free(g_scans);
    return 0;
}


typedef struct run {
    void *arena;
    rs_slam_t *slam;
} run_t;

static void feed(run_t *r, const rs_config_t *cfg)
{
    size_t need = rs_slam_mem_required(cfg);
    assert_true(need > 0);
    r->arena = malloc(need);
    assert_int_equal(rs_slam_init(&r->slam, cfg, r->arena, need), RS_OK);
    for (uint32_t i = 0; i < RUN_SCANS; ++i) {
        rs_status_t st = rs_slam_add_scan(r->slam, &g_scans[i].scan, &g_scans[i].odom, NULL);
        assert_true(st == 0 || st == 1);
    }
}

/* The scan behind node i. */
static const synth_scan_t *scan_of(const rs_slam_t *slam, uint32_t i)
{
    uint64_t stamp;
    assert_int_equal(rs_slam_node(slam, i, &stamp, NULL), RS_OK);
    for (uint32_t k = 0; k < RUN_SCANS; ++k) {
        if (g_scans[k].scan.stamp_us == stamp) return &g_scans[k];
    }
    fail();
    return NULL;
}

/* An earlier node where the robot truly was within 0.5 m of node ni, at least 40 nodes before. */
static uint32_t earlier_pass(const rs_slam_t *slam, uint32_t ni)
{
    const rs_pose2_t t = scan_of(slam, ni)->truth;
    for (uint32_t ci = 0; ci + 40 < ni; ++ci) {
        const rs_pose2_t c = scan_of(slam, ci)->truth;
        if (hypot(c.x_m - t.x_m, c.y_m - t.y_m) < 0.5) return ci;
    }
    fail();
    return 0;
}

/* Node ni as a match against node ci would place it: the true relative pose applied to ci's
 * estimate, then moved by `shift_m` along ni's heading (an aliased place one door along). */
static rs_pose2_t matched_pose(const rs_slam_t *slam, uint32_t ni, uint32_t ci, double shift_m)
{
    rs_pose2_t pc;
    assert_int_equal(rs_slam_node(slam, ci, NULL, &pc), RS_OK);
    rs_pose2_t rel = rs_pose_between(scan_of(slam, ci)->truth, scan_of(slam, ni)->truth);
    rs_pose2_t shift = {shift_m, 0.0, 0.0};
    return rs_pose_compose(rs_pose_compose(pc, rel), shift);
}

static double node_rmse(const rs_slam_t *slam)
{
    /* Translation-only fit is enough here: every run starts at the true start pose. */
    uint32_t n = rs_slam_num_nodes(slam);
    double sum = 0.0;
    for (uint32_t i = 0; i < n; ++i) {
        rs_pose2_t p;
        rs_slam_node(slam, i, NULL, &p);
        const rs_pose2_t t = scan_of(slam, i)->truth;
        sum += (p.x_m - t.x_m) * (p.x_m - t.x_m) + (p.y_m - t.y_m) * (p.y_m - t.y_m);
    }
    return sqrt(sum / n);
}

static void test_gate_refuses_aliased_closure_and_accepts_true_one(void **state)
{
    (void)state;
    rs_config_t cfg;
    synth_small_config(&cfg);
    run_t r;
    feed(&r, &cfg);
    rs_graph_t *g = rs_slam_graph(r.slam);
    assert_non_null(g);
    const uint32_t ni = rs_slam_num_nodes(r.slam) - 1, ci = earlier_pass(r.slam, ni);
    rs_slam_stats_t before;
    rs_slam_get_stats(r.slam, &before);
    const uint32_t logged = rs_slam_num_loop_closures(r.slam);
    /* 1.2 m off: an office door along, scoring as well as the true place. */
    assert_int_equal(rs_graph_offer_loop(g, ni, ci, matched_pose(r.slam, ni, ci, 1.2), 0.9f), 0);
    rs_slam_stats_t after;
    rs_slam_get_stats(r.slam, &after);
    assert_int_equal(after.loop_closures_rejected, before.loop_closures_rejected + 1u);
    assert_int_equal(rs_slam_num_loop_closures(r.slam), logged);
    /* The true relative pose passes. */
    assert_int_equal(rs_graph_offer_loop(g, ni, ci, matched_pose(r.slam, ni, ci, 0.0), 0.9f), 1);
    assert_int_equal(rs_slam_num_loop_closures(r.slam), logged + 1u);
    assert_int_equal(rs_slam_finish(r.slam), RS_OK);
    rs_loop_closure_t lc;
    assert_int_equal(rs_slam_loop_closure(r.slam, logged, &lc), RS_OK);
    assert_int_equal(lc.from_node, ci);
    assert_int_equal(lc.to_node, ni);
    assert_int_equal(lc.active, 1);
    assert_true(lc.residual_m < 0.05f);
    assert_int_equal(rs_slam_loop_closure(r.slam, logged + 1u, &lc), RS_ERR_INVALID_ARG);
    free(r.arena);
}

static void test_false_closure_past_the_gate_is_switched_off(void **state)
{
    (void)state;
    rs_config_t cfg;
    synth_small_config(&cfg);
    cfg.constraint_builder.gate_chi2 = 0.0f; /* let it through the front end */
    run_t clean;
    feed(&clean, &cfg);
    assert_int_equal(rs_slam_finish(clean.slam), RS_OK);
    const double clean_rmse = node_rmse(clean.slam);
    free(clean.arena);
    run_t r;
    feed(&r, &cfg);
    rs_graph_t *g = rs_slam_graph(r.slam);
    const uint32_t ni = rs_slam_num_nodes(r.slam) - 1, ci = earlier_pass(r.slam, ni);
    const uint32_t k = rs_slam_num_loop_closures(r.slam);
    assert_int_equal(rs_graph_offer_loop(g, ni, ci, matched_pose(r.slam, ni, ci, 1.2), 0.9f), 1);
    assert_int_equal(rs_slam_finish(r.slam), RS_OK);
    rs_loop_closure_t lc;
    assert_int_equal(rs_slam_loop_closure(r.slam, k, &lc), RS_OK);
    assert_int_equal(lc.active, 0);
    assert_true(lc.chi2 > cfg.optimization.loop_residual_chi2);
    rs_slam_stats_t st;
    rs_slam_get_stats(r.slam, &st);
    assert_true(st.loop_closures_switched_off >= 1u);
    assert_true(node_rmse(r.slam) < clean_rmse + 0.01);
    assert_int_equal(st.health, RS_HEALTH_OK);
    free(r.arena);
}

/* With both checks off, wrong closures trusted at several places bend the map. */
static void offer_false_closures(run_t *r, uint32_t count)
{
    rs_graph_t *g = rs_slam_graph(r->slam);
    const uint32_t n = rs_slam_num_nodes(r->slam);
    for (uint32_t k = 0; k < count; ++k) {
        uint32_t ni = n - 1 - 2 * k, ci = earlier_pass(r->slam, ni);
        assert_int_equal(rs_graph_offer_loop(g, ni, ci, matched_pose(r->slam, ni, ci, 1.5), 0.9f), 1);
    }
}

static void test_health_is_ok_on_a_clean_run_and_broken_on_a_corrupted_one(void **state)
{
    (void)state;
    rs_config_t cfg;
    synth_small_config(&cfg);
    run_t clean;
    feed(&clean, &cfg);
    assert_int_equal(rs_slam_finish(clean.slam), RS_OK);
    rs_slam_stats_t st;
    rs_slam_get_stats(clean.slam, &st);
    assert_int_equal(st.health, RS_HEALTH_OK);
    assert_int_equal(st.health_flags, 0u);
    assert_true(st.loop_closures > 5u);
    free(clean.arena);

    cfg.constraint_builder.gate_chi2 = 0.0f;
    cfg.optimization.loop_residual_chi2 = 0.0f;
    run_t bad;
    feed(&bad, &cfg);
    offer_false_closures(&bad, 12);
    assert_int_equal(rs_slam_finish(bad.slam), RS_OK);
    rs_slam_get_stats(bad.slam, &st);
    assert_int_equal(st.health, RS_HEALTH_BROKEN);
    assert_true(st.health_flags & RS_HEALTH_LOOPS);
    assert_true(st.loop_closures_strained > 0u);
    free(bad.arena);
}

/* Odometry whose heading jumps 0.15 rad on every other scan: the matcher puts the scans back, so
 * matching and odometry disagree on every step, far beyond the odometry's noise model (sigma
 * 1.3 degrees per step). */
static void test_health_flags_odometry_that_disagrees_with_matching(void **state)
{
    (void)state;
    rs_config_t cfg;
    synth_small_config(&cfg);
    synth_scan_t *saved = malloc(RUN_SCANS * sizeof *saved);
    memcpy(saved, g_scans, RUN_SCANS * sizeof *saved);
    for (uint32_t i = 0; i < RUN_SCANS; ++i) {
        g_scans[i].scan.range_m = g_scans[i].ranges;
        g_scans[i].odom.yaw_rad += (i & 1u) ? 0.15 : 0.0;
    }
    run_t r;
    feed(&r, &cfg);
    assert_int_equal(rs_slam_finish(r.slam), RS_OK);
    rs_slam_stats_t st;
    rs_slam_get_stats(r.slam, &st);
    assert_true(st.health_flags & RS_HEALTH_ODOMETRY);
    assert_true(st.health != RS_HEALTH_OK);
    free(r.arena);
    memcpy(g_scans, saved, RUN_SCANS * sizeof *saved);
    for (uint32_t i = 0; i < RUN_SCANS; ++i) g_scans[i].scan.range_m = g_scans[i].ranges;
    free(saved);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gate_refuses_aliased_closure_and_accepts_true_one),
        cmocka_unit_test(test_false_closure_past_the_gate_is_switched_off),
        cmocka_unit_test(test_health_is_ok_on_a_clean_run_and_broken_on_a_corrupted_one),
        cmocka_unit_test(test_health_flags_odometry_that_disagrees_with_matching),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}

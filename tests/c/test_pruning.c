/* Redundant-node retirement (pruning.*): laps over the same floor fill a graph whose capacities
 * hold little more than one lap, and nothing is refused; what is kept stops growing; every scan's
 * pose survives the re-anchoring unchanged at the moment of retirement; and the trajectory stays as
 * accurate as an unpruned run with room for everything. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "internal/math2d.h"
#include "rangeslam/rs_slam.h"
#include "support/synth_world.h"

#define LAPS_SCANS 1400u /* about seven laps of the synthetic floor (190 scans each) */

static synth_scan_t *g_scans;

static int setup(void **state)
{
    (void)state;
    g_scans = calloc(LAPS_SCANS, sizeof *g_scans);
    synth_make_run(g_scans, LAPS_SCANS, 11, 0.02);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    free(g_scans);
    return 0;
}

typedef struct laps {
    void *arena;
    rs_slam_t *slam;
    rs_scan_result_t *results;
    uint32_t max_nodes_seen;
    uint32_t nodes_at_half;
    uint64_t max_points_seen;
    uint32_t retirements;
    double max_reanchor_jump_m; /* largest change of a scan's pose caused by re-anchoring */
} laps_t;

static rs_pose2_t pose_of(const rs_slam_t *slam, const rs_scan_result_t *r)
{
    rs_pose2_t node;
    assert_int_equal(rs_slam_node(slam, r->node_index, NULL, &node), RS_OK);
    return rs_pose_compose(node, r->pose_in_node);
}

static void run_laps(laps_t *L, const rs_config_t *cfg, uint32_t check_from)
{
    memset(L, 0, sizeof *L);
    size_t need = rs_slam_mem_required(cfg);
    assert_true(need > 0);
    L->arena = malloc(need);
    L->results = calloc(LAPS_SCANS, sizeof *L->results);
    assert_int_equal(rs_slam_init(&L->slam, cfg, L->arena, need), RS_OK);
    for (uint32_t i = 0; i < LAPS_SCANS; ++i) {
        /* Poses of the scans a retirement will touch, before it. */
        rs_pose2_t before[64];
        uint32_t nb = 0;
        if (i >= check_from) {
            for (uint32_t j = i; j-- > 0 && nb < 64;) before[nb++] = pose_of(L->slam, &L->results[j]);
        }
        rs_slam_stats_t s0;
        rs_slam_get_stats(L->slam, &s0);
        rs_status_t st = rs_slam_add_scan(L->slam, &g_scans[i].scan, &g_scans[i].odom, &L->results[i]);
        rs_slam_stats_t s;
        rs_slam_get_stats(L->slam, &s);
        if (s.optimizations != s0.optimizations) nb = 0; /* the poses moved anyway */
        assert_true(st == 0 || st == 1);
        rs_scan_result_t *r = &L->results[i];
        if (r->retired) {
            L->retirements++;
            assert_true(r->retired_anchor < r->retired_index);
            uint32_t k = 0;
            for (uint32_t j = i; j-- > 0;) {
                if (L->results[j].node_index < r->retired_index) break;
                rs_scan_result_reanchor(r, &L->results[j]);
                if (k < nb) {
                    /* Re-anchoring keeps the pose (when no optimisation moved it in the same call). */
                    rs_pose2_t after = pose_of(L->slam, &L->results[j]);
                    double d = hypot(after.x_m - before[k].x_m, after.y_m - before[k].y_m);
                    if (d > L->max_reanchor_jump_m) L->max_reanchor_jump_m = d;
                }
                k++;
            }
        }
        if (s.nodes > L->max_nodes_seen) L->max_nodes_seen = s.nodes;
        if (i == LAPS_SCANS / 2u) L->nodes_at_half = s.nodes;
        if (s.stored_points > L->max_points_seen) L->max_points_seen = s.stored_points;
    }
    assert_int_equal(rs_slam_finish(L->slam), RS_OK);
}

/* Translation error of every scan's final pose, both trajectories taken relative to their first
 * pose (the estimate starts at the odometry origin, the truth on the floor). */
static double rmse(const laps_t *L)
{
    const rs_pose2_t e0 = pose_of(L->slam, &L->results[0]), t0 = g_scans[0].truth;
    double sum = 0.0;
    for (uint32_t i = 0; i < LAPS_SCANS; ++i) {
        rs_pose2_t p = rs_pose_between(e0, pose_of(L->slam, &L->results[i]));
        rs_pose2_t t = rs_pose_between(t0, g_scans[i].truth);
        sum += (p.x_m - t.x_m) * (p.x_m - t.x_m) + (p.y_m - t.y_m) * (p.y_m - t.y_m);
    }
    return sqrt(sum / LAPS_SCANS);
}

static void free_laps(laps_t *L)
{
    free(L->arena);
    free(L->results);
}

static void test_laps_fit_a_graph_sized_for_one_lap(void **state)
{
    (void)state;
    rs_config_t big;
    synth_small_config(&big);
    big.pruning.redundant_distance_m = 0.0f; /* never retire: the reference */
    big.max_nodes = 4096;
    big.max_stored_points = 2000000;
    big.max_constraints = 32768;
    laps_t ref;
    run_laps(&ref, &big, LAPS_SCANS);
    rs_slam_stats_t rs;
    rs_slam_get_stats(ref.slam, &rs);
    assert_int_equal(rs.nodes_retired, 0);
    assert_true(rs.nodes > 1200u); /* unpruned, the graph grows with every lap */

    rs_config_t small;
    synth_small_config(&small);
    small.max_nodes = 400;            /* about two laps' worth */
    small.max_stored_points = 160000;
    small.max_constraints = 3000;
    small.pruning.start_fill = 0.0f;  /* from the start: what is kept is then bounded by the floor alone */
    laps_t pr;
    run_laps(&pr, &small, 0);
    rs_slam_stats_t ps;
    rs_slam_get_stats(pr.slam, &ps);
    assert_int_equal(ps.capacity_errors, 0);
    assert_int_equal(ps.scans_rejected, 0);
    assert_true(ps.nodes_retired > 800u);
    assert_int_equal(ps.nodes_retired, pr.retirements);
    assert_true(pr.max_nodes_seen < small.max_nodes);
    assert_true(pr.max_points_seen < small.max_stored_points);
    /* What is kept stops growing: the later laps add almost nothing, well inside the capacity. */
    print_message("laps: pruned run kept %u nodes at half time, %u at the end\n", pr.nodes_at_half, ps.nodes);
    assert_true(ps.nodes <= pr.nodes_at_half + 10u);
    assert_true(ps.nodes < small.max_nodes / 2u);
    assert_true(pr.max_reanchor_jump_m < 1e-6);
    const double e_ref = rmse(&ref), e_pr = rmse(&pr);
    print_message("laps: unpruned %u nodes rmse %.4f m; pruned %u nodes (%u retired) rmse %.4f m\n", rs.nodes, e_ref,
                  ps.nodes, ps.nodes_retired, e_pr);
    assert_true(e_pr < 0.10);
    assert_true(e_pr < 1.5 * e_ref + 0.02);
    free_laps(&ref);
    free_laps(&pr);
}

/* Below start_fill nothing is retired: a short run is the same run as without pruning. */
static void test_below_start_fill_nothing_changes(void **state)
{
    (void)state;
    rs_config_t on, off;
    synth_small_config(&on);
    on.max_nodes = 4096;
    on.max_stored_points = 2000000;
    on.max_constraints = 32768;
    off = on;
    off.pruning.redundant_distance_m = 0.0f;
    laps_t a, b;
    run_laps(&a, &on, LAPS_SCANS);
    run_laps(&b, &off, LAPS_SCANS);
    rs_slam_stats_t sa;
    rs_slam_get_stats(a.slam, &sa);
    assert_int_equal(sa.nodes_retired, 0);
    for (uint32_t i = 0; i < LAPS_SCANS; ++i) {
        rs_pose2_t pa = pose_of(a.slam, &a.results[i]), pb = pose_of(b.slam, &b.results[i]);
        assert_memory_equal(&pa, &pb, sizeof pa);
    }
    free_laps(&a);
    free_laps(&b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_laps_fit_a_graph_sized_for_one_lap),
        cmocka_unit_test(test_below_start_fill_nothing_changes),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}

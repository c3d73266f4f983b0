/* The pose-graph solver: known optima, Huber, gauge, capacity and memory limits, bad input,
 * no heap during a solve, determinism; and its parts (minimum-degree ordering, block Cholesky). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "internal/arena.h"
#include "internal/block_chol.h"
#include "internal/math2d.h"
#include "internal/mindeg.h"
#include "rangeslam/rs_pgsolve.h"

/* Heap calls counted through -Wl,--wrap (see mk/ceres_posegraph.mk). */
void *__real_malloc(size_t n);
void *__real_calloc(size_t n, size_t m);
void *__real_realloc(void *p, size_t n);
void __real_free(void *p);
static unsigned g_heap_calls;
void *__wrap_malloc(size_t n) { g_heap_calls++; return __real_malloc(n); }
void *__wrap_calloc(size_t n, size_t m) { g_heap_calls++; return __real_calloc(n, m); }
void *__wrap_realloc(void *p, size_t n) { g_heap_calls++; return __real_realloc(p, n); }
void __wrap_free(void *p) { g_heap_calls++; __real_free(p); }

static const double k_identity_info[6] = {1, 0, 0, 1, 0, 1};

static rs_pg_edge_t make_edge(uint32_t from, uint32_t to, rs_pose2_t a, rs_pose2_t b, const double info[6])
{
    rs_pg_edge_t e;
    memset(&e, 0, sizeof(e));
    rs_pose2_t z = rs_pose_between(a, b);
    e.from = from;
    e.to = to;
    e.dx_m = z.x_m;
    e.dy_m = z.y_m;
    e.dyaw_rad = z.yaw_rad;
    memcpy(e.info, info, sizeof(e.info));
    return e;
}

typedef struct solver_box {
    rs_pgsolve_t *solver;
    void *arena;
    size_t bytes;
} solver_box_t;

static solver_box_t make_solver(uint32_t max_poses, uint32_t max_edges, uint32_t max_fill, double huber)
{
    rs_pgsolve_config_t cfg;
    memset(&cfg, 0, sizeof(cfg));
    cfg.max_poses = max_poses;
    cfg.max_edges = max_edges;
    cfg.max_iterations = 100;
    cfg.huber_scale = huber;
    cfg.function_tolerance = 1e-15;
    cfg.gradient_tolerance = 1e-14;
    cfg.parameter_tolerance = 1e-14;
    cfg.max_fill_blocks = max_fill;
    solver_box_t box;
    box.bytes = rs_pgsolve_mem_required(&cfg);
    assert_true(box.bytes > 0);
    box.arena = malloc(box.bytes);
    assert_non_null(box.arena);
    assert_int_equal(rs_pgsolve_init(&box.solver, &cfg, box.arena, box.bytes), RS_OK);
    return box;
}

/* A unit square driven counter-clockwise, closed by 3 -> 0, and a perturbed start. */
static const rs_pose2_t k_square[4] = {
    {0.0, 0.0, 0.0}, {1.0, 0.0, RS_PI / 2}, {1.0, 1.0, RS_PI}, {0.0, 1.0, -RS_PI / 2}};

static void square_graph(rs_pg_edge_t edges[4], rs_pose2_t start[4])
{
    /* Correlated information, so the L^T vs L distinction of the residual matters. */
    static const double info[6] = {40.0, 5.0, 1.0, 30.0, -2.0, 80.0};
    for (uint32_t i = 0; i < 4; i++) {
        edges[i] = make_edge(i, (i + 1u) % 4u, k_square[i], k_square[(i + 1u) % 4u], info);
    }
    static const double noise[4][3] = {{0, 0, 0}, {0.2, -0.1, 0.15}, {-0.15, 0.25, -0.2}, {0.1, 0.2, 0.3}};
    for (uint32_t i = 0; i < 4; i++) {
        start[i].x_m = k_square[i].x_m + noise[i][0];
        start[i].y_m = k_square[i].y_m + noise[i][1];
        start[i].yaw_rad = rs_wrap_angle(k_square[i].yaw_rad + noise[i][2]);
    }
}

static void test_square_loop_converges_to_truth(void **state)
{
    (void)state;
    rs_pg_edge_t edges[4];
    rs_pose2_t poses[4];
    square_graph(edges, poses);
    solver_box_t box = make_solver(4, 4, 0, 1.0);
    rs_pgsolve_report_t rep;
    assert_int_equal(rs_pgsolve_solve(box.solver, poses, 4, edges, 4, 0, &rep), RS_OK);
    for (int i = 0; i < 4; i++) {
        assert_float_equal(poses[i].x_m, k_square[i].x_m, 1e-6);
        assert_float_equal(poses[i].y_m, k_square[i].y_m, 1e-6);
        assert_float_equal(rs_wrap_angle(poses[i].yaw_rad - k_square[i].yaw_rad), 0.0, 1e-6);
    }
    assert_true(rep.initial_cost > 1.0);
    assert_true(rep.final_cost < 1e-12);
    assert_int_equal(rep.converged, 1);
    assert_true(rep.iterations >= 2 && rep.iterations < 30);
    assert_float_equal(rep.final_cost, rs_pgsolve_cost(poses, edges, 4, 1.0), 1e-18);
    free(box.arena);
}

/* Chain 0..4 along x with unit odometry plus a closure 0 -> 4 claiming 2 m. Least squares: each
 * step d minimises 4 (d-1)^2 + (4d-2)^2, d = 0.6. Huber (s = 0.1) on the closure: 8 (d-1) + 8 s = 0,
 * d = 1 - s = 0.9 (the closure residual 4d - 2 = 1.6 stays above s). */
static void chain_with_outlier(rs_pg_edge_t edges[5], rs_pose2_t poses[5], uint32_t robust)
{
    for (uint32_t i = 0; i < 5; i++) {
        poses[i] = (rs_pose2_t){1.0 * i, 0.0, 0.0};
    }
    for (uint32_t i = 0; i < 4; i++) {
        edges[i] = make_edge(i, i + 1u, poses[i], poses[i + 1u], k_identity_info);
    }
    rs_pose2_t claimed = {2.0, 0.0, 0.0};
    edges[4] = make_edge(0, 4, poses[0], claimed, k_identity_info);
    edges[4].robust = robust;
}

static void test_huber_edge_downweights_outlier(void **state)
{
    (void)state;
    rs_pg_edge_t edges[5];
    rs_pose2_t poses[5];
    solver_box_t box = make_solver(5, 5, 0, 0.1);

    chain_with_outlier(edges, poses, 0);
    assert_int_equal(rs_pgsolve_solve(box.solver, poses, 5, edges, 5, 0, NULL), RS_OK);
    assert_float_equal(poses[4].x_m, 2.4, 1e-6);
    assert_float_equal(poses[2].x_m, 1.2, 1e-6);

    rs_pgsolve_report_t rep;
    chain_with_outlier(edges, poses, 1);
    assert_int_equal(rs_pgsolve_solve(box.solver, poses, 5, edges, 5, 0, &rep), RS_OK);
    assert_float_equal(poses[4].x_m, 3.6, 1e-6);
    assert_float_equal(poses[1].x_m, 0.9, 1e-6);
    assert_float_equal(poses[4].y_m, 0.0, 1e-9);
    /* Cost at the optimum: 1/2 (4 s^2 + 2 s (4 (1-s) - 2) - s^2) = 0.175. */
    assert_float_equal(rep.final_cost, 0.175, 1e-9);
    free(box.arena);
}

static void test_fixed_pose_stays_fixed(void **state)
{
    (void)state;
    rs_pg_edge_t edges[4];
    rs_pose2_t poses[4];
    square_graph(edges, poses);
    poses[2] = (rs_pose2_t){3.0, -2.0, 0.7};
    const rs_pose2_t held = poses[2];
    solver_box_t box = make_solver(4, 4, 0, 1.0);
    assert_int_equal(rs_pgsolve_solve(box.solver, poses, 4, edges, 4, 2, NULL), RS_OK);
    assert_memory_equal(&poses[2], &held, sizeof(held));
    /* The others sit where the measurements put them relative to the held pose. */
    for (uint32_t i = 0; i < 4; i++) {
        rs_pose2_t z = rs_pose_between(poses[edges[i].from], poses[edges[i].to]);
        assert_float_equal(z.x_m, edges[i].dx_m, 1e-6);
        assert_float_equal(z.y_m, edges[i].dy_m, 1e-6);
        assert_float_equal(rs_wrap_angle(z.yaw_rad - edges[i].dyaw_rad), 0.0, 1e-6);
    }
    free(box.arena);
}

static void test_pose_and_edge_capacity_refused(void **state)
{
    (void)state;
    rs_pg_edge_t edges[4];
    rs_pose2_t poses[4], before[4];
    square_graph(edges, poses);
    memcpy(before, poses, sizeof(poses));
    solver_box_t small_poses = make_solver(3, 8, 0, 1.0);
    assert_int_equal(rs_pgsolve_solve(small_poses.solver, poses, 4, edges, 4, 0, NULL), RS_ERR_CAPACITY);
    solver_box_t small_edges = make_solver(8, 3, 0, 1.0);
    assert_int_equal(rs_pgsolve_solve(small_edges.solver, poses, 4, edges, 4, 0, NULL), RS_ERR_CAPACITY);
    assert_memory_equal(poses, before, sizeof(poses));
    free(small_poses.arena);
    free(small_edges.arena);
}

static void test_fill_budget_refused_then_enough(void **state)
{
    (void)state;
    /* The square with pose 0 fixed leaves a 3-chain 1-2-3: L needs exactly 2 blocks. */
    rs_pg_edge_t edges[4];
    rs_pose2_t poses[4], before[4];
    square_graph(edges, poses);
    memcpy(before, poses, sizeof(poses));
    solver_box_t tight = make_solver(4, 4, 1, 1.0);
    assert_int_equal(rs_pgsolve_solve(tight.solver, poses, 4, edges, 4, 0, NULL), RS_ERR_CAPACITY);
    assert_memory_equal(poses, before, sizeof(poses));
    solver_box_t enough = make_solver(4, 4, 2, 1.0);
    rs_pgsolve_report_t rep;
    assert_int_equal(rs_pgsolve_solve(enough.solver, poses, 4, edges, 4, 0, &rep), RS_OK);
    assert_int_equal(rep.factor_blocks, 2);
    free(tight.arena);
    free(enough.arena);
}

static void test_arena_one_byte_short_is_no_memory(void **state)
{
    (void)state;
    rs_pgsolve_config_t cfg;
    memset(&cfg, 0, sizeof(cfg));
    cfg.max_poses = 100;
    cfg.max_edges = 300;
    size_t need = rs_pgsolve_mem_required(&cfg);
    assert_true(need > 0);
    uint8_t *buf = malloc(need + 16u);
    rs_pgsolve_t *s = NULL;
    assert_int_equal(rs_pgsolve_init(&s, &cfg, buf, need - 1u), RS_ERR_NO_MEMORY);
    assert_null(s);
    /* Exactly the figure suffices at any alignment. */
    for (size_t off = 0; off < 16u; off += 5u) {
        assert_int_equal(rs_pgsolve_init(&s, &cfg, buf + off, need), RS_OK);
        assert_non_null(s);
        assert_true((uint8_t *)s >= buf + off && (uint8_t *)s < buf + off + need);
    }
    free(buf);
}

static void test_invalid_config_refused(void **state)
{
    (void)state;
    rs_pgsolve_config_t cfg;
    memset(&cfg, 0, sizeof(cfg));
    cfg.max_poses = 10;
    assert_int_equal(rs_pgsolve_mem_required(&cfg), 0); /* max_edges 0 */
    cfg.max_edges = 10;
    cfg.huber_scale = -1.0;
    assert_int_equal(rs_pgsolve_mem_required(&cfg), 0);
    cfg.huber_scale = 0.0;
    cfg.function_tolerance = NAN;
    assert_int_equal(rs_pgsolve_mem_required(&cfg), 0);
    uint8_t buf[64];
    rs_pgsolve_t *s = NULL;
    assert_int_equal(rs_pgsolve_init(&s, &cfg, buf, sizeof(buf)), RS_ERR_BAD_CONFIG);
    assert_int_equal(rs_pgsolve_mem_required(NULL), 0);
}

static void test_bad_edges_refused_poses_untouched(void **state)
{
    (void)state;
    rs_pg_edge_t edges[4];
    rs_pose2_t poses[4], before[4];
    square_graph(edges, poses);
    memcpy(before, poses, sizeof(poses));
    solver_box_t box = make_solver(8, 8, 0, 1.0);

    edges[2].to = 4; /* out of range for 4 poses */
    assert_int_equal(rs_pgsolve_solve(box.solver, poses, 4, edges, 4, 0, NULL), RS_ERR_INVALID_ARG);
    edges[2].to = 2; /* 2 -> 2 */
    assert_int_equal(rs_pgsolve_solve(box.solver, poses, 4, edges, 4, 0, NULL), RS_ERR_INVALID_ARG);
    edges[2].to = 3;
    edges[1].info[1] = 100.0; /* xx yy = 1200 < xy^2: indefinite */
    assert_int_equal(rs_pgsolve_solve(box.solver, poses, 4, edges, 4, 0, NULL), RS_ERR_INVALID_ARG);
    edges[1].info[1] = 5.0;
    edges[0].dx_m = INFINITY;
    assert_int_equal(rs_pgsolve_solve(box.solver, poses, 4, edges, 4, 0, NULL), RS_ERR_INVALID_ARG);
    edges[0].dx_m = 1.0;
    assert_int_equal(rs_pgsolve_solve(box.solver, poses, 4, edges, 4, 4, NULL), RS_ERR_INVALID_ARG);
    assert_int_equal(rs_pgsolve_solve(box.solver, poses, 0, edges, 0, 0, NULL), RS_ERR_INVALID_ARG);
    assert_int_equal(rs_pgsolve_solve(NULL, poses, 4, edges, 4, 0, NULL), RS_ERR_INVALID_ARG);
    assert_memory_equal(poses, before, sizeof(poses));
    free(box.arena);
}

static void test_non_finite_cost_is_diverged_and_restores(void **state)
{
    (void)state;
    rs_pg_edge_t edges[4];
    rs_pose2_t poses[4], before[4];
    square_graph(edges, poses);
    solver_box_t box = make_solver(4, 4, 0, 1.0);

    poses[1].y_m = NAN;
    memcpy(before, poses, sizeof(poses));
    rs_pgsolve_report_t rep;
    assert_int_equal(rs_pgsolve_solve(box.solver, poses, 4, edges, 4, 0, &rep), RS_ERR_DIVERGED);
    assert_memory_equal(poses, before, sizeof(poses));
    assert_true(isnan(rep.initial_cost));

    /* Finite everywhere, but the cost overflows. */
    square_graph(edges, poses);
    edges[3].info[0] = 1e308;
    edges[3].info[3] = 1e308;
    poses[3].x_m += 10.0;
    memcpy(before, poses, sizeof(poses));
    assert_int_equal(rs_pgsolve_solve(box.solver, poses, 4, edges, 4, 0, &rep), RS_ERR_DIVERGED);
    assert_memory_equal(poses, before, sizeof(poses));
    free(box.arena);
}

/* A grid-like SLAM graph: chain of n poses with loop closures every `stride` poses. */
static uint32_t make_loop_graph(uint32_t n, uint32_t stride, rs_pose2_t *truth, rs_pose2_t *start,
                                rs_pg_edge_t *edges, uint32_t seed)
{
    uint32_t m = 0, rng = seed;
    for (uint32_t i = 0; i < n; i++) {
        double a = 2.0 * RS_PI * i / 40.0; /* circles of 40 poses, 5 m radius */
        truth[i] = (rs_pose2_t){5.0 * cos(a), 5.0 * sin(a) + 0.01 * i, rs_wrap_angle(a + RS_PI / 2)};
    }
    static const double info[6] = {100.0, 3.0, 0.5, 80.0, -1.0, 400.0};
    for (uint32_t i = 0; i + 1u < n; i++) edges[m++] = make_edge(i, i + 1u, truth[i], truth[i + 1u], info);
    for (uint32_t i = stride; i < n; i += stride) {
        uint32_t j = i % 40u;
        if (j != i) edges[m++] = make_edge(j, i, truth[j], truth[i], info);
        if (i >= 40u) edges[m++] = make_edge(i - 40u, i, truth[i - 40u], truth[i], info);
    }
    for (uint32_t i = 0; i < n; i++) {
        rng = rng * 1664525u + 1013904223u;
        double u = (double)(rng >> 8) / 16777216.0 - 0.5;
        start[i] = truth[i];
        if (i > 0) {
            start[i].x_m += 0.3 * u;
            start[i].y_m -= 0.2 * u;
            start[i].yaw_rad = rs_wrap_angle(start[i].yaw_rad + 0.1 * u);
        }
    }
    return m;
}

static void test_loop_graph_recovers_truth_without_heap_and_deterministically(void **state)
{
    (void)state;
    enum { N = 240, MAX_E = 400 };
    static rs_pose2_t truth[N], start[N], a[N], b[N];
    static rs_pg_edge_t edges[MAX_E];
    uint32_t m = make_loop_graph(N, 5, truth, start, edges, 7u);
    assert_true(m < MAX_E);
    solver_box_t box = make_solver(N, MAX_E, 0, 1.0);
    memcpy(a, start, sizeof(a));
    memcpy(b, start, sizeof(b));
    rs_pgsolve_report_t ra, rb;
    g_heap_calls = 0;
    assert_int_equal(rs_pgsolve_solve(box.solver, a, N, edges, m, 0, &ra), RS_OK);
    assert_int_equal(rs_pgsolve_solve(box.solver, b, N, edges, m, 0, &rb), RS_OK);
    assert_int_equal(g_heap_calls, 0);
    assert_memory_equal(a, b, sizeof(a));
    assert_memory_equal(&ra, &rb, sizeof(ra));
    for (uint32_t i = 0; i < N; i++) {
        assert_float_equal(a[i].x_m, truth[i].x_m, 1e-6);
        assert_float_equal(a[i].y_m, truth[i].y_m, 1e-6);
        assert_float_equal(rs_wrap_angle(a[i].yaw_rad - truth[i].yaw_rad), 0.0, 1e-6);
    }
    assert_int_equal(ra.converged, 1);
    assert_true(ra.final_cost < 1e-10);
    /* A different start is a different path: the comparison above can fail. */
    make_loop_graph(N, 5, truth, start, edges, 8u);
    memcpy(b, start, sizeof(b));
    assert_int_equal(rs_pgsolve_solve(box.solver, b, N, edges, m, 0, &rb), RS_OK);
    assert_true(rb.initial_cost != ra.initial_cost);
    free(box.arena);
}

static void test_cost_matches_hand_values(void **state)
{
    (void)state;
    rs_pose2_t p[2] = {{0.0, 0.0, 0.0}, {1.1, 2.0, 0.5}};
    rs_pg_edge_t e;
    memset(&e, 0, sizeof(e));
    e.from = 0;
    e.to = 1;
    e.dx_m = 1.0;
    e.dy_m = 2.0;
    e.dyaw_rad = 0.5;
    e.info[0] = 4.0;
    e.info[3] = 1.0;
    e.info[5] = 9.0;
    assert_float_equal(rs_pgsolve_cost(p, &e, 1, 1.0), 0.5 * 4.0 * 0.01, 1e-15);
    e.robust = 1; /* q = 0.04 > s^2 = 0.01: rho = 2 s sqrt(q) - s^2 = 0.03 */
    assert_float_equal(rs_pgsolve_cost(p, &e, 1, 0.1), 0.5 * 0.03, 1e-15);
    /* Yaw error wraps: -pi + 0.1 measured as pi - 0.1 is an error of 0.2 rad. */
    rs_pose2_t q[2] = {{0.0, 0.0, 0.0}, {0.0, 0.0, -RS_PI + 0.1}};
    e.robust = 0;
    e.dx_m = 0.0;
    e.dy_m = 0.0;
    e.dyaw_rad = RS_PI - 0.1;
    assert_float_equal(rs_pgsolve_cost(q, &e, 1, 1.0), 0.5 * 9.0 * 0.04, 1e-12);
}

/* Block Cholesky against a dense solve on a random SPD block matrix with a random pattern. */
static void test_block_cholesky_matches_dense_solve(void **state)
{
    (void)state;
    enum { N = 30, MAXADJ = 2 * 80 };
    static uint32_t ptr[N + 1], adj[MAXADJ], perm[N], iperm[N], up_ptr[N + 1], up_row[MAXADJ / 2];
    static double up_val[9 * (MAXADJ / 2)], diag[9 * N], dense[3 * N][3 * N], x[3 * N], rhs[3 * N];
    static uint8_t arena_buf[1u << 20];
    uint8_t pattern[N][N];
    memset(pattern, 0, sizeof(pattern));
    uint32_t rng = 12345u, pairs = 0;
    while (pairs < 70) {
        rng = rng * 1664525u + 1013904223u;
        uint32_t i = (rng >> 8) % N;
        rng = rng * 1664525u + 1013904223u;
        uint32_t j = (rng >> 8) % N;
        if (i == j || pattern[i][j]) continue;
        pattern[i][j] = pattern[j][i] = 1;
        pairs++;
    }
    uint32_t t = 0;
    for (uint32_t i = 0; i < N; i++) {
        ptr[i] = t;
        for (uint32_t j = 0; j < N; j++) if (pattern[i][j]) adj[t++] = j;
    }
    ptr[N] = t;
    rs_arena_t arena;
    rs_arena_init(&arena, arena_buf, sizeof(arena_buf));
    rs_mindeg_t md;
    rs_bchol_t chol;
    assert_int_equal(rs_mindeg_reserve(&md, &arena, N, MAXADJ), RS_OK);
    assert_int_equal(rs_bchol_reserve(&chol, &arena, N, N * N), RS_OK);
    assert_int_equal(rs_mindeg_order(&md, N, ptr, adj, perm, iperm), RS_OK);
    uint8_t seen[N];
    memset(seen, 0, sizeof(seen));
    for (uint32_t k = 0; k < N; k++) {
        assert_true(perm[k] < N && !seen[perm[k]] && iperm[perm[k]] == k);
        seen[perm[k]] = 1;
    }
    /* Dense symmetric matrix in permuted order: random off-diagonal blocks, dominant diagonal. */
    memset(dense, 0, sizeof(dense));
    for (uint32_t i = 0; i < N; i++) {
        for (uint32_t j = i + 1; j < N; j++) {
            if (!pattern[i][j]) continue;
            uint32_t a = iperm[i], b = iperm[j];
            for (int r = 0; r < 3; r++) for (int c = 0; c < 3; c++) {
                rng = rng * 1664525u + 1013904223u;
                double v = (double)(rng >> 8) / 16777216.0 - 0.5;
                dense[3 * a + r][3 * b + c] = v;
                dense[3 * b + c][3 * a + r] = v;
            }
        }
    }
    for (uint32_t i = 0; i < 3 * N; i++) {
        double s = 0.0;
        for (uint32_t j = 0; j < 3 * N; j++) if (j != i) s += fabs(dense[i][j]);
        dense[i][i] = s + 1.0 + 0.01 * i;
    }
    for (uint32_t i = 0; i < 3 * N; i += 3) { /* couple the diagonal block too */
        dense[i][i + 1] = dense[i + 1][i] = 0.3;
    }
    t = 0;
    for (uint32_t k = 0; k < N; k++) {
        up_ptr[k] = t;
        for (uint32_t j = 0; j < k; j++) {
            if (!pattern[perm[j]][perm[k]]) continue;
            up_row[t] = j;
            for (int r = 0; r < 3; r++) for (int c = 0; c < 3; c++) up_val[9 * t + 3 * r + c] = dense[3 * j + r][3 * k + c];
            t++;
        }
        for (int r = 0; r < 3; r++) for (int c = 0; c < 3; c++) diag[9 * k + 3 * r + c] = dense[3 * k + r][3 * k + c];
    }
    up_ptr[N] = t;
    assert_int_equal(rs_bchol_analyze(&chol, N, up_ptr, up_row), RS_OK);
    assert_int_equal(rs_bchol_factor(&chol, up_ptr, up_row, up_val, diag), RS_OK);
    for (uint32_t i = 0; i < 3 * N; i++) rhs[i] = x[i] = sin(1.0 + i);
    rs_bchol_solve(&chol, x);
    for (uint32_t i = 0; i < 3 * N; i++) {
        double r = -rhs[i];
        for (uint32_t j = 0; j < 3 * N; j++) r += dense[i][j] * x[j];
        assert_float_equal(r, 0.0, 1e-10);
    }
    /* Not positive definite: refused. */
    diag[0] = -1.0;
    assert_int_equal(rs_bchol_factor(&chol, up_ptr, up_row, up_val, diag), RS_ERR_DIVERGED);
}

static uint32_t fill_of(const uint32_t *ptr, const uint32_t *adj, uint32_t n, const uint32_t *perm,
                        const uint32_t *iperm, uint32_t *up_ptr, uint32_t *up_row, rs_bchol_t *chol)
{
    uint32_t t = 0;
    for (uint32_t k = 0; k < n; k++) {
        up_ptr[k] = t;
        for (uint32_t j = 0; j < k; j++) {
            uint32_t a = perm[j], b = perm[k];
            for (uint32_t q = ptr[b]; q < ptr[b + 1]; q++) {
                if (adj[q] == a) { up_row[t++] = j; break; }
            }
        }
        (void)iperm;
    }
    up_ptr[n] = t;
    assert_int_equal(rs_bchol_analyze(chol, n, up_ptr, up_row), RS_OK);
    return chol->fill;
}

static void test_minimum_degree_reduces_fill(void **state)
{
    (void)state;
    enum { S = 10, N = S * S, MAXADJ = 4 * N };
    static uint32_t ptr[N + 1], adj[MAXADJ], perm[N], iperm[N], natural[N], up_ptr[N + 1], up_row[MAXADJ];
    static uint8_t arena_buf[1u << 21];
    rs_arena_t arena;
    rs_arena_init(&arena, arena_buf, sizeof(arena_buf));
    rs_mindeg_t md;
    rs_bchol_t chol;
    assert_int_equal(rs_mindeg_reserve(&md, &arena, N, MAXADJ), RS_OK);
    assert_int_equal(rs_bchol_reserve(&chol, &arena, N, N * N / 2), RS_OK);

    /* Star: the hub first would fill everything (45 blocks); minimum degree keeps the 9 edges. */
    uint32_t t = 0;
    ptr[0] = 0;
    for (uint32_t j = 1; j < 10; j++) adj[t++] = j;
    for (uint32_t i = 1; i < 10; i++) { ptr[i] = t; adj[t++] = 0; }
    ptr[10] = t;
    for (uint32_t i = 0; i < 10; i++) natural[i] = i;
    assert_int_equal(fill_of(ptr, adj, 10, natural, natural, up_ptr, up_row, &chol), 45);
    assert_int_equal(rs_mindeg_order(&md, 10, ptr, adj, perm, iperm), RS_OK);
    assert_int_equal(fill_of(ptr, adj, 10, perm, iperm, up_ptr, up_row, &chol), 9);
    assert_true(iperm[0] >= 8); /* the hub goes (almost) last */

    /* 10 x 10 grid: natural (banded) order vs minimum degree. */
    t = 0;
    for (uint32_t r = 0; r < S; r++) {
        for (uint32_t c = 0; c < S; c++) {
            uint32_t v = r * S + c;
            ptr[v] = t;
            if (r > 0) adj[t++] = v - S;
            if (c > 0) adj[t++] = v - 1;
            if (c + 1 < S) adj[t++] = v + 1;
            if (r + 1 < S) adj[t++] = v + S;
        }
    }
    ptr[N] = t;
    for (uint32_t i = 0; i < N; i++) natural[i] = i;
    uint32_t f_nat = fill_of(ptr, adj, N, natural, natural, up_ptr, up_row, &chol);
    assert_int_equal(rs_mindeg_order(&md, N, ptr, adj, perm, iperm), RS_OK);
    uint32_t f_md = fill_of(ptr, adj, N, perm, iperm, up_ptr, up_row, &chol);
    assert_true(f_md * 10u < f_nat * 8u); /* at least 20 % fewer blocks than the band */
    /* Too small a reservation is refused, not overrun. */
    assert_int_equal(rs_mindeg_order(&md, N + 1, ptr, adj, perm, iperm), RS_ERR_CAPACITY);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_square_loop_converges_to_truth),
        cmocka_unit_test(test_huber_edge_downweights_outlier),
        cmocka_unit_test(test_fixed_pose_stays_fixed),
        cmocka_unit_test(test_pose_and_edge_capacity_refused),
        cmocka_unit_test(test_fill_budget_refused_then_enough),
        cmocka_unit_test(test_arena_one_byte_short_is_no_memory),
        cmocka_unit_test(test_invalid_config_refused),
        cmocka_unit_test(test_bad_edges_refused_poses_untouched),
        cmocka_unit_test(test_non_finite_cost_is_diverged_and_restores),
        cmocka_unit_test(test_loop_graph_recovers_truth_without_heap_and_deterministically),
        cmocka_unit_test(test_cost_matches_hand_values),
        cmocka_unit_test(test_block_cholesky_matches_dense_solve),
        cmocka_unit_test(test_minimum_degree_reduces_fill),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

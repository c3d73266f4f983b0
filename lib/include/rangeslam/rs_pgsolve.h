/*
 * rangeslam — sparse nonlinear least squares for 2D pose graphs, in a fixed arena.
 *
 * Problem: poses p_k = (x, y, yaw); edges i->j with measurement z = (dx, dy, dyaw) in frame i and
 * a 3x3 information matrix. The residual is the one of Ceres's pose_graph_2d example:
 *   e = [ R(yaw_i)^T (t_j - t_i) - (dx, dy) ;  wrap(yaw_j - yaw_i - dyaw) ],  r = L^T e,
 * where L L^T = information (so |r|^2 = e^T information e). Cost = 1/2 sum_edges rho(|r|^2), rho
 * the identity, or Huber with scale s (rho(q) = q for q <= s^2, 2 s sqrt(q) - s^2 otherwise) on
 * edges flagged robust. This is exactly Ceres's cost with ceres::HuberLoss(s), so final costs
 * compare directly.
 *
 * Method: Levenberg-Marquardt with Ceres's trust-region rules (damping diag(H) clamped to
 * [1e-6, 1e32] divided by the radius, initial radius 1e4, step accepted when the actual/model cost
 * decrease exceeds 1e-3); robust edges by iteratively reweighted least squares (weight rho'),
 * as Ceres does for a loss with rho'' <= 0. The normal equations are 3x3-block sparse: each solve
 * orders the free poses by minimum degree (exact external degree on the quotient graph), runs
 * one symbolic block Cholesky and then one numeric block Cholesky per iteration. Yaw is wrapped
 * to [-pi, pi] after every step. Deterministic: same input, same bits.
 *
 * Memory (all reserved at init, nothing after), with N = max_poses, M = max_edges,
 * F = max_fill_blocks (off-diagonal 3x3 blocks of the Cholesky factor L):
 *   76 F + 104 M + 489 N bytes, plus about 1.6 kB (rs_pgsolve_mem_required() is exact).
 * F depends on the graph, not only on its size; measured with the minimum-degree ordering:
 * Intel (1228 poses, 1483 edges) 2960 blocks, CSAIL (1045, 1172) 2275, w100 (100, 300) 477, a
 * synthetic graph revisiting the same 30 x 20 m loop five times (3000 poses, 23.9k edges, up to
 * 8 closures per pose) 281k. The default 4 M + 8 N covers the first three with a wide margin
 * but not the last; a solve that needs more returns RS_ERR_CAPACITY (nothing changed).
 */
#ifndef RANGESLAM_RS_PGSOLVE_H
#define RANGESLAM_RS_PGSOLVE_H

#include "rs_types.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct rs_pg_edge {
    uint32_t from;
    uint32_t to;
    double dx_m;
    double dy_m;
    double dyaw_rad;
    double info[6]; /* upper triangle of the information matrix: xx, xy, xt, yy, yt, tt */
    uint32_t robust; /* 1: apply the Huber loss */
} rs_pg_edge_t;

/* Zero fields take the default given beside them. */
typedef struct rs_pgsolve_config {
    uint32_t max_poses;          /* >= 1 */
    uint32_t max_edges;          /* >= 1, < 2^30 */
    uint32_t max_iterations;     /* LM iterations per solve, accepted or not; default 50 */
    double huber_scale;          /* s of the robust edges, > 0; default 1 */
    double function_tolerance;   /* stop when |cost change| <= tol * cost; default 1e-6 */
    double gradient_tolerance;   /* stop when max |gradient| <= tol; default 1e-10 */
    double parameter_tolerance;  /* stop when |step| <= tol * (|x| + tol); default 1e-8 */
    uint32_t max_fill_blocks;    /* off-diagonal blocks of the factor; default 4 M + 8 N */
} rs_pgsolve_config_t;

typedef struct rs_pgsolve_report {
    double initial_cost;
    double final_cost;
    uint32_t iterations;       /* LM iterations run, accepted or not */
    uint32_t successful_steps; /* accepted steps */
    uint32_t converged;        /* 1: stopped on a tolerance, 0: on the iteration limit */
    uint32_t factor_blocks;    /* off-diagonal blocks of the factor for this graph (<= F) */
} rs_pgsolve_report_t;

typedef struct rs_pgsolve rs_pgsolve_t;

/* Bytes an instance needs for cfg; 0 when cfg is invalid (a capacity of 0, max_edges >= 2^30, a
 * negative or non-finite scale or tolerance). O(1). */
size_t rs_pgsolve_mem_required(const rs_pgsolve_config_t *cfg);

/* Builds an instance in arena (any alignment; BORROWS arena for the instance's lifetime, which
 * ends when the caller reuses the memory: there is nothing to free). LENDS *out, which points
 * into arena. RS_ERR_INVALID_ARG for NULL arguments, RS_ERR_BAD_CONFIG for a config that
 * rs_pgsolve_mem_required() refuses, RS_ERR_NO_MEMORY when arena_bytes is smaller than that
 * figure (then *out is untouched). O(N + M + F) (the arena is zeroed). */
rs_status_t rs_pgsolve_init(rs_pgsolve_t **out, const rs_pgsolve_config_t *cfg, void *arena,
                            size_t arena_bytes);

/* Optimises poses[0..num_poses) in place, holding poses[fixed_index] constant. BORROWS edges
 * (read only, during the call). Returns:
 *   RS_OK; RS_ERR_INVALID_ARG for NULL pointers, num_poses == 0, fixed_index >= num_poses, or
 *   an edge that rs_pgsolve_check_edge() refuses; RS_ERR_CAPACITY when num_poses/num_edges exceed the
 *   config or the factor needs more than max_fill_blocks; RS_ERR_DIVERGED when a cost became
 *   non-finite (also for a non-finite initial guess). On every error the poses are left (or
 *   restored) exactly as given.
 * FILLS *report when not NULL (on RS_OK and RS_ERR_DIVERGED). No allocation.
 * Cost, with n free poses, m edges, f = factor blocks, c = the largest column of the factor:
 *   ordering O(sum over pivots of the degree work, <= n c^2), symbolic O(m log m + f), then per
 *   iteration O(m) assembly + O(27 f c) numeric factorisation + O(f) solves: worst case
 *   O(max_iterations x f x c) flops. With the minimum-degree ordering c stays small (tens) on SLAM
 *   graphs, so a solve is roughly linear in f. */
rs_status_t rs_pgsolve_solve(rs_pgsolve_t *solver, rs_pose2_t *poses, uint32_t num_poses,
                             const rs_pg_edge_t *edges, uint32_t num_edges, uint32_t fixed_index,
                             rs_pgsolve_report_t *report);

/* RS_OK when edge names two different poses below num_poses, its measurement is finite and its
 * information matrix is finite and positive semi-definite (the principal minors of its
 * correlation matrix >= -1e-12, so any scale passes without overflow), else
 * RS_ERR_INVALID_ARG. BORROWS edge. O(1). rs_pgsolve_solve() applies it to every edge. */
rs_status_t rs_pgsolve_check_edge(const rs_pg_edge_t *edge, uint32_t num_poses);

/* The cost (as defined above) of the given poses; BORROWS both arrays, does not check indices
 * (the caller guarantees them). huber_scale applies to robust edges. O(num_edges). */
double rs_pgsolve_cost(const rs_pose2_t *poses, const rs_pg_edge_t *edges, uint32_t num_edges,
                       double huber_scale);

#ifdef __cplusplus
}
#endif

#endif /* RANGESLAM_RS_PGSOLVE_H */

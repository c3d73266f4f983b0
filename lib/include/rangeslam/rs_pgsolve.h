/*
 * rangeslam — sparse nonlinear least squares for 2D pose graphs, in a fixed arena.
 *
 * Problem: poses p_k = (x, y, yaw); edges i->j with measurement z = (dx, dy, dyaw) in frame i and
 * a 3x3 information matrix. The residual is the one of Ceres's pose_graph_2d example:
 *   e = [ R(yaw_i)^T (t_j - t_i) - (dx, dy) ;  wrap(yaw_j - yaw_i - dyaw) ],  r = L^T e,
 * where L L^T = information. Cost = 1/2 sum_edges rho(|r|^2), rho the identity, or Huber with
 * scale s (rho(q) = q for q <= s^2, 2 s sqrt(q) - s^2 otherwise) on edges flagged robust.
 * This is exactly Ceres's cost with ceres::HuberLoss(s), so final costs compare directly.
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

typedef struct rs_pgsolve_config {
    uint32_t max_poses;
    uint32_t max_edges;
    uint32_t max_iterations;   /* Levenberg-Marquardt iterations per solve */
    double huber_scale;        /* for robust edges */
    double function_tolerance; /* stop when the relative cost decrease falls below */
} rs_pgsolve_config_t;

typedef struct rs_pgsolve_report {
    double initial_cost;
    double final_cost;
    uint32_t iterations;
    uint32_t converged; /* 1: stopped on a tolerance, 0: on the iteration limit */
} rs_pgsolve_report_t;

typedef struct rs_pgsolve rs_pgsolve_t;

/* Bytes an instance needs for cfg; 0 when cfg is invalid. O(1). */
size_t rs_pgsolve_mem_required(const rs_pgsolve_config_t *cfg);

/* Builds an instance in arena; LENDS *out (points into arena). RS_ERR_NO_MEMORY when short. */
rs_status_t rs_pgsolve_init(rs_pgsolve_t **out, const rs_pgsolve_config_t *cfg, void *arena,
                            size_t arena_bytes);

/* Optimises poses[0..num_poses) in place, holding poses[fixed_index] constant. BORROWS edges.
 * Returns RS_OK, RS_ERR_CAPACITY when num_poses/num_edges exceed the config or the fill-in of
 * the factorisation exceeds the reserved memory, RS_ERR_INVALID_ARG for an edge naming a pose
 * out of range, RS_ERR_DIVERGED when the cost became non-finite (poses restored).
 * FILLS *report when not NULL. No allocation; worst case O(max_iterations x factorisation). */
rs_status_t rs_pgsolve_solve(rs_pgsolve_t *solver, rs_pose2_t *poses, uint32_t num_poses,
                             const rs_pg_edge_t *edges, uint32_t num_edges, uint32_t fixed_index,
                             rs_pgsolve_report_t *report);

/* The cost (as defined above) of the given poses. */
double rs_pgsolve_cost(const rs_pose2_t *poses, const rs_pg_edge_t *edges, uint32_t num_edges,
                       double huber_scale);

#ifdef __cplusplus
}
#endif

#endif /* RANGESLAM_RS_PGSOLVE_H */

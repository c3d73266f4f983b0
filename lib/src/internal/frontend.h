/*
 * The contract between rs_slam (range filter, stats, dispatch; slam.c) and each front-end:
 * graph (graph.c), hector (hector.c), rbpf (rbpf.c). A front-end receives filtered points in the
 * robot frame and the odometry pose at the scan's stamp, and owns its map and trajectory.
 *
 * For each front-end <fe>:
 *   size_t      rs_<fe>_mem_required(const rs_config_t *cfg);
 *   rs_status_t rs_<fe>_init(rs_<fe>_t **out, const rs_config_t *cfg, rs_arena_t *arena);
 *   rs_status_t rs_<fe>_add(rs_<fe>_t *fe, const rs_frontend_input_t *in, rs_scan_result_t *res);
 *               1 = inserted as a node, 0 = motion-filtered, <0 = error with state unchanged
 *   rs_status_t rs_<fe>_finish(rs_<fe>_t *fe);
 *   uint32_t    rs_<fe>_num_nodes(const rs_<fe>_t *fe);
 *   rs_status_t rs_<fe>_node(const rs_<fe>_t *fe, uint32_t i, uint64_t *stamp_us, rs_pose2_t *pose);
 *   rs_status_t rs_<fe>_map_bounds(const rs_<fe>_t *fe, float res_m, uint32_t margin_cells,
 *                                  rs_map_raster_t *raster);
 *   rs_status_t rs_<fe>_render_map(const rs_<fe>_t *fe, rs_map_raster_t *raster);
 *   void        rs_<fe>_fill_stats(const rs_<fe>_t *fe, rs_slam_stats_t *stats);
 * mem_required must equal what init takes from the arena (use a measuring arena, see arena.h).
 * Every scan is anchored to a node (res->node_index, res->pose_in_node), so the caller can
 * recompute every scan's final pose after optimisation.
 */
#ifndef RS_INTERNAL_FRONTEND_H
#define RS_INTERNAL_FRONTEND_H

#include "internal/arena.h"
#include "internal/range_filter.h"
#include "rangeslam/rs_slam.h"

typedef struct rs_frontend_input {
    uint64_t stamp_us;
    const rs_point2f_t *points; /* BORROWED for the call: filtered points, robot frame */
    uint32_t num_points;
    rs_pose2_t odom;            /* odometry pose at stamp_us (odometry frame) */
    uint32_t has_odom;          /* 0: no odometry, extrapolate */
} rs_frontend_input_t;

#define RS_DECLARE_FRONTEND(fe)                                                                  \
    typedef struct rs_##fe rs_##fe##_t;                                                          \
    size_t rs_##fe##_mem_required(const rs_config_t *cfg);                                       \
    rs_status_t rs_##fe##_init(rs_##fe##_t **out, const rs_config_t *cfg, rs_arena_t *arena);    \
    rs_status_t rs_##fe##_add(rs_##fe##_t *f, const rs_frontend_input_t *in,                     \
                              rs_scan_result_t *res);                                            \
    rs_status_t rs_##fe##_finish(rs_##fe##_t *f);                                                \
    uint32_t rs_##fe##_num_nodes(const rs_##fe##_t *f);                                          \
    rs_status_t rs_##fe##_node(const rs_##fe##_t *f, uint32_t i, uint64_t *stamp_us,             \
                               rs_pose2_t *pose);                                                \
    rs_status_t rs_##fe##_map_bounds(const rs_##fe##_t *f, float res_m, uint32_t margin_cells,   \
                                     rs_map_raster_t *raster);                                   \
    rs_status_t rs_##fe##_render_map(const rs_##fe##_t *f, rs_map_raster_t *raster);             \
    void rs_##fe##_fill_stats(const rs_##fe##_t *f, rs_slam_stats_t *stats)

RS_DECLARE_FRONTEND(graph);
/* The graph's accepted loop closures, in the order accepted (rs_slam_loop_closure). */
uint32_t rs_graph_num_loops(const rs_graph_t *g);
rs_status_t rs_graph_loop(const rs_graph_t *g, uint32_t i, rs_loop_closure_t *out);
/* Tests: offers the graph a loop closure as if a match had put node ni at `matched` (global frame)
 * against earlier node ci; it goes through the same verification. Returns 1 accepted, 0 refused
 * by the gate, or RS_ERR_INVALID_ARG / RS_ERR_CAPACITY. */
rs_status_t rs_graph_offer_loop(rs_graph_t *g, uint32_t ni, uint32_t ci, rs_pose2_t matched, float score);
/* Tests: the graph front-end of a slam instance (NULL for the others). */
rs_graph_t *rs_slam_graph(rs_slam_t *slam);
RS_DECLARE_FRONTEND(hector);
RS_DECLARE_FRONTEND(rbpf);

#endif

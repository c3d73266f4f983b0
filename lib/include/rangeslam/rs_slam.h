/*
 * rangeslam — the SLAM instance: one arena in, poses and maps out.
 *
 * Life cycle:
 *   size_t need = rs_slam_mem_required(&cfg);          // 0 when cfg is invalid
 *   rs_slam_init(&slam, &cfg, arena, need);             // carves everything from the arena
 *   for each scan: rs_slam_add_scan(slam, &scan, &odom, &result);
 *   rs_slam_finish(slam);                               // final global optimisation
 *   rs_slam_node(...), rs_slam_render_map(...)          // results
 * The caller owns the arena and frees it when done; there is no deinit. Nothing is allocated
 * after init, no clock is read, no global state is kept: the same input, config and seed give
 * bit-identical results on the same platform and compiler.
 *
 * Not thread-safe: one instance is driven by one thread at a time. Distinct instances are
 * independent.
 */
#ifndef RANGESLAM_RS_SLAM_H
#define RANGESLAM_RS_SLAM_H

#include "rs_config.h"
#include "rs_types.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct rs_slam rs_slam_t;

/* Counters of everything dropped or refused; never reset except by init. */
typedef struct rs_slam_stats {
    uint64_t scans_in;
    uint64_t scans_rejected;        /* whole scans refused (bad stamp, no valid beam, too long) */
    uint64_t scans_motion_filtered; /* accepted but not inserted (robot did not move enough) */
    uint64_t scans_odometry_only;   /* accepted without a usable return: posed by odometry alone */
    uint64_t beams_in;
    uint64_t beams_invalid;         /* NaN, infinite, zero or negative range */
    uint64_t beams_no_return;       /* at or beyond the scan's declared maximum range */
    uint64_t beams_out_of_range;    /* outside [min_range, max_range] */
    uint64_t beams_low_amplitude;
    uint64_t beams_flying_pixel;
    uint64_t beams_voxel_merged;
    uint64_t points_outside_submap; /* points beyond an active submap's fixed extent */
    uint32_t nodes;
    uint32_t submaps;
    uint32_t loop_closures;         /* accepted inter-submap constraints */
    uint32_t loop_searches;         /* branch-and-bound searches run */
    uint32_t loop_closures_skipped; /* searches not run because the constraint pool was full */
    uint32_t optimizations;
    uint32_t capacity_errors;       /* scans refused with RS_ERR_CAPACITY */
    uint64_t stored_points;         /* graph: filtered points kept (capacity.max_stored_points) */
    uint32_t constraints;           /* graph: pose-graph constraints kept (capacity.max_constraints) */
    uint32_t map_tiles;             /* RBPF: tiles of the shared map pool (0 for the others) */
    uint32_t map_tiles_peak;        /* RBPF: most of them in use after any update */
    uint32_t particles_collapsed;   /* RBPF: particles made copies of the best for want of tiles */
    uint32_t shared_history_nodes;  /* RBPF: leading nodes every particle's history shares: their
                                     * drift is one hypothesis, which no later loop can re-weigh */
    uint64_t arena_used_bytes;
    /* Loop-closure verification (graph; docs/core.md). */
    uint32_t loop_closures_rejected;     /* matches refused by the gate against the graph's prediction */
    uint32_t loop_closures_switched_off; /* accepted, then off: the optimised graph cannot satisfy them */
    uint32_t loop_closures_strained;     /* on, but above health.loop_chi2 after the latest optimisation */
    float loop_residual_rms_m;           /* translation residual of the closures that are on */
    float loop_residual_max_m;
    float loop_chi2_max;
    /* Health evidence and verdict (docs/core.md): computed from the run's own figures. */
    uint32_t scored_nodes;               /* nodes that were locally matched */
    uint32_t low_score_nodes;            /* ... scoring below health.low_score */
    uint32_t odom_steps;                 /* node steps with odometry at both ends */
    uint32_t odom_disagreements;         /* ... where matching and odometry disagree beyond health.odom_chi2 */
    uint32_t loop_closures_consensus;    /* refused by the gate, then accepted by consensus (counted in
                                          * loop_closures, not in loop_closures_rejected) */
    uint32_t nodes_retired;              /* redundant nodes retired (pruning.*), their scans re-anchored */
    uint32_t loop_closures_dropped;      /* closures of retired nodes not carried on to the next node */
    uint32_t filter_updates;             /* RBPF: filter updates (weighing and resampling) after the first scan */
    uint32_t neff_collapses;             /* RBPF: ... whose Neff / N fell below health.neff_collapse */
    float neff_min;                      /* RBPF: the smallest Neff of any update (particles before the first) */
    uint32_t health;                     /* rs_health_t */
    uint32_t health_flags;               /* RS_HEALTH_* bits: which evidence is past its suspect threshold */
} rs_slam_stats_t;

/* The map-health verdict (rs_slam_stats_t.health). */
typedef enum rs_health {
    RS_HEALTH_OK = 0,
    RS_HEALTH_SUSPECT = 1, /* some evidence past its suspect threshold */
    RS_HEALTH_BROKEN = 2   /* some evidence past its broken threshold: the map is probably wrong */
} rs_health_t;
#define RS_HEALTH_LOW_SCORE 1u  /* health_flags: too many low-score local matches */
#define RS_HEALTH_ODOMETRY 2u   /* ... matching disagrees with odometry too often */
#define RS_HEALTH_LOOPS 4u      /* ... accepted closures strained after optimisation */
#define RS_HEALTH_DISPUTED 8u   /* ... many matches refused by the gate or switched off */
#define RS_HEALTH_PARTICLES 16u /* ... the RBPF's effective sample size collapsed too often */
#define RS_HEALTH_UNCHECKED 32u /* ... the graph ran without global optimisation: nothing checked it (suspect) */

/* What happened to one scan. */
typedef struct rs_scan_result {
    uint32_t inserted;      /* 1 when the scan became a trajectory node, 0 when motion-filtered */
    uint32_t node_index;    /* the node this scan is anchored to (itself when inserted) */
    rs_pose2_t pose;        /* current estimate of the scan's pose in the map frame */
    rs_pose2_t pose_in_node;/* the scan's pose relative to node_index (identity when inserted);
                               node pose after optimisation composed with this gives the
                               scan's final pose */
    float match_score;      /* mean occupancy probability at the matched points, 0..1 */
    uint32_t loop_closures_added;
    /* Set when this scan's insertion retired a redundant earlier node (pruning.*): scans anchored
     * to retired_index are now anchored to retired_anchor (an earlier node, kept), the retired
     * node's pose in its frame being retired_in_anchor, and every node above retired_index moved
     * down by one. A caller that keeps earlier results applies rs_scan_result_reanchor to them. */
    uint32_t retired;
    uint32_t retired_index;
    uint32_t retired_anchor;
    rs_pose2_t retired_in_anchor;
} rs_scan_result_t;

/* Brings an earlier result up to date with a retirement reported in `event` (event->retired set):
 * re-anchors it when it was anchored to the retired node, renumbers it when it was anchored above.
 * BORROWS event; MODIFIES *earlier in place. O(1). Results anchored below retired_index are never
 * touched, so a caller walking its results back from the newest can stop at the first of those. */
void rs_scan_result_reanchor(const rs_scan_result_t *event, rs_scan_result_t *earlier);

/* Bytes the instance needs for cfg, including alignment slack; 0 when cfg is invalid.
 * O(1). Deterministic: depends only on the capacities in cfg. */
size_t rs_slam_mem_required(const rs_config_t *cfg);

/* Builds an instance inside arena. BORROWS cfg (copied; may be freed after return). LENDS
 * *out, which points into arena and stays valid until the caller reuses the arena.
 * Returns RS_ERR_BAD_CONFIG for an invalid cfg, RS_ERR_NO_MEMORY when arena_bytes is below
 * rs_slam_mem_required(cfg); in both cases *out is NULL and the arena holds nothing usable. */
rs_status_t rs_slam_init(rs_slam_t **out, const rs_config_t *cfg, void *arena, size_t arena_bytes);

/* Feeds one scan. BORROWS scan (and its arrays) and odom for the call only.
 * odom: the odometry pose at scan->stamp_us in the odometry frame, or NULL when the robot has
 * no odometry (the previous motion is then extrapolated at constant velocity).
 * FILLS *result when not NULL. Returns 1 when the scan was inserted as a node, 0 when it was
 * motion-filtered or had fewer than 3 usable returns (then, with odometry and an earlier scan, its
 * pose is the last scan's carried by the odometry delta, nothing is inserted, and it counts in
 * scans_odometry_only), or a negative error with the instance unchanged:
 *   RS_ERR_TIME      stamp earlier than the previous scan's
 *   RS_ERR_BAD_INPUT fewer than 3 usable beams after filtering and no odometry (or no scan
 *                    before it), a non-finite odometry pose, or more beams than capacity.max_beams
 *   RS_ERR_CAPACITY  node, submap or constraint pool full (the map is frozen from then on); with
 *                    pruning on (the default), only once the area mapped outgrows the pools
 * Cost: local matching O(window cells x beams) plus, every optimize_every_n_nodes nodes, one
 * global optimisation (bounded by optimization_problem.max_num_iterations). */
rs_status_t rs_slam_add_scan(rs_slam_t *slam, const rs_scan_t *scan, const rs_pose2_t *odom,
                             rs_scan_result_t *result);

/* Ends the trajectory: finishes the active submaps, runs their loop-closure searches and the final
 * optimisation (optimization_problem.max_num_final_iterations). Later rs_slam_add_scan calls
 * return RS_ERR_STATE. Returns RS_OK or RS_ERR_DIVERGED (the poses before the call are kept). */
rs_status_t rs_slam_finish(rs_slam_t *slam);

/* FILLS *stats. */
void rs_slam_get_stats(const rs_slam_t *slam, rs_slam_stats_t *stats);

/* Latest pose estimate of the most recent scan, in the map frame. */
rs_pose2_t rs_slam_current_pose(const rs_slam_t *slam);

/* Number of trajectory nodes, and node i's stamp and current (optimised) pose.
 * rs_slam_node returns RS_ERR_INVALID_ARG for i out of range. O(1), except the RBPF with
 * rbpf.trajectory 1 (the default): O(particles), a weighted mean over the particles. */
uint32_t rs_slam_num_nodes(const rs_slam_t *slam);
rs_status_t rs_slam_node(const rs_slam_t *slam, uint32_t i, uint64_t *stamp_us, rs_pose2_t *pose);

/* A raster of the global map in the ROS map_server trinary convention: 0 occupied, 254 free,
 * 205 unknown, row 0 at the top (largest y). The caller owns `cells` (width*height bytes)
 * and `scratch` (width*height int16 cells, any content). origin_x_m/origin_y_m: the world
 * position of the lower-left corner of the lower-left cell. */
typedef struct rs_map_raster {
    uint8_t *cells;
    int16_t *scratch;
    uint32_t width;
    uint32_t height;
    float resolution_m;
    double origin_x_m;
    double origin_y_m;
} rs_map_raster_t;

/* The unknown border the host tools and the device daemon leave around a written map, so that
 * both write the same raster of the same scans. */
#define RS_MAP_MARGIN_CELLS 10u

/* Bounds of everything mapped so far at `resolution_m`, plus a margin of `margin_cells`:
 * FILLS width, height and origin of *raster (cells/scratch untouched). */
rs_status_t rs_slam_map_bounds(const rs_slam_t *slam, float resolution_m, uint32_t margin_cells,
                               rs_map_raster_t *raster);

/* Renders all nodes' stored points at their optimised poses into raster (hits and misses,
 * log-odds, thresholded). BORROWS raster's buffers for the call. O(nodes x points x ray). */
rs_status_t rs_slam_render_map(const rs_slam_t *slam, rs_map_raster_t *raster);

/* One accepted loop closure (graph front-end), with its state after the latest optimisation. */
typedef struct rs_loop_closure {
    uint32_t from_node;  /* the earlier node */
    uint32_t to_node;
    float score;         /* match score, 0..1 */
    float residual_m;    /* translation residual at the current poses */
    float residual_rad;
    float chi2;          /* residual in the closure's information */
    uint32_t active;     /* 0: switched off (optimization_problem.loop_residual_chi2) */
} rs_loop_closure_t;

/* Number of loop closures accepted so far (0 for the Hector and RBPF front-ends), and closure i
 * in the order accepted: FILLS *out; RS_ERR_INVALID_ARG for i out of range. O(1). */
uint32_t rs_slam_num_loop_closures(const rs_slam_t *slam);
rs_status_t rs_slam_loop_closure(const rs_slam_t *slam, uint32_t i, rs_loop_closure_t *out);

#ifdef __cplusplus
}
#endif

#endif /* RANGESLAM_RS_SLAM_H */

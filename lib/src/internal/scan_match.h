/*
 * Scan matching against one grid: real-time correlative search (exhaustive over a small window,
 * scored by mean probability with a penalty on the distance from the prior), then Gauss-Newton /
 * Levenberg-Marquardt refinement on the interpolated grid with a prior toward the search result.
 */
#ifndef RS_INTERNAL_SCAN_MATCH_H
#define RS_INTERNAL_SCAN_MATCH_H

#include "internal/grid.h"
#include "rangeslam/rs_config.h"

/* A grid the refinement can sample: probability in [0, 1] and its gradient (per metre). */
typedef float (*rs_grid_sampler_fn)(const void *grid, double x_m, double y_m, float *dpdx, float *dpdy);

float rs_sample_grid16(const void *grid, double x_m, double y_m, float *dpdx, float *dpdy);

/* Angular step that moves the farthest point by at most one cell (Cartographer's eq. 7). */
double rs_angular_step(float resolution_m, double max_range_m);

/* Coarse-to-fine correlative search: 1-degree steps over the whole window on aligned 2x2-cell
 * block maxima of the grid's pyramid level 1 (a subset of ~96 points), then every cell and the fine
 * angles around the three best coarse candidates. Not exact, but wide windows cost little. */
rs_pose2_t rs_multires_search(const rs_grid_t *g, const rs_point2f_t *points, uint32_t n, rs_pose2_t prior,
                              float linear_window_m, float angular_window_rad, float translation_cost_weight,
                              float rotation_cost_weight, int32_t *cell_scratch, float *score);

typedef struct rs_refine_options {
    float occupied_space_weight;
    float translation_weight;
    float rotation_weight;
    uint32_t max_iterations;
} rs_refine_options_t;

/* Minimises sum_i w_occ^2/n (1 - M(T p_i))^2 + w_t^2 |t - t0|^2 + w_r^2 (yaw - yaw0)^2 over T,
 * starting at `initial`, with (t0, yaw0) = `anchor`. As in Cartographer, local SLAM anchors the
 * translation to the motion prediction: where the scan cannot tell (along a corridor) the
 * prediction wins. Returns the refined pose; *score gets the mean probability. */
rs_pose2_t rs_refine_pose(rs_grid_sampler_fn sample, const void *grid, const rs_point2f_t *points,
                          uint32_t n, rs_pose2_t initial, rs_pose2_t anchor, const rs_refine_options_t *opt,
                          float *score);

#endif

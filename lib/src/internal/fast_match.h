/*
 * Loop closure matching against finished submaps: compact uint8 submap grids with aligned max
 * pyramids, and branch-and-bound search over (yaw, x, y) that returns exactly the best discrete
 * candidate scoring at least min_score.
 */
#ifndef RS_INTERNAL_FAST_MATCH_H
#define RS_INTERNAL_FAST_MATCH_H

#include "internal/arena.h"
#include "internal/grid.h"
#include "internal/math2d.h"

/* A finished submap: probability q/255 per cell, 0 = unknown, plus an aligned max pyramid:
 * level k (1..levels) holds the max of each aligned 2^k x 2^k block. A box of 2^k offsets moves a
 * point over at most 2 x 2 such blocks, so 4 lookups bound it: cheap, exact-safe bounds for
 * branch-and-bound without per-search precomputation. */
#define RS_GRID8_MAX_LEVELS 12

typedef struct rs_grid8 {
    uint8_t *cells;
    uint32_t width;
    uint32_t height;
    float resolution_m;
    double origin_x_m;
    double origin_y_m;
    uint32_t levels;
    uint8_t *level[RS_GRID8_MAX_LEVELS + 1]; /* level[0] == cells */
    /* bound[k] at block (bx, by): max of level k over blocks bx..bx+1 x by..by+1, so one lookup
     * bounds a point moved anywhere in a box of 2^k offsets. bound[0] is unused. */
    uint8_t *bound[RS_GRID8_MAX_LEVELS + 1];
} rs_grid8_t;

/* Bytes of the pyramid levels 1..levels of a w x h grid (16-byte aligned each). */
size_t rs_grid8_pyramid_bytes(uint32_t w, uint32_t h, uint32_t levels);

/* Builds the pyramid in mem (rs_grid8_pyramid_bytes long) from g->cells. */
void rs_grid8_build_pyramid(rs_grid8_t *g, uint32_t levels, uint8_t *mem);

/* Bilinear sampler over a grid8 (rs_grid_sampler_fn). */
float rs_sample_grid8(const void *grid, double x_m, double y_m, float *dpdx, float *dpdy);

/* A box of 2^level x 2^level offsets from (dx, dy) and its bound (exact score at level 0). */
typedef struct rs_bnb_candidate {
    int32_t dx;
    int32_t dy;
    int32_t level;
    float score;
} rs_bnb_candidate_t;

/* Scratch for one search, sized at init from the largest scan and window. */
typedef struct rs_bnb_scratch {
    int32_t *cells;        /* 2 * max_points */
    rs_bnb_candidate_t *candidates;
    uint32_t max_candidates;
    uint32_t max_points;
} rs_bnb_scratch_t;

rs_status_t rs_bnb_scratch_init(rs_bnb_scratch_t *s, uint32_t max_points, uint32_t levels,
                                float linear_window_m, float resolution_m, rs_arena_t *arena);

/* The coarsest level whose boxes (2^level offsets a side) still fit in the window's 2 lin + 1
 * offsets, lin = ceil(linear_window / resolution), at most max_levels. */
uint32_t rs_bnb_top_level(float linear_window_m, float resolution_m, uint32_t max_levels);

/* Upper bound (exact at level 0) of the score over the box of 2^level x 2^level offsets from
 * (dx, dy); ctx is the caller's. */
typedef float (*rs_bnb_bound_fn)(const void *ctx, int32_t level, int32_t dx, int32_t dy);

/* Depth-first branch-and-bound over the cell offsets [-lin, lin]^2 of one rotation, from root boxes
 * of 2^top offsets, best child first. Raises *best and returns 1 with *winner (level 0) when an
 * offset scores above *best; returns 0 and leaves both when none does. Uses scr->candidates. */
uint32_t rs_bnb_search_offsets(rs_bnb_scratch_t *scr, int32_t lin, int32_t top, rs_bnb_bound_fn bound,
                               const void *ctx, float *best, rs_bnb_candidate_t *winner);

typedef struct rs_bnb_result {
    rs_pose2_t pose; /* robot pose in the submap's world frame */
    float score;
    uint32_t found;
} rs_bnb_result_t;

/* The result for winner `win` of the rotation `yaw`: prior moved by its cell offsets. */
static inline void rs_bnb_take(rs_bnb_result_t *r, rs_pose2_t prior, const rs_bnb_candidate_t *win, double yaw,
                               float resolution_m)
{
    r->found = 1;
    r->score = win->score;
    r->pose.x_m = prior.x_m + win->dx * resolution_m;
    r->pose.y_m = prior.y_m + win->dy * resolution_m;
    r->pose.yaw_rad = rs_wrap_angle(yaw);
}

/* Searches yaw in prior.yaw +- angular_window (step from the points' reach), x/y within
 * +- linear_window of prior. Points in the robot frame. */
rs_bnb_result_t rs_bnb_match(const rs_grid8_t *g, const rs_point2f_t *points, uint32_t n, rs_pose2_t prior,
                             float linear_window_m, float angular_window_rad, float min_score,
                             rs_bnb_scratch_t *scratch);

#endif

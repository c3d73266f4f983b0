/*
 * Probability grids with uint16 cells (Cartographer's encoding): 0 = unknown, 1..32767 linear in
 * probability 0.1..0.9. Bit 15 marks a cell already updated by the current scan, so each cell
 * changes at most once per insertion (hits first, then misses).
 * Cell (ix, iy) covers [origin + ix*res, origin + (ix+1)*res) in x, likewise y; y grows upward.
 */
#ifndef RS_INTERNAL_GRID_H
#define RS_INTERNAL_GRID_H

#include <math.h>

#include "internal/arena.h"
#include "internal/range_filter.h"

#define RS_PROB_MIN 0.1f
#define RS_PROB_MAX 0.9f
#define RS_VALUE_MAX 32767u
#define RS_UPDATE_MARKER 0x8000u
#define RS_TABLE_SIZE 32768u

static inline float rs_value_to_prob(uint16_t v)
{
    v &= 0x7FFFu;
    return v == 0 ? RS_PROB_MIN : RS_PROB_MIN + (float)(v - 1u) * ((RS_PROB_MAX - RS_PROB_MIN) / 32766.0f);
}

uint16_t rs_prob_to_value(float p);

/* Odds-update tables: table[v] = encode(odds^-1(odds(p_update) * odds(p(v)))) | marker. */
typedef struct rs_prob_tables {
    uint16_t *hit;
    uint16_t *miss;
} rs_prob_tables_t;

rs_status_t rs_prob_tables_init(rs_prob_tables_t *t, float hit_probability, float miss_probability,
                                rs_arena_t *arena);

#define RS_GRID_MAX_PYRAMID 6

typedef struct rs_grid {
    uint16_t *cells;     /* width * height, row-major, row 0 = lowest y */
    /* Optional max pyramid: level k (1..pyramid_levels) holds, per aligned 2^k block, an upper
     * bound of the cell values in it (raised on every update, never lowered until reset), so a
     * search can bound a box of offsets without precomputation. */
    uint16_t *pyramid[RS_GRID_MAX_PYRAMID + 1];
    uint32_t pyramid_width[RS_GRID_MAX_PYRAMID + 1];
    uint32_t pyramid_levels;
    uint32_t width;
    uint32_t height;
    float resolution_m;
    double origin_x_m;   /* lower-left corner of cell (0, 0) */
    double origin_y_m;
    int32_t min_ix, min_iy, max_ix, max_iy; /* bounds of known cells; min > max when empty */
} rs_grid_t;

/* Reserves a width x height grid from the arena. */
rs_status_t rs_grid_init(rs_grid_t *g, uint32_t width, uint32_t height, float resolution_m,
                         rs_arena_t *arena);

/* Adds the max pyramid (levels 1..levels) to an initialised grid. */
rs_status_t rs_grid_init_pyramid(rs_grid_t *g, uint32_t levels, rs_arena_t *arena);

/* Upper bound of the cell values (0x7FFF-masked, 0 = unknown) in level-k block (bx, by). */
static inline uint16_t rs_grid_block_max(const rs_grid_t *g, uint32_t k, int32_t bx, int32_t by)
{
    uint32_t w = g->pyramid_width[k];
    uint32_t h = (g->height + (1u << k) - 1u) >> k;
    if (bx < 0 || by < 0 || (uint32_t)bx >= w || (uint32_t)by >= h) {
        return 0;
    }
    return g->pyramid[k][(size_t)by * w + (size_t)bx];
}

/* Empties g and centres it on (cx, cy). */
void rs_grid_reset(rs_grid_t *g, double cx_m, double cy_m);

/* Inserts one scan: points already in the world frame, sensor at (sx, sy). Misses along each
 * ray (ray casting), a hit at each endpoint. `touched` is scratch for the cells updated, with room
 * for `touched_capacity` indices; updates beyond it are skipped (and counted in *skipped).
 * Returns the number of endpoints that fell outside the grid. */
uint32_t rs_grid_insert(rs_grid_t *g, const rs_prob_tables_t *t, double sx_m, double sy_m,
                        const rs_point2f_t *world_points, uint32_t n, uint32_t *touched,
                        uint32_t touched_capacity, uint32_t *skipped);

/* Where world (x, y) falls between cell centres: the lower-left cell and the fractions. */
static inline void rs_cell_centre_split(double x_m, double y_m, double origin_x_m, double origin_y_m,
                                        float resolution_m, int32_t *ix, int32_t *iy, float *tx, float *ty)
{
    double gx = (x_m - origin_x_m) / resolution_m - 0.5;
    double gy = (y_m - origin_y_m) / resolution_m - 0.5;
    double fx = floor(gx), fy = floor(gy);
    *ix = (int32_t)fx;
    *iy = (int32_t)fy;
    *tx = (float)(gx - fx);
    *ty = (float)(gy - fy);
}

/* Bilinear value of four cell-centre samples and, when dpdx is not NULL, its gradient per metre. */
static inline float rs_bilinear(float p00, float p10, float p01, float p11, float tx, float ty,
                                float resolution_m, float *dpdx, float *dpdy)
{
    float a = p00 + tx * (p10 - p00), b = p01 + tx * (p11 - p01);
    if (dpdx != NULL) {
        float inv = 1.0f / resolution_m;
        *dpdx = ((1.0f - ty) * (p10 - p00) + ty * (p11 - p01)) * inv;
        *dpdy = (b - a) * inv;
    }
    return a + ty * (b - a);
}

/* Bilinear probability at world (x, y) and its gradient; unknown and outside cells count as
 * RS_PROB_MIN. */
float rs_grid_interpolate(const rs_grid_t *g, double x_m, double y_m, float *dpdx, float *dpdy);

static inline float rs_grid_prob_at(const rs_grid_t *g, int32_t ix, int32_t iy)
{
    if (ix < 0 || iy < 0 || ix >= (int32_t)g->width || iy >= (int32_t)g->height) {
        return RS_PROB_MIN;
    }
    return rs_value_to_prob(g->cells[(size_t)iy * g->width + (size_t)ix]);
}

static inline int32_t rs_grid_cell_x(const rs_grid_t *g, double x_m)
{
    return (int32_t)floor((x_m - g->origin_x_m) / g->resolution_m);
}
static inline int32_t rs_grid_cell_y(const rs_grid_t *g, double y_m)
{
    return (int32_t)floor((y_m - g->origin_y_m) / g->resolution_m);
}

#endif

/*
 * Signed log-odds occupancy maps with compact cells (int8 or int16), as the Hector and RBPF
 * front-ends keep them: 0 = unknown, > 0 occupied, < 0 free. Log-odds add, so an update is one
 * saturating addition; each cell changes at most once per inserted scan (hits first, then misses),
 * tracked in a caller-supplied bitmap.
 * Cell (ix, iy) covers [origin + ix*res, origin + (ix+1)*res) in x, likewise y; y grows upward.
 */
#ifndef RS_INTERNAL_LOMAP_H
#define RS_INTERNAL_LOMAP_H

#include <math.h>
#include <string.h>

#include "internal/arena.h"
#include "internal/range_filter.h"
#include "rangeslam/rs_slam.h"

typedef struct rs_lomap {
    void *cells;          /* int8_t or int16_t per cell, row-major, row 0 = lowest y */
    uint32_t cell_bytes;  /* 1 or 2 */
    uint32_t width;
    uint32_t height;
    float resolution_m;
    double origin_x_m;    /* lower-left corner of cell (0, 0) */
    double origin_y_m;
    int32_t min_ix, min_iy, max_ix, max_iy; /* bounds of touched cells; min > max when empty */
} rs_lomap_t;

/* One scan's effect on a cell, in the map's cell units. */
typedef struct rs_lomap_update {
    int32_t hit;         /* added at an endpoint (> 0) */
    int32_t miss;        /* added along a ray (< 0) */
    int32_t hit_ceiling; /* a hit applies only while the cell is below this (Hector: 50 nats) */
    int32_t lo, hi;      /* saturation bounds */
} rs_lomap_update_t;

/* Makes m an empty width x height grid centred on the origin without cells (m->cells NULL): the
 * geometry and bounds record that other cell stores keep (tilemap.h). */
void rs_lomap_frame_init(rs_lomap_t *m, uint32_t width, uint32_t height, float resolution_m);

/* Widens m's bounds of touched cells to (ix, iy). */
static inline void rs_lomap_note_touched(rs_lomap_t *m, int32_t ix, int32_t iy)
{
    if (ix < m->min_ix) m->min_ix = ix;
    if (iy < m->min_iy) m->min_iy = iy;
    if (ix > m->max_ix) m->max_ix = ix;
    if (iy > m->max_iy) m->max_iy = iy;
}

/* Reserves a width x height map of cell_bytes cells (all unknown, centred on the origin) and
 * FILLS *m, which must not live in a measuring arena. RS_ERR_NO_MEMORY when short. */
rs_status_t rs_lomap_init(rs_lomap_t *m, uint32_t cell_bytes, uint32_t width, uint32_t height,
                          float resolution_m, rs_arena_t *arena);

/* Bytes of the marker bitmap rs_lomap_insert needs for a map of this size. */
static inline size_t rs_lomap_marks_bytes(uint32_t width, uint32_t height)
{
    return (size_t)((width + 7u) / 8u) * height;
}

/* Empties m and centres it on (cx, cy). O(cells). */
void rs_lomap_reset(rs_lomap_t *m, double cx_m, double cy_m);

/* Centres an empty map on (cx, cy) without touching its cells. O(1). */
static inline void rs_lomap_centre(rs_lomap_t *m, double cx_m, double cy_m)
{
    RS_ASSERT(m->min_ix > m->max_ix);
    m->origin_x_m = cx_m - 0.5 * m->width * m->resolution_m;
    m->origin_y_m = cy_m - 0.5 * m->height * m->resolution_m;
}

static inline int32_t rs_clamp_i32(int32_t v, int32_t lo, int32_t hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

/* Applies one scan's change `delta` to cell (ix, iy), inside the grid. */
typedef void (*rs_cell_touch_fn)(void *ctx, int32_t ix, int32_t iy, int32_t delta,
                                 const rs_lomap_update_t *u);

/* The scan insertion shared by every log-odds store: a hit at each endpoint inside the grid,
 * then misses along each ray (Bresenham from the sensor's cell, endpoint excluded, clipped to
 * the grid); each cell is touched at most once (marks, all zero on entry and on return). g gives
 * the geometry only: the cells are the store's.
 * RETURNS the number of endpoints outside the grid. Inline so the store's touch inlines too. */
static inline uint32_t rs_grid_insert_scan(const rs_lomap_t *g, const rs_lomap_update_t *u,
                                           double sx_m, double sy_m, const rs_point2f_t *pts,
                                           uint32_t n, uint8_t *marks, rs_cell_touch_fn touch,
                                           void *ctx)
{
    const int32_t w = (int32_t)g->width, h = (int32_t)g->height;
    const uint32_t stride = (g->width + 7u) / 8u;
    uint32_t outside = 0;
#define RS_GRID_CELL(v, o) ((int32_t)floor(((v) - (o)) / g->resolution_m))
#define RS_GRID_TOUCH(x, y, d)                                                                    \
    do {                                                                                           \
        uint8_t *mb_ = &marks[(size_t)(y) * stride + ((uint32_t)(x) >> 3)];                         \
        uint8_t bit_ = (uint8_t)(1u << ((uint32_t)(x) & 7u));                                       \
        if (!(*mb_ & bit_)) {                                                                      \
            *mb_ |= bit_;                                                                          \
            touch(ctx, (x), (y), (d), u);                                                          \
        }                                                                                          \
    } while (0)
    int32_t x0 = RS_GRID_CELL(sx_m, g->origin_x_m), y0 = RS_GRID_CELL(sy_m, g->origin_y_m);
    /* Every mark lies inside the box of the sensor and the endpoints: clear only that. */
    int32_t bx0 = rs_clamp_i32(x0, 0, w - 1), bx1 = bx0, by0 = rs_clamp_i32(y0, 0, h - 1), by1 = by0;
    for (uint32_t i = 0; i < n; ++i) {
        int32_t ix = RS_GRID_CELL(pts[i].x_m, g->origin_x_m), iy = RS_GRID_CELL(pts[i].y_m, g->origin_y_m);
        if (ix < 0 || iy < 0 || ix >= w || iy >= h) {
            outside++;
            ix = rs_clamp_i32(ix, 0, w - 1);
            iy = rs_clamp_i32(iy, 0, h - 1);
        } else {
            RS_GRID_TOUCH(ix, iy, u->hit);
        }
        if (ix < bx0) bx0 = ix;
        if (ix > bx1) bx1 = ix;
        if (iy < by0) by0 = iy;
        if (iy > by1) by1 = iy;
    }
    for (uint32_t i = 0; i < n; ++i) {
        int32_t x1 = RS_GRID_CELL(pts[i].x_m, g->origin_x_m), y1 = RS_GRID_CELL(pts[i].y_m, g->origin_y_m);
        int32_t dx = x1 > x0 ? x1 - x0 : x0 - x1, dy = y1 > y0 ? y0 - y1 : y1 - y0;
        int32_t stx = x0 < x1 ? 1 : -1, sty = y0 < y1 ? 1 : -1;
        int32_t err = dx + dy, x = x0, y = y0;
        while (x != x1 || y != y1) {
            if (x >= 0 && y >= 0 && x < w && y < h) {
                RS_GRID_TOUCH(x, y, u->miss);
            }
            int32_t e2 = 2 * err;
            if (e2 >= dy) { err += dy; x += stx; }
            if (e2 <= dx) { err += dx; y += sty; }
        }
    }
#undef RS_GRID_TOUCH
#undef RS_GRID_CELL
    uint32_t b0 = (uint32_t)bx0 >> 3, b1 = (uint32_t)bx1 >> 3;
    for (int32_t y = by0; y <= by1; ++y) {
        memset(&marks[(size_t)y * stride + b0], 0, b1 - b0 + 1u);
    }
    return outside;
}

/* Inserts one scan: world-frame endpoints seen from the sensor at (sx, sy). A hit at each
 * endpoint, misses along each ray (Bresenham, endpoint excluded, clipped to the map). `marks`
 * (rs_lomap_marks_bytes) must be all zero on entry and is all zero again on return.
 * Returns the number of endpoints outside the map. O(points x ray cells). */
uint32_t rs_lomap_insert(rs_lomap_t *m, const rs_lomap_update_t *u, double sx_m, double sy_m,
                         const rs_point2f_t *world_points, uint32_t n, uint8_t *marks);

static inline int32_t rs_lomap_cell_x(const rs_lomap_t *m, double x_m)
{
    return (int32_t)floor((x_m - m->origin_x_m) / m->resolution_m);
}
static inline int32_t rs_lomap_cell_y(const rs_lomap_t *m, double y_m)
{
    return (int32_t)floor((y_m - m->origin_y_m) / m->resolution_m);
}

/* Cell value, 0 (unknown) outside the map. */
static inline int32_t rs_lomap_get(const rs_lomap_t *m, int32_t ix, int32_t iy)
{
    if (ix < 0 || iy < 0 || ix >= (int32_t)m->width || iy >= (int32_t)m->height) {
        return 0;
    }
    size_t i = (size_t)iy * m->width + (size_t)ix;
    return m->cell_bytes == 1 ? (int32_t)((const int8_t *)m->cells)[i]
                              : (int32_t)((const int16_t *)m->cells)[i];
}

/* Extends a world-frame box (min_x, min_y, max_x, max_y; start from +inf, +inf, -inf, -inf). */
static inline void rs_box_add(double box[4], double x_m, double y_m)
{
    if (x_m < box[0]) box[0] = x_m;
    if (y_m < box[1]) box[1] = y_m;
    if (x_m > box[2]) box[2] = x_m;
    if (y_m > box[3]) box[3] = y_m;
}

/* A read-only view of a log-odds grid in whatever storage holds it (a dense rs_lomap, a tiled
 * map), for rendering and bounds. `get` returns a cell's value, 0 (unknown) outside the grid. */
typedef struct rs_grid_view {
    const void *grid, *store;
    int32_t (*get)(const struct rs_grid_view *v, int32_t ix, int32_t iy);
    float resolution_m;
    double origin_x_m, origin_y_m;
    int32_t min_ix, min_iy, max_ix, max_iy; /* bounds of touched cells; min > max when empty */
} rs_grid_view_t;

/* The view of m; it keeps a pointer to m. */
rs_grid_view_t rs_lomap_view(const rs_lomap_t *m);

/* Extends a world-frame bounding box (min_x, min_y, max_x, max_y) by the grid's known cells. */
void rs_grid_extend_bounds(const rs_grid_view_t *v, double box[4]);

/* Extends a world-frame bounding box (min_x, min_y, max_x, max_y) by the map's known cells. */
void rs_lomap_extend_bounds(const rs_lomap_t *m, double box[4]);

/* FILLS width/height/origin/resolution of r to cover box plus margin_cells. RS_ERR_STATE when
 * box is empty (min > max), RS_ERR_INVALID_ARG for res_m <= 0. */
rs_status_t rs_lomap_box_to_raster(const double box[4], float res_m, uint32_t margin_cells,
                                   rs_map_raster_t *r);

/* Renders m into r (ROS trinary: 0 occupied, 254 free, 205 unknown, row 0 at the top). Every
 * raster cell takes the most occupied state among the map cells it covers, or the map cell under
 * its centre when finer than the map. Uses r->scratch. O(raster cells + map known cells). */
rs_status_t rs_lomap_render(const rs_lomap_t *m, rs_map_raster_t *r);

/* rs_lomap_render for any grid view. */
rs_status_t rs_grid_render(const rs_grid_view_t *v, rs_map_raster_t *r);

#endif

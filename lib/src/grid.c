#include "internal/grid.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

uint16_t rs_prob_to_value(float p)
{
    if (p < RS_PROB_MIN) p = RS_PROB_MIN;
    if (p > RS_PROB_MAX) p = RS_PROB_MAX;
    return (uint16_t)(lroundf((p - RS_PROB_MIN) * (32766.0f / (RS_PROB_MAX - RS_PROB_MIN))) + 1);
}

static float odds(float p) { return p / (1.0f - p); }
static float prob_from_odds(float o) { return o / (1.0f + o); }

static void fill_table(uint16_t *table, float p_update)
{
    float o = odds(p_update);
    table[0] = (uint16_t)(rs_prob_to_value(p_update) | RS_UPDATE_MARKER);
    for (uint32_t v = 1; v < RS_TABLE_SIZE; ++v) {
        float p = prob_from_odds(o * odds(rs_value_to_prob((uint16_t)v)));
        table[v] = (uint16_t)(rs_prob_to_value(p) | RS_UPDATE_MARKER);
    }
}

rs_status_t rs_prob_tables_init(rs_prob_tables_t *t, float hit_probability, float miss_probability,
                                rs_arena_t *arena)
{
    t->hit = RS_ARENA_NEW(arena, uint16_t, RS_TABLE_SIZE);
    t->miss = RS_ARENA_NEW(arena, uint16_t, RS_TABLE_SIZE);
    RS_VERIFY(t->hit != NULL && t->miss != NULL, RS_ERR_NO_MEMORY);
    if (arena->base != NULL) {
        fill_table(t->hit, hit_probability);
        fill_table(t->miss, miss_probability);
    }
    return RS_OK;
}

rs_status_t rs_grid_init(rs_grid_t *g, uint32_t width, uint32_t height, float resolution_m,
                         rs_arena_t *arena)
{
    g->cells = RS_ARENA_NEW(arena, uint16_t, (size_t)width * height);
    RS_VERIFY(g->cells != NULL, RS_ERR_NO_MEMORY);
    g->width = width;
    g->height = height;
    g->pyramid_levels = 0;
    g->resolution_m = resolution_m;
    g->min_ix = g->min_iy = INT32_MAX;
    g->max_ix = g->max_iy = INT32_MIN;
    return RS_OK;
}

static size_t pyramid_cells(const rs_grid_t *g, uint32_t k)
{
    size_t w = (g->width + (1u << k) - 1u) >> k, h = (g->height + (1u << k) - 1u) >> k;
    return w * h;
}

rs_status_t rs_grid_init_pyramid(rs_grid_t *g, uint32_t levels, rs_arena_t *arena)
{
    RS_VERIFY(levels <= RS_GRID_MAX_PYRAMID, RS_ERR_INVALID_ARG);
    for (uint32_t k = 1; k <= levels; ++k) {
        g->pyramid[k] = RS_ARENA_NEW(arena, uint16_t, pyramid_cells(g, k));
        RS_VERIFY(g->pyramid[k] != NULL, RS_ERR_NO_MEMORY);
        g->pyramid_width[k] = (g->width + (1u << k) - 1u) >> k;
    }
    g->pyramid_levels = levels;
    return RS_OK;
}

void rs_grid_reset(rs_grid_t *g, double cx_m, double cy_m)
{
    memset(g->cells, 0, sizeof(uint16_t) * (size_t)g->width * g->height);
    for (uint32_t k = 1; k <= g->pyramid_levels; ++k) {
        memset(g->pyramid[k], 0, sizeof(uint16_t) * pyramid_cells(g, k));
    }
    g->origin_x_m = cx_m - 0.5 * g->width * g->resolution_m;
    g->origin_y_m = cy_m - 0.5 * g->height * g->resolution_m;
    g->min_ix = g->min_iy = INT32_MAX;
    g->max_ix = g->max_iy = INT32_MIN;
}

static inline void apply(rs_grid_t *g, const uint16_t *table, int32_t ix, int32_t iy,
                         uint32_t *touched, uint32_t cap, uint32_t *n_touched, uint32_t *skipped)
{
    size_t idx = (size_t)iy * g->width + (size_t)ix;
    uint16_t v = g->cells[idx];
    if (v & RS_UPDATE_MARKER) {
        return;
    }
    if (*n_touched >= cap) {
        (*skipped)++;
        return;
    }
    uint16_t nv = table[v];
    g->cells[idx] = nv;
    touched[(*n_touched)++] = (uint32_t)idx;
    nv &= 0x7FFFu;
    for (uint32_t k = 1; k <= g->pyramid_levels; ++k) {
        uint16_t *b = &g->pyramid[k][(size_t)((uint32_t)iy >> k) * g->pyramid_width[k] + ((uint32_t)ix >> k)];
        if (*b < nv) *b = nv;
    }
    if (ix < g->min_ix) g->min_ix = ix;
    if (iy < g->min_iy) g->min_iy = iy;
    if (ix > g->max_ix) g->max_ix = ix;
    if (iy > g->max_iy) g->max_iy = iy;
}

uint32_t rs_grid_insert(rs_grid_t *g, const rs_prob_tables_t *t, double sx_m, double sy_m,
                        const rs_point2f_t *pts, uint32_t n, uint32_t *touched, uint32_t cap,
                        uint32_t *skipped)
{
    uint32_t n_touched = 0, outside = 0;
    const int32_t w = (int32_t)g->width, h = (int32_t)g->height;
    for (uint32_t i = 0; i < n; ++i) {
        int32_t ix = rs_grid_cell_x(g, pts[i].x_m), iy = rs_grid_cell_y(g, pts[i].y_m);
        if (ix < 0 || iy < 0 || ix >= w || iy >= h) {
            outside++;
            continue;
        }
        apply(g, t->hit, ix, iy, touched, cap, &n_touched, skipped);
    }
    /* Misses: Bresenham from the sensor cell to each endpoint, endpoint excluded. Cells outside
     * the grid are clipped, so rays from a sensor near the border still clear what they cross. */
    int32_t x0 = rs_grid_cell_x(g, sx_m), y0 = rs_grid_cell_y(g, sy_m);
    for (uint32_t i = 0; i < n; ++i) {
        int32_t x1 = rs_grid_cell_x(g, pts[i].x_m), y1 = rs_grid_cell_y(g, pts[i].y_m);
        int32_t dx = abs(x1 - x0), dy = -abs(y1 - y0);
        int32_t stx = x0 < x1 ? 1 : -1, sty = y0 < y1 ? 1 : -1;
        int32_t err = dx + dy, x = x0, y = y0;
        while (x != x1 || y != y1) {
            if (x >= 0 && y >= 0 && x < w && y < h) {
                apply(g, t->miss, x, y, touched, cap, &n_touched, skipped);
            }
            int32_t e2 = 2 * err;
            if (e2 >= dy) { err += dy; x += stx; }
            if (e2 <= dx) { err += dx; y += sty; }
        }
    }
    for (uint32_t k = 0; k < n_touched; ++k) {
        g->cells[touched[k]] &= (uint16_t)~RS_UPDATE_MARKER;
    }
    return outside;
}

float rs_grid_interpolate(const rs_grid_t *g, double x_m, double y_m, float *dpdx, float *dpdy)
{
    int32_t ix, iy;
    float tx, ty;
    rs_cell_centre_split(x_m, y_m, g->origin_x_m, g->origin_y_m, g->resolution_m, &ix, &iy, &tx, &ty);
    return rs_bilinear(rs_grid_prob_at(g, ix, iy), rs_grid_prob_at(g, ix + 1, iy), rs_grid_prob_at(g, ix, iy + 1),
                       rs_grid_prob_at(g, ix + 1, iy + 1), tx, ty, g->resolution_m, dpdx, dpdy);
}

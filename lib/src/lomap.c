#include "internal/lomap.h"

#include <string.h>

rs_status_t rs_lomap_init(rs_lomap_t *m, uint32_t cell_bytes, uint32_t width, uint32_t height,
                          float resolution_m, rs_arena_t *arena)
{
    RS_ASSERT(cell_bytes == 1u || cell_bytes == 2u);
    rs_lomap_frame_init(m, width, height, resolution_m);
    m->cells = rs_arena_alloc(arena, (size_t)cell_bytes * width * height);
    RS_VERIFY(m->cells != NULL, RS_ERR_NO_MEMORY);
    m->cell_bytes = cell_bytes;
    return RS_OK;
}

void rs_lomap_frame_init(rs_lomap_t *m, uint32_t width, uint32_t height, float resolution_m)
{
    m->cells = NULL;
    m->cell_bytes = 1u;
    m->width = width;
    m->height = height;
    m->resolution_m = resolution_m;
    m->origin_x_m = -0.5 * width * resolution_m;
    m->origin_y_m = -0.5 * height * resolution_m;
    m->min_ix = m->min_iy = INT32_MAX;
    m->max_ix = m->max_iy = INT32_MIN;
}

void rs_lomap_reset(rs_lomap_t *m, double cx_m, double cy_m)
{
    memset(m->cells, 0, (size_t)m->cell_bytes * m->width * m->height);
    m->origin_x_m = cx_m - 0.5 * m->width * m->resolution_m;
    m->origin_y_m = cy_m - 0.5 * m->height * m->resolution_m;
    m->min_ix = m->min_iy = INT32_MAX;
    m->max_ix = m->max_iy = INT32_MIN;
}

/* Applies one update to a cell; the caller's marks already keep it to one change per scan. */
static void lomap_touch(void *ctx, int32_t ix, int32_t iy, int32_t delta, const rs_lomap_update_t *u)
{
    rs_lomap_t *m = (rs_lomap_t *)ctx;
    size_t i = (size_t)iy * m->width + (size_t)ix;
    int32_t v = m->cell_bytes == 1 ? (int32_t)((int8_t *)m->cells)[i] : (int32_t)((int16_t *)m->cells)[i];
    if (delta > 0 && v >= u->hit_ceiling) {
        return;
    }
    v = rs_clamp_i32(v + delta, u->lo, u->hi);
    if (m->cell_bytes == 1) {
        ((int8_t *)m->cells)[i] = (int8_t)v;
    } else {
        ((int16_t *)m->cells)[i] = (int16_t)v;
    }
    rs_lomap_note_touched(m, ix, iy);
}

uint32_t rs_lomap_insert(rs_lomap_t *m, const rs_lomap_update_t *u, double sx_m, double sy_m,
                         const rs_point2f_t *pts, uint32_t n, uint8_t *marks)
{
    return rs_grid_insert_scan(m, u, sx_m, sy_m, pts, n, marks, lomap_touch, m);
}

static int32_t lomap_view_get(const rs_grid_view_t *v, int32_t ix, int32_t iy)
{
    return rs_lomap_get((const rs_lomap_t *)v->grid, ix, iy);
}

rs_grid_view_t rs_lomap_view(const rs_lomap_t *m)
{
    rs_grid_view_t v = {m, NULL, lomap_view_get, m->resolution_m, m->origin_x_m, m->origin_y_m,
                        m->min_ix, m->min_iy, m->max_ix, m->max_iy};
    return v;
}

void rs_grid_extend_bounds(const rs_grid_view_t *v, double box[4])
{
    if (v->min_ix > v->max_ix) {
        return;
    }
    double x0 = v->origin_x_m + v->min_ix * (double)v->resolution_m;
    double y0 = v->origin_y_m + v->min_iy * (double)v->resolution_m;
    double x1 = v->origin_x_m + (v->max_ix + 1) * (double)v->resolution_m;
    double y1 = v->origin_y_m + (v->max_iy + 1) * (double)v->resolution_m;
    if (x0 < box[0]) box[0] = x0;
    if (y0 < box[1]) box[1] = y0;
    if (x1 > box[2]) box[2] = x1;
    if (y1 > box[3]) box[3] = y1;
}

void rs_lomap_extend_bounds(const rs_lomap_t *m, double box[4])
{
    rs_grid_view_t v = rs_lomap_view(m);
    rs_grid_extend_bounds(&v, box);
}

rs_status_t rs_lomap_box_to_raster(const double box[4], float res_m, uint32_t margin_cells,
                                   rs_map_raster_t *r)
{
    RS_VERIFY(r != NULL && box != NULL, RS_ERR_INVALID_ARG);
    RS_VERIFY(res_m > 0.0f && isfinite(res_m), RS_ERR_INVALID_ARG);
    RS_VERIFY(box[0] <= box[2] && box[1] <= box[3], RS_ERR_STATE);
    double w = ceil((box[2] - box[0]) / res_m), h = ceil((box[3] - box[1]) / res_m);
    double side_max = 65535.0 - 2.0 * margin_cells;
    RS_VERIFY(w <= side_max && h <= side_max, RS_ERR_INVALID_ARG);
    r->width = (uint32_t)(w < 1.0 ? 1.0 : w) + 2u * margin_cells;
    r->height = (uint32_t)(h < 1.0 ? 1.0 : h) + 2u * margin_cells;
    r->resolution_m = res_m;
    r->origin_x_m = box[0] - (double)margin_cells * res_m;
    r->origin_y_m = box[1] - (double)margin_cells * res_m;
    return RS_OK;
}

enum { STATE_UNKNOWN = 0, STATE_FREE = 1, STATE_OCCUPIED = 2 };

static inline int16_t cell_state(int32_t v)
{
    return v > 0 ? STATE_OCCUPIED : (v < 0 ? STATE_FREE : STATE_UNKNOWN);
}

static inline int32_t view_cell_x(const rs_grid_view_t *v, double x_m)
{
    return (int32_t)floor((x_m - v->origin_x_m) / v->resolution_m);
}
static inline int32_t view_cell_y(const rs_grid_view_t *v, double y_m)
{
    return (int32_t)floor((y_m - v->origin_y_m) / v->resolution_m);
}

rs_status_t rs_lomap_render(const rs_lomap_t *m, rs_map_raster_t *r)
{
    RS_VERIFY(m != NULL, RS_ERR_INVALID_ARG);
    rs_grid_view_t v = rs_lomap_view(m);
    return rs_grid_render(&v, r);
}

rs_status_t rs_grid_render(const rs_grid_view_t *v, rs_map_raster_t *r)
{
    RS_VERIFY(v != NULL && r != NULL && r->cells != NULL && r->scratch != NULL, RS_ERR_INVALID_ARG);
    RS_VERIFY(r->width > 0 && r->height > 0 && r->resolution_m > 0.0f, RS_ERR_INVALID_ARG);
    const double rres = r->resolution_m, mres = v->resolution_m;
    /* Pass 1: the map cell under each raster cell's centre (covers rasters finer than the map). */
    for (uint32_t ry = 0; ry < r->height; ++ry) {
        double y = r->origin_y_m + (ry + 0.5) * rres;
        int32_t iy = view_cell_y(v, y);
        for (uint32_t rx = 0; rx < r->width; ++rx) {
            double x = r->origin_x_m + (rx + 0.5) * rres;
            r->scratch[(size_t)ry * r->width + rx] = cell_state(v->get(v, view_cell_x(v, x), iy));
        }
    }
    /* Pass 2: the most occupied known map cell inside each raster cell (coarser rasters). */
    if (v->min_ix <= v->max_ix) {
        for (int32_t iy = v->min_iy; iy <= v->max_iy; ++iy) {
            double y = v->origin_y_m + (iy + 0.5) * mres;
            double fy = floor((y - r->origin_y_m) / rres);
            if (fy < 0.0 || fy >= (double)r->height) continue;
            for (int32_t ix = v->min_ix; ix <= v->max_ix; ++ix) {
                double x = v->origin_x_m + (ix + 0.5) * mres;
                double fx = floor((x - r->origin_x_m) / rres);
                if (fx < 0.0 || fx >= (double)r->width) continue;
                int16_t s = cell_state(v->get(v, ix, iy));
                int16_t *d = &r->scratch[(size_t)fy * r->width + (size_t)fx];
                if (s > *d) *d = s;
            }
        }
    }
    static const uint8_t k_value[3] = {205u, 254u, 0u};
    for (uint32_t ry = 0; ry < r->height; ++ry) {
        uint8_t *row = &r->cells[(size_t)(r->height - 1u - ry) * r->width];
        for (uint32_t rx = 0; rx < r->width; ++rx) {
            row[rx] = k_value[r->scratch[(size_t)ry * r->width + rx]];
        }
    }
    return RS_OK;
}

#include "internal/raster.h"

#include <math.h>
#include <string.h>

#include "internal/math2d.h"

/* Log-odds increments in 1/64 units; clamped so a wall seen a thousand times can still be
 * cleared by a thousand misses, no more. */
#define RASTER_HIT 56   /* ~ logit(0.7) * 64 */
#define RASTER_MISS 26  /* ~ -logit(0.4) * 64 */
#define RASTER_LIMIT 32000

void rs_bounds_reset(rs_bounds_t *b)
{
    b->min_x = b->min_y = 0.0;
    b->max_x = b->max_y = 0.0;
    b->empty = 1;
}

void rs_bounds_extend(rs_bounds_t *b, double x, double y)
{
    if (b->empty) {
        b->min_x = b->max_x = x;
        b->min_y = b->max_y = y;
        b->empty = 0;
        return;
    }
    if (x < b->min_x) b->min_x = x;
    if (y < b->min_y) b->min_y = y;
    if (x > b->max_x) b->max_x = x;
    if (y > b->max_y) b->max_y = y;
}

rs_status_t rs_bounds_to_raster(const rs_bounds_t *b, float res_m, uint32_t margin, rs_map_raster_t *r)
{
    RS_VERIFY(b != NULL && r != NULL && res_m > 0.0f, RS_ERR_INVALID_ARG);
    RS_VERIFY(!b->empty, RS_ERR_STATE);
    double w = ceil((b->max_x - b->min_x) / res_m) + 1.0 + 2.0 * margin;
    double h = ceil((b->max_y - b->min_y) / res_m) + 1.0 + 2.0 * margin;
    RS_VERIFY(w < 65536.0 && h < 65536.0, RS_ERR_CAPACITY);
    r->width = (uint32_t)w;
    r->height = (uint32_t)h;
    r->resolution_m = res_m;
    r->origin_x_m = floor(b->min_x / res_m) * res_m - (double)margin * res_m;
    r->origin_y_m = floor(b->min_y / res_m) * res_m - (double)margin * res_m;
    return RS_OK;
}

rs_status_t rs_raster_begin(rs_map_raster_t *r)
{
    RS_VERIFY(r != NULL && r->scratch != NULL && r->cells != NULL, RS_ERR_INVALID_ARG);
    RS_VERIFY(r->width > 0 && r->height > 0 && r->resolution_m > 0.0f, RS_ERR_INVALID_ARG);
    memset(r->scratch, 0, sizeof(int16_t) * (size_t)r->width * r->height);
    return RS_OK;
}

static inline void bump(rs_map_raster_t *r, int32_t x, int32_t y, int32_t delta)
{
    if (x < 0 || y < 0 || x >= (int32_t)r->width || y >= (int32_t)r->height) {
        return;
    }
    int16_t *c = &r->scratch[(size_t)y * r->width + (size_t)x];
    int32_t v = *c + delta;
    if (v > RASTER_LIMIT) v = RASTER_LIMIT;
    if (v < -RASTER_LIMIT) v = -RASTER_LIMIT;
    /* Keep 0 for "never observed": an observed cell is never exactly 0. */
    if (v == 0) v = delta > 0 ? 1 : -1;
    *c = (int16_t)v;
}

void rs_raster_add_scan(rs_map_raster_t *r, rs_pose2_t pose, const rs_point2f_t *pts, uint32_t n)
{
    const double inv = 1.0 / r->resolution_m;
    const double c = cos(pose.yaw_rad), s = sin(pose.yaw_rad);
    int32_t x0 = (int32_t)floor((pose.x_m - r->origin_x_m) * inv);
    int32_t y0 = (int32_t)floor((pose.y_m - r->origin_y_m) * inv);
    for (uint32_t i = 0; i < n; ++i) {
        double wx = pose.x_m + c * pts[i].x_m - s * pts[i].y_m;
        double wy = pose.y_m + s * pts[i].x_m + c * pts[i].y_m;
        int32_t x1 = (int32_t)floor((wx - r->origin_x_m) * inv);
        int32_t y1 = (int32_t)floor((wy - r->origin_y_m) * inv);
        int32_t dx = x1 > x0 ? x1 - x0 : x0 - x1, dy = y1 > y0 ? y0 - y1 : y1 - y0;
        int32_t sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
        int32_t err = dx + dy, x = x0, y = y0;
        while (x != x1 || y != y1) {
            bump(r, x, y, -RASTER_MISS);
            int32_t e2 = 2 * err;
            if (e2 >= dy) { err += dy; x += sx; }
            if (e2 <= dx) { err += dx; y += sy; }
        }
        bump(r, x1, y1, RASTER_HIT);
    }
}

void rs_raster_end(rs_map_raster_t *r)
{
    const uint32_t w = r->width, h = r->height;
    for (uint32_t y = 0; y < h; ++y) {
        const int16_t *src = &r->scratch[(size_t)y * w];
        uint8_t *dst = &r->cells[(size_t)(h - 1u - y) * w]; /* row 0 = top */
        for (uint32_t x = 0; x < w; ++x) {
            int16_t v = src[x];
            dst[x] = v == 0 ? 205u : (v > 0 ? 0u : 254u);
        }
    }
}

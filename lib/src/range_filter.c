#include "internal/range_filter.h"

#include <math.h>
#include <string.h>

rs_status_t rs_range_filter_init(rs_range_filter_t *f, const rs_range_filter_config_t *cfg,
                                 uint32_t max_beams, rs_arena_t *arena)
{
    RS_VERIFY(f != NULL && cfg != NULL && max_beams > 0, RS_ERR_INVALID_ARG);
    uint32_t size = 16;
    while (size < 2u * max_beams) {
        size <<= 1;
    }
    f->cfg = *cfg;
    f->max_beams = max_beams;
    f->table_mask = size - 1u;
    f->table = RS_ARENA_NEW(arena, uint64_t, size);
    f->keep = RS_ARENA_NEW(arena, uint8_t, max_beams);
    RS_VERIFY(f->table != NULL && f->keep != NULL, RS_ERR_NO_MEMORY);
    return RS_OK;
}

/* NaN for every "no return" encoding except the declared maximum (counted apart by the caller). */
static float beam_range(const rs_scan_t *scan, uint32_t i)
{
    float r = scan->range_m[i];
    return (isfinite(r) && r > 0.0f) ? r : NAN;
}

static int is_no_return(const rs_scan_t *scan, float r)
{
    return isnan(r) || (scan->max_range_m > 0.0f && r >= scan->max_range_m);
}

/* A mixed pixel sits between a near and a far surface: far from both neighbours, or in the
 * middle of a depth step that its neighbours span. */
static int is_flying_pixel(const rs_scan_t *scan, uint32_t i, float jump)
{
    if (i == 0 || i + 1 >= scan->num_beams) {
        return 0;
    }
    float a = beam_range(scan, i - 1), r = beam_range(scan, i), b = beam_range(scan, i + 1);
    if (is_no_return(scan, a) || is_no_return(scan, b)) {
        return 0;
    }
    float da = fabsf(r - a), db = fabsf(r - b);
    if (da > jump && db > jump) {
        return 1;
    }
    float lo = a < b ? a : b, hi = a < b ? b : a;
    return (hi - lo > 2.0f * jump) && r > lo + 0.25f * jump && r < hi - 0.25f * jump;
}

rs_status_t rs_range_filter_apply(rs_range_filter_t *f, const rs_scan_t *scan,
                                  rs_point2f_t *points, rs_filter_counts_t *counts)
{
    RS_VERIFY(f != NULL && scan != NULL && points != NULL && counts != NULL, RS_ERR_INVALID_ARG);
    RS_VERIFY(scan->num_beams <= f->max_beams, RS_ERR_BAD_INPUT);
    RS_VERIFY(scan->num_beams == 0 || scan->range_m != NULL, RS_ERR_INVALID_ARG);
    const rs_range_filter_config_t *c = &f->cfg;
    counts->beams_in += scan->num_beams;
    uint32_t n = 0;
    for (uint32_t i = 0; i < scan->num_beams; ++i) {
        float r = beam_range(scan, i);
        if (isnan(r)) {
            counts->invalid++;
            continue;
        }
        if (scan->max_range_m > 0.0f && r >= scan->max_range_m) {
            counts->no_return++;
            continue;
        }
        if (r < c->min_range_m || r > c->max_range_m) {
            counts->out_of_range++;
            continue;
        }
        if (c->min_amplitude > 0.0f && scan->amplitude != NULL && !(scan->amplitude[i] >= c->min_amplitude)) {
            counts->low_amplitude++;
            continue;
        }
        if (c->flying_pixel_max_jump_m > 0.0f && is_flying_pixel(scan, i, c->flying_pixel_max_jump_m)) {
            counts->flying_pixel++;
            continue;
        }
        double a = scan->angle_rad != NULL
                       ? (double)scan->angle_rad[i]
                       : (double)scan->angle_min_rad + (double)i * (double)scan->angle_increment_rad;
        if (!isfinite(a)) {
            counts->invalid++;
            continue;
        }
        points[n].x_m = (float)((double)r * cos(a));
        points[n].y_m = (float)((double)r * sin(a));
        ++n;
    }
    uint32_t kept = rs_voxel_filter(f, points, n, c->voxel_filter_size_m);
    counts->voxel_merged += n - kept;
    return (rs_status_t)kept;
}

static uint64_t voxel_key(float x, float y, float inv)
{
    int64_t ix = (int64_t)floorf(x * inv) + (1ll << 30);
    int64_t iy = (int64_t)floorf(y * inv) + (1ll << 30);
    return ((uint64_t)ix << 32) ^ (uint64_t)iy ^ 0x8000000000000000ull; /* never 0 */
}

uint32_t rs_voxel_filter(rs_range_filter_t *f, rs_point2f_t *points, uint32_t n, float voxel_size_m)
{
    if (voxel_size_m <= 0.0f || n == 0) {
        return n;
    }
    RS_ASSERT(n <= f->max_beams);
    memset(f->table, 0, sizeof(uint64_t) * ((size_t)f->table_mask + 1u));
    float inv = 1.0f / voxel_size_m;
    uint32_t out = 0;
    for (uint32_t i = 0; i < n; ++i) {
        uint64_t key = voxel_key(points[i].x_m, points[i].y_m, inv);
        uint32_t h = (uint32_t)((key * 0x9E3779B97F4A7C15ull) >> 32) & f->table_mask;
        int seen = 0;
        while (f->table[h] != 0) {
            if (f->table[h] == key) {
                seen = 1;
                break;
            }
            h = (h + 1u) & f->table_mask;
        }
        if (!seen) {
            f->table[h] = key;
            points[out++] = points[i];
        }
    }
    return out;
}

#include "internal/field_match.h"

#include <math.h>
#include <string.h>

#include "internal/math2d.h"

static size_t plane_bytes(uint32_t w, uint32_t h) { return ((size_t)w * h + 15u) & ~(size_t)15u; }

size_t rs_field_stack_bytes(uint32_t w, uint32_t h, uint32_t levels) { return plane_bytes(w, h) * levels; }

static const uint8_t *plane(const rs_grid8_t *f, const uint8_t *stack, uint32_t k)
{
    return k == 0 ? f->cells : stack + plane_bytes(f->width, f->height) * (k - 1u);
}

/* out[x] = max(in[x], in[x + s]); the last s cells keep their own value. */
static void shift_max(const uint8_t *restrict in, uint8_t *restrict out, size_t w, size_t s)
{
    size_t x = 0;
    /* Fixed-length blocks: compilers vectorise these even at their cheapest cost model. */
    for (; x + 16 + s <= w; x += 16) {
        for (size_t j = 0; j < 16; ++j) out[x + j] = in[x + j] > in[x + j + s] ? in[x + j] : in[x + j + s];
    }
    for (; x + s < w; ++x) out[x] = in[x] > in[x + s] ? in[x] : in[x + s];
    for (; x < w; ++x) out[x] = in[x];
}

/* out[x] = max(out[x], other[x]) for two distinct rows. */
static void max_into(uint8_t *restrict out, const uint8_t *restrict other, size_t w)
{
    size_t x = 0;
    for (; x + 16 <= w; x += 16) {
        for (size_t j = 0; j < 16; ++j) out[x + j] = out[x + j] > other[x + j] ? out[x + j] : other[x + j];
    }
    for (; x < w; ++x) out[x] = out[x] > other[x] ? out[x] : other[x];
}

void rs_field_build_stack(const rs_grid8_t *f, uint32_t levels, uint8_t *stack)
{
    const size_t w = f->width, h = f->height;
    for (uint32_t k = 1; k <= levels; ++k) {
        const uint8_t *src = plane(f, stack, k - 1u);
        uint8_t *dst = (uint8_t *)plane(f, stack, k);
        const size_t s = (size_t)1 << (k - 1u);
        /* Level k at (x, y) = max of level k-1 over (x | x+s) x (y | y+s), so by induction the
         * max over 2^k x 2^k; the right and top edges keep what they have. */
        for (size_t y = 0; y < h; ++y) shift_max(src + y * w, dst + y * w, w, s);
        /* Ascending y: row y + s is not yet modified when row y reads it. */
        for (size_t y = 0; y + s < h; ++y) max_into(dst + y * w, dst + (y + s) * w, w);
    }
}

/* The largest penalty exp(-(wt |t| + rot)^2) over a box of w x w offsets from (dx, dy): at the
 * box's offset nearest the prior, so bound x factor bounds every offset inside. */
static float box_penalty(double wt_per_cell, double rot_term, int32_t dx, int32_t dy, int32_t w)
{
    if (wt_per_cell == 0.0 && rot_term == 0.0) return 1.0f;
    int32_t mx = dx > 0 ? dx : (dx + w - 1 < 0 ? -(dx + w - 1) : 0);
    int32_t my = dy > 0 ? dy : (dy + w - 1 < 0 ? -(dy + w - 1) : 0);
    double p = wt_per_cell * sqrt((double)mx * mx + (double)my * my) + rot_term;
    return (float)exp(-p * p);
}

static uint32_t sum_at(const uint8_t *pl, const int32_t *idx, uint32_t m, int32_t off)
{
    uint32_t sum = 0;
    for (uint32_t i = 0; i < m; ++i) sum += pl[idx[i] + off];
    return sum;
}

typedef struct field_bound_ctx {
    const rs_grid8_t *f;
    const uint8_t *stack;
    const int32_t *idx;
    uint32_t m;
    float norm;
    double wt_cell;
    double rot_term;
} field_bound_ctx_t;

/* One lookup per point at the box's level, times the penalty's largest value over the box. */
static float field_bound(const void *ctx, int32_t level, int32_t dx, int32_t dy)
{
    const field_bound_ctx_t *c = ctx;
    const int32_t w = (int32_t)c->f->width;
    return (float)sum_at(plane(c->f, c->stack, (uint32_t)level), c->idx, c->m, dy * w + dx) * c->norm *
           box_penalty(c->wt_cell, c->rot_term, dx, dy, 1 << level);
}

rs_bnb_result_t rs_field_match(const rs_grid8_t *f, const uint8_t *stack, uint32_t levels,
                               const rs_point2f_t *points, uint32_t n, rs_pose2_t prior,
                               float linear_window_m, float angular_window_rad, double step,
                               float translation_cost_weight, float rotation_cost_weight,
                               rs_bnb_scratch_t *scr)
{
    rs_bnb_result_t result = {prior, 0.0f, 0};
    if (n == 0 || n > scr->max_points || !(step > 0.0)) return result;
    const float res = f->resolution_m;
    const double inv = 1.0 / res;
    const int32_t w = (int32_t)f->width, h = (int32_t)f->height;
    const int32_t lin = (int32_t)ceil(linear_window_m / res);
    const int32_t top = (int32_t)levels;
    int32_t nang = (int32_t)ceil(angular_window_rad / step);
    if (nang > 0) step = angular_window_rad / nang;
    const double wt_cell = (double)translation_cost_weight * res;
    const float norm = 1.0f / (255.0f * (float)n);
    float best = 0.0f;
    int32_t *idx = scr->cells;
    /* Angles from the prior outward, so a good early best prunes the rest. */
    for (int32_t k = 0; k <= 2 * nang; ++k) {
        const int32_t a = (k & 1) ? (k + 1) / 2 : -(k / 2);
        const double yaw = prior.yaw_rad + a * step;
        const double rot_term = (double)rotation_cost_weight * fabs(a * step);
        if (box_penalty(0.0, rot_term, 0, 0, 1) <= best) continue; /* no offset can beat the best */
        const double c = cos(yaw), s = sin(yaw);
        uint32_t m = 0;
        for (uint32_t i = 0; i < n; ++i) {
            double wx = prior.x_m + c * points[i].x_m - s * points[i].y_m;
            double wy = prior.y_m + s * points[i].x_m + c * points[i].y_m;
            double fx = floor((wx - f->origin_x_m) * inv), fy = floor((wy - f->origin_y_m) * inv);
            /* Only points inside the field at every offset: no bounds checks in the inner loop. */
            if (fx - lin < 0.0 || fy - lin < 0.0 || fx + lin >= (double)w || fy + lin >= (double)h) continue;
            idx[m++] = (int32_t)fy * w + (int32_t)fx;
        }
        if (m == 0) continue;
        const field_bound_ctx_t ctx = {f, stack, idx, m, norm, wt_cell, rot_term};
        rs_bnb_candidate_t win;
        if (rs_bnb_search_offsets(scr, lin, top, field_bound, &ctx, &best, &win)) rs_bnb_take(&result, prior, &win, yaw, res);
    }
    return result;
}

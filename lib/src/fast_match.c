#include "internal/fast_match.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "internal/math2d.h"
#include "internal/scan_match.h"

static inline float g8_at(const rs_grid8_t *g, int32_t x, int32_t y)
{
    if (x < 0 || y < 0 || x >= (int32_t)g->width || y >= (int32_t)g->height) {
        return 0.0f;
    }
    return (float)g->cells[(size_t)y * g->width + (size_t)x] * (1.0f / 255.0f);
}

float rs_sample_grid8(const void *grid, double x_m, double y_m, float *dpdx, float *dpdy)
{
    const rs_grid8_t *g = (const rs_grid8_t *)grid;
    int32_t ix, iy;
    float tx, ty;
    rs_cell_centre_split(x_m, y_m, g->origin_x_m, g->origin_y_m, g->resolution_m, &ix, &iy, &tx, &ty);
    return rs_bilinear(g8_at(g, ix, iy), g8_at(g, ix + 1, iy), g8_at(g, ix, iy + 1), g8_at(g, ix + 1, iy + 1), tx,
                       ty, g->resolution_m, dpdx, dpdy);
}

static size_t level_dim(uint32_t d, uint32_t k) { return ((size_t)d + (1u << k) - 1u) >> k; }

size_t rs_grid8_pyramid_bytes(uint32_t w, uint32_t h, uint32_t levels)
{
    size_t total = 0;
    for (uint32_t k = 1; k <= levels; ++k) {
        total += 2u * ((level_dim(w, k) * level_dim(h, k) + 15u) & ~(size_t)15u); /* level k + its bound */
    }
    return total;
}

static inline uint8_t max_u8(uint8_t a, uint8_t b) { return a > b ? a : b; }

/* out[x] = max of prev rows r0 (and r1 when present) over columns 2x, 2x+1 (when present). */
static void pool_row(const uint8_t *r0, const uint8_t *r1, size_t pw, uint8_t *out, size_t w)
{
    size_t full = pw / 2; /* output columns with both source columns */
    if (r1 != NULL) {
        for (size_t x = 0; x < full; ++x) out[x] = max_u8(max_u8(r0[2 * x], r0[2 * x + 1]), max_u8(r1[2 * x], r1[2 * x + 1]));
        if (full < w) out[full] = max_u8(r0[2 * full], r1[2 * full]);
    } else {
        for (size_t x = 0; x < full; ++x) out[x] = max_u8(r0[2 * x], r0[2 * x + 1]);
        if (full < w) out[full] = r0[2 * full];
    }
}

/* out[x] = max of lv rows y, y+1 (when present) over columns x, x+1 (when present). */
static void bound_row(const uint8_t *r0, const uint8_t *r1, size_t w, uint8_t *out)
{
    if (w == 0) return;
    if (r1 != NULL) {
        for (size_t x = 0; x + 1 < w; ++x) out[x] = max_u8(max_u8(r0[x], r0[x + 1]), max_u8(r1[x], r1[x + 1]));
        out[w - 1] = max_u8(r0[w - 1], r1[w - 1]);
    } else {
        for (size_t x = 0; x + 1 < w; ++x) out[x] = max_u8(r0[x], r0[x + 1]);
        out[w - 1] = r0[w - 1];
    }
}

void rs_grid8_build_pyramid(rs_grid8_t *g, uint32_t levels, uint8_t *mem)
{
    RS_ASSERT(levels <= RS_GRID8_MAX_LEVELS);
    g->level[0] = g->cells;
    g->levels = levels;
    for (uint32_t k = 1; k <= levels; ++k) {
        size_t pw = level_dim(g->width, k - 1), ph = level_dim(g->height, k - 1);
        size_t w = level_dim(g->width, k), h = level_dim(g->height, k);
        const uint8_t *prev = g->level[k - 1];
        uint8_t *out = mem;
        for (size_t y = 0; y < h; ++y) {
            const uint8_t *r0 = prev + 2 * y * pw;
            const uint8_t *r1 = 2 * y + 1 < ph ? r0 + pw : NULL;
            pool_row(r0, r1, pw, out + y * w, w);
        }
        g->level[k] = out;
        mem += (w * h + 15u) & ~(size_t)15u;
    }
    g->bound[0] = NULL; /* level 0 is scored exactly from the cells */
    for (uint32_t k = 1; k <= levels; ++k) {
        size_t w = level_dim(g->width, k), h = level_dim(g->height, k);
        const uint8_t *lv = g->level[k];
        uint8_t *out = mem;
        for (size_t y = 0; y < h; ++y) bound_row(lv + y * w, y + 1 < h ? lv + (y + 1) * w : NULL, w, out + y * w);
        g->bound[k] = out;
        mem += (w * h + 15u) & ~(size_t)15u;
    }
}

rs_status_t rs_bnb_scratch_init(rs_bnb_scratch_t *s, uint32_t max_points, uint32_t levels,
                                float linear_window_m, float resolution_m, rs_arena_t *arena)
{
    int32_t lin = (int32_t)ceil(linear_window_m / resolution_m);
    int32_t top = 1 << levels;
    int32_t per_side = (2 * lin) / top + 3;
    s->max_candidates = (uint32_t)(per_side * per_side) + 8u * levels + 8u;
    s->max_points = max_points;
    s->cells = RS_ARENA_NEW(arena, int32_t, 2 * (size_t)max_points);
    s->candidates = RS_ARENA_NEW(arena, rs_bnb_candidate_t, s->max_candidates);
    RS_VERIFY(s->cells != NULL && s->candidates != NULL, RS_ERR_NO_MEMORY);
    return RS_OK;
}

static inline uint8_t block_at(const rs_grid8_t *g, uint32_t k, int32_t bx, int32_t by)
{
    int32_t w = (int32_t)level_dim(g->width, k), h = (int32_t)level_dim(g->height, k);
    if (bx < 0 || by < 0 || bx >= w || by >= h) return 0;
    return g->level[k][(size_t)by * (size_t)w + (size_t)bx];
}

/* Upper bound (exact at level 0) of the mean probability over offsets [dx, dx+2^k) x [dy, dy+2^k):
 * a point's box of cells spans at most two level-k blocks per axis, which bound[k] covers. */
static float score_level(const rs_grid8_t *g, const int32_t *cells, const int32_t *bbox, uint32_t n, int32_t k,
                         int32_t dx, int32_t dy)
{
    uint32_t sum = 0;
    const int32_t w = (int32_t)level_dim(g->width, (uint32_t)k), h = (int32_t)level_dim(g->height, (uint32_t)k);
    const uint8_t *table = k == 0 ? g->level[0] : g->bound[k];
    if (bbox[0] + dx >= 0 && bbox[1] + dy >= 0 && ((bbox[2] + dx) >> k) < w && ((bbox[3] + dy) >> k) < h) {
        /* Every point lands inside: no per-point checks. */
        for (uint32_t i = 0; i < n; ++i) {
            sum += table[(size_t)((cells[2 * i + 1] + dy) >> k) * (size_t)w + (size_t)((cells[2 * i] + dx) >> k)];
        }
        return (float)sum / (255.0f * (float)n);
    }
    for (uint32_t i = 0; i < n; ++i) {
        /* Blocks at -1 still reach into the grid through their right/upper neighbour. */
        int32_t x = cells[2 * i] + dx, y = cells[2 * i + 1] + dy;
        int32_t bx = x >> k, by = y >> k;
        if (bx >= 0 && by >= 0 && bx < w && by < h) {
            sum += table[(size_t)by * (size_t)w + (size_t)bx];
        } else if (k > 0 && bx >= -1 && by >= -1 && bx < w && by < h) {
            /* Just left of or below the grid: the box still reaches the first row or column. */
            const int32_t span = (1 << k) - 1;
            int32_t x1 = (x + span) >> k, y1 = (y + span) >> k;
            uint8_t m = block_at(g, (uint32_t)k, bx, by), v;
            if ((v = block_at(g, (uint32_t)k, x1, by)) > m) m = v;
            if ((v = block_at(g, (uint32_t)k, bx, y1)) > m) m = v;
            if ((v = block_at(g, (uint32_t)k, x1, y1)) > m) m = v;
            sum += m;
        }
    }
    return (float)sum / (255.0f * (float)n);
}

static double reach_of(const rs_point2f_t *p, uint32_t n)
{
    double m = 0.0;
    for (uint32_t i = 0; i < n; ++i) {
        double d = (double)p[i].x_m * p[i].x_m + (double)p[i].y_m * p[i].y_m;
        if (d > m) m = d;
    }
    return sqrt(m);
}

uint32_t rs_bnb_top_level(float linear_window_m, float resolution_m, uint32_t max_levels)
{
    const int32_t lin = (int32_t)ceil(linear_window_m / resolution_m);
    uint32_t top = 0;
    while (top < max_levels && (1 << (top + 1)) <= 2 * lin + 1) ++top;
    return top;
}

/* Inserts c into list[0..*n), kept in ascending score (best last, to be popped first). */
static inline void insert_by_score(rs_bnb_candidate_t *list, uint32_t *n, rs_bnb_candidate_t c)
{
    uint32_t j = (*n)++;
    while (j > 0 && list[j - 1].score > c.score) { list[j] = list[j - 1]; --j; }
    list[j] = c;
}

uint32_t rs_bnb_search_offsets(rs_bnb_scratch_t *scr, int32_t lin, int32_t top, rs_bnb_bound_fn bound,
                               const void *ctx, float *best, rs_bnb_candidate_t *winner)
{
    rs_bnb_candidate_t *cand = scr->candidates;
    const int32_t top_w = 1 << top;
    uint32_t found = 0;
    /* Roots: boxes of top_w offsets covering [-lin, lin]^2, sorted by bound (best last). */
    uint32_t nc = 0;
    for (int32_t dy = -lin; dy <= lin; dy += top_w) {
        for (int32_t dx = -lin; dx <= lin; dx += top_w) {
            float sc = bound(ctx, top, dx, dy);
            if (sc <= *best) continue;
            insert_by_score(cand, &nc, (rs_bnb_candidate_t){dx, dy, top, sc});
        }
    }
    /* Depth-first, best child first: pop from the end. */
    while (nc > 0) {
        rs_bnb_candidate_t cd = cand[--nc];
        if (cd.score <= *best) continue;
        if (cd.level == 0) {
            *best = cd.score;
            *winner = cd;
            found = 1;
            continue;
        }
        int32_t lvl = cd.level - 1, half = 1 << lvl;
        rs_bnb_candidate_t kids[4];
        uint32_t nk = 0;
        for (int32_t q = 0; q < 4; ++q) {
            int32_t dx = cd.dx + (q & 1) * half, dy = cd.dy + (q >> 1) * half;
            if (dx > lin || dy > lin) continue;
            float sc = bound(ctx, lvl, dx, dy);
            if (sc <= *best) continue;
            insert_by_score(kids, &nk, (rs_bnb_candidate_t){dx, dy, lvl, sc});
        }
        RS_ASSERT(nc + nk <= scr->max_candidates);
        for (uint32_t q = 0; q < nk; ++q) cand[nc++] = kids[q];
    }
    return found;
}

typedef struct grid_bound_ctx {
    const rs_grid8_t *g;
    const int32_t *cells;
    const int32_t *bbox;
    uint32_t n;
} grid_bound_ctx_t;

static float grid_bound(const void *ctx, int32_t level, int32_t dx, int32_t dy)
{
    const grid_bound_ctx_t *c = ctx;
    return score_level(c->g, c->cells, c->bbox, c->n, level, dx, dy);
}

rs_bnb_result_t rs_bnb_match(const rs_grid8_t *g, const rs_point2f_t *points, uint32_t n, rs_pose2_t prior,
                             float linear_window_m, float angular_window_rad, float min_score,
                             rs_bnb_scratch_t *scr)
{
    rs_bnb_result_t result = {prior, 0.0f, 0};
    if (n == 0 || n > scr->max_points) {
        return result;
    }
    const float res = g->resolution_m;
    const double inv = 1.0 / res;
    const int32_t lin = (int32_t)ceil(linear_window_m / res);
    const int32_t top = (int32_t)rs_bnb_top_level(linear_window_m, res, g->levels);
    double reach = reach_of(points, n);
    double step = rs_angular_step(res, reach < 10.0 ? reach : 10.0);
    int32_t nang = (int32_t)ceil(angular_window_rad / step);
    if (nang > 0) step = angular_window_rad / nang;
    float best = min_score;
    /* Angles from the prior outward, so a good early best prunes the rest. */
    for (int32_t k = 0; k <= 2 * nang; ++k) {
        int32_t a = (k & 1) ? (k + 1) / 2 : -(k / 2);
        double yaw = prior.yaw_rad + a * step;
        double c = cos(yaw), s = sin(yaw);
        for (uint32_t i = 0; i < n; ++i) {
            double wx = prior.x_m + c * points[i].x_m - s * points[i].y_m;
            double wy = prior.y_m + s * points[i].x_m + c * points[i].y_m;
            scr->cells[2 * i] = (int32_t)floor((wx - g->origin_x_m) * inv);
            scr->cells[2 * i + 1] = (int32_t)floor((wy - g->origin_y_m) * inv);
        }
        int32_t bbox[4] = {INT32_MAX, INT32_MAX, INT32_MIN, INT32_MIN}; /* min x, min y, max x, max y */
        for (uint32_t i = 0; i < n; ++i) {
            const int32_t x = scr->cells[2 * i], y = scr->cells[2 * i + 1];
            if (x < bbox[0]) bbox[0] = x;
            if (y < bbox[1]) bbox[1] = y;
            if (x > bbox[2]) bbox[2] = x;
            if (y > bbox[3]) bbox[3] = y;
        }
        const grid_bound_ctx_t ctx = {g, scr->cells, bbox, n};
        rs_bnb_candidate_t win;
        if (rs_bnb_search_offsets(scr, lin, top, grid_bound, &ctx, &best, &win)) rs_bnb_take(&result, prior, &win, yaw, res);
    }
    return result;
}

#include "internal/scan_match.h"

#include <float.h>
#include <math.h>

#include "internal/math2d.h"

float rs_sample_grid16(const void *grid, double x_m, double y_m, float *dpdx, float *dpdy)
{
    return rs_grid_interpolate((const rs_grid_t *)grid, x_m, y_m, dpdx, dpdy);
}

double rs_angular_step(float resolution_m, double max_range_m)
{
    double d = max_range_m < 3.0 * resolution_m ? 3.0 * resolution_m : max_range_m;
    double r = resolution_m;
    return 0.999 * acos(1.0 - (r * r) / (2.0 * d * d));
}

static double max_point_range(const rs_point2f_t *p, uint32_t n)
{
    double m = 0.0;
    for (uint32_t i = 0; i < n; ++i) {
        double d = (double)p[i].x_m * p[i].x_m + (double)p[i].y_m * p[i].y_m;
        if (d > m) m = d;
    }
    return sqrt(m);
}

/* Cost, gradient and Gauss-Newton Hessian of the refinement objective at pose p. */
static double refine_terms(rs_grid_sampler_fn sample, const void *grid, const rs_point2f_t *pts,
                           uint32_t n, rs_pose2_t p, rs_pose2_t anchor, const rs_refine_options_t *o,
                           double H[3][3], double gvec[3], double *mean_prob)
{
    const double c = cos(p.yaw_rad), s = sin(p.yaw_rad);
    const double wocc2 = (double)o->occupied_space_weight * o->occupied_space_weight / (double)n;
    double cost = 0.0, psum = 0.0;
    for (int i = 0; i < 3; ++i) {
        gvec[i] = 0.0;
        for (int j = 0; j < 3; ++j) H[i][j] = 0.0;
    }
    for (uint32_t i = 0; i < n; ++i) {
        double px = pts[i].x_m, py = pts[i].y_m;
        double wx = p.x_m + c * px - s * py, wy = p.y_m + s * px + c * py;
        float gx, gy;
        float m = sample(grid, wx, wy, &gx, &gy);
        psum += m;
        double r = 1.0 - m;
        /* d r / d (x, y, yaw) = -(grad M) . d w / d(.) */
        double j0 = -gx, j1 = -gy;
        double j2 = -(gx * (-s * px - c * py) + gy * (c * px - s * py));
        double J[3] = {j0, j1, j2};
        cost += wocc2 * r * r;
        for (int a = 0; a < 3; ++a) {
            gvec[a] += wocc2 * J[a] * r;
            for (int b = 0; b < 3; ++b) H[a][b] += wocc2 * J[a] * J[b];
        }
    }
    double wt2 = (double)o->translation_weight * o->translation_weight;
    double wr2 = (double)o->rotation_weight * o->rotation_weight;
    double ex = p.x_m - anchor.x_m, ey = p.y_m - anchor.y_m;
    double er = rs_wrap_angle(p.yaw_rad - anchor.yaw_rad);
    cost += wt2 * (ex * ex + ey * ey) + wr2 * er * er;
    gvec[0] += wt2 * ex;
    gvec[1] += wt2 * ey;
    gvec[2] += wr2 * er;
    H[0][0] += wt2;
    H[1][1] += wt2;
    H[2][2] += wr2;
    *mean_prob = n > 0 ? psum / n : 0.0;
    return cost;
}

static int solve3(double A[3][3], const double b[3], double x[3])
{
    double det = A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) -
                 A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
                 A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
    if (!(fabs(det) > 1e-300)) {
        return 0;
    }
    double inv = 1.0 / det;
    x[0] = inv * (b[0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) - A[0][1] * (b[1] * A[2][2] - A[1][2] * b[2]) +
                  A[0][2] * (b[1] * A[2][1] - A[1][1] * b[2]));
    x[1] = inv * (A[0][0] * (b[1] * A[2][2] - A[1][2] * b[2]) - b[0] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
                  A[0][2] * (A[1][0] * b[2] - b[1] * A[2][0]));
    x[2] = inv * (A[0][0] * (A[1][1] * b[2] - b[1] * A[2][1]) - A[0][1] * (A[1][0] * b[2] - b[1] * A[2][0]) +
                  b[0] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]));
    return 1;
}

rs_pose2_t rs_refine_pose(rs_grid_sampler_fn sample, const void *grid, const rs_point2f_t *pts,
                          uint32_t n, rs_pose2_t initial, rs_pose2_t anchor, const rs_refine_options_t *o,
                          float *score)
{
    rs_pose2_t p = initial;
    double H[3][3], g[3], mp = 0.0;
    if (n == 0) {
        if (score) *score = 0.0f;
        return p;
    }
    double cost = refine_terms(sample, grid, pts, n, p, anchor, o, H, g, &mp);
    double lambda = 1e-3;
    for (uint32_t it = 0; it < o->max_iterations; ++it) {
        double A[3][3], dx[3], Hn[3][3], gn[3], mpn;
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b) A[a][b] = H[a][b] + (a == b ? lambda * (H[a][a] + 1e-9) : 0.0);
        double rhs[3] = {-g[0], -g[1], -g[2]};
        if (!solve3(A, rhs, dx)) {
            break;
        }
        if (dx[2] > 0.2) dx[2] = 0.2; /* keep the linearisation valid (as Hector clamps) */
        if (dx[2] < -0.2) dx[2] = -0.2;
        rs_pose2_t q = {p.x_m + dx[0], p.y_m + dx[1], rs_wrap_angle(p.yaw_rad + dx[2])};
        double c2 = refine_terms(sample, grid, pts, n, q, anchor, o, Hn, gn, &mpn);
        if (c2 < cost) {
            double rel = (cost - c2) / (cost + 1e-30);
            p = q;
            cost = c2;
            mp = mpn;
            for (int a = 0; a < 3; ++a) {
                g[a] = gn[a];
                for (int b = 0; b < 3; ++b) H[a][b] = Hn[a][b];
            }
            lambda *= 0.3;
            if (rel < 1e-9) break;
        } else {
            lambda *= 10.0;
            if (lambda > 1e6) break;
        }
    }
    if (score) *score = (float)mp;
    return p;
}

/* Mean probability of the points shifted by (dx, dy) cells, read from aligned level-k blocks. */
static float block_score(const rs_grid_t *g, const int32_t *cells, uint32_t n, uint32_t stride, uint32_t k,
                         int32_t dx, int32_t dy)
{
    uint64_t sum = 0;
    uint32_t count = 0;
    for (uint32_t i = 0; i < n; i += stride) {
        uint16_t v = rs_grid_block_max(g, k, (cells[2 * i] + dx) >> k, (cells[2 * i + 1] + dy) >> k);
        sum += v ? v : 1u;
        ++count;
    }
    double mean_value = (double)sum / (double)count;
    return (float)(RS_PROB_MIN + (mean_value - 1.0) * ((RS_PROB_MAX - RS_PROB_MIN) / 32766.0));
}

static float cell_score(const rs_grid_t *g, const int32_t *cells, uint32_t n, int32_t dx, int32_t dy)
{
    double sum = 0.0;
    for (uint32_t i = 0; i < n; ++i) sum += rs_grid_prob_at(g, cells[2 * i] + dx, cells[2 * i + 1] + dy);
    return (float)(sum / (double)n);
}

static void rotate_to_cells(const rs_grid_t *g, const rs_point2f_t *points, uint32_t n, rs_pose2_t at, double yaw,
                            int32_t *cells)
{
    const double inv = 1.0 / g->resolution_m, c = cos(yaw), s = sin(yaw);
    for (uint32_t i = 0; i < n; ++i) {
        double wx = at.x_m + c * points[i].x_m - s * points[i].y_m;
        double wy = at.y_m + s * points[i].x_m + c * points[i].y_m;
        cells[2 * i] = (int32_t)floor((wx - g->origin_x_m) * inv);
        cells[2 * i + 1] = (int32_t)floor((wy - g->origin_y_m) * inv);
    }
}

rs_pose2_t rs_multires_search(const rs_grid_t *g, const rs_point2f_t *points, uint32_t n, rs_pose2_t prior,
                              float linear_window_m, float angular_window_rad, float wt, float wr,
                              int32_t *cells, float *score_out)
{
    const float res = g->resolution_m;
    const uint32_t k = g->pyramid_levels < 1 ? 0u : 1u;
    const int32_t block = 1 << k;
    const int32_t lin = (int32_t)ceil(linear_window_m / res);
    const int32_t lin_blocks = (lin + block - 1) / block;
    /* Coarse: 1 degree (or finer for a narrow window) over the whole window, block steps. */
    double coarse_step = 0.0174533;
    int32_t nang = (int32_t)ceil(angular_window_rad / coarse_step);
    if (nang > 0) coarse_step = angular_window_rad / nang;
    const uint32_t stride = n > 96 ? n / 96 : 1;
    enum { TOP = 3 };
    float top_score[TOP] = {-1.0f, -1.0f, -1.0f};
    int32_t top_a[TOP] = {0}, top_x[TOP] = {0}, top_y[TOP] = {0};
    for (int32_t a = -nang; a <= nang; ++a) {
        double yaw = prior.yaw_rad + a * coarse_step;
        double rot_pen = wr * fabs(a * coarse_step);
        rotate_to_cells(g, points, n, prior, yaw, cells);
        for (int32_t by = -lin_blocks; by <= lin_blocks; ++by) {
            for (int32_t bx = -lin_blocks; bx <= lin_blocks; ++bx) {
                double pen = wt * hypot(bx * block * res, by * block * res) + rot_pen;
                float sc = block_score(g, cells, n, stride, k, bx * block, by * block) * (float)exp(-pen * pen);
                int32_t slot = -1;
                for (int32_t t = 0; t < TOP; ++t) {
                    if (sc > top_score[t]) { slot = t; break; }
                }
                if (slot < 0) continue;
                for (int32_t t = TOP - 1; t > slot; --t) {
                    top_score[t] = top_score[t - 1]; top_a[t] = top_a[t - 1];
                    top_x[t] = top_x[t - 1]; top_y[t] = top_y[t - 1];
                }
                top_score[slot] = sc; top_a[slot] = a; top_x[slot] = bx * block; top_y[slot] = by * block;
            }
        }
    }
    /* Fine: every cell of the best coarse boxes, angles within one coarse step. */
    double reach = max_point_range(points, n);
    double fine_step = rs_angular_step(res, reach < 8.0 ? reach : 8.0);
    /* Fine angles cover half a coarse step either side; the refinement that follows does the rest. */
    int32_t nfine = (int32_t)ceil(0.5 * coarse_step / fine_step);
    if (nfine > 0) fine_step = 0.5 * coarse_step / nfine;
    float best = -1.0f, best_raw = 0.0f;
    rs_pose2_t best_pose = prior;
    for (int32_t t = 0; t < TOP; ++t) {
        if (top_score[t] < 0.0f) continue;
        for (int32_t f = -nfine; f <= nfine; ++f) {
            double da = top_a[t] * coarse_step + f * fine_step;
            if (fabs(da) > angular_window_rad + 1e-9) continue;
            double yaw = prior.yaw_rad + da;
            double rot_pen = wr * fabs(da);
            rotate_to_cells(g, points, n, prior, yaw, cells);
            for (int32_t dy = top_y[t] - block / 2 - 1; dy <= top_y[t] + block / 2 + 1; ++dy) {
                for (int32_t dx = top_x[t] - block / 2 - 1; dx <= top_x[t] + block / 2 + 1; ++dx) {
                    if (dx < -lin || dx > lin || dy < -lin || dy > lin) continue;
                    double pen = wt * hypot(dx * res, dy * res) + rot_pen;
                    float raw = cell_score(g, cells, n, dx, dy);
                    float sc = raw * (float)exp(-pen * pen);
                    if (sc > best) {
                        best = sc;
                        best_raw = raw;
                        best_pose.x_m = prior.x_m + dx * res;
                        best_pose.y_m = prior.y_m + dy * res;
                        best_pose.yaw_rad = rs_wrap_angle(yaw);
                    }
                }
            }
        }
    }
    if (score_out != NULL) *score_out = best_raw;
    return best_pose;
}

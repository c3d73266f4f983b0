/* Likelihood-field matcher: the max stack against brute force, branch-and-bound against an
 * exhaustive search of the same objective (with the motion penalty), and recovery of a pose far
 * from its prior. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>
#include <math.h>

#include "internal/field_match.h"
#include "internal/math2d.h"

#define SIDE 256u
#define RES 0.05f
#define MAX_POINTS 720u
#define LEVELS_CAP 6u

static uint8_t g_cells[SIDE * SIDE];
static uint8_t g_stack[SIDE * SIDE * LEVELS_CAP];
static uint8_t g_arena_buf[1u << 20];
static rs_point2f_t g_wall[MAX_POINTS];
static rs_point2f_t g_scan[MAX_POINTS];

/* An L-shaped room with a pillar, as points 2.5 cm apart in the world frame. */
static uint32_t room_walls(rs_point2f_t *out, uint32_t cap)
{
    static const float v[][2] = {{-3.0f, -2.0f}, {3.5f, -2.0f}, {3.5f, 0.5f}, {1.0f, 0.5f},
                                 {1.0f, 2.5f}, {-3.0f, 2.5f}, {-3.0f, -2.0f}};
    uint32_t n = 0;
    for (uint32_t e = 0; e + 1 < sizeof v / sizeof v[0]; ++e) {
        float dx = v[e + 1][0] - v[e][0], dy = v[e + 1][1] - v[e][1];
        uint32_t steps = (uint32_t)(sqrtf(dx * dx + dy * dy) / 0.05f);
        for (uint32_t k = 0; k < steps && n < cap; ++k) {
            out[n].x_m = v[e][0] + dx * (float)k / (float)steps;
            out[n].y_m = v[e][1] + dy * (float)k / (float)steps;
            ++n;
        }
    }
    for (uint32_t k = 0; k < 16 && n < cap; ++k, ++n) { /* pillar: a 0.4 m square's outline */
        out[n].x_m = -1.0f + 0.1f * (float)(k % 4) * ((k / 4) % 2 == 0);
        out[n].y_m = 0.5f + 0.1f * (float)(k % 4) * ((k / 4) % 2 == 1);
    }
    return n;
}

/* Gaussian of sigma 0.1 m around every wall point, max-combined, in a field centred on (0, 0). */
static rs_grid8_t make_field(const rs_point2f_t *wall, uint32_t n)
{
    rs_grid8_t f;
    memset(&f, 0, sizeof f);
    f.cells = g_cells;
    f.width = f.height = SIDE;
    f.resolution_m = RES;
    f.origin_x_m = -0.5 * SIDE * RES;
    f.origin_y_m = -0.5 * SIDE * RES;
    memset(g_cells, 0, sizeof g_cells);
    for (uint32_t i = 0; i < n; ++i) {
        int32_t ix = (int32_t)floor((wall[i].x_m - f.origin_x_m) / RES);
        int32_t iy = (int32_t)floor((wall[i].y_m - f.origin_y_m) / RES);
        for (int32_t dy = -6; dy <= 6; ++dy) {
            for (int32_t dx = -6; dx <= 6; ++dx) {
                int32_t x = ix + dx, y = iy + dy;
                if (x < 0 || y < 0 || x >= (int32_t)SIDE || y >= (int32_t)SIDE) continue;
                double d2 = (double)(dx * dx + dy * dy) * RES * RES;
                uint8_t val = (uint8_t)(255.0 * exp(-d2 / (2.0 * 0.1 * 0.1)) + 0.5);
                if (g_cells[y * SIDE + x] < val) g_cells[y * SIDE + x] = val;
            }
        }
    }
    return f;
}

/* Every third wall point seen from `pose`, in the robot frame. */
static uint32_t scan_from(rs_pose2_t pose, const rs_point2f_t *wall, uint32_t n, rs_point2f_t *out)
{
    double c = cos(pose.yaw_rad), s = sin(pose.yaw_rad);
    uint32_t m = 0;
    for (uint32_t i = 0; i < n; i += 3) {
        double dx = wall[i].x_m - pose.x_m, dy = wall[i].y_m - pose.y_m;
        out[m].x_m = (float)(c * dx + s * dy);
        out[m].y_m = (float)(-s * dx + c * dy);
        ++m;
    }
    return m;
}

static rs_bnb_scratch_t make_scratch(uint32_t levels, float lin)
{
    rs_arena_t a;
    rs_arena_init(&a, g_arena_buf, sizeof g_arena_buf);
    rs_bnb_scratch_t scr;
    assert_int_equal(rs_bnb_scratch_init(&scr, MAX_POINTS, levels, lin, RES, &a), RS_OK);
    return scr;
}

static void test_stack_is_the_box_max(void **state)
{
    (void)state;
    uint32_t seed = 12345u;
    for (uint32_t i = 0; i < SIDE * SIDE; ++i) {
        seed = seed * 1664525u + 1013904223u;
        g_cells[i] = (uint8_t)(seed >> 24);
    }
    rs_grid8_t f;
    memset(&f, 0, sizeof f);
    f.cells = g_cells;
    f.width = SIDE;
    f.height = SIDE - 3u; /* not a power of two, not square */
    f.resolution_m = RES;
    const uint32_t levels = 5;
    assert_true(rs_field_stack_bytes(f.width, f.height, levels) <= sizeof g_stack);
    rs_field_build_stack(&f, levels, g_stack);
    const size_t plane = ((size_t)f.width * f.height + 15u) & ~(size_t)15u;
    uint32_t checked = 0;
    for (uint32_t k = 1; k <= levels; ++k) {
        const uint32_t span = 1u << k;
        for (uint32_t y = 0; y < f.height; y += 7) {
            for (uint32_t x = 0; x < f.width; x += 5) {
                uint8_t m = 0;
                for (uint32_t yy = y; yy < y + span && yy < f.height; ++yy)
                    for (uint32_t xx = x; xx < x + span && xx < f.width; ++xx)
                        if (g_cells[yy * f.width + xx] > m) m = g_cells[yy * f.width + xx];
                assert_int_equal(g_stack[plane * (k - 1) + y * f.width + x], m);
                ++checked;
            }
        }
    }
    assert_true(checked > 1000);
}

/* The objective rs_field_match documents, evaluated at every candidate. */
static float brute_force(const rs_grid8_t *f, const rs_point2f_t *pts, uint32_t n, rs_pose2_t prior, float lin_m,
                         float ang, double step, float wt, float wr, rs_pose2_t *best_pose)
{
    const int32_t lin = (int32_t)ceil(lin_m / RES), w = (int32_t)f->width, h = (int32_t)f->height;
    int32_t nang = (int32_t)ceil(ang / step);
    if (nang > 0) step = ang / nang;
    const float norm = 1.0f / (255.0f * (float)n);
    float best = 0.0f;
    static int32_t cx[MAX_POINTS], cy[MAX_POINTS];
    for (int32_t a = -nang; a <= nang; ++a) {
        double yaw = prior.yaw_rad + a * step, c = cos(yaw), s = sin(yaw);
        uint32_t m = 0;
        for (uint32_t i = 0; i < n; ++i) {
            double wx = prior.x_m + c * pts[i].x_m - s * pts[i].y_m;
            double wy = prior.y_m + s * pts[i].x_m + c * pts[i].y_m;
            double fx = floor((wx - f->origin_x_m) / RES), fy = floor((wy - f->origin_y_m) / RES);
            if (fx - lin < 0.0 || fy - lin < 0.0 || fx + lin >= (double)w || fy + lin >= (double)h) continue;
            cx[m] = (int32_t)fx;
            cy[m] = (int32_t)fy;
            ++m;
        }
        const double rot = (double)wr * fabs(a * step);
        for (int32_t dy = -lin; dy <= lin; ++dy) {
            for (int32_t dx = -lin; dx <= lin; ++dx) {
                uint32_t sum = 0;
                for (uint32_t i = 0; i < m; ++i) sum += f->cells[(cy[i] + dy) * w + cx[i] + dx];
                double p = (double)wt * RES * sqrt((double)dx * dx + (double)dy * dy) + rot;
                float pen = (wt == 0.0f && wr == 0.0f) ? 1.0f : (float)exp(-p * p);
                float sc = (float)sum * norm * pen;
                if (sc > best) {
                    best = sc;
                    best_pose->x_m = prior.x_m + dx * RES;
                    best_pose->y_m = prior.y_m + dy * RES;
                    best_pose->yaw_rad = rs_wrap_angle(yaw);
                }
            }
        }
    }
    return best;
}

static void test_branch_and_bound_is_exact(void **state)
{
    (void)state;
    uint32_t nw = room_walls(g_wall, MAX_POINTS);
    rs_grid8_t f = make_field(g_wall, nw);
    const float lin = 0.4f, ang = 0.3f;
    const double step = 0.02;
    const uint32_t levels = rs_bnb_top_level(lin, RES, LEVELS_CAP);
    assert_int_equal(levels, 4); /* 2^4 = 16 <= 2 * 8 + 1 < 32 */
    rs_field_build_stack(&f, levels, g_stack);
    rs_bnb_scratch_t scr = make_scratch(levels, lin);
    const rs_pose2_t truth = {0.3, -0.2, 0.15};
    uint32_t n = scan_from(truth, g_wall, nw, g_scan);
    const rs_pose2_t priors[] = {{0.1, 0.0, 0.0}, {0.55, -0.45, 0.35}, {0.3, -0.2, 0.15}};
    const float weights[][2] = {{0.0f, 0.0f}, {1.0f, 0.0f}, {3.0f, 2.0f}};
    for (size_t p = 0; p < sizeof priors / sizeof priors[0]; ++p) {
        for (size_t q = 0; q < sizeof weights / sizeof weights[0]; ++q) {
            rs_pose2_t bf_pose = {0, 0, 0};
            float bf = brute_force(&f, g_scan, n, priors[p], lin, ang, step, weights[q][0], weights[q][1], &bf_pose);
            rs_bnb_result_t r = rs_field_match(&f, g_stack, levels, g_scan, n, priors[p], lin, ang, step,
                                               weights[q][0], weights[q][1], &scr);
            assert_true(bf > 0.0f);
            assert_int_equal(r.found, 1);
            assert_true(r.score == bf); /* same arithmetic: bit-equal, not approximately */
        }
    }
}

static void test_recovers_pose_far_from_prior(void **state)
{
    (void)state;
    uint32_t nw = room_walls(g_wall, MAX_POINTS);
    rs_grid8_t f = make_field(g_wall, nw);
    const float lin = 0.6f, ang = 0.7f;
    const uint32_t levels = rs_bnb_top_level(lin, RES, LEVELS_CAP);
    rs_field_build_stack(&f, levels, g_stack);
    rs_bnb_scratch_t scr = make_scratch(levels, lin);
    const rs_pose2_t truth = {0.2, 0.1, 0.0};
    uint32_t n = scan_from(truth, g_wall, nw, g_scan);
    /* Odometry 0.45 m and 30 degrees off, as on the public logs' worst steps. */
    const rs_pose2_t prior = {0.2 + 0.35, 0.1 - 0.28, 0.5236};
    rs_bnb_result_t r = rs_field_match(&f, g_stack, levels, g_scan, n, prior, lin, ang, 0.0087, 1.0f, 0.0f, &scr);
    assert_int_equal(r.found, 1);
    assert_true(fabs(r.pose.x_m - truth.x_m) <= 0.051);
    assert_true(fabs(r.pose.y_m - truth.y_m) <= 0.051);
    assert_true(fabs(r.pose.yaw_rad - truth.yaw_rad) <= 0.0175);
    /* A prior beyond the windows cannot reach the truth: the matcher must say what it found,
     * and what it found is worse than the true pose's score. */
    const rs_pose2_t far = {0.2 + 1.5, 0.1, 0.0};
    rs_bnb_result_t rf = rs_field_match(&f, g_stack, levels, g_scan, n, far, lin, ang, 0.0087, 1.0f, 0.0f, &scr);
    assert_true(!rf.found || rf.score < r.score);
}

static void test_refuses_what_it_cannot_search(void **state)
{
    (void)state;
    uint32_t nw = room_walls(g_wall, MAX_POINTS);
    rs_grid8_t f = make_field(g_wall, nw);
    rs_field_build_stack(&f, 4, g_stack);
    rs_bnb_scratch_t scr = make_scratch(4, 0.4f);
    rs_pose2_t prior = {0, 0, 0};
    uint32_t n = scan_from(prior, g_wall, nw, g_scan);
    assert_int_equal(rs_field_match(&f, g_stack, 4, g_scan, 0, prior, 0.4f, 0.3f, 0.01, 0, 0, &scr).found, 0);
    assert_int_equal(rs_field_match(&f, g_stack, 4, g_scan, n, prior, 0.4f, 0.3f, 0.0, 0, 0, &scr).found, 0);
    assert_int_equal(rs_field_match(&f, g_stack, 4, g_scan, MAX_POINTS + 1, prior, 0.4f, 0.3f, 0.01, 0, 0, &scr).found,
                     0);
    /* Every point off the field: nothing to score, so nothing found (not a pose at score 0). */
    rs_pose2_t away = {100.0, 100.0, 0.0};
    assert_int_equal(rs_field_match(&f, g_stack, 4, g_scan, n, away, 0.4f, 0.3f, 0.01, 0, 0, &scr).found, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_stack_is_the_box_max),
        cmocka_unit_test(test_branch_and_bound_is_exact),
        cmocka_unit_test(test_recovers_pose_far_from_prior),
        cmocka_unit_test(test_refuses_what_it_cannot_search),
    };
    return cmocka_run_group_tests_name("field_match", tests, NULL, NULL);
}

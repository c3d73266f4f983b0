/*
 * A synthetic room for the Hector and RBPF front-end tests: line-segment walls, a robot driving an
 * elliptic loop around a central box, scans ray-cast with range noise, odometry with scale noise
 * and a heading bias (so odometry alone drifts by metres). Header-only: each test includes it.
 */
#ifndef RS_TEST_FE_WORLD_H
#define RS_TEST_FE_WORLD_H

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "internal/frontend.h"
#include "internal/math2d.h"

#define FE_BEAMS 360u
#define FE_MAX_RANGE_M 12.0

typedef struct fe_seg {
    double x0, y0, x1, y1;
} fe_seg_t;

/* 14 x 10 m: outer walls, a central box, a corner box, a wall stub, a diagonal and a shelf. */
static const fe_seg_t k_fe_walls[] = {
    {0, 0, 14, 0}, {14, 0, 14, 10}, {14, 10, 0, 10}, {0, 10, 0, 0},
    {6, 4.4, 8, 4.4}, {8, 4.4, 8, 5.6}, {8, 5.6, 6, 5.6}, {6, 5.6, 6, 4.4},
    {1, 1, 2, 1}, {2, 1, 2, 2}, {2, 2, 1, 2}, {1, 2, 1, 1},
    {12, 3, 12.5, 6}, {9, 0.5, 10.5, 1.5}, {4, 8.6, 8, 8.6}, {12.5, 8, 14, 8},
};

typedef struct fe_frame {
    uint64_t stamp_us;
    rs_pose2_t truth;
    rs_pose2_t odom;
    uint32_t num_points;
    rs_point2f_t points[FE_BEAMS];
} fe_frame_t;

static inline double fe_cast(double x, double y, double a)
{
    double dx = cos(a), dy = sin(a), best = FE_MAX_RANGE_M;
    for (size_t i = 0; i < sizeof k_fe_walls / sizeof k_fe_walls[0]; ++i) {
        const fe_seg_t *s = &k_fe_walls[i];
        double ex = s->x1 - s->x0, ey = s->y1 - s->y0;
        double den = dx * ey - dy * ex;
        if (fabs(den) < 1e-12) continue;
        double t = ((s->x0 - x) * ey - (s->y0 - y) * ex) / den;
        double u = ((s->x0 - x) * dy - (s->y0 - y) * dx) / den;
        if (t > 1e-6 && u >= 0.0 && u <= 1.0 && t < best) best = t;
    }
    return best >= FE_MAX_RANGE_M ? 0.0 : best;
}

/* Unit Gaussian from a test-local LCG (independent of the core's generator). */
static inline double fe_noise(uint32_t *st)
{
    double s = 0.0;
    for (int k = 0; k < 12; ++k) {
        *st = *st * 1664525u + 1013904223u;
        s += (double)(*st >> 8) / 16777216.0;
    }
    return s - 6.0;
}

/* The loop: an ellipse around the central box, heading along the tangent. */
static inline rs_pose2_t fe_truth(double s_m)
{
    const double a = 4.0, b = 2.8;
    /* Arc length is not linear in the angle; a fine fixed-step walk keeps steps even. */
    double t = 0.0, walked = 0.0;
    while (walked < s_m) {
        double v = hypot(a * sin(t), b * cos(t));
        double dt = fmin(0.002, (s_m - walked) / v);
        t += dt;
        walked += v * dt;
    }
    rs_pose2_t p = {7.0 + a * cos(t), 5.0 + b * sin(t), atan2(b * cos(t), -a * sin(t))};
    return p;
}

/* Fills frames[0..n) spaced step_m apart along the loop. seed drives range and odometry noise;
 * odom_bias_rad_per_m is the systematic heading drift. Odometry starts at the true pose. */
static inline void fe_make_run(fe_frame_t *frames, uint32_t n, double step_m, uint32_t seed,
                               double odom_bias_rad_per_m)
{
    uint32_t st = seed * 2654435761u + 7u;
    rs_pose2_t odom = fe_truth(0.0), prev = odom;
    for (uint32_t k = 0; k < n; ++k) {
        fe_frame_t *f = &frames[k];
        memset(f, 0, sizeof *f);
        rs_pose2_t p = fe_truth(step_m * k);
        rs_pose2_t d = rs_pose_between(prev, p);
        if (k > 0) {
            double dist = hypot(d.x_m, d.y_m);
            d.x_m = d.x_m * (1.0 + 0.03 * fe_noise(&st)) + 0.003 * fe_noise(&st);
            d.y_m += 0.003 * fe_noise(&st);
            d.yaw_rad = d.yaw_rad * (1.0 + 0.05 * fe_noise(&st)) + 0.003 * fe_noise(&st) +
                        odom_bias_rad_per_m * dist;
            odom = rs_pose_compose(odom, d);
        }
        prev = p;
        f->stamp_us = 100000ull * k;
        f->truth = p;
        f->odom = odom;
        for (uint32_t b = 0; b < FE_BEAMS; ++b) {
            double ang = -RS_PI + (2.0 * RS_PI / FE_BEAMS) * b;
            double r = fe_cast(p.x_m, p.y_m, p.yaw_rad + ang);
            if (r <= 0.0) continue;
            r += 0.01 * fe_noise(&st);
            f->points[f->num_points].x_m = (float)(r * cos(ang));
            f->points[f->num_points].y_m = (float)(r * sin(ang));
            f->num_points++;
        }
    }
}

static inline rs_frontend_input_t fe_input(const fe_frame_t *f, uint32_t with_odom)
{
    rs_frontend_input_t in;
    in.stamp_us = f->stamp_us;
    in.points = f->points;
    in.num_points = f->num_points;
    in.odom = with_odom ? f->odom : rs_pose_identity();
    in.has_odom = with_odom;
    return in;
}

/* Largest position error of the odometry itself over the run (shows the front-end has work). */
static inline double fe_odom_max_error(const fe_frame_t *frames, uint32_t n)
{
    double worst = 0.0;
    for (uint32_t k = 0; k < n; ++k) {
        double e = hypot(frames[k].odom.x_m - frames[k].truth.x_m, frames[k].odom.y_m - frames[k].truth.y_m);
        if (e > worst) worst = e;
    }
    return worst;
}

/* Wheel slip: from every `every`-th frame on (k > 0), the odometry is offset by one more `slip`
 * (robot frame of the slip), so the step into that frame is wrong by it and the others are not. */
static inline void fe_add_odom_slips(fe_frame_t *frames, uint32_t n, uint32_t every, rs_pose2_t slip)
{
    rs_pose2_t total = rs_pose_identity();
    for (uint32_t k = 1; k < n; ++k) {
        if (k % every == 0u) total = rs_pose_compose(total, slip);
        rs_pose2_t rel = rs_pose_between(frames[0].odom, frames[k].odom);
        frames[k].odom = rs_pose_compose(frames[0].odom, rs_pose_compose(total, rel));
    }
}

/* A scanner that lies: from frame `from` on, every scan is mirrored left to right. */
static inline void fe_mirror_scans(fe_frame_t *frames, uint32_t n, uint32_t from)
{
    for (uint32_t k = from; k < n; ++k) {
        for (uint32_t b = 0; b < frames[k].num_points; ++b) frames[k].points[b].y_m = -frames[k].points[b].y_m;
    }
}

/* Runs frames [0, n) through the whole pipeline (rs_slam: range filter, front-end, verdict) as
 * scans with per-beam angles, and FILLS *st with the final stats. Returns the arena (the caller frees it). */
static inline void *fe_slam_run(const rs_config_t *cfg, const fe_frame_t *frames, uint32_t n, rs_slam_stats_t *st)
{
    size_t need = rs_slam_mem_required(cfg);
    if (need == 0) return NULL;
    void *buf = aligned_alloc(RS_ARENA_ALIGN, (need + RS_ARENA_ALIGN - 1) / RS_ARENA_ALIGN * RS_ARENA_ALIGN);
    rs_slam_t *slam = NULL;
    if (buf == NULL || rs_slam_init(&slam, cfg, buf, need) != RS_OK) return buf;
    static float range[FE_BEAMS], angle[FE_BEAMS];
    for (uint32_t k = 0; k < n; ++k) {
        const fe_frame_t *f = &frames[k];
        for (uint32_t b = 0; b < f->num_points; ++b) {
            range[b] = hypotf(f->points[b].x_m, f->points[b].y_m);
            angle[b] = atan2f(f->points[b].y_m, f->points[b].x_m);
        }
        rs_scan_t scan;
        memset(&scan, 0, sizeof scan);
        scan.stamp_us = f->stamp_us;
        scan.num_beams = f->num_points;
        scan.range_m = range;
        scan.angle_rad = angle;
        (void)rs_slam_add_scan(slam, &scan, &f->odom, NULL);
    }
    (void)rs_slam_finish(slam);
    rs_slam_get_stats(slam, st);
    return buf;
}

#endif

#include "synth_world.h"

#include <math.h>
#include <string.h>

typedef struct seg {
    double x0, y0, x1, y1;
} seg_t;

/* Outer walls, a corridor wall with door gaps, and a few boxes: enough structure to match. */
static const seg_t k_walls[] = {
    {0, 0, 20, 0}, {20, 0, 20, 12}, {20, 12, 0, 12}, {0, 12, 0, 0},
    {0, 4, 3, 4}, {4.2, 4, 9, 4}, {10.2, 4, 15, 4}, {16.2, 4, 20, 4},
    {0, 8, 5, 8}, {6.2, 8, 12, 8}, {13.2, 8, 20, 8},
    {5, 8, 5, 12}, {12, 8, 12, 12}, {9, 0, 9, 4}, {15, 0, 15, 2.5},
    {2, 1, 3, 1}, {3, 1, 3, 2}, {3, 2, 2, 2}, {2, 2, 2, 1},
    {17, 9.5, 18.5, 9.5}, {18.5, 9.5, 18.5, 10.7}, {7, 10, 8, 11}, {11, 1.5, 12.5, 1.5},
};

float synth_cast(double x, double y, double a, double max_range)
{
    double dx = cos(a), dy = sin(a), best = max_range;
    for (size_t i = 0; i < sizeof k_walls / sizeof k_walls[0]; ++i) {
        const seg_t *s = &k_walls[i];
        double ex = s->x1 - s->x0, ey = s->y1 - s->y0;
        double den = dx * ey - dy * ex;
        if (fabs(den) < 1e-12) continue;
        double t = ((s->x0 - x) * ey - (s->y0 - y) * ex) / den;
        double u = ((s->x0 - x) * dy - (s->y0 - y) * dx) / den;
        if (t > 1e-6 && u >= 0.0 && u <= 1.0 && t < best) best = t;
    }
    return best >= max_range ? 0.0f : (float)best;
}

/* A small deterministic generator (independent of the core's) for odometry noise. */
static double noise(uint32_t *state)
{
    double s = 0.0;
    for (int k = 0; k < 4; ++k) {
        *state = *state * 1664525u + 1013904223u;
        s += (double)(*state >> 8) / 16777216.0 - 0.5;
    }
    return s * 1.7320508; /* unit variance */
}

static rs_pose2_t waypoint(double s)
{
    /* A loop through the corridor y = 6 and back along y = 2 / y = 10 rooms. */
    static const double pts[][2] = {{1.5, 6}, {10, 6}, {18.5, 6}, {18.5, 5}, {15.6, 4.5}, {15.6, 2.2},
                                    {13, 2.5}, {10, 2.5}, {9.6, 4.5}, {9.6, 6}, {5.6, 6}, {5.6, 10},
                                    {3, 10}, {2, 9}, {1.5, 6}};
    const size_t n = sizeof pts / sizeof pts[0];
    double total = 0.0;
    for (size_t i = 0; i + 1 < n; ++i) total += hypot(pts[i + 1][0] - pts[i][0], pts[i + 1][1] - pts[i][1]);
    s = fmod(s, total);
    for (size_t i = 0; i + 1 < n; ++i) {
        double l = hypot(pts[i + 1][0] - pts[i][0], pts[i + 1][1] - pts[i][1]);
        if (s <= l || i + 2 == n) {
            double t = l > 0 ? s / l : 0.0;
            rs_pose2_t p = {pts[i][0] + t * (pts[i + 1][0] - pts[i][0]), pts[i][1] + t * (pts[i + 1][1] - pts[i][1]),
                            atan2(pts[i + 1][1] - pts[i][1], pts[i + 1][0] - pts[i][0])};
            return p;
        }
        s -= l;
    }
    rs_pose2_t z = {pts[0][0], pts[0][1], 0};
    return z;
}

uint32_t synth_make_run(synth_scan_t *scans, uint32_t n, uint32_t seed, double odom_noise)
{
    uint32_t st = seed * 2654435761u + 1u;
    rs_pose2_t odom = {0, 0, 0};
    rs_pose2_t prev = waypoint(0.0);
    for (uint32_t k = 0; k < n; ++k) {
        synth_scan_t *sc = &scans[k];
        memset(sc, 0, sizeof *sc);
        rs_pose2_t p = waypoint(0.25 * k);
        sc->truth = p;
        /* Odometry integrates the true relative motion with multiplicative and additive noise. */
        double c = cos(prev.yaw_rad), s = sin(prev.yaw_rad);
        double dx = c * (p.x_m - prev.x_m) + s * (p.y_m - prev.y_m);
        double dy = -s * (p.x_m - prev.x_m) + c * (p.y_m - prev.y_m);
        double dth = atan2(sin(p.yaw_rad - prev.yaw_rad), cos(p.yaw_rad - prev.yaw_rad));
        if (seed != 0 && k > 0) {
            dx = dx * (1.0 + odom_noise * noise(&st)) + 0.002 * noise(&st);
            dy += 0.002 * noise(&st);
            dth = dth * (1.0 + 1.5 * odom_noise * noise(&st)) + 0.002 * noise(&st) + 0.01 * odom_noise;
        }
        double oc = cos(odom.yaw_rad), os = sin(odom.yaw_rad);
        odom.x_m += oc * dx - os * dy;
        odom.y_m += os * dx + oc * dy;
        odom.yaw_rad = atan2(sin(odom.yaw_rad + dth), cos(odom.yaw_rad + dth));
        sc->odom = odom;
        prev = p;
        for (uint32_t b = 0; b < SYNTH_BEAMS; ++b) {
            double a = -RS_PI + (2.0 * RS_PI / SYNTH_BEAMS) * b;
            sc->ranges[b] = synth_cast(p.x_m, p.y_m, p.yaw_rad + a, 12.0);
        }
        sc->scan.stamp_us = 100000ull * k;
        sc->scan.num_beams = SYNTH_BEAMS;
        sc->scan.angle_min_rad = (float)-RS_PI;
        sc->scan.angle_increment_rad = (float)(2.0 * RS_PI / SYNTH_BEAMS);
        sc->scan.range_m = sc->ranges;
    }
    return n;
}

void synth_small_config(rs_config_t *cfg)
{
    rs_config_default(cfg);
    cfg->max_nodes = 512;
    cfg->max_constraints = 8192;
    cfg->max_stored_points = 200000;
    cfg->submaps.max_cells_side = 512;
    cfg->filter.max_range_m = 11.9f;
}

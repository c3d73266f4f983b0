/*
 * Hector-style front-end (Kohlbrecher et al., SSRR 2011; hector_mapping's defaults): a stack of
 * log-odds grids, each level half the resolution of the one below, all centred on the start;
 * Gauss-Newton scan-to-map matching on bilinearly interpolated occupancy with analytic gradients,
 * coarsest level first; map updates only after map_update_distance/angle of motion; no loop
 * closure. Every scan is a node.
 *
 * Memory: map_size^2 x 2 bytes x (1 + 1/4 + 1/16 ... over the levels) + a marker bitmap of the finest
 * level + 32 bytes per node + 8 bytes per beam. Defaults (2048 cells, 3 levels, 8192 nodes):
 * 11.8 MB.
 */
#include <math.h>
#include <string.h>

#include "internal/frontend.h"
#include "internal/lomap.h"
#include "internal/math2d.h"
#include "internal/step_evidence.h"

#define HECTOR_MAX_LEVELS 6u
#define LO_SCALE 256.0          /* int16 cell units per nat of log-odds */
#define LO_HIT_CEILING 12800    /* 50 nats: hector's GridMapLogOdds stops adding hits there */
#define ANGLE_STEP_MAX_RAD 0.2  /* hector's clamp of one Gauss-Newton angle step */
#define FINE_ITERATIONS 5u
#define COARSE_ITERATIONS 3u

struct rs_hector {
    rs_hector_config_t hc;
    uint32_t max_beams;
    uint32_t max_nodes;
    uint32_t levels;
    rs_lomap_t maps[HECTOR_MAX_LEVELS]; /* 0 = finest */
    rs_lomap_update_t update;
    uint8_t *marks;        /* insertion bitmap, sized for level 0 */
    rs_point2f_t *world;   /* scratch: the scan in the map frame */
    uint64_t *stamps;
    rs_pose2_t *poses;
    uint32_t num_nodes;
    rs_pose2_t last_odom;
    uint32_t last_has_odom;
    rs_pose2_t map_update_pose;
    uint64_t points_outside;
    rs_step_evidence_t evidence; /* health: low-score matches, odometry disagreement */
};

static int32_t logodds_units(float p)
{
    return (int32_t)lround(log((double)p / (1.0 - (double)p)) * LO_SCALE);
}

static rs_status_t build(rs_hector_t **out, const rs_config_t *cfg, rs_arena_t *a)
{
    const rs_hector_config_t *hc = &cfg->hector;
    RS_VERIFY(hc->levels >= 1u && hc->levels <= HECTOR_MAX_LEVELS, RS_ERR_BAD_CONFIG);
    RS_VERIFY((hc->map_size_cells >> (hc->levels - 1u)) >= 8u, RS_ERR_BAD_CONFIG);
    RS_VERIFY(hc->resolution_m > 0.0f && hc->update_factor_free > 0.0f &&
                  hc->update_factor_free < 0.5f && hc->update_factor_occupied > 0.5f &&
                  hc->update_factor_occupied < 1.0f,
              RS_ERR_BAD_CONFIG);
    RS_VERIFY(cfg->max_beams > 0u && cfg->max_nodes > 0u, RS_ERR_BAD_CONFIG);

    rs_hector_t h;
    memset(&h, 0, sizeof h);
    rs_hector_t *self = RS_ARENA_NEW(a, rs_hector_t, 1);
    RS_VERIFY(self != NULL, RS_ERR_NO_MEMORY);
    h.hc = *hc;
    h.max_beams = cfg->max_beams;
    h.max_nodes = cfg->max_nodes;
    h.levels = hc->levels;
    for (uint32_t k = 0; k < h.levels; ++k) {
        uint32_t side = (hc->map_size_cells + (1u << k) - 1u) >> k;
        rs_status_t st = rs_lomap_init(&h.maps[k], 2u, side, side,
                                       hc->resolution_m * (float)(1u << k), a);
        RS_VERIFY(st == RS_OK, st);
    }
    h.marks = RS_ARENA_NEW(a, uint8_t, rs_lomap_marks_bytes(h.maps[0].width, h.maps[0].height));
    h.world = RS_ARENA_NEW(a, rs_point2f_t, cfg->max_beams);
    h.stamps = RS_ARENA_NEW(a, uint64_t, cfg->max_nodes);
    h.poses = RS_ARENA_NEW(a, rs_pose2_t, cfg->max_nodes);
    RS_VERIFY(h.marks != NULL && h.world != NULL && h.stamps != NULL && h.poses != NULL,
              RS_ERR_NO_MEMORY);
    h.update.hit = logodds_units(hc->update_factor_occupied);
    h.update.miss = logodds_units(hc->update_factor_free);
    h.update.hit_ceiling = LO_HIT_CEILING;
    h.update.lo = -32767;
    h.update.hi = 32767;
    rs_step_evidence_init(&h.evidence, cfg, cfg->health.hector_low_score);
    if (a->base != NULL) {
        *self = h;
    }
    *out = self;
    return RS_OK;
}

size_t rs_hector_mem_required(const rs_config_t *cfg)
{
    if (cfg == NULL) {
        return 0;
    }
    rs_arena_t a;
    rs_arena_measure(&a);
    rs_hector_t *dummy;
    return build(&dummy, cfg, &a) == RS_OK ? a.used : 0;
}

rs_status_t rs_hector_init(rs_hector_t **out, const rs_config_t *cfg, rs_arena_t *arena)
{
    RS_VERIFY(out != NULL && cfg != NULL && arena != NULL && arena->base != NULL,
              RS_ERR_INVALID_ARG);
    *out = NULL;
    size_t used = arena->used;
    rs_hector_t *h;
    rs_status_t st = build(&h, cfg, arena);
    if (st != RS_OK) {
        arena->used = used;
        return st;
    }
    *out = h;
    return RS_OK;
}

static inline float cell_prob(const int16_t *cells, size_t i)
{
    return 1.0f / (1.0f + expf(-(float)cells[i] * (float)(1.0 / LO_SCALE)));
}

/* Bilinear occupancy at (x, y) with its gradient per metre. Outside the map (the four cells not
 * all inside) it is 0 with a zero gradient, so such points do not pull, as in hector. */
static float interpolate(const rs_lomap_t *m, double x_m, double y_m, float *dmdx, float *dmdy)
{
    double gx = (x_m - m->origin_x_m) / m->resolution_m - 0.5;
    double gy = (y_m - m->origin_y_m) / m->resolution_m - 0.5;
    double fx = floor(gx), fy = floor(gy);
    if (fx < 0.0 || fy < 0.0 || fx + 1.0 >= (double)m->width || fy + 1.0 >= (double)m->height) {
        *dmdx = *dmdy = 0.0f;
        return 0.0f;
    }
    const int16_t *c = (const int16_t *)m->cells;
    size_t i = (size_t)fy * m->width + (size_t)fx;
    float p00 = cell_prob(c, i), p10 = cell_prob(c, i + 1);
    float p01 = cell_prob(c, i + m->width), p11 = cell_prob(c, i + m->width + 1);
    float tx = (float)(gx - fx), ty = (float)(gy - fy);
    float a = p00 + tx * (p10 - p00), b = p01 + tx * (p11 - p01);
    float inv = 1.0f / m->resolution_m;
    *dmdx = ((1.0f - ty) * (p10 - p00) + ty * (p11 - p01)) * inv;
    *dmdy = (b - a) * inv;
    return a + ty * (b - a);
}

/* Solves the symmetric 3x3 system H d = g; 0 when H is (numerically) singular. */
static int solve3(const double H[6], const double g[3], double d[3])
{
    /* H = [a b c; b e f; c f i] */
    double a = H[0], b = H[1], c = H[2], e = H[3], f = H[4], i = H[5];
    double A = e * i - f * f, B = -(b * i - c * f), C = b * f - c * e;
    double det = a * A + b * B + c * C;
    double scale = fabs(a * e * i) + 1e-300;
    if (!(fabs(det) > 1e-12 * scale)) {
        return 0;
    }
    double D = a * i - c * c, E = -(a * f - b * c), F = a * e - b * b;
    d[0] = (A * g[0] + B * g[1] + C * g[2]) / det;
    d[1] = (B * g[0] + D * g[1] + E * g[2]) / det;
    d[2] = (C * g[0] + E * g[1] + F * g[2]) / det;
    return isfinite(d[0]) && isfinite(d[1]) && isfinite(d[2]);
}

/* Gauss-Newton on sum (1 - M(T(xi) p))^2 (hector's estimateTransformationLogLh). */
static void match_level(const rs_lomap_t *m, const rs_point2f_t *pts, uint32_t n, rs_pose2_t *est,
                        uint32_t iterations)
{
    for (uint32_t it = 0; it < iterations; ++it) {
        double H[6] = {0}, g[3] = {0};
        double c = cos(est->yaw_rad), s = sin(est->yaw_rad);
        for (uint32_t k = 0; k < n; ++k) {
            double px = pts[k].x_m, py = pts[k].y_m;
            float dx, dy;
            float mv = interpolate(m, c * px - s * py + est->x_m, s * px + c * py + est->y_m, &dx, &dy);
            double f = 1.0 - (double)mv;
            double rot = (double)dx * (-s * px - c * py) + (double)dy * (c * px - s * py);
            g[0] += dx * f;
            g[1] += dy * f;
            g[2] += rot * f;
            H[0] += (double)dx * dx;
            H[1] += (double)dx * dy;
            H[2] += dx * rot;
            H[3] += (double)dy * dy;
            H[4] += dy * rot;
            H[5] += rot * rot;
        }
        double d[3];
        if (H[0] == 0.0 || H[3] == 0.0 || !solve3(H, g, d)) {
            return;
        }
        if (d[2] > ANGLE_STEP_MAX_RAD) d[2] = ANGLE_STEP_MAX_RAD;
        if (d[2] < -ANGLE_STEP_MAX_RAD) d[2] = -ANGLE_STEP_MAX_RAD;
        est->x_m += d[0];
        est->y_m += d[1];
        est->yaw_rad = rs_wrap_angle(est->yaw_rad + d[2]);
    }
}

static float mean_occupancy(const rs_lomap_t *m, const rs_point2f_t *world, uint32_t n)
{
    double sum = 0.0;
    for (uint32_t k = 0; k < n; ++k) {
        float dx, dy;
        sum += interpolate(m, world[k].x_m, world[k].y_m, &dx, &dy);
    }
    return n > 0 ? (float)(sum / n) : 0.0f;
}

static void to_world(rs_pose2_t p, const rs_point2f_t *pts, uint32_t n, rs_point2f_t *out)
{
    double c = cos(p.yaw_rad), s = sin(p.yaw_rad);
    for (uint32_t k = 0; k < n; ++k) {
        out[k].x_m = (float)(c * pts[k].x_m - s * pts[k].y_m + p.x_m);
        out[k].y_m = (float)(s * pts[k].x_m + c * pts[k].y_m + p.y_m);
    }
}

rs_status_t rs_hector_add(rs_hector_t *h, const rs_frontend_input_t *in, rs_scan_result_t *res)
{
    RS_VERIFY(h != NULL && in != NULL && res != NULL, RS_ERR_INVALID_ARG);
    RS_VERIFY(in->num_points > 0u && in->num_points <= h->max_beams && in->points != NULL,
              RS_ERR_BAD_INPUT);
    const uint32_t first = h->num_nodes == 0u;
    RS_VERIFY(first || in->stamp_us >= h->stamps[h->num_nodes - 1u], RS_ERR_TIME);
    RS_VERIFY(h->num_nodes < h->max_nodes, RS_ERR_CAPACITY);

    rs_pose2_t pose;
    float score = 0.0f;
    if (first) {
        pose = in->has_odom ? in->odom : rs_pose_identity();
        for (uint32_t k = 0; k < h->levels; ++k) {
            rs_lomap_centre(&h->maps[k], pose.x_m, pose.y_m);
        }
    } else {
        const rs_pose2_t last = h->poses[h->num_nodes - 1u];
        rs_pose2_t guess = last;
        if (in->has_odom && h->last_has_odom) {
            guess = rs_pose_compose(last, rs_pose_between(h->last_odom, in->odom));
        }
        pose = guess;
        for (uint32_t k = h->levels; k-- > 0;) {
            match_level(&h->maps[k], in->points, in->num_points, &pose,
                        k == 0 ? FINE_ITERATIONS : COARSE_ITERATIONS);
        }
        if (!isfinite(pose.x_m) || !isfinite(pose.y_m) || !isfinite(pose.yaw_rad)) {
            pose = guess;
        }
    }
    to_world(pose, in->points, in->num_points, h->world);
    if (!first) {
        score = mean_occupancy(&h->maps[0], h->world, in->num_points);
        rs_step_evidence_score(&h->evidence, score);
    }
    rs_step_evidence_pose(&h->evidence, in->stamp_us, pose, in->has_odom, in->odom);

    rs_pose2_t moved = rs_pose_between(h->map_update_pose, pose);
    if (first || hypot(moved.x_m, moved.y_m) > h->hc.map_update_distance_m ||
        fabs(moved.yaw_rad) > h->hc.map_update_angle_rad) {
        for (uint32_t k = 0; k < h->levels; ++k) {
            uint32_t out = rs_lomap_insert(&h->maps[k], &h->update, pose.x_m, pose.y_m, h->world,
                                           in->num_points, h->marks);
            if (k == 0) {
                h->points_outside += out;
            }
        }
        h->map_update_pose = pose;
    }

    uint32_t idx = h->num_nodes++;
    h->stamps[idx] = in->stamp_us;
    h->poses[idx] = pose;
    h->last_odom = in->odom;
    h->last_has_odom = in->has_odom;

    memset(res, 0, sizeof *res);
    res->inserted = 1;
    res->node_index = idx;
    res->pose = pose;
    res->pose_in_node = rs_pose_identity();
    res->match_score = score;
    return 1;
}

rs_status_t rs_hector_finish(rs_hector_t *h)
{
    RS_VERIFY(h != NULL, RS_ERR_INVALID_ARG);
    return RS_OK;
}

uint32_t rs_hector_num_nodes(const rs_hector_t *h) { return h != NULL ? h->num_nodes : 0u; }

rs_status_t rs_hector_node(const rs_hector_t *h, uint32_t i, uint64_t *stamp_us, rs_pose2_t *pose)
{
    RS_VERIFY(h != NULL && i < h->num_nodes, RS_ERR_INVALID_ARG);
    if (stamp_us != NULL) *stamp_us = h->stamps[i];
    if (pose != NULL) *pose = h->poses[i];
    return RS_OK;
}

rs_status_t rs_hector_map_bounds(const rs_hector_t *h, float res_m, uint32_t margin_cells,
                                 rs_map_raster_t *raster)
{
    RS_VERIFY(h != NULL && raster != NULL, RS_ERR_INVALID_ARG);
    double box[4] = {INFINITY, INFINITY, -INFINITY, -INFINITY};
    rs_lomap_extend_bounds(&h->maps[0], box);
    for (uint32_t i = 0; i < h->num_nodes; ++i) {
        rs_box_add(box, h->poses[i].x_m, h->poses[i].y_m);
    }
    return rs_lomap_box_to_raster(box, res_m, margin_cells, raster);
}

rs_status_t rs_hector_render_map(const rs_hector_t *h, rs_map_raster_t *raster)
{
    RS_VERIFY(h != NULL, RS_ERR_INVALID_ARG);
    return rs_lomap_render(&h->maps[0], raster);
}

void rs_hector_fill_stats(const rs_hector_t *h, rs_slam_stats_t *stats)
{
    if (h == NULL || stats == NULL) {
        return;
    }
    stats->nodes = h->num_nodes;
    stats->points_outside_submap = h->points_outside;
    rs_step_evidence_fill(&h->evidence, stats);
}

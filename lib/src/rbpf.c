/*
 * GMapping-style Rao-Blackwellized particle filter (Grisetti et al.; openslam_gmapping's
 * gridslamprocessor / scanmatcher / motionmodel, with its ROS defaults), in fixed memory.
 *
 * Each scan moves every particle by a sample of the odometry motion model (drawFromMotion).
 * After linearUpdate of travel or angularUpdate of turn (every scan without odometry) the filter
 * updates: each particle's pose is refined by greedy hill climbing on its own map (score
 * sum exp(-d^2/sigma)), weighted by the likelihood sum -d^2/lsigma, the weights are flattened by
 * ogain, the set is resampled (systematic, from the instance PRNG) when Neff < resampleThreshold
 * * N, and the scan is written into every particle's map. Each update is a node; the particle with
 * the highest accumulated log-likelihood gives the node poses.
 *
 * Maps: one int8 log-odds grid per particle (hit +4, miss -1: a cell is occupied when more than
 * a fifth of the rays that reached it ended there), copied on resampling into the slots of the
 * particles that died (only the known region is copied). Trajectories: one pose array per
 * particle, copied with the map. Memory, dominated by the maps:
 *   particles x (map_size^2 + 24 x max_nodes) + map_size^2 / 8 + 8 x max_nodes + 16 x max_beams
 * Defaults (30 particles, 1600 cells = 80 m at 5 cm, 8192 nodes): about 83 MB; a 40 m map with
 * 2048 nodes and 30 particles: about 21 MB.
 * Without odometry the motion prior is zero (the particles do not spread) and every scan is an
 * update: the filter degrades to per-particle scan matching.
 */
#include <math.h>
#include <string.h>

#include "internal/frontend.h"
#include "internal/lomap.h"
#include "internal/math2d.h"
#include "internal/rbpf.h"
#include "internal/rng.h"

#define LO_HIT 4
#define LO_MISS (-1)
#define FREE_CELL_RATIO 1.41421356237309515 /* gmapping's m_freeCellRatio: the free probe sqrt(2) cells back */
#define NULL_LIKELIHOOD (-0.5)              /* gmapping's m_nullLikelihood for a beam without match */
#define MAX_CLIMB_ROUNDS 200u               /* bounds the hill climbing: 6 scores per round */

typedef struct particle {
    rs_pose2_t pose;
    double weight;     /* log-likelihood since the last resampling */
    double weight_sum; /* log-likelihood over the whole run */
    rs_lomap_t map;
    rs_pose2_t *traj;  /* node poses, max_nodes */
} particle_t;

struct rs_rbpf {
    rs_rbpf_config_t rc;
    uint32_t n;
    uint32_t max_beams;
    uint32_t max_nodes;
    particle_t *p;
    rs_rng_t rng;
    rs_lomap_update_t update;
    uint8_t *marks;
    rs_point2f_t *world;    /* scratch: the scan in the map frame */
    rs_point2f_t *probe;    /* scratch: the free probe of each beam, robot frame */
    double *w;              /* scratch: normalised weights */
    uint32_t *count;        /* scratch: children per particle at resampling */
    uint64_t *stamps;
    uint32_t num_nodes;
    uint32_t best;
    rs_pose2_t last_odom;
    uint32_t last_has_odom;
    rs_pose2_t node_odom;   /* odometry at the last node: motion-filtered scans hang off it */
    uint64_t last_stamp_us;
    double linear_m;
    double angular_rad;
    double neff;
    uint32_t resamples;
    uint64_t points_outside;
    float last_score;
};

static rs_status_t build(rs_rbpf_t **out, const rs_config_t *cfg, rs_arena_t *a)
{
    const rs_rbpf_config_t *rc = &cfg->rbpf;
    RS_VERIFY(rc->particles >= 1u && rc->map_size_cells >= 8u && rc->resolution_m > 0.0f,
              RS_ERR_BAD_CONFIG);
    RS_VERIFY(rc->sigma > 0.0f && rc->lsigma > 0.0f && rc->ogain > 0.0f && rc->lstep > 0.0f &&
                  rc->astep > 0.0f,
              RS_ERR_BAD_CONFIG);
    RS_VERIFY(cfg->max_beams > 0u && cfg->max_nodes > 0u, RS_ERR_BAD_CONFIG);

    rs_rbpf_t f;
    memset(&f, 0, sizeof f);
    rs_rbpf_t *self = RS_ARENA_NEW(a, rs_rbpf_t, 1);
    RS_VERIFY(self != NULL, RS_ERR_NO_MEMORY);
    f.rc = *rc;
    f.n = rc->particles;
    f.max_beams = cfg->max_beams;
    f.max_nodes = cfg->max_nodes;
    f.p = RS_ARENA_NEW(a, particle_t, f.n);
    RS_VERIFY(f.p != NULL, RS_ERR_NO_MEMORY);
    for (uint32_t i = 0; i < f.n; ++i) {
        rs_lomap_t m;
        rs_status_t st = rs_lomap_init(&m, 1u, rc->map_size_cells, rc->map_size_cells,
                                       rc->resolution_m, a);
        RS_VERIFY(st == RS_OK, st);
        rs_pose2_t *traj = RS_ARENA_NEW(a, rs_pose2_t, cfg->max_nodes);
        RS_VERIFY(traj != NULL, RS_ERR_NO_MEMORY);
        if (a->base != NULL) {
            f.p[i].map = m;
            f.p[i].traj = traj;
        }
    }
    f.marks = RS_ARENA_NEW(a, uint8_t, rs_lomap_marks_bytes(rc->map_size_cells, rc->map_size_cells));
    f.world = RS_ARENA_NEW(a, rs_point2f_t, cfg->max_beams);
    f.probe = RS_ARENA_NEW(a, rs_point2f_t, cfg->max_beams);
    f.w = RS_ARENA_NEW(a, double, f.n);
    f.count = RS_ARENA_NEW(a, uint32_t, f.n);
    f.stamps = RS_ARENA_NEW(a, uint64_t, cfg->max_nodes);
    RS_VERIFY(f.marks != NULL && f.world != NULL && f.probe != NULL && f.w != NULL &&
                  f.count != NULL && f.stamps != NULL,
              RS_ERR_NO_MEMORY);
    f.update.hit = LO_HIT;
    f.update.miss = LO_MISS;
    f.update.hit_ceiling = 127;
    f.update.lo = -127;
    f.update.hi = 127;
    f.neff = (double)f.n;
    if (a->base != NULL) {
        rs_rng_seed(&f.rng, cfg->seed);
        *self = f;
    }
    *out = self;
    return RS_OK;
}

size_t rs_rbpf_mem_required(const rs_config_t *cfg)
{
    if (cfg == NULL) {
        return 0;
    }
    rs_arena_t a;
    rs_arena_measure(&a);
    rs_rbpf_t *dummy;
    return build(&dummy, cfg, &a) == RS_OK ? a.used : 0;
}

rs_status_t rs_rbpf_init(rs_rbpf_t **out, const rs_config_t *cfg, rs_arena_t *arena)
{
    RS_VERIFY(out != NULL && cfg != NULL && arena != NULL && arena->base != NULL,
              RS_ERR_INVALID_ARG);
    *out = NULL;
    size_t used = arena->used;
    rs_rbpf_t *f;
    rs_status_t st = build(&f, cfg, arena);
    if (st != RS_OK) {
        arena->used = used;
        return st;
    }
    *out = f;
    return RS_OK;
}

/* gmapping's drawFromMotion: the odometry step `d` (in the previous pose's frame) with noise
 * growing with translation (srr, srt) and rotation (str, stt). */
static rs_pose2_t draw_from_motion(rs_rbpf_t *f, rs_pose2_t pose, rs_pose2_t d)
{
    const double srr = f->rc.srr, srt = f->rc.srt, str = f->rc.str, stt = f->rc.stt;
    const double sxy = 0.3 * srr;
    const double ax = fabs(d.x_m), ay = fabs(d.y_m), at = fabs(d.yaw_rad);
    rs_pose2_t noisy;
    noisy.x_m = d.x_m + rs_rng_gaussian(&f->rng) * (srr * ax + str * at + sxy * ay);
    noisy.y_m = d.y_m + rs_rng_gaussian(&f->rng) * (srr * ay + str * at + sxy * ax);
    noisy.yaw_rad = rs_wrap_angle(d.yaw_rad + rs_rng_gaussian(&f->rng) *
                                                  (stt * at + srt * sqrt(d.x_m * d.x_m + d.y_m * d.y_m)));
    return rs_pose_compose(pose, noisy);
}

/* floor() without the libm call (the hot loop below needs four per beam); values beyond 1e6
 * cells (and NaN) are clamped, so they land outside any map. */
static inline int32_t fast_floor(double v)
{
    if (!(v >= -1e6)) v = -1e6;
    if (!(v <= 1e6)) v = 1e6;
    return (int32_t)(v + 1048576.0) - 1048576;
}

/* gmapping's score / likelihoodAndScore: for each beam the nearest occupied cell within
 * +-kernelSize of the endpoint whose free probe (one step back along the beam) is not occupied;
 * d is the distance from the endpoint to that cell's centre. */
static double evaluate(const rs_rbpf_t *f, const rs_lomap_t *m, rs_pose2_t pose,
                       const rs_point2f_t *pts, uint32_t n, double *likelihood)
{
    const double c = cos(pose.yaw_rad), s = sin(pose.yaw_rad);
    const double res = m->resolution_m, inv_res = 1.0 / res;
    const double inv_sigma = 1.0 / f->rc.sigma, inv_lsigma = 1.0 / f->rc.lsigma;
    const int32_t ks = (int32_t)f->rc.kernel_size;
    const int8_t *cells = (const int8_t *)m->cells;
    const int32_t w = (int32_t)m->width, h = (int32_t)m->height;
    double score = 0.0, l = 0.0;
    for (uint32_t k = 0; k < n; ++k) {
        double hx = c * pts[k].x_m - s * pts[k].y_m + pose.x_m;
        double hy = s * pts[k].x_m + c * pts[k].y_m + pose.y_m;
        double fx = c * f->probe[k].x_m - s * f->probe[k].y_m + pose.x_m;
        double fy = s * f->probe[k].x_m + c * f->probe[k].y_m + pose.y_m;
        int32_t ihx = fast_floor((hx - m->origin_x_m) * inv_res);
        int32_t ihy = fast_floor((hy - m->origin_y_m) * inv_res);
        int32_t ox = fast_floor((fx - m->origin_x_m) * inv_res) - ihx;
        int32_t oy = fast_floor((fy - m->origin_y_m) * inv_res) - ihy;
        double best = INFINITY;
        for (int32_t yy = -ks; yy <= ks; ++yy) {
            int32_t cy = ihy + yy, py = cy + oy;
            if (cy < 0 || cy >= h) continue;
            for (int32_t xx = -ks; xx <= ks; ++xx) {
                int32_t cx = ihx + xx, px = cx + ox;
                if (cx < 0 || cx >= w || cells[(size_t)cy * (size_t)w + (size_t)cx] <= 0) continue;
                if (px >= 0 && py >= 0 && px < w && py < h &&
                    cells[(size_t)py * (size_t)w + (size_t)px] > 0) {
                    continue;
                }
                double dx = hx - (m->origin_x_m + (cx + 0.5) * res);
                double dy = hy - (m->origin_y_m + (cy + 0.5) * res);
                double d2 = dx * dx + dy * dy;
                if (d2 < best) best = d2;
            }
        }
        if (best < INFINITY) {
            score += exp(-best * inv_sigma);
            l -= best * inv_lsigma;
        } else {
            l += NULL_LIKELIHOOD * inv_lsigma;
        }
    }
    if (likelihood != NULL) {
        *likelihood = l;
    }
    return score;
}

/* gmapping's ScanMatcher::optimize: greedy moves of +-lstep in x and y and +-astep in yaw (map
 * frame); when none improves, both steps halve, up to `iterations` times. */
static double hill_climb(const rs_rbpf_t *f, const rs_lomap_t *m, rs_pose2_t *pose,
                         const rs_point2f_t *pts, uint32_t n)
{
    double ldelta = f->rc.lstep, adelta = f->rc.astep;
    rs_pose2_t current = *pose;
    double current_score = evaluate(f, m, current, pts, n, NULL);
    double best_score = -1.0;
    uint32_t refinement = 0;
    for (uint32_t round = 0; round < MAX_CLIMB_ROUNDS; ++round) {
        if (best_score >= current_score) {
            refinement++;
            ldelta *= 0.5;
            adelta *= 0.5;
        }
        best_score = current_score;
        rs_pose2_t best_local = current;
        for (uint32_t move = 0; move < 6; ++move) {
            rs_pose2_t local = current;
            switch (move) {
            case 0: local.x_m += ldelta; break;
            case 1: local.x_m -= ldelta; break;
            case 2: local.y_m -= ldelta; break;
            case 3: local.y_m += ldelta; break;
            case 4: local.yaw_rad += adelta; break;
            default: local.yaw_rad -= adelta; break;
            }
            double sc = evaluate(f, m, local, pts, n, NULL);
            if (sc > current_score) {
                current_score = sc;
                best_local = local;
            }
        }
        current = best_local;
        if (!(current_score > best_score || refinement < f->rc.iterations)) {
            break;
        }
    }
    current.yaw_rad = rs_wrap_angle(current.yaw_rad);
    *pose = current;
    return best_score;
}

static void to_world(rs_pose2_t p, const rs_point2f_t *pts, uint32_t n, rs_point2f_t *out)
{
    double c = cos(p.yaw_rad), s = sin(p.yaw_rad);
    for (uint32_t k = 0; k < n; ++k) {
        out[k].x_m = (float)(c * pts[k].x_m - s * pts[k].y_m + p.x_m);
        out[k].y_m = (float)(s * pts[k].x_m + c * pts[k].y_m + p.y_m);
    }
}

static void copy_particle(rs_rbpf_t *f, uint32_t dst, uint32_t src)
{
    particle_t *d = &f->p[dst];
    const particle_t *s = &f->p[src];
    d->pose = s->pose;
    d->weight = s->weight;
    d->weight_sum = s->weight_sum;
    rs_lomap_copy(&d->map, &s->map);
    memcpy(d->traj, s->traj, sizeof(rs_pose2_t) * f->num_nodes);
}

/* Normalises the weights (gmapping's updateTreeWeights/normalize) and returns Neff. */
static double normalise(rs_rbpf_t *f)
{
    const double gain = 1.0 / (f->rc.ogain * (double)f->n);
    double lmax = -INFINITY;
    for (uint32_t i = 0; i < f->n; ++i) {
        if (f->p[i].weight > lmax) lmax = f->p[i].weight;
    }
    double sum = 0.0;
    for (uint32_t i = 0; i < f->n; ++i) {
        f->w[i] = exp(gain * (f->p[i].weight - lmax));
        sum += f->w[i];
    }
    double sq = 0.0;
    for (uint32_t i = 0; i < f->n; ++i) {
        f->w[i] /= sum;
        sq += f->w[i] * f->w[i];
    }
    return 1.0 / sq;
}

/* Systematic resampling; a particle drawn k times keeps its slot and is copied into k - 1 slots
 * of particles drawn zero times, so no slot beyond the N is needed. */
static void resample(rs_rbpf_t *f)
{
    const double interval = 1.0 / (double)f->n;
    double target = interval * rs_rng_uniform(&f->rng), cw = 0.0;
    uint32_t drawn = 0;
    memset(f->count, 0, sizeof(uint32_t) * f->n);
    for (uint32_t i = 0; i < f->n; ++i) {
        cw += f->w[i];
        while (cw > target && drawn < f->n) {
            f->count[i]++;
            drawn++;
            target += interval;
        }
    }
    f->count[f->n - 1u] += f->n - drawn; /* rounding: the sum of weights fell short of 1 */
    uint32_t free_slot = 0;
    for (uint32_t i = 0; i < f->n; ++i) {
        for (uint32_t k = 1; k < f->count[i]; ++k) {
            while (f->count[free_slot] != 0u) free_slot++;
            copy_particle(f, free_slot, i);
            f->count[free_slot] = 1u; /* taken: the outer loop copies nothing from it */
            free_slot++;
        }
    }
    for (uint32_t i = 0; i < f->n; ++i) {
        f->p[i].weight = 0.0;
    }
    f->resamples++;
}

static uint32_t best_particle(const rs_rbpf_t *f)
{
    uint32_t best = 0;
    for (uint32_t i = 1; i < f->n; ++i) {
        if (f->p[i].weight_sum > f->p[best].weight_sum) best = i;
    }
    return best;
}

rs_status_t rs_rbpf_add(rs_rbpf_t *f, const rs_frontend_input_t *in, rs_scan_result_t *res)
{
    RS_VERIFY(f != NULL && in != NULL && res != NULL, RS_ERR_INVALID_ARG);
    RS_VERIFY(in->num_points > 0u && in->num_points <= f->max_beams && in->points != NULL,
              RS_ERR_BAD_INPUT);
    const uint32_t first = f->num_nodes == 0u;
    RS_VERIFY(first || in->stamp_us >= f->last_stamp_us, RS_ERR_TIME);

    rs_pose2_t step = rs_pose_identity();
    if (!first && in->has_odom && f->last_has_odom) {
        step = rs_pose_between(f->last_odom, in->odom);
    }
    const double linear = f->linear_m + hypot(step.x_m, step.y_m);
    const double angular = f->angular_rad + fabs(step.yaw_rad);
    const uint32_t update = first || !in->has_odom || linear >= f->rc.linear_update_m ||
                            angular >= f->rc.angular_update_rad;
    RS_VERIFY(!update || f->num_nodes < f->max_nodes, RS_ERR_CAPACITY);

    /* From here on the call succeeds. */
    f->last_stamp_us = in->stamp_us;
    f->last_odom = in->odom;
    f->last_has_odom = in->has_odom;
    memset(res, 0, sizeof *res);
    if (first) {
        rs_pose2_t start = in->has_odom ? in->odom : rs_pose_identity();
        for (uint32_t i = 0; i < f->n; ++i) {
            f->p[i].pose = start;
            rs_lomap_centre(&f->p[i].map, start.x_m, start.y_m);
        }
    } else {
        for (uint32_t i = 0; i < f->n; ++i) {
            f->p[i].pose = draw_from_motion(f, f->p[i].pose, step);
        }
    }
    if (!update) {
        f->linear_m = linear;
        f->angular_rad = angular;
        /* Anchored by the odometry since the node, not by the best particle's noisy sample. */
        const particle_t *b = &f->p[f->best];
        res->node_index = f->num_nodes - 1u;
        res->pose_in_node = rs_pose_between(f->node_odom, in->odom);
        res->pose = rs_pose_compose(b->traj[f->num_nodes - 1u], res->pose_in_node);
        res->match_score = f->last_score;
        return 0;
    }
    f->linear_m = 0.0;
    f->angular_rad = 0.0;

    const uint32_t n = in->num_points;
    const double free_step = FREE_CELL_RATIO * f->rc.resolution_m;
    for (uint32_t k = 0; k < n; ++k) {
        double r = hypot(in->points[k].x_m, in->points[k].y_m);
        double t = r > free_step ? 1.0 - free_step / r : 0.0;
        f->probe[k].x_m = (float)(in->points[k].x_m * t);
        f->probe[k].y_m = (float)(in->points[k].y_m * t);
    }
    double best_score = 0.0;
    if (!first) {
        for (uint32_t i = 0; i < f->n; ++i) {
            particle_t *p = &f->p[i];
            rs_pose2_t matched = p->pose;
            double sc = hill_climb(f, &p->map, &matched, in->points, n);
            if (sc > f->rc.minimum_score) {
                p->pose = matched;
            }
            double l;
            evaluate(f, &p->map, p->pose, in->points, n, &l);
            p->weight += l;
            p->weight_sum += l;
        }
        f->neff = normalise(f);
        if (f->neff < f->rc.resample_threshold * (double)f->n) {
            resample(f);
        }
        f->best = best_particle(f);
        best_score = evaluate(f, &f->p[f->best].map, f->p[f->best].pose, in->points, n, NULL);
    }
    const uint32_t idx = f->num_nodes++;
    f->stamps[idx] = in->stamp_us;
    f->node_odom = in->odom;
    for (uint32_t i = 0; i < f->n; ++i) {
        particle_t *p = &f->p[i];
        to_world(p->pose, in->points, n, f->world);
        uint32_t out = rs_lomap_insert(&p->map, &f->update, p->pose.x_m, p->pose.y_m, f->world, n,
                                       f->marks);
        if (i == f->best) {
            f->points_outside += out;
        }
        p->traj[idx] = p->pose;
    }
    f->last_score = (float)(best_score / n);
    res->inserted = 1;
    res->node_index = idx;
    res->pose = f->p[f->best].pose;
    res->pose_in_node = rs_pose_identity();
    res->match_score = f->last_score;
    return 1;
}

rs_status_t rs_rbpf_finish(rs_rbpf_t *f)
{
    RS_VERIFY(f != NULL, RS_ERR_INVALID_ARG);
    return RS_OK;
}

uint32_t rs_rbpf_num_nodes(const rs_rbpf_t *f) { return f != NULL ? f->num_nodes : 0u; }

rs_status_t rs_rbpf_node(const rs_rbpf_t *f, uint32_t i, uint64_t *stamp_us, rs_pose2_t *pose)
{
    RS_VERIFY(f != NULL && i < f->num_nodes, RS_ERR_INVALID_ARG);
    if (stamp_us != NULL) *stamp_us = f->stamps[i];
    if (pose != NULL) *pose = f->p[f->best].traj[i];
    return RS_OK;
}

rs_status_t rs_rbpf_map_bounds(const rs_rbpf_t *f, float res_m, uint32_t margin_cells,
                               rs_map_raster_t *raster)
{
    RS_VERIFY(f != NULL && raster != NULL, RS_ERR_INVALID_ARG);
    const particle_t *b = &f->p[f->best];
    double box[4] = {INFINITY, INFINITY, -INFINITY, -INFINITY};
    rs_lomap_extend_bounds(&b->map, box);
    for (uint32_t i = 0; i < f->num_nodes; ++i) {
        rs_box_add(box, b->traj[i].x_m, b->traj[i].y_m);
    }
    return rs_lomap_box_to_raster(box, res_m, margin_cells, raster);
}

rs_status_t rs_rbpf_render_map(const rs_rbpf_t *f, rs_map_raster_t *raster)
{
    RS_VERIFY(f != NULL, RS_ERR_INVALID_ARG);
    return rs_lomap_render(&f->p[f->best].map, raster);
}

void rs_rbpf_fill_stats(const rs_rbpf_t *f, rs_slam_stats_t *stats)
{
    if (f == NULL || stats == NULL) {
        return;
    }
    stats->nodes = f->num_nodes;
    stats->points_outside_submap = f->points_outside;
}

double rs_rbpf_neff(const rs_rbpf_t *f) { return f->neff; }

uint32_t rs_rbpf_resamples(const rs_rbpf_t *f) { return f->resamples; }

uint32_t rs_rbpf_best(const rs_rbpf_t *f) { return f->best; }

rs_status_t rs_rbpf_particle_pose(const rs_rbpf_t *f, uint32_t i, rs_pose2_t *pose)
{
    RS_VERIFY(f != NULL && pose != NULL && i < f->n, RS_ERR_INVALID_ARG);
    *pose = f->p[i].pose;
    return RS_OK;
}

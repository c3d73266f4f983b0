/*
 * GMapping-style Rao-Blackwellized particle filter (Grisetti et al.; openslam_gmapping's
 * gridslamprocessor / scanmatcher / motionmodel, with its ROS defaults), in fixed memory, with a
 * correlative pre-search of every scan's step for scans far apart under poor odometry.
 *
 * Each scan is first matched on the best particle's map around the odometry prediction (two
 * priors: the odometry's and a wide one; see SEARCH_*); every particle then moves by the matched
 * step (alternate particles take the wide prior's match when the two disagree). After
 * linearUpdate of travel or angularUpdate of turn (every scan without odometry) the filter
 * updates: each particle's pose is refined by greedy hill climbing on its own map (score sum
 * exp(-d^2/sigma)), then drawn from the improved proposal of Grisetti et al. (the likelihood sum
 * -d^2/lsigma times the motion model around the refined pose, fitted by a Gaussian; see
 * sample_proposal) and weighted by that proposal's normaliser. The weights are flattened by
 * ogain, the set is resampled (systematic, from the instance PRNG) when Neff <
 * resampleThreshold * N, and the scan is written into every particle's map. Each update is a
 * node. The node poses reported are the weighted mean of all particles' histories (mean_node;
 * rbpf.trajectory 1) or GMapping's, the history of the particle with the highest accumulated
 * log-likelihood (0). That best particle gives the map and the tracked pose either way.
 *
 * Maps: one int8 log-odds grid per particle (hit +4, miss -1: a cell is occupied when more than
 * a fifth of the rays that reached it ended there), kept as 32 x 32-cell tiles in one shared
 * copy-on-write pool (tilemap.h): resampling copies a particle's tile table, not its cells, and
 * an update duplicates only the shared tiles its scan changes, so the particles, descended from a
 * few recent ancestors, store the building once and their recent differences apart. The pool
 * holds rbpf.map_pool full maps (at least 2); when an update finds it short, the weakest
 * particles become copies of the best (insert_all), as a resampling would make them. Trajectories:
 * one pose array per particle, copied with the map. Memory:
 *   map_pool x 1032 x tiles + particles x (4 x tiles + 24 x max_nodes) + 1.25 x map_size^2
 *   (pre-search fields) + map_size^2 / 8 + 8 x max_nodes + 16 x max_beams
 *   + 4 x (2 x 0.9 m / delta + 1)^2, with tiles = ceil(map_size / 32)^2.
 * Defaults (30 particles, 1600 cells = 80 m at 5 cm, a pool of 8 maps): about 28 MB.
 * Without odometry the motion prior is the widest window and every scan is an update.
 */
#include <math.h>
#include <string.h>

#include "internal/frontend.h"
#include "internal/lomap.h"
#include "internal/math2d.h"
#include "internal/rbpf.h"
#include "internal/rng.h"
#include "internal/step_evidence.h"
#include "internal/tilemap.h"

#define LO_HIT 4
#define LO_MISS (-1)
#define NULL_LIKELIHOOD (-0.5)              /* gmapping's m_nullLikelihood for a beam without match */
#define MAX_CLIMB_ROUNDS 200u               /* bounds the hill climbing: 6 scores per round */
/* The climb refines the pre-search's pose: it stays within a few of its steps of its start, so a
 * flat or ambiguous score cannot carry it off along a corridor or round a symmetric room. */
#define CLIMB_MAX_LINEAR_M 0.05
#define CLIMB_MAX_ANGULAR_RAD 0.02

/* Correlative pre-search of every scan's step (not in gmapping, whose logs have dense scans): with
 * scans a metre apart and odometry off by decimetres and tens of degrees, the hill climbing's
 * basin (a cell or two) is far too small. One exhaustive search on the best particle's map around
 * the odometry prediction gives the step every particle then moves by. */
#define SEARCH_LINEAR_M 0.9           /* largest +- window in x and y */
#define SEARCH_ANGULAR_RAD 0.8        /* largest +- window in yaw (46 degrees) */
/* The odometry step's error, 1 sigma, grows with the step: tight, since well-paired wheel odometry
 * is better over one step than a match in a corridor (which slides along it). The wide prior takes
 * the heavy tail (a scan paired with a stale sample: decimetres, tens of degrees); the windows span
 * 3 sigma of it. */
#define SIGMA_T0_M 0.01
#define SIGMA_T_PER_M 0.02
#define SIGMA_R0_RAD 0.02
#define SIGMA_R_PER_RAD 0.1
#define SIGMA_R_PER_M 0.02
#define WEAK_PRIOR_SCALE 4.0          /* the wide (heavy-tail) prior's sigmas over the odometry's, */
#define WEAK_SIGMA_T0_M 0.12          /* but in translation at least these: a few per cent of a  */
#define WEAK_SIGMA_T_PER_M 0.4        /* step is the odometry's, a stale sample is decimetres */
/* The wide prior's match counts only when it fits clearly better: a near tie is a corridor's
 * slide or a symmetric room's alias. Then the tracked pose (the next prediction's origin and the
 * pose of motion-filtered scans) follows it, and if it lies farther than SPLIT_* from the
 * odometry prior's match alternate particles follow each and the weights decide. */
#define SWITCH_MIN_GAIN 0.03          /* mean field units */
#define SPLIT_LINEAR_M 0.1
#define SPLIT_ANGULAR_RAD 0.026
#define SEARCH_PRIOR_WEIGHT 0.05      /* per squared sigma off the prediction, mean field units */
#define SEARCH_MIN_SCORE 0.25         /* below this mean field value the odometry step is kept */
#define SEARCH_ANGLE_STEP_RAD 0.00873 /* 0.5 degree: the fine step; the coarse one is twice it */
#define SEARCH_SPACING_M 0.1          /* searched points at least this far apart in scan order, so
                                       * the many close hits of a corridor do not outvote far ones */
#define FIELD_LEVELS 5                /* field 255 at a hit, a Gaussian of two cells in L1 distance */
#define FIELD_UNKNOWN 30              /* an endpoint in unknown space: above one in seen free space */
/* The proposal's motion prior. A matched step is far better than an odometry one: gmapping's
 * motion noise shrinks, most in rotation (srt/stt), whose full value (0.2 rad per metre) would
 * undo the match. */
#define MATCHED_NOISE_SCALE 0.1
#define MATCHED_TRANSLATION_NOISE_SCALE 0.5
/* The improved proposal's grid (see sample_proposal) and its least spread. */
#define PROPOSAL_LINEAR_M 0.05
#define PROPOSAL_ANGULAR_RAD 0.01
#define PROPOSAL_FLOOR_M 0.002
#define PROPOSAL_FLOOR_RAD 0.001

typedef struct particle {
    rs_pose2_t pose;
    double weight;     /* log-likelihood since the last resampling */
    double weight_sum; /* log-likelihood over the whole run */
    rs_tilemap_t map;  /* tiles in the filter's pool, shared copy-on-write */
    rs_pose2_t *traj;  /* node poses, max_nodes */
} particle_t;

struct rs_rbpf {
    rs_rbpf_config_t rc;
    uint32_t n;
    uint32_t max_beams;
    uint32_t max_nodes;
    particle_t *p;
    rs_tile_pool_t pool;
    uint32_t map_tiles;     /* tiles of one full map */
    uint32_t collapses;     /* particles replaced by the best one for want of pool tiles */
    uint32_t peak_tiles;    /* most pool tiles in use after an update */
    uint32_t shared_nodes;  /* leading nodes every particle's history shares (never shrinks) */
    rs_rng_t rng;
    rs_lomap_update_t update;
    uint8_t *marks;
    rs_point2f_t *world;    /* scratch: the scan in the map frame */
    rs_point2f_t *sparse;   /* scratch: the scan thinned for the pre-search */
    double *w;              /* scratch: normalised weights */
    uint32_t *count;        /* scratch: children per particle at resampling */
    uint8_t *field;         /* scratch: the pre-search's smoothed hit field, map_size^2 */
    uint8_t *coarse;        /* scratch: its 2 x 2 max, (map_size / 2)^2 */
    uint32_t *sums;         /* scratch: the pre-search's score per offset */
    int32_t search_cells;   /* +- window in cells */
    uint32_t searches, corrections, splits;
    uint64_t *stamps;
    uint32_t num_nodes;
    uint32_t best;
    rs_pose2_t last_odom;
    uint32_t last_has_odom;
    rs_pose2_t track;       /* the robot's pose: the best particle's, moved by matched steps */
    uint64_t last_stamp_us;
    double linear_m;
    double angular_rad;
    double neff;
    uint32_t resamples;
    uint64_t points_outside;
    float last_score;
    rs_step_evidence_t evidence; /* health: the tracked pose's steps against odometry, best scores */
    float neff_collapse;         /* health.neff_collapse */
    uint32_t updates;            /* filter updates after the first scan */
    uint32_t neff_collapses;     /* ... whose Neff / N fell below neff_collapse */
    double neff_min;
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
    /* Two full maps at least: with every particle a copy of the best, one scan can then still
     * write a whole map's worth of tiles (see insert_all). */
    RS_VERIFY(rc->map_pool >= 2.0f, RS_ERR_BAD_CONFIG);
    f.map_tiles = rs_tilemap_max_tiles(rc->map_size_cells, rc->map_size_cells);
    const double pool_tiles = ceil((double)rc->map_pool * f.map_tiles) + 1.0;
    RS_VERIFY(pool_tiles < (double)UINT32_MAX && pool_tiles * RS_TILE_CELLS < (double)SIZE_MAX,
              RS_ERR_BAD_CONFIG);
    rs_status_t pst = rs_tile_pool_init(&f.pool, (uint32_t)pool_tiles, a);
    RS_VERIFY(pst == RS_OK, pst);
    for (uint32_t i = 0; i < f.n; ++i) {
        rs_tilemap_t m;
        rs_status_t st = rs_tilemap_init(&m, rc->map_size_cells, rc->map_size_cells, rc->resolution_m, a);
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
    f.sparse = RS_ARENA_NEW(a, rs_point2f_t, cfg->max_beams);
    f.w = RS_ARENA_NEW(a, double, f.n);
    f.count = RS_ARENA_NEW(a, uint32_t, f.n);
    f.stamps = RS_ARENA_NEW(a, uint64_t, cfg->max_nodes);
    f.search_cells = (int32_t)ceil(SEARCH_LINEAR_M / rc->resolution_m);
    const uint32_t side = 2u * (uint32_t)f.search_cells + 1u; /* >= both levels' sides */
    f.field = RS_ARENA_NEW(a, uint8_t, (size_t)rc->map_size_cells * rc->map_size_cells);
    f.coarse = RS_ARENA_NEW(a, uint8_t, (size_t)(rc->map_size_cells / 2u) * (rc->map_size_cells / 2u));
    f.sums = RS_ARENA_NEW(a, uint32_t, (size_t)side * side);
    RS_VERIFY(f.marks != NULL && f.world != NULL && f.sparse != NULL && f.w != NULL &&
                  f.count != NULL && f.stamps != NULL && f.field != NULL && f.coarse != NULL &&
                  f.sums != NULL,
              RS_ERR_NO_MEMORY);
    f.update.hit = LO_HIT;
    f.update.miss = LO_MISS;
    f.update.hit_ceiling = 127;
    f.update.lo = -127;
    f.update.hi = 127;
    f.neff = (double)f.n;
    f.neff_min = (double)f.n;
    rs_step_evidence_init(&f.evidence, cfg, cfg->health.low_score);
    f.neff_collapse = cfg->health.neff_collapse;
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

/* floor() without the libm call (the hot loop below needs four per beam); values beyond 1e6
 * cells (and NaN) are clamped, so they land outside any map. */
static inline int32_t fast_floor(double v)
{
    if (!(v >= -1e6)) v = -1e6;
    if (!(v <= 1e6)) v = 1e6;
    return (int32_t)(v + 1048576.0) - 1048576;
}

/* gmapping's score / likelihoodAndScore: for each beam the nearest occupied cell within
 * +-kernelSize of the endpoint; d is the distance from the endpoint to that cell's centre.
 * gmapping counts only front-surface cells (whose neighbour back toward the sensor is free). Not
 * here: a wall blurred over several cells has its front surface short of the wall, and matching
 * it pulls each pose back from the walls ahead, so with a forward-looking laser the travel comes
 * out short (Radish logs, scans a metre apart: 0.2-0.8 % of the distance with that test, -0.3 to
 * +0.05 % without). The price is a flatter likelihood on sharp, thin walls.
 * RETURNS the score sum exp(-d^2/sigma) (the climb's objective) or the likelihood sum -d^2/lsigma
 * (the proposal's): no caller needs both, and the score's exp per beam is the costly part. */
typedef enum { FIT_SCORE, FIT_LIKELIHOOD } fit_t;
static double evaluate(const rs_rbpf_t *f, const rs_tilemap_t *m, rs_pose2_t pose,
                       const rs_point2f_t *pts, uint32_t n, fit_t fit)
{
    const double c = cos(pose.yaw_rad), s = sin(pose.yaw_rad);
    const double res = m->frame.resolution_m, inv_res = 1.0 / res;
    const double inv_sigma = 1.0 / f->rc.sigma, inv_lsigma = 1.0 / f->rc.lsigma;
    const int32_t ks = (int32_t)f->rc.kernel_size;
    const int32_t w = (int32_t)m->frame.width, h = (int32_t)m->frame.height;
    double sum = 0.0;
    for (uint32_t k = 0; k < n; ++k) {
        double hx = c * pts[k].x_m - s * pts[k].y_m + pose.x_m;
        double hy = s * pts[k].x_m + c * pts[k].y_m + pose.y_m;
        int32_t ihx = fast_floor((hx - m->frame.origin_x_m) * inv_res);
        int32_t ihy = fast_floor((hy - m->frame.origin_y_m) * inv_res);
        double best = INFINITY;
        for (int32_t yy = -ks; yy <= ks; ++yy) {
            int32_t cy = ihy + yy;
            if (cy < 0 || cy >= h) continue;
            const rs_tilemap_row_t row = rs_tilemap_row(m, &f->pool, cy);
            for (int32_t xx = -ks; xx <= ks; ++xx) {
                int32_t cx = ihx + xx;
                if (cx < 0 || cx >= w || rs_tilemap_row_get(row, cx) <= 0) continue;
                double dx = hx - (m->frame.origin_x_m + (cx + 0.5) * res);
                double dy = hy - (m->frame.origin_y_m + (cy + 0.5) * res);
                double d2 = dx * dx + dy * dy;
                if (d2 < best) best = d2;
            }
        }
        if (fit == FIT_LIKELIHOOD) {
            sum += best < INFINITY ? -best * inv_lsigma : NULL_LIKELIHOOD * inv_lsigma;
        } else if (best < INFINITY) {
            sum += exp(-best * inv_sigma);
        }
    }
    return sum;
}

/* gmapping's ScanMatcher::optimize: greedy moves of +-lstep in x and y and +-astep in yaw (map
 * frame); when none improves, both steps halve, up to `iterations` times. */
static double hill_climb(const rs_rbpf_t *f, const rs_tilemap_t *m, rs_pose2_t *pose,
                         const rs_point2f_t *pts, uint32_t n)
{
    double ldelta = f->rc.lstep, adelta = f->rc.astep;
    rs_pose2_t current = *pose;
    double current_score = evaluate(f, m, current, pts, n, FIT_SCORE);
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
            if (fabs(local.x_m - pose->x_m) > CLIMB_MAX_LINEAR_M ||
                fabs(local.y_m - pose->y_m) > CLIMB_MAX_LINEAR_M ||
                fabs(local.yaw_rad - pose->yaw_rad) > CLIMB_MAX_ANGULAR_RAD) {
                continue;
            }
            double sc = evaluate(f, m, local, pts, n, FIT_SCORE);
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

/* Fills f->field over the window [x0, x0 + ww) x [y0, y0 + wh) of m: 255 on an occupied cell,
 * 155 and 35 one and two cells (L1) away (a Gaussian of one cell), beyond that FIELD_UNKNOWN on
 * unknown cells and 0 on free ones (endpoints in seen free space refute a pose); and f->coarse, each
 * cell the max of a 2 x 2 block of the field (cw x ch cells). */
static void build_field(rs_rbpf_t *f, const rs_tilemap_t *m, int32_t x0, int32_t y0, int32_t ww,
                        int32_t wh)
{
    static const uint8_t weight[FIELD_LEVELS + 1] = {0, 35, 83, 155, 225, 255};
    uint8_t *fd = f->field;
    for (int32_t y = 0; y < wh; ++y) {
        const rs_tilemap_row_t src = rs_tilemap_row(m, &f->pool, y0 + y);
        uint8_t *row = fd + (size_t)y * (size_t)ww;
        for (int32_t x = 0; x < ww; ++x) row[x] = rs_tilemap_row_get(src, x0 + x) > 0 ? FIELD_LEVELS : 0;
        for (int32_t x = 1; x < ww; ++x) if (row[x - 1] > row[x] + 1) row[x] = (uint8_t)(row[x - 1] - 1);
        for (int32_t x = ww - 2; x >= 0; --x) if (row[x + 1] > row[x] + 1) row[x] = (uint8_t)(row[x + 1] - 1);
    }
    for (int32_t y = 1; y < wh; ++y) {
        uint8_t *row = fd + (size_t)y * (size_t)ww, *prev = row - ww;
        for (int32_t x = 0; x < ww; ++x) if (prev[x] > row[x] + 1) row[x] = (uint8_t)(prev[x] - 1);
    }
    for (int32_t y = wh - 2; y >= 0; --y) {
        uint8_t *row = fd + (size_t)y * (size_t)ww, *next = row + ww;
        for (int32_t x = 0; x < ww; ++x) if (next[x] > row[x] + 1) row[x] = (uint8_t)(next[x] - 1);
    }
    for (int32_t y = 0; y < wh; ++y) {
        const rs_tilemap_row_t src = rs_tilemap_row(m, &f->pool, y0 + y);
        uint8_t *row = fd + (size_t)y * (size_t)ww;
        for (int32_t x = 0; x < ww; ++x) {
            row[x] = row[x] != 0 ? weight[row[x]] : rs_tilemap_row_get(src, x0 + x) < 0 ? 0 : FIELD_UNKNOWN;
        }
    }
    const int32_t cw = ww / 2, ch = wh / 2;
    for (int32_t y = 0; y < ch; ++y) {
        const uint8_t *r0 = fd + (size_t)(2 * y) * (size_t)ww, *r1 = r0 + ww;
        uint8_t *out = f->coarse + (size_t)y * (size_t)cw;
        for (int32_t x = 0; x < cw; ++x) {
            uint8_t v = r0[2 * x] > r0[2 * x + 1] ? r0[2 * x] : r0[2 * x + 1];
            uint8_t u = r1[2 * x] > r1[2 * x + 1] ? r1[2 * x] : r1[2 * x + 1];
            out[x] = v > u ? v : u;
        }
    }
}

/* One level of the search: yaw centre.yaw + a * astep for |a| <= na, offsets of +-L cells of a
 * field (fw x fh cells of res, lower-left corner at ox, oy) around centre. Under each of the k
 * priors, the score is the mean field value at the endpoints (0..1) minus SEARCH_PRIOR_WEIGHT x
 * the squared offset from the prediction in that prior's sigmas. FILLS best[0..k) and raw[0..k)
 * (the mean field value at each best). */
typedef struct search_prior {
    rs_pose2_t pred;
    double sigma_t_m, sigma_r_rad;
} search_prior_t;

typedef struct search_level {
    const uint8_t *field;
    int32_t fw, fh;
    double ox, oy, res;
} search_level_t;

static void search(rs_rbpf_t *f, const search_level_t *lv, rs_pose2_t centre, int32_t L, int32_t na,
                   double astep, const search_prior_t *pr, uint32_t k, const rs_point2f_t *pts,
                   uint32_t n, rs_pose2_t *best, double *raw)
{
    const int32_t side = 2 * L + 1;
    const double inv_res = 1.0 / lv->res, norm = 1.0 / (255.0 * n);
    double top[2] = {-INFINITY, -INFINITY};
    for (uint32_t j = 0; j < k; ++j) {
        best[j] = centre;
        raw[j] = 0.0;
    }
    for (int32_t a = -na; a <= na; ++a) {
        const double yaw = centre.yaw_rad + a * astep;
        const double c = cos(yaw), s = sin(yaw);
        memset(f->sums, 0, sizeof(uint32_t) * (size_t)side * (size_t)side);
        for (uint32_t i = 0; i < n; ++i) {
            double wx = c * pts[i].x_m - s * pts[i].y_m + centre.x_m;
            double wy = s * pts[i].x_m + c * pts[i].y_m + centre.y_m;
            int32_t cx = fast_floor((wx - lv->ox) * inv_res), cy = fast_floor((wy - lv->oy) * inv_res);
            if (cx - L < 0 || cy - L < 0 || cx + L >= lv->fw || cy + L >= lv->fh) continue;
            const uint8_t *base = lv->field + (size_t)(cy - L) * (size_t)lv->fw + (size_t)(cx - L);
            for (int32_t dy = 0; dy < side; ++dy) {
                const uint8_t *row = base + (size_t)dy * (size_t)lv->fw;
                uint32_t *sum = f->sums + (size_t)dy * (size_t)side;
                for (int32_t dx = 0; dx < side; ++dx) sum[dx] += row[dx];
            }
        }
        for (uint32_t j = 0; j < k; ++j) {
            const double inv_t = 1.0 / pr[j].sigma_t_m;
            const double ea = rs_wrap_angle(yaw - pr[j].pred.yaw_rad) / pr[j].sigma_r_rad;
            for (int32_t dy = 0; dy < side; ++dy) {
                const double y = centre.y_m + (dy - L) * lv->res, ey = (y - pr[j].pred.y_m) * inv_t;
                for (int32_t dx = 0; dx < side; ++dx) {
                    const double x = centre.x_m + (dx - L) * lv->res, ex = (x - pr[j].pred.x_m) * inv_t;
                    const double r = f->sums[(size_t)dy * (size_t)side + (size_t)dx] * norm;
                    const double sc = r - SEARCH_PRIOR_WEIGHT * (ex * ex + ey * ey + ea * ea);
                    if (sc > top[j]) {
                        top[j] = sc;
                        raw[j] = r;
                        best[j].x_m = x;
                        best[j].y_m = y;
                        best[j].yaw_rad = rs_wrap_angle(yaw);
                    }
                }
            }
        }
    }
}

/* Correlative search around the prediction on map m under k (1 or 2) priors sharing one
 * prediction: exhaustive over 3 sigma of the widest prior (at most SEARCH_LINEAR_M and
 * SEARCH_ANGULAR_RAD) on the coarse field (two cells, 2 x SEARCH_ANGLE_STEP_RAD), then +-2 cells
 * and +-1 coarse step around each prior's coarse best on the fine field. FILLS match[0..k) and
 * raw[0..k) (mean field values, 0..1; 0 and the prediction on an empty map).
 * O(window cells + angles x beams x offsets). */
static void pre_search(rs_rbpf_t *f, const rs_tilemap_t *m, const search_prior_t *pr, uint32_t k,
                       const rs_point2f_t *pts, uint32_t n, rs_pose2_t *match, double *raw)
{
    const rs_pose2_t pred = pr[0].pred;
    double lin_m = 0.0, ang_rad = 0.0;
    for (uint32_t j = 0; j < k; ++j) {
        match[j] = pred;
        raw[j] = 0.0;
        lin_m = fmax(lin_m, fmin(SEARCH_LINEAR_M, 3.0 * pr[j].sigma_t_m));
        ang_rad = fmax(ang_rad, fmin(SEARCH_ANGULAR_RAD, 3.0 * pr[j].sigma_r_rad));
    }
    if (m->frame.min_ix > m->frame.max_ix) {
        return;
    }
    const double res = m->frame.resolution_m, inv_res = 1.0 / res;
    double reach = 0.0;
    for (uint32_t i = 0; i < n; ++i) {
        double r = hypot(pts[i].x_m, pts[i].y_m);
        if (r > reach) reach = r;
    }
    const int32_t margin = (int32_t)ceil((reach + lin_m) * inv_res) + FIELD_LEVELS + 4;
    const int32_t pcx = rs_lomap_cell_x(&m->frame, pred.x_m), pcy = rs_lomap_cell_y(&m->frame, pred.y_m);
    int32_t x0 = pcx - margin, x1 = pcx + margin, y0 = pcy - margin, y1 = pcy + margin;
    if (x0 < m->frame.min_ix - FIELD_LEVELS) x0 = m->frame.min_ix - FIELD_LEVELS;
    if (y0 < m->frame.min_iy - FIELD_LEVELS) y0 = m->frame.min_iy - FIELD_LEVELS;
    if (x1 > m->frame.max_ix + FIELD_LEVELS) x1 = m->frame.max_ix + FIELD_LEVELS;
    if (y1 > m->frame.max_iy + FIELD_LEVELS) y1 = m->frame.max_iy + FIELD_LEVELS;
    if (x0 < 0) x0 = 0;
    if (y0 < 0) y0 = 0;
    if (x1 >= (int32_t)m->frame.width) x1 = (int32_t)m->frame.width - 1;
    if (y1 >= (int32_t)m->frame.height) y1 = (int32_t)m->frame.height - 1;
    if (x1 - x0 < 8 || y1 - y0 < 8) {
        return;
    }
    const int32_t ww = x1 - x0 + 1, wh = y1 - y0 + 1;
    build_field(f, m, x0, y0, ww, wh);
    const double ox = m->frame.origin_x_m + x0 * res, oy = m->frame.origin_y_m + y0 * res;
    const search_level_t coarse = {f->coarse, ww / 2, wh / 2, ox, oy, 2.0 * res};
    const search_level_t fine = {f->field, ww, wh, ox, oy, res};
    const double astep = 2.0 * SEARCH_ANGLE_STEP_RAD;
    const int32_t na = (int32_t)ceil(ang_rad / astep);
    const int32_t lc = (int32_t)ceil(lin_m / (2.0 * res));
    rs_pose2_t c[2];
    double craw[2];
    search(f, &coarse, pred, lc, na, astep, pr, k, pts, n, c, craw);
    for (uint32_t j = 0; j < k; ++j) {
        search(f, &fine, c[j], 2, 2, 0.5 * astep, &pr[j], 1, pts, n, &match[j], &raw[j]);
    }
}

/* The k-th pose of the proposal's 3 x 3 x 3 grid, as (x, y, yaw) offsets: x fastest, yaw slowest. */
#define PROPOSAL_POSES 27u
static void proposal_offset(uint32_t k, double o[3])
{
    o[0] = ((int32_t)(k % 3u) - 1) * PROPOSAL_LINEAR_M;
    o[1] = ((int32_t)(k / 3u % 3u) - 1) * PROPOSAL_LINEAR_M;
    o[2] = ((int32_t)(k / 9u) - 1) * PROPOSAL_ANGULAR_RAD;
}

/* Grisetti et al.'s improved proposal: the scan likelihood around a particle's matched pose times
 * its motion prior, on a 3 x 3 x 3 grid of PROPOSAL_LINEAR_M and PROPOSAL_ANGULAR_RAD steps, is
 * fitted by a Gaussian and the particle is drawn from it. Along a corridor the likelihood is flat
 * and the draw spreads as the motion prior does; across it and in yaw the scan pins it. Where the
 * scan cannot tell, the particles keep the diversity a later loop needs; where it can, they do not
 * blur the map. RETURNS log eta, the grid's total weight: the particle's weight factor. */
static double sample_proposal(rs_rbpf_t *f, particle_t *p, rs_pose2_t mode, rs_pose2_t prior,
                              double sigma_t_m, double sigma_r_rad, const rs_point2f_t *pts,
                              uint32_t n)
{
    double lk[PROPOSAL_POSES];
    double lmax = -INFINITY;
    const double it = 1.0 / sigma_t_m, ir = 1.0 / sigma_r_rad;
    for (uint32_t k = 0; k < PROPOSAL_POSES; ++k) {
        double o[3];
        proposal_offset(k, o);
        rs_pose2_t x = {mode.x_m + o[0], mode.y_m + o[1], rs_wrap_angle(mode.yaw_rad + o[2])};
        const double l = evaluate(f, &p->map, x, pts, n, FIT_LIKELIHOOD);
        const double ex = (x.x_m - prior.x_m) * it, ey = (x.y_m - prior.y_m) * it;
        const double er = rs_wrap_angle(x.yaw_rad - prior.yaw_rad) * ir;
        lk[k] = l - 0.5 * (ex * ex + ey * ey + er * er);
        if (lk[k] > lmax) lmax = lk[k];
    }
    double sw = 0.0, m[3] = {0.0, 0.0, 0.0};
    for (uint32_t k = 0; k < PROPOSAL_POSES; ++k) {
        double o[3];
        proposal_offset(k, o);
        lk[k] = exp(lk[k] - lmax);
        sw += lk[k];
        for (uint32_t c = 0; c < 3u; ++c) m[c] += lk[k] * o[c];
    }
    for (uint32_t c = 0; c < 3u; ++c) m[c] /= sw;
    double cov[3][3] = {{0.0}};
    for (uint32_t k = 0; k < PROPOSAL_POSES; ++k) {
        double o[3];
        proposal_offset(k, o);
        const double d[3] = {o[0] - m[0], o[1] - m[1], o[2] - m[2]};
        for (uint32_t r = 0; r < 3u; ++r) {
            for (uint32_t c = 0; c <= r; ++c) cov[r][c] += lk[k] * d[r] * d[c];
        }
    }
    /* Cholesky of the lower triangle, floored so a pinned axis still gets a draw. */
    const double floor2[3] = {PROPOSAL_FLOOR_M * PROPOSAL_FLOOR_M, PROPOSAL_FLOOR_M * PROPOSAL_FLOOR_M,
                              PROPOSAL_FLOOR_RAD * PROPOSAL_FLOOR_RAD};
    double L[3][3] = {{0.0}};
    for (uint32_t r = 0; r < 3u; ++r) {
        for (uint32_t c = 0; c <= r; ++c) {
            double v = cov[r][c] / sw + (r == c ? floor2[r] : 0.0);
            for (uint32_t q = 0; q < c; ++q) v -= L[r][q] * L[c][q];
            L[r][c] = r == c ? sqrt(v > floor2[r] ? v : floor2[r]) : v / L[c][c];
        }
    }
    const double z[3] = {rs_rng_gaussian(&f->rng), rs_rng_gaussian(&f->rng), rs_rng_gaussian(&f->rng)};
    p->pose.x_m = mode.x_m + m[0] + L[0][0] * z[0];
    p->pose.y_m = mode.y_m + m[1] + L[1][0] * z[0] + L[1][1] * z[1];
    p->pose.yaw_rad = rs_wrap_angle(mode.yaw_rad + m[2] + L[2][0] * z[0] + L[2][1] * z[1] + L[2][2] * z[2]);
    return lmax + log(sw);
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
    rs_tilemap_share(&d->map, &s->map, &f->pool);
    memcpy(d->traj, s->traj, sizeof(rs_pose2_t) * f->num_nodes);
}

static double max_log_weight(const rs_rbpf_t *f)
{
    double lmax = -INFINITY;
    for (uint32_t i = 0; i < f->n; ++i) {
        if (f->p[i].weight > lmax) lmax = f->p[i].weight;
    }
    return lmax;
}

/* Particle i's weight flattened by ogain (gmapping's normalize), unnormalised: relative to the
 * largest log-weight lmax (max_log_weight), so the best particle's is 1. */
static double flat_weight(const rs_rbpf_t *f, uint32_t i, double lmax)
{
    const double gain = 1.0 / (f->rc.ogain * (double)f->n);
    return exp(gain * (f->p[i].weight - lmax));
}

/* Normalises the weights (gmapping's updateTreeWeights/normalize) and returns Neff. */
static double normalise(rs_rbpf_t *f)
{
    const double lmax = max_log_weight(f);
    double sum = 0.0;
    for (uint32_t i = 0; i < f->n; ++i) {
        f->w[i] = flat_weight(f, i, lmax);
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

/* Makes particle i a copy of the best one (as a resampling that drew the best twice would),
 * for want of pool tiles. */
static void collapse(rs_rbpf_t *f, uint32_t i)
{
    copy_particle(f, i, f->best);
    f->collapses++;
}

/* Writes the scan at node idx into every particle's map, the best particle's first. A particle
 * whose insert the pool cannot take becomes a copy of the best. Before the best's insert the
 * weakest particles (lowest run-long log-likelihood) are so replaced until a full map's worth of
 * tiles is free, so the best's insert always completes: a pool of two full maps leaves one free
 * even when every particle shares the best's tiles. */
static void insert_all(rs_rbpf_t *f, uint32_t idx, const rs_point2f_t *pts, uint32_t n)
{
    const uint32_t best = f->best;
    memset(f->count, 0, sizeof(uint32_t) * f->n); /* 1: already a copy of the best */
    f->count[best] = 1u;
    while (f->pool.free_count < f->map_tiles) {
        uint32_t weakest = f->n;
        for (uint32_t i = 0; i < f->n; ++i) {
            if (f->count[i] == 0u && (weakest == f->n || f->p[i].weight_sum < f->p[weakest].weight_sum)) {
                weakest = i;
            }
        }
        RS_ASSERT(weakest < f->n); /* unreachable: the pool holds at least two full maps */
        if (weakest == f->n) break;
        collapse(f, weakest);
        f->count[weakest] = 1u;
    }
    for (uint32_t k = 0; k < f->n; ++k) {
        const uint32_t i = k == 0u ? best : (k <= best ? k - 1u : k);
        particle_t *p = &f->p[i];
        to_world(p->pose, pts, n, f->world);
        uint32_t complete;
        uint32_t out = rs_tilemap_insert(&p->map, &f->pool, &f->update, p->pose.x_m, p->pose.y_m,
                                         f->world, n, f->marks, &complete);
        if (i == best) {
            RS_ASSERT(complete);
            f->points_outside += out;
        }
        p->traj[idx] = p->pose;
        if (!complete) {
            collapse(f, i);
        }
    }
    const uint32_t used = rs_tile_pool_used(&f->pool);
    if (used > f->peak_tiles) f->peak_tiles = used;
}

/* Extends the count of leading nodes all particles share. Histories are only ever copied whole or
 * appended to, so a shared node stays shared and the count only grows: each update checks one
 * node per particle, plus one more per node resampling has just made common. */
static void advance_shared_history(rs_rbpf_t *f)
{
    while (f->shared_nodes < f->num_nodes) {
        const rs_pose2_t a = f->p[0].traj[f->shared_nodes];
        for (uint32_t i = 1; i < f->n; ++i) {
            const rs_pose2_t b = f->p[i].traj[f->shared_nodes];
            if (a.x_m != b.x_m || a.y_m != b.y_m || a.yaw_rad != b.yaw_rad) return;
        }
        f->shared_nodes++;
    }
}

static uint32_t best_particle(const rs_rbpf_t *f)
{
    uint32_t best = 0;
    for (uint32_t i = 1; i < f->n; ++i) {
        if (f->p[i].weight_sum > f->p[best].weight_sum) best = i;
    }
    return best;
}

/* Node k as the particles' weighted mean (flat_weight, as normalise() weighs them; uniform right
 * after a resampling), yaw as the mean direction. The particles' histories sample the posterior over the
 * whole path, so this is its mean. Where the scans cannot tell the histories apart (a bend between
 * two loop closures fits the particle's own map as well as the truth does), the best particle is
 * any one of them, and the mean lies in their midst. */
static rs_pose2_t mean_node(const rs_rbpf_t *f, uint32_t k)
{
    const double lmax = max_log_weight(f);
    double sw = 0.0, x = 0.0, y = 0.0, c = 0.0, s = 0.0;
    for (uint32_t i = 0; i < f->n; ++i) {
        const double w = flat_weight(f, i, lmax);
        const rs_pose2_t p = f->p[i].traj[k];
        sw += w;
        x += w * p.x_m;
        y += w * p.y_m;
        c += w * cos(p.yaw_rad);
        s += w * sin(p.yaw_rad);
    }
    const rs_pose2_t m = {x / sw, y / sw, atan2(s, c)};
    return m;
}

/* Node k as reported (rbpf.trajectory). */
static rs_pose2_t reported_node(const rs_rbpf_t *f, uint32_t k)
{
    return f->rc.trajectory == RS_RBPF_TRAJECTORY_MEAN ? mean_node(f, k) : f->p[f->best].traj[k];
}

rs_status_t rs_rbpf_add(rs_rbpf_t *f, const rs_frontend_input_t *in, rs_scan_result_t *res)
{
    RS_VERIFY(f != NULL && in != NULL && res != NULL, RS_ERR_INVALID_ARG);
    RS_VERIFY(in->num_points > 0u && in->num_points <= f->max_beams && in->points != NULL,
              RS_ERR_BAD_INPUT);
    const uint32_t first = f->num_nodes == 0u;
    RS_VERIFY(first || in->stamp_us >= f->last_stamp_us, RS_ERR_TIME);

    rs_pose2_t step = rs_pose_identity();
    const uint32_t odom_step = !first && in->has_odom && f->last_has_odom;
    if (odom_step) {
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
    const uint32_t n = in->num_points;
    if (first) {
        rs_pose2_t start = in->has_odom ? in->odom : rs_pose_identity();
        f->track = start;
        for (uint32_t i = 0; i < f->n; ++i) {
            f->p[i].pose = start;
            rs_lomap_centre(&f->p[i].map.frame, start.x_m, start.y_m);
        }
    } else {
        /* Every scan: the pre-search on the best particle's map corrects the odometry step and
         * every particle moves by the corrected step. */
        const particle_t *b = &f->p[f->best];
        const rs_pose2_t pred = rs_pose_compose(f->track, step);
        uint32_t ns = 0;
        for (uint32_t k = 0; k < n; ++k) {
            const rs_point2f_t q = in->points[k];
            if (ns == 0u || hypot(q.x_m - f->sparse[ns - 1u].x_m, q.y_m - f->sparse[ns - 1u].y_m) >=
                                SEARCH_SPACING_M) {
                f->sparse[ns++] = q;
            }
        }
        /* Two priors: the odometry's (sigmas growing with the step) and one WEAK_PRIOR_SCALE times
         * wider for its heavy tail. When the wide one fits clearly better and lies apart, alternate
         * particles take it: the weights of the next updates decide. */
        search_prior_t pr[2] = {{pred, SEARCH_LINEAR_M / 3.0, SEARCH_ANGULAR_RAD / 3.0},
                                {pred, SEARCH_LINEAR_M, SEARCH_ANGULAR_RAD}};
        if (odom_step) {
            const double dt = hypot(step.x_m, step.y_m), dr = fabs(step.yaw_rad);
            pr[0].sigma_t_m = SIGMA_T0_M + SIGMA_T_PER_M * dt;
            pr[0].sigma_r_rad = SIGMA_R0_RAD + SIGMA_R_PER_RAD * dr + SIGMA_R_PER_M * dt;
            pr[1].sigma_t_m = fmax(WEAK_PRIOR_SCALE * pr[0].sigma_t_m, WEAK_SIGMA_T0_M + WEAK_SIGMA_T_PER_M * dt);
            pr[1].sigma_r_rad = WEAK_PRIOR_SCALE * pr[0].sigma_r_rad;
        }
        rs_pose2_t match[2];
        double raw[2];
        f->searches++;
        pre_search(f, &b->map, pr, 2u, f->sparse, ns, match, raw);
        uint32_t ok[2];
        for (uint32_t j = 0; j < 2u; ++j) {
            ok[j] = raw[j] >= SEARCH_MIN_SCORE;
            rs_pose2_t climbed = match[j];
            if (!ok[j]) {
                match[j] = pred;
            } else if (!update && hill_climb(f, &b->map, &climbed, in->points, n) > f->rc.minimum_score) {
                match[j] = climbed;
            }
        }
        const rs_pose2_t d = rs_pose_between(match[0], match[1]);
        const uint32_t wide_wins = ok[1] && raw[1] > raw[0] + SWITCH_MIN_GAIN;
        const uint32_t split = wide_wins && (hypot(d.x_m, d.y_m) > SPLIT_LINEAR_M ||
                                             fabs(d.yaw_rad) > SPLIT_ANGULAR_RAD);
        f->corrections += ok[0];
        f->splits += split;
        const rs_pose2_t mstep[2] = {rs_pose_between(f->track, match[0]),
                                     rs_pose_between(f->track, match[1])};
        /* No noise here: the update's proposal draws each particle with the spread of all the
         * travel since the last update, shaped by its own map. */
        for (uint32_t i = 0; i < f->n; ++i) {
            const uint32_t j = split && (i & 1u);
            f->p[i].pose = rs_pose_compose(f->p[i].pose, mstep[j]);
        }
        f->track = wide_wins ? match[1] : match[0];
    }
    if (!update) {
        f->linear_m = linear;
        f->angular_rad = angular;
        /* The tracked pose relative to the best particle's last node, placed on that node as
         * reported, so the scan stays anchored to it. */
        const particle_t *b = &f->p[f->best];
        res->node_index = f->num_nodes - 1u;
        res->pose_in_node = rs_pose_between(b->traj[f->num_nodes - 1u], f->track);
        res->pose = f->rc.trajectory == RS_RBPF_TRAJECTORY_MEAN
                        ? rs_pose_compose(mean_node(f, res->node_index), res->pose_in_node)
                        : f->track;
        res->match_score = f->last_score;
        rs_step_evidence_pose(&f->evidence, in->stamp_us, f->track, in->has_odom, in->odom);
        return 0;
    }
    f->linear_m = 0.0;
    f->angular_rad = 0.0;

    double best_score = 0.0;
    if (!first) {
        /* The proposal's motion prior: the motion model's spread over the travel since the last
         * update, shrunk as for a matched step; without odometry, the pre-search's window. */
        double sigma_t = SEARCH_LINEAR_M / 3.0, sigma_r = SEARCH_ANGULAR_RAD / 3.0;
        if (odom_step) {
            sigma_t = MATCHED_TRANSLATION_NOISE_SCALE * (f->rc.srr * linear + f->rc.str * angular);
            sigma_r = MATCHED_NOISE_SCALE * (f->rc.stt * angular + f->rc.srt * linear);
        }
        if (sigma_t < PROPOSAL_LINEAR_M) sigma_t = PROPOSAL_LINEAR_M;
        if (sigma_r < PROPOSAL_ANGULAR_RAD) sigma_r = PROPOSAL_ANGULAR_RAD;
        for (uint32_t i = 0; i < f->n; ++i) {
            particle_t *p = &f->p[i];
            const rs_pose2_t prior = p->pose;
            rs_pose2_t matched = p->pose;
            double sc = hill_climb(f, &p->map, &matched, in->points, n);
            if (sc > f->rc.minimum_score) {
                p->pose = matched;
            }
            const double l = sample_proposal(f, p, p->pose, prior, sigma_t, sigma_r, in->points, n);
            p->weight += l;
            p->weight_sum += l;
        }
        f->neff = normalise(f);
        f->updates++;
        if (f->neff < f->neff_min) f->neff_min = f->neff;
        if (f->neff < (double)f->neff_collapse * (double)f->n) f->neff_collapses++;
        if (f->neff < f->rc.resample_threshold * (double)f->n) {
            resample(f);
        }
        f->best = best_particle(f);
        f->track = f->p[f->best].pose;
        best_score = evaluate(f, &f->p[f->best].map, f->track, in->points, n, FIT_SCORE);
        rs_step_evidence_score(&f->evidence, (float)(best_score / n));
    }
    rs_step_evidence_pose(&f->evidence, in->stamp_us, f->track, in->has_odom, in->odom);
    const uint32_t idx = f->num_nodes++;
    f->stamps[idx] = in->stamp_us;
    insert_all(f, idx, in->points, n);
    advance_shared_history(f);
    f->last_score = (float)(best_score / n);
    res->inserted = 1;
    res->node_index = idx;
    res->pose = reported_node(f, idx);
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
    if (pose != NULL) *pose = reported_node(f, i);
    return RS_OK;
}

rs_status_t rs_rbpf_map_bounds(const rs_rbpf_t *f, float res_m, uint32_t margin_cells,
                               rs_map_raster_t *raster)
{
    RS_VERIFY(f != NULL && raster != NULL, RS_ERR_INVALID_ARG);
    const particle_t *b = &f->p[f->best];
    double box[4] = {INFINITY, INFINITY, -INFINITY, -INFINITY};
    const rs_grid_view_t v = rs_tilemap_view(&b->map, &f->pool);
    rs_grid_extend_bounds(&v, box);
    for (uint32_t i = 0; i < f->num_nodes; ++i) {
        rs_box_add(box, b->traj[i].x_m, b->traj[i].y_m);
    }
    return rs_lomap_box_to_raster(box, res_m, margin_cells, raster);
}

rs_status_t rs_rbpf_render_map(const rs_rbpf_t *f, rs_map_raster_t *raster)
{
    RS_VERIFY(f != NULL, RS_ERR_INVALID_ARG);
    const rs_grid_view_t v = rs_tilemap_view(&f->p[f->best].map, &f->pool);
    return rs_grid_render(&v, raster);
}

void rs_rbpf_fill_stats(const rs_rbpf_t *f, rs_slam_stats_t *stats)
{
    if (f == NULL || stats == NULL) {
        return;
    }
    stats->nodes = f->num_nodes;
    stats->points_outside_submap = f->points_outside;
    rs_rbpf_pool_counts(f, &stats->map_tiles, &stats->map_tiles_peak, &stats->particles_collapsed);
    stats->shared_history_nodes = f->shared_nodes;
    rs_step_evidence_fill(&f->evidence, stats);
    stats->filter_updates = f->updates;
    stats->neff_collapses = f->neff_collapses;
    stats->neff_min = (float)f->neff_min;
}

double rs_rbpf_neff(const rs_rbpf_t *f) { return f->neff; }

uint32_t rs_rbpf_resamples(const rs_rbpf_t *f) { return f->resamples; }

uint32_t rs_rbpf_best(const rs_rbpf_t *f) { return f->best; }

void rs_rbpf_search_counts(const rs_rbpf_t *f, uint32_t *searches, uint32_t *matched,
                           uint32_t *splits)
{
    if (searches != NULL) *searches = f->searches;
    if (matched != NULL) *matched = f->corrections;
    if (splits != NULL) *splits = f->splits;
}

void rs_rbpf_pool_counts(const rs_rbpf_t *f, uint32_t *capacity, uint32_t *peak_used,
                         uint32_t *collapses)
{
    if (capacity != NULL) *capacity = f->pool.capacity - 1u;
    if (peak_used != NULL) *peak_used = f->peak_tiles;
    if (collapses != NULL) *collapses = f->collapses;
}

rs_status_t rs_rbpf_particle_pose(const rs_rbpf_t *f, uint32_t i, rs_pose2_t *pose)
{
    RS_VERIFY(f != NULL && pose != NULL && i < f->n, RS_ERR_INVALID_ARG);
    *pose = f->p[i].pose;
    return RS_OK;
}

rs_status_t rs_rbpf_particle_node(const rs_rbpf_t *f, uint32_t i, uint32_t k, rs_pose2_t *pose)
{
    RS_VERIFY(f != NULL && pose != NULL && i < f->n && k < f->num_nodes, RS_ERR_INVALID_ARG);
    *pose = f->p[i].traj[k];
    return RS_OK;
}

/*
 * The graph front-end: local SLAM on two active submaps, loop closure by branch-and-bound against
 * chains of earlier scans rendered at their optimised poses, and a pose graph of trajectory nodes
 * optimised every optimize_every_n_nodes.
 *
 * Why scan chains and not finished submaps as loop-closure targets: with sparse scans (a metre and
 * tens of degrees apart, as in the public logs) a submap spans tens of metres of travel, and the
 * drift inside it is baked into its grid. A chain of a few scans re-rendered with the current
 * optimised poses carries no such distortion, and costs one small grid per search.
 *
 * Frames: "local" is the frame local SLAM tracks in (never corrected); "global" is the optimised
 * frame. The active submaps' grids are axis-aligned in the local frame.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal/fast_match.h"
#include "internal/field_match.h"
#include "internal/frontend.h"
#include "internal/grid.h"
#include "internal/math2d.h"
#include "internal/raster.h"
#include "internal/scan_match.h"
#include "rangeslam/rs_pgsolve.h"

typedef struct submap {
    rs_pose2_t local_pose;
    uint32_t num_inserted;
} submap_t;

typedef struct node {
    uint64_t stamp_us;
    rs_pose2_t local_pose;
    rs_pose2_t global_pose;
    rs_pose2_t odom;
    uint32_t has_odom;
    uint32_t first_point;
    uint32_t num_points;
    uint32_t searched; /* tried for loop closure on the way */
    uint32_t seq;      /* insertion order: indices shift when nodes are retired, this never does */
    double travel_m;   /* path length up to this node */
} node_t;

/* One accepted loop closure: its edge, what the match said, and its state after optimisation. */
typedef struct loop_rec {
    uint32_t edge;
    float score;
    float chi2;        /* in the edge's own information, at the latest poses */
    float residual_m;
    float residual_rad;
    uint32_t active;   /* 0: switched off by the residual check */
    double info_t;     /* the information it was added with */
    double info_r;
} loop_rec_t;

#define RS_CONSENSUS_SLOTS 16u
#define RS_CONSENSUS_NODES 40u    /* partners' nodes at most this many nodes apart */
#define RS_CONSENSUS_TRANSLATION_M 0.15
#define RS_CONSENSUS_ROTATION_RAD 0.03

/* A closure the gate refused, kept a while for the consensus check. */
typedef struct pending {
    uint32_t ni;
    uint32_t ci;
    float score;
    rs_pose2_t z;          /* the measurement, ni in ci's frame */
    rs_pose2_t correction; /* matched pose of ni composed with the inverse of its pose then */
} pending_t;

struct rs_graph {
    rs_config_t cfg;
    rs_prob_tables_t tables;
    rs_grid_t active[2];
    int32_t active_id[2]; /* submap id in each slot, -1 when free; slot order is not age order */
    uint32_t *touched;
    uint32_t touched_cap;

    submap_t slots[2];
    uint32_t num_submaps;

    node_t *nodes;
    uint32_t num_nodes;
    rs_point2f_t *points;
    uint32_t points_cap;
    uint32_t points_used;

    rs_pg_edge_t *edges;
    uint8_t *edge_kind;      /* edge_kind_t of each edge */
    uint32_t *edge_remap;    /* scratch of node retirement */
    uint32_t num_edges;
    rs_pose2_t *solve_poses;
    rs_pgsolve_t *solver;
    rs_grid8_t target;       /* scratch: the rendered loop-closure target */
    uint8_t *target_pyramid;
    uint32_t pulses;         /* fixed-ratio sampler of loop-closure attempts */
    uint32_t samples;

    rs_point2f_t *world_points;
    rs_point2f_t *lc_points;
    int32_t *cells;
    rs_range_filter_t voxel;
    rs_bnb_scratch_t bnb;

    /* Local search against a likelihood field of the last recent_scans nodes (when > 0). */
    rs_grid8_t field;
    uint8_t *field_stack;
    uint32_t field_levels;
    uint8_t *kernel;          /* (2 * kernel_radius + 1)^2 Gaussian weights, 255 at the centre */
    int32_t kernel_radius;
    rs_bnb_scratch_t field_bnb;

    uint32_t have_last;
    uint64_t last_stamp_us;
    rs_pose2_t last_local;     /* pose of the most recent scan */
    rs_pose2_t prev_local;     /* of the scan before, for extrapolation without odometry */
    uint64_t prev_stamp_us;
    rs_pose2_t last_odom;
    uint32_t last_has_odom;
    rs_pose2_t global_from_local;
    uint32_t nodes_since_optimization;
    uint32_t finished_trajectory;

    uint64_t points_outside;
    uint32_t loop_closures;
    uint32_t loop_searches;
    uint32_t optimizations;
    uint32_t loop_skipped_capacity;
    uint32_t loop_rejected_gate;
    loop_rec_t *loops;           /* capacity.max_constraints */
    /* Graph distance for the gate: adjacency lists of the edges (entry 2e + end) and Dijkstra's
     * scratch, all max_nodes long except adj_next. */
    uint32_t *adj_head;
    uint32_t *adj_next;
    double *gd_dist;
    uint32_t *gd_heap;
    uint32_t *gd_pos;
    uint32_t *gd_seen;
    uint32_t num_loops;
    pending_t pending[RS_CONSENSUS_SLOTS];
    uint32_t num_pending;
    uint32_t loop_consensus;     /* refused by the gate, then accepted by consensus */
    uint32_t odom_steps;         /* health evidence: node steps with odometry on both ends */
    uint32_t odom_disagree;      /* ... whose matching disagrees beyond health.odom_chi2 */
    uint32_t low_score_nodes;    /* nodes whose local match scored below health.low_score */
    uint32_t scored_nodes;
    double travel_m;             /* path length so far */
    double travel_at_last_loop_m;
    uint32_t num_inserted;       /* nodes ever inserted: the next node's seq */
    uint32_t nodes_retired;
    uint32_t loops_dropped;      /* closures of retired nodes not carried on (RS_PRUNE_MAX_CLOSURES) */
};

typedef enum edge_kind { EDGE_LOCAL = 0, EDGE_ODOM = 1, EDGE_LOOP = 2 } edge_kind_t;

/* A node carries at most this many loop closures composed onto it from retired nodes: the newest
 * few say where the present pass sits in the map; older ones, composed over many steps, add little. */
#define RS_PRUNE_MAX_CLOSURES 6u


static rs_pgsolve_config_t solver_config(const rs_config_t *cfg)
{
    rs_pgsolve_config_t sc;
    memset(&sc, 0, sizeof sc);
    sc.max_poses = cfg->max_nodes;
    sc.max_edges = cfg->max_constraints;
    sc.max_iterations = cfg->optimization.max_num_iterations;
    sc.huber_scale = cfg->optimization.huber_scale;
    sc.function_tolerance = 1e-9;
    return sc;
}

/* The likelihood field, its max stack (deep enough that a few root boxes cover the linear window)
 * and the Gaussian stamp; nothing when the local search always reads the submap. */
static rs_status_t carve_field(rs_graph_t *g, const rs_config_t *cfg, rs_arena_t *a)
{
    const rs_local_matcher_config_t *lm = &cfg->local;
    if (lm->recent_scans == 0 && lm->sparse_recent_scans == 0) return RS_OK;
    const float res = cfg->submaps.resolution_m;
    /* No wider than the submap: the field holds the last few scans around one pose. */
    const uint32_t side = lm->field_cells_side < cfg->submaps.max_cells_side ? lm->field_cells_side : cfg->submaps.max_cells_side;
    const uint32_t levels = rs_bnb_top_level(lm->linear_search_window_m, res, RS_GRID8_MAX_LEVELS);
    g->field_levels = levels;
    g->field.width = g->field.height = side;
    g->field.resolution_m = res;
    g->field.cells = RS_ARENA_NEW(a, uint8_t, (size_t)side * side);
    g->field_stack = RS_ARENA_NEW(a, uint8_t, rs_field_stack_bytes(side, side, levels));
    int32_t r = (int32_t)ceil(3.0 * lm->field_sigma_m / res);
    if (r > 31) r = 31;
    g->kernel_radius = r;
    const uint32_t kw = (uint32_t)(2 * r + 1);
    g->kernel = RS_ARENA_NEW(a, uint8_t, (size_t)kw * kw);
    RS_VERIFY(g->field.cells != NULL && g->field_stack != NULL && g->kernel != NULL, RS_ERR_NO_MEMORY);
    if (a->base != NULL) {
        const double inv2s2 = (double)res * res / (2.0 * (double)lm->field_sigma_m * lm->field_sigma_m);
        for (int32_t dy = -r; dy <= r; ++dy) {
            for (int32_t dx = -r; dx <= r; ++dx) {
                double v = 255.0 * exp(-(double)(dx * dx + dy * dy) * inv2s2);
                g->kernel[(size_t)(dy + r) * kw + (size_t)(dx + r)] = (uint8_t)(v + 0.5);
            }
        }
    }
    return rs_bnb_scratch_init(&g->field_bnb, cfg->max_beams, levels, lm->linear_search_window_m, res, a);
}

/* One code path for measuring and for carving: see rs_arena_measure. */
static rs_status_t carve(rs_graph_t *g, const rs_config_t *cfg, rs_arena_t *a)
{
    const uint32_t side = cfg->submaps.max_cells_side;
    rs_status_t st;
    g->cfg = *cfg;
    if ((st = rs_prob_tables_init(&g->tables, cfg->submaps.hit_probability, cfg->submaps.miss_probability, a)) != RS_OK)
        return st;
    /* The local search reads 2x2-cell block maxima: one pyramid level. */
    const uint32_t levels = 1;
    for (int i = 0; i < 2; ++i) {
        if ((st = rs_grid_init(&g->active[i], side, side, cfg->submaps.resolution_m, a)) != RS_OK) return st;
        if ((st = rs_grid_init_pyramid(&g->active[i], levels, a)) != RS_OK) return st;
        g->active_id[i] = -1;
    }
    /* Each cell changes once per scan, so a scan touches at most max_beams rays of
     * max_range / resolution cells; past the cap, updates are skipped and counted. */
    double per_ray = ceil((double)cfg->filter.max_range_m / cfg->submaps.resolution_m) + 2.0;
    double cap = (double)cfg->max_beams * per_ray;
    if (cap > (double)side * side) cap = (double)side * side; /* and at most every cell once */
    g->touched_cap = cap > 262144.0 ? 262144u : (uint32_t)cap;
    g->touched = RS_ARENA_NEW(a, uint32_t, g->touched_cap);
    g->nodes = RS_ARENA_NEW(a, node_t, cfg->max_nodes);
    g->points_cap = cfg->max_stored_points;
    g->points = RS_ARENA_NEW(a, rs_point2f_t, g->points_cap);
    g->edges = RS_ARENA_NEW(a, rs_pg_edge_t, cfg->max_constraints);
    g->edge_kind = RS_ARENA_NEW(a, uint8_t, cfg->max_constraints);
    g->edge_remap = RS_ARENA_NEW(a, uint32_t, cfg->max_constraints);
    if (g->edge_kind == NULL || g->edge_remap == NULL) return RS_ERR_NO_MEMORY;
    g->solve_poses = RS_ARENA_NEW(a, rs_pose2_t, cfg->max_nodes);
    const uint32_t ts = cfg->constraint_builder.grid_size_cells;
    const uint32_t lc_levels = cfg->constraint_builder.branch_and_bound_depth - 1u;
    g->target.cells = RS_ARENA_NEW(a, uint8_t, (size_t)ts * ts);
    g->target_pyramid = RS_ARENA_NEW(a, uint8_t, rs_grid8_pyramid_bytes(ts, ts, lc_levels));
    g->target.width = g->target.height = ts;
    g->target.resolution_m = cfg->submaps.resolution_m;
    g->world_points = RS_ARENA_NEW(a, rs_point2f_t, cfg->max_beams);
    g->lc_points = RS_ARENA_NEW(a, rs_point2f_t, cfg->max_beams);
    g->cells = RS_ARENA_NEW(a, int32_t, 2u * cfg->max_beams);
    g->loops = RS_ARENA_NEW(a, loop_rec_t, cfg->max_constraints);
    g->adj_head = RS_ARENA_NEW(a, uint32_t, cfg->max_nodes);
    g->adj_next = RS_ARENA_NEW(a, uint32_t, 2u * (size_t)cfg->max_constraints);
    g->gd_dist = RS_ARENA_NEW(a, double, cfg->max_nodes);
    g->gd_heap = RS_ARENA_NEW(a, uint32_t, cfg->max_nodes);
    g->gd_pos = RS_ARENA_NEW(a, uint32_t, cfg->max_nodes);
    g->gd_seen = RS_ARENA_NEW(a, uint32_t, cfg->max_nodes);
    if (g->adj_head == NULL || g->adj_next == NULL || g->gd_dist == NULL || g->gd_heap == NULL ||
        g->gd_pos == NULL || g->gd_seen == NULL)
        return RS_ERR_NO_MEMORY;
    if (a->base != NULL) {
        for (uint32_t i = 0; i < cfg->max_nodes; ++i) {
            g->adj_head[i] = UINT32_MAX;
            g->gd_pos[i] = UINT32_MAX;
        }
    }
    if (g->loops == NULL || g->touched == NULL || g->nodes == NULL || g->points == NULL || g->edges == NULL ||
        g->solve_poses == NULL || g->target.cells == NULL ||
        g->target_pyramid == NULL || g->world_points == NULL || g->lc_points == NULL || g->cells == NULL)
        return RS_ERR_NO_MEMORY;
    if ((st = rs_range_filter_init(&g->voxel, &cfg->filter, cfg->max_beams, a)) != RS_OK) return st;
    const rs_constraint_builder_config_t *cb = &cfg->constraint_builder;
    if ((st = rs_bnb_scratch_init(&g->bnb, cfg->max_beams, cb->branch_and_bound_depth - 1u, cb->linear_search_window_m,
                                  cfg->submaps.resolution_m, a)) != RS_OK)
        return st;
    if ((st = carve_field(g, cfg, a)) != RS_OK) return st;
    rs_pgsolve_config_t sc = solver_config(cfg);
    size_t solver_bytes = rs_pgsolve_mem_required(&sc);
    RS_VERIFY(solver_bytes > 0, RS_ERR_BAD_CONFIG);
    void *solver_mem = rs_arena_alloc(a, solver_bytes);
    RS_VERIFY(solver_mem != NULL, RS_ERR_NO_MEMORY);
    if (a->base != NULL) {
        if ((st = rs_pgsolve_init(&g->solver, &sc, solver_mem, solver_bytes)) != RS_OK) return st;
    }
    g->global_from_local = rs_pose_identity();
    return RS_OK;
}

size_t rs_graph_mem_required(const rs_config_t *cfg)
{
    rs_arena_t a;
    rs_graph_t scratch;
    rs_arena_measure(&a);
    if (rs_arena_alloc(&a, sizeof(rs_graph_t)) == NULL) return 0;
    memset(&scratch, 0, sizeof scratch);
    if (carve(&scratch, cfg, &a) != RS_OK) return 0;
    return a.used + RS_ARENA_ALIGN;
}

rs_status_t rs_graph_init(rs_graph_t **out, const rs_config_t *cfg, rs_arena_t *arena)
{
    rs_graph_t *g = RS_ARENA_NEW(arena, rs_graph_t, 1);
    RS_VERIFY(g != NULL, RS_ERR_NO_MEMORY);
    rs_status_t st = carve(g, cfg, arena);
    if (st != RS_OK) return st;
    *out = g;
    return RS_OK;
}

/* ---------------------------------------------------------------------------------------------
 * Submaps */

static int32_t older_slot(const rs_graph_t *g)
{
    if (g->active_id[0] < 0) return g->active_id[1] < 0 ? -1 : 1;
    if (g->active_id[1] < 0) return 0;
    return g->active_id[0] < g->active_id[1] ? 0 : 1;
}

static int32_t newer_slot(const rs_graph_t *g)
{
    int32_t o = older_slot(g);
    if (o < 0) return -1;
    int32_t other = 1 - o;
    return g->active_id[other] >= 0 ? other : o;
}

static uint32_t active_count(const rs_graph_t *g)
{
    return (g->active_id[0] >= 0) + (g->active_id[1] >= 0);
}

static void start_submap(rs_graph_t *g, int32_t slot, rs_pose2_t local_pose)
{
    submap_t *sm = &g->slots[slot];
    sm->local_pose.x_m = local_pose.x_m;
    sm->local_pose.y_m = local_pose.y_m;
    sm->local_pose.yaw_rad = 0.0;
    sm->num_inserted = 0;
    rs_grid_reset(&g->active[slot], local_pose.x_m, local_pose.y_m);
    g->active_id[slot] = (int32_t)g->num_submaps++;
}

/* ---------------------------------------------------------------------------------------------
 * Constraints */

/* Diagonal information: t on x and y, r on yaw, as every edge here. */
static void set_info(rs_pg_edge_t *e, double t, double r)
{
    memset(e->info, 0, sizeof e->info);
    e->info[0] = t;
    e->info[3] = t;
    e->info[5] = r;
}

/* Puts edge k at the head of both its nodes' adjacency lists (entry 2k + end). */
static void link_edge(rs_graph_t *g, uint32_t k)
{
    const rs_pg_edge_t *e = &g->edges[k];
    g->adj_next[2u * k] = g->adj_head[e->from];
    g->adj_head[e->from] = 2u * k;
    g->adj_next[2u * k + 1u] = g->adj_head[e->to];
    g->adj_head[e->to] = 2u * k + 1u;
}

static void add_edge(rs_graph_t *g, uint32_t from, uint32_t to, rs_pose2_t z, double wt, double wr,
                     edge_kind_t kind)
{
    const uint32_t robust = kind == EDGE_LOOP;
    RS_ASSERT(g->num_edges < g->cfg.max_constraints);
    rs_pg_edge_t *e = &g->edges[g->num_edges];
    e->from = from;
    e->to = to;
    e->dx_m = z.x_m;
    e->dy_m = z.y_m;
    e->dyaw_rad = z.yaw_rad;
    set_info(e, wt, wr);
    e->robust = robust;
    g->edge_kind[g->num_edges] = (uint8_t)kind;
    link_edge(g, g->num_edges);
    g->num_edges++;
}

/* Cartographer's fixed-ratio sampler: take a sample whenever samples/pulses falls below ratio. */
static int sampler_pulse(rs_graph_t *g, float ratio)
{
    g->pulses++;
    if ((double)g->samples / (double)g->pulses < (double)ratio) {
        g->samples++;
        return 1;
    }
    return 0;
}

/* The earlier node nearest to `ni` (inserted at least min_index_gap nodes before it, and not
 * within `exclude` insertions of node `avoid`), within max_constraint_distance; -1 when none.
 * Gaps count insertions (seq), so they mean the same travel whether nodes were retired or not. */
static int32_t nearest_earlier(const rs_graph_t *g, uint32_t ni, int32_t avoid, uint32_t exclude, double pass_gap_m)
{
    const rs_constraint_builder_config_t *cb = &g->cfg.constraint_builder;
    const node_t *nd = &g->nodes[ni];
    if (nd->seq < cb->min_index_gap) return -1;
    /* Like the search windows, the candidate radius grows with the travel since the last loop
     * closure, up to max_constraint_distance. */
    double radius = 3.0 + 0.1 * (g->travel_m - g->travel_at_last_loop_m);
    if (radius > cb->max_constraint_distance_m) radius = cb->max_constraint_distance_m;
    double best = radius * radius;
    int32_t found = -1;
    for (uint32_t i = 0; i < ni && g->nodes[i].seq + cb->min_index_gap <= nd->seq; ++i) {
        if (avoid >= 0 && (uint32_t)abs((int32_t)g->nodes[i].seq - (int32_t)g->nodes[avoid].seq) <= exclude) continue;
        if (avoid >= 0 && pass_gap_m > 0.0 &&
            (fabs(g->nodes[i].travel_m - g->nodes[avoid].travel_m) < pass_gap_m || nd->travel_m - g->nodes[i].travel_m < pass_gap_m))
            continue;
        double dx = g->nodes[i].global_pose.x_m - nd->global_pose.x_m;
        double dy = g->nodes[i].global_pose.y_m - nd->global_pose.y_m;
        double d = dx * dx + dy * dy;
        if (d < best) {
            best = d;
            found = (int32_t)i;
        }
    }
    return found;
}

/* Clears `grid` and centres it on `centre`. */
static void clear_centred(rs_grid8_t *grid, rs_pose2_t centre)
{
    grid->origin_x_m = centre.x_m - 0.5 * grid->width * (double)grid->resolution_m;
    grid->origin_y_m = centre.y_m - 0.5 * grid->height * (double)grid->resolution_m;
    memset(grid->cells, 0, (size_t)grid->width * grid->height);
}

/* Max-stamps the (2r + 1)^2 `kernel` around every point of node nd placed at `pose`. */
static void stamp_node(const rs_graph_t *g, const node_t *nd, rs_pose2_t pose, rs_grid8_t *grid,
                       const uint8_t *kernel, int32_t r)
{
    const int32_t w = (int32_t)grid->width, h = (int32_t)grid->height, kw = 2 * r + 1;
    const double inv = 1.0 / grid->resolution_m;
    const double c = cos(pose.yaw_rad), s = sin(pose.yaw_rad);
    for (uint32_t i = 0; i < nd->num_points; ++i) {
        const rs_point2f_t *p = &g->points[nd->first_point + i];
        double wx = pose.x_m + c * p->x_m - s * p->y_m;
        double wy = pose.y_m + s * p->x_m + c * p->y_m;
        int32_t ix = (int32_t)floor((wx - grid->origin_x_m) * inv), iy = (int32_t)floor((wy - grid->origin_y_m) * inv);
        if (ix < -r || iy < -r || ix >= w + r || iy >= h + r) continue;
        for (int32_t dy = -r; dy <= r; ++dy) {
            int32_t y = iy + dy;
            if (y < 0 || y >= h) continue;
            const uint8_t *krow = &kernel[(size_t)(dy + r) * (size_t)kw + (size_t)r];
            uint8_t *row = &grid->cells[(size_t)y * (size_t)w];
            int32_t x0 = ix - r < 0 ? -ix : -r, x1 = ix + r >= w ? w - 1 - ix : r;
            for (int32_t dx = x0; dx <= x1; ++dx) {
                if (row[ix + dx] < krow[dx]) row[ix + dx] = krow[dx];
            }
        }
    }
}

/* Renders nodes [first, last] at their global poses into the target grid centred on `centre`:
 * hits at 255 and a one-cell halo at 128, so the search tolerates what the chain disagrees on. */
static void render_target(rs_graph_t *g, uint32_t first, uint32_t last, rs_pose2_t centre)
{
    static const uint8_t halo[9] = {128, 128, 128, 128, 255, 128, 128, 128, 128};
    clear_centred(&g->target, centre);
    for (uint32_t k = first; k <= last; ++k) stamp_node(g, &g->nodes[k], g->nodes[k].global_pose, &g->target, halo, 1);
    rs_grid8_build_pyramid(&g->target, g->cfg.constraint_builder.branch_and_bound_depth - 1u, g->target_pyramid);
}

static uint32_t lc_point_set(rs_graph_t *g, const node_t *nd)
{
    uint32_t n = nd->num_points;
    memcpy(g->lc_points, &g->points[nd->first_point], sizeof(rs_point2f_t) * n);
    return rs_voxel_filter(&g->voxel, g->lc_points, n, g->cfg.constraint_builder.voxel_filter_size_m);
}

static void heap_swap(rs_graph_t *g, uint32_t a, uint32_t b)
{
    uint32_t na = g->gd_heap[a], nb = g->gd_heap[b];
    g->gd_heap[a] = nb;
    g->gd_heap[b] = na;
    g->gd_pos[nb] = a;
    g->gd_pos[na] = b;
}

static void heap_up(rs_graph_t *g, uint32_t i)
{
    while (i > 0 && g->gd_dist[g->gd_heap[(i - 1) / 2]] > g->gd_dist[g->gd_heap[i]]) {
        heap_swap(g, i, (i - 1) / 2);
        i = (i - 1) / 2;
    }
}

static void heap_down(rs_graph_t *g, uint32_t i, uint32_t n)
{
    for (;;) {
        uint32_t l = 2 * i + 1, r = l + 1, m = i;
        if (l < n && g->gd_dist[g->gd_heap[l]] < g->gd_dist[g->gd_heap[m]]) m = l;
        if (r < n && g->gd_dist[g->gd_heap[r]] < g->gd_dist[g->gd_heap[m]]) m = r;
        if (m == i) return;
        heap_swap(g, i, m);
        i = m;
    }
}

/* Travel along the graph from node a to node b: consecutive edges count the path length between
 * their nodes, loop closures that are on count nothing. This is what the prediction of b from a
 * has drifted over. Dijkstra, stopped at b or at `cap` (the trajectory's own path length).
 * O(E log N) worst case; scratch reset over the nodes it reached. */
static double graph_distance(rs_graph_t *g, uint32_t a, uint32_t b, double cap)
{
    uint32_t nseen = 0, nheap = 0;
    double result = cap;
    g->gd_dist[a] = 0.0;
    g->gd_heap[nheap] = a;
    g->gd_pos[a] = nheap++;
    g->gd_seen[nseen++] = a;
    while (nheap > 0) {
        uint32_t u = g->gd_heap[0];
        double du = g->gd_dist[u];
        heap_swap(g, 0, nheap - 1);
        g->gd_pos[u] = UINT32_MAX - 1u; /* settled */
        if (--nheap > 0) heap_down(g, 0, nheap);
        if (du >= cap) break;
        if (u == b) {
            result = du;
            break;
        }
        for (uint32_t ent = g->adj_head[u]; ent != UINT32_MAX; ent = g->adj_next[ent]) {
            const rs_pg_edge_t *e = &g->edges[ent >> 1];
            uint32_t v = (ent & 1u) ? e->from : e->to;
            double w;
            if (e->robust) {
                if (e->info[0] == 0.0) continue; /* switched off */
                w = 0.0;
            } else {
                w = fabs(g->nodes[v].travel_m - g->nodes[u].travel_m);
            }
            double dv = du + w;
            uint32_t pv = g->gd_pos[v];
            if (pv == UINT32_MAX - 1u) continue;
            if (pv == UINT32_MAX) {
                g->gd_dist[v] = dv;
                g->gd_heap[nheap] = v;
                g->gd_pos[v] = nheap;
                heap_up(g, nheap++);
                g->gd_seen[nseen++] = v;
            } else if (dv < g->gd_dist[v]) {
                g->gd_dist[v] = dv;
                heap_up(g, pv);
            }
        }
    }
    for (uint32_t i = 0; i < nseen; ++i) g->gd_pos[g->gd_seen[i]] = UINT32_MAX;
    return result;
}

/* chi^2 of the matched pose of node ni against where the graph puts it now, the prediction's
 * sigma grown over d metres of graph distance between the candidate and ni. */
static double gate_chi2(const rs_graph_t *g, uint32_t ni, double d, rs_pose2_t matched)
{
    const rs_constraint_builder_config_t *cb = &g->cfg.constraint_builder;
    const node_t *nd = &g->nodes[ni];
    double st = cb->gate_translation_sigma_m + cb->gate_translation_drift * d;
    double sr = cb->gate_rotation_sigma_rad + cb->gate_rotation_drift_rad * d;
    double dx = matched.x_m - nd->global_pose.x_m, dy = matched.y_m - nd->global_pose.y_m;
    double dr = rs_wrap_angle(matched.yaw_rad - nd->global_pose.yaw_rad);
    return (dx * dx + dy * dy) / (st * st) + dr * dr / (sr * sr);
}

static uint32_t accept_closure(rs_graph_t *g, uint32_t ni, uint32_t ci, rs_pose2_t z, float score);

/* Consensus over what the gate refused (as PCM / incremental consensus): when a refused closure
 * and at least two others refused from nearby nodes imply the same correction of the trajectory
 * (the rigid transform taking the current poses to the matched ones), and they tie in places at
 * least other_pass_travel apart, the graph's prediction is what is wrong (a local failure the drift
 * model does not cover, e.g. a heading jump beyond the local window): all of them are accepted.
 * An alias at one place is not confirmed by another place. The corrections are taken at refusal
 * time; an optimisation in between moves them little over RS_CONSENSUS_NODES nodes. */
static uint32_t consensus(rs_graph_t *g, uint32_t ni, uint32_t ci, rs_pose2_t matched, float score)
{
    const rs_constraint_builder_config_t *cb = &g->cfg.constraint_builder;
    pending_t cand;
    cand.ni = ni;
    cand.ci = ci;
    cand.score = score;
    cand.z = rs_pose_between(g->nodes[ci].global_pose, matched);
    cand.correction = rs_pose_compose(matched, rs_pose_inverse(g->nodes[ni].global_pose));
    uint32_t partner[RS_CONSENSUS_SLOTS], np = 0;
    double lo = g->nodes[ci].travel_m, hi = lo;
    for (uint32_t k = 0; k < g->num_pending; ++k) {
        const pending_t *p = &g->pending[k];
        if (p->ni == ni || g->nodes[p->ni].seq + RS_CONSENSUS_NODES < g->nodes[ni].seq) continue;
        rs_pose2_t d = rs_pose_between(p->correction, cand.correction);
        if (hypot(d.x_m, d.y_m) > RS_CONSENSUS_TRANSLATION_M || fabs(d.yaw_rad) > RS_CONSENSUS_ROTATION_RAD) continue;
        partner[np++] = k;
        double t = g->nodes[p->ci].travel_m;
        if (t < lo) lo = t;
        if (t > hi) hi = t;
    }
    if (np >= 2 && hi - lo >= (double)cb->other_pass_travel_m && cb->other_pass_travel_m > 0.0f &&
        g->num_edges + np + 3u <= g->cfg.max_constraints) {
        uint32_t added = accept_closure(g, ni, ci, cand.z, score);
        for (uint32_t j = 0; j < np; ++j) {
            const pending_t *p = &g->pending[partner[j]];
            added += accept_closure(g, p->ni, p->ci, p->z, p->score);
        }
        g->loop_consensus += added;
        /* Drop the accepted ones (partner[] ascending). */
        uint32_t w = 0, j = 0;
        for (uint32_t k = 0; k < g->num_pending; ++k) {
            if (j < np && partner[j] == k) { ++j; continue; }
            g->pending[w++] = g->pending[k];
        }
        g->num_pending = w;
        return added;
    }
    /* Keep it, the oldest making room. */
    if (g->num_pending == RS_CONSENSUS_SLOTS) {
        memmove(&g->pending[0], &g->pending[1], sizeof(pending_t) * (RS_CONSENSUS_SLOTS - 1u));
        g->num_pending--;
    }
    g->pending[g->num_pending++] = cand;
    return 0;
}

/* Adds the closure ci -> ni with measurement z (ni in ci's frame), and logs it. */
static uint32_t accept_closure(rs_graph_t *g, uint32_t ni, uint32_t ci, rs_pose2_t z, float score)
{
    const rs_constraint_builder_config_t *cb = &g->cfg.constraint_builder;
    loop_rec_t *lr = &g->loops[g->num_loops++];
    memset(lr, 0, sizeof *lr);
    lr->edge = g->num_edges;
    lr->score = score;
    lr->active = 1;
    lr->info_t = cb->loop_closure_translation_weight;
    lr->info_r = cb->loop_closure_rotation_weight;
    add_edge(g, ci, ni, z, cb->loop_closure_translation_weight, cb->loop_closure_rotation_weight, EDGE_LOOP);
    g->loop_closures++;
    g->travel_at_last_loop_m = g->travel_m;
    return 1;
}

/* Matches node ni against the chain around earlier node ci; adds a loop constraint ci -> ni. */
static uint32_t try_loop_closure(rs_graph_t *g, uint32_t ni, uint32_t ci)
{
    const rs_constraint_builder_config_t *cb = &g->cfg.constraint_builder;
    if (g->num_edges >= g->cfg.max_constraints) {
        g->loop_skipped_capacity++;
        return 0;
    }
    /* The chain: the nodes inserted within chain_half_length of ci, and min_index_gap before ni. */
    const uint32_t half = cb->chain_half_length, cseq = g->nodes[ci].seq, nseq = g->nodes[ni].seq;
    uint32_t first = ci, last = ci;
    while (first > 0 && g->nodes[first - 1u].seq + half >= cseq) first--;
    while (last + 1u < ni && g->nodes[last + 1u].seq <= cseq + half && g->nodes[last + 1u].seq + cb->min_index_gap <= nseq)
        last++;
    const node_t *cn = &g->nodes[ci];
    render_target(g, first, last, cn->global_pose);
    uint32_t n = lc_point_set(g, &g->nodes[ni]);
    if (n < 3) return 0;
    /* The pose error to search over grows with the graph distance between the two (the travel the
     * prediction has drifted over): with the gate on, the windows are the gate's region; else they
     * start small (cheap) and widen with the travel since the last closure. Both up to the
     * configured maxima. */
    double path = g->nodes[ni].travel_m - cn->travel_m;
    double drift = graph_distance(g, ci, ni, path > 0.0 ? path : 0.0);
    float lin, ang;
    if (cb->gate_chi2 > 0.0f) {
        double k = sqrt((double)cb->gate_chi2);
        lin = (float)(k * (cb->gate_translation_sigma_m + cb->gate_translation_drift * drift));
        ang = (float)(k * (cb->gate_rotation_sigma_rad + cb->gate_rotation_drift_rad * drift));
    } else {
        double since = g->travel_m - g->travel_at_last_loop_m;
        lin = (float)(1.0 + 0.05 * since);
        ang = (float)(0.1 + 0.005 * since);
    }
    if (lin > cb->linear_search_window_m) lin = cb->linear_search_window_m;
    if (ang > cb->angular_search_window_rad) ang = cb->angular_search_window_rad;
    g->loop_searches++;
    rs_pose2_t prior = g->nodes[ni].global_pose;
    rs_bnb_result_t r = rs_bnb_match(&g->target, g->lc_points, n, prior, lin, ang, cb->min_score, &g->bnb);
    if (!r.found) return 0;
    rs_refine_options_t ro = {20.0f, 10.0f, 1.0f, 10};
    float score = 0.0f;
    rs_pose2_t refined = rs_refine_pose(rs_sample_grid8, &g->target, g->lc_points, n, r.pose, r.pose, &ro, &score);
    const double gc = gate_chi2(g, ni, drift, refined);
    const int refused = cb->gate_chi2 > 0.0f && gc > cb->gate_chi2;
    if (refused) {
        g->loop_rejected_gate++;
        return consensus(g, ni, ci, refined, score);
    }
    return accept_closure(g, ni, ci, rs_pose_between(cn->global_pose, refined), score);
}

rs_status_t rs_graph_offer_loop(rs_graph_t *g, uint32_t ni, uint32_t ci, rs_pose2_t matched, float score)
{
    RS_VERIFY(ci < ni && ni < g->num_nodes, RS_ERR_INVALID_ARG);
    RS_VERIFY(g->num_edges < g->cfg.max_constraints, RS_ERR_CAPACITY);
    const rs_constraint_builder_config_t *cb = &g->cfg.constraint_builder;
    double path = g->nodes[ni].travel_m - g->nodes[ci].travel_m;
    double d = graph_distance(g, ci, ni, path > 0.0 ? path : 0.0);
    if (cb->gate_chi2 > 0.0f && gate_chi2(g, ni, d, matched) > cb->gate_chi2) {
        g->loop_rejected_gate++;
        return consensus(g, ni, ci, matched, score) > 0 ? 1 : 0;
    }
    return (rs_status_t)accept_closure(g, ni, ci, rs_pose_between(g->nodes[ci].global_pose, matched), score);
}

/* Up to two attempts per sampled node: the nearest earlier node, and the nearest from another
 * pass through the same place. */
static uint32_t search_loops(rs_graph_t *g, uint32_t ni)
{
    const rs_constraint_builder_config_t *cb = &g->cfg.constraint_builder;
    if (!sampler_pulse(g, cb->sampling_ratio)) return 0;
    g->nodes[ni].searched = 1;
    uint32_t added = 0;
    int32_t c1 = nearest_earlier(g, ni, -1, 0, 0.0);
    if (c1 < 0) return 0;
    added += try_loop_closure(g, ni, (uint32_t)c1);
    /* The second from another pass: far from both in travel, so it ties in an older part of the map. */
    int32_t c2 = nearest_earlier(g, ni, c1, 4u * cb->chain_half_length + 1u, cb->other_pass_travel_m);
    if (c2 >= 0) added += try_loop_closure(g, ni, (uint32_t)c2);
    return added;
}

/* ---------------------------------------------------------------------------------------------
 * Optimisation */

static rs_status_t solve(rs_graph_t *g, uint32_t iterations)
{
    /* The solver runs max_num_iterations per call; longer solves are repeated calls. */
    uint32_t per_call = g->cfg.optimization.max_num_iterations;
    for (uint32_t done = 0; done < iterations; done += per_call) {
        rs_pgsolve_report_t rep;
        rs_status_t st = rs_pgsolve_solve(g->solver, g->solve_poses, g->num_nodes, g->edges, g->num_edges, 0, &rep);
        if (st != RS_OK) return st;
        if (rep.converged) break;
    }
    return RS_OK;
}

/* Residual of every accepted loop closure at solve_poses, in the information it was added with. */
static void loop_residuals(rs_graph_t *g)
{
    for (uint32_t k = 0; k < g->num_loops; ++k) {
        loop_rec_t *lr = &g->loops[k];
        const rs_pg_edge_t *e = &g->edges[lr->edge];
        rs_pose2_t z = {e->dx_m, e->dy_m, e->dyaw_rad};
        rs_pose2_t d = rs_pose_between(z, rs_pose_between(g->solve_poses[e->from], g->solve_poses[e->to]));
        double t2 = d.x_m * d.x_m + d.y_m * d.y_m;
        lr->residual_m = (float)sqrt(t2);
        lr->residual_rad = (float)fabs(d.yaw_rad);
        lr->chi2 = (float)(lr->info_t * t2 + lr->info_r * d.yaw_rad * d.yaw_rad);
    }
}

/* Hard switchable constraints: a closure the optimised graph cannot satisfy (chi^2 above
 * loop_residual_chi2) is switched off, one switched off earlier comes back when the graph now
 * agrees with it (below a quarter of that). Returns how many changed. */
static uint32_t update_switches(rs_graph_t *g)
{
    const double on = 0.25 * g->cfg.optimization.loop_residual_chi2, off = g->cfg.optimization.loop_residual_chi2;
    uint32_t changed = 0;
    for (uint32_t k = 0; k < g->num_loops; ++k) {
        loop_rec_t *lr = &g->loops[k];
        uint32_t want = lr->active ? (double)lr->chi2 <= off : (double)lr->chi2 <= on;
        if (want == lr->active) continue;
        lr->active = want;
        rs_pg_edge_t *e = &g->edges[lr->edge];
        set_info(e, want ? lr->info_t : 0.0, want ? lr->info_r : 0.0);
        changed++;
    }
    return changed;
}

static rs_status_t optimize(rs_graph_t *g, uint32_t iterations)
{
    if (g->num_nodes < 2 || g->num_edges == 0 || iterations == 0) return RS_OK;
    for (uint32_t i = 0; i < g->num_nodes; ++i) g->solve_poses[i] = g->nodes[i].global_pose;
    rs_status_t st = solve(g, iterations);
    if (st != RS_OK) return st;
    loop_residuals(g);
    if (g->cfg.optimization.loop_residual_chi2 > 0.0f) {
        for (uint32_t round = 0; round < 3 && update_switches(g) > 0; ++round) {
            if ((st = solve(g, iterations)) != RS_OK) return st;
            loop_residuals(g);
        }
    }
    for (uint32_t i = 0; i < g->num_nodes; ++i) g->nodes[i].global_pose = g->solve_poses[i];
    const node_t *last = &g->nodes[g->num_nodes - 1];
    g->global_from_local = rs_pose_compose(last->global_pose, rs_pose_inverse(last->local_pose));
    g->optimizations++;
    return RS_OK;
}

/* ---------------------------------------------------------------------------------------------
 * Node retirement (pruning.*): a reduced pose graph, as in Johannsson et al. (2013), so that what
 * is kept grows with the area mapped, not with the time driven. A node that has left the live
 * window is retired when an earlier pass left a node close to it in position and heading. Its
 * consecutive edges are composed into one between its neighbours (covariances add), its loop
 * closures are carried onto the next node, and its scans are re-anchored to the earlier node at
 * their relative pose then. Everything stays contiguous: nodes, points and edges are compacted. */

static double fill_fraction(const rs_graph_t *g)
{
    double f = (double)g->num_nodes / (double)g->cfg.max_nodes;
    double p = (double)g->points_used / (double)g->points_cap;
    double e = (double)g->num_edges / (double)g->cfg.max_constraints;
    if (p > f) f = p;
    if (e > f) f = e;
    return f;
}

/* The newest nodes are never retired: the recent-scan field (of recent_scans, or of
 * sparse_recent_scans on a sparse step) reads them, and the newest needs a kept node before it. */
static uint32_t live_window(const rs_graph_t *g)
{
    const rs_local_matcher_config_t *lm = &g->cfg.local;
    uint32_t w = lm->recent_scans > lm->sparse_recent_scans ? lm->recent_scans : lm->sparse_recent_scans;
    return w > 1u ? w : 1u;
}

/* The nearest earlier node within redundant_distance and redundant_angle of node k, or -1:
 * from an earlier pass through the same place, or the node before it on a slow stretch or a
 * turn (what is kept then thins to one node per redundant_distance or redundant_angle).
 * O(nodes). */
static int32_t redundant_with(const rs_graph_t *g, uint32_t k)
{
    const rs_pruning_config_t *pc = &g->cfg.pruning;
    const rs_pose2_t p = g->nodes[k].global_pose;
    double best = (double)pc->redundant_distance_m * (double)pc->redundant_distance_m;
    int32_t found = -1;
    for (uint32_t i = 0; i < k; ++i) {
        const rs_pose2_t *q = &g->nodes[i].global_pose;
        double dx = q->x_m - p.x_m, dy = q->y_m - p.y_m, d = dx * dx + dy * dy;
        if (d >= best || fabs(rs_wrap_angle(q->yaw_rad - p.yaw_rad)) > (double)pc->redundant_angle_rad) continue;
        best = d;
        found = (int32_t)i;
    }
    return found;
}

/* Information of measurement a followed by b: the covariances add, plus a's rotation uncertainty
 * swinging b's translation (lever_m long). Diagonal, as every edge here. */
static void compose_info(double at, double ar, double bt, double br, double lever_m, double *out_t, double *out_r)
{
    if (at <= 0.0 || ar <= 0.0 || bt <= 0.0 || br <= 0.0) {
        *out_t = 0.0;
        *out_r = 0.0;
        return;
    }
    *out_t = 1.0 / (1.0 / at + 1.0 / bt + lever_m * lever_m / ar);
    *out_r = 1.0 / (1.0 / ar + 1.0 / br);
}

static loop_rec_t *loop_of_edge(rs_graph_t *g, uint32_t edge)
{
    for (uint32_t k = 0; k < g->num_loops; ++k) {
        if (g->loops[k].edge == edge) return &g->loops[k];
    }
    return NULL;
}

#define EDGE_DEAD UINT32_MAX

/* Moves loop closure e off node k onto k + 1 (step: k + 1 in k's frame, with its information). */
static void carry_closure(rs_graph_t *g, uint32_t e, uint32_t k, rs_pose2_t step, double step_t, double step_r)
{
    rs_pg_edge_t *ed = &g->edges[e];
    loop_rec_t *lr = loop_of_edge(g, e);
    rs_pose2_t z = {ed->dx_m, ed->dy_m, ed->dyaw_rad};
    double lever;
    if (ed->to == k) {
        z = rs_pose_compose(z, step);
        lever = hypot(step.x_m, step.y_m);
        ed->to = k + 1u;
    } else {
        lever = hypot(z.x_m, z.y_m);
        z = rs_pose_compose(rs_pose_inverse(step), z);
        ed->from = k + 1u;
    }
    if (ed->from == ed->to || lr == NULL) {
        g->edge_remap[e] = EDGE_DEAD;
        g->loops_dropped++;
        return;
    }
    ed->dx_m = z.x_m;
    ed->dy_m = z.y_m;
    ed->dyaw_rad = z.yaw_rad;
    /* The closure's own information first, the step's after it. */
    compose_info(lr->info_t, lr->info_r, step_t, step_r, lever, &lr->info_t, &lr->info_r);
    set_info(ed, lr->active ? lr->info_t : 0.0, lr->active ? lr->info_r : 0.0);
}

/* Keeps the RS_PRUNE_MAX_CLOSURES most informative loop closures on node n. */
static void cap_closures(rs_graph_t *g, uint32_t n)
{
    for (;;) {
        uint32_t count = 0, weakest = EDGE_DEAD;
        double weakest_t = 0.0;
        for (uint32_t k = 0; k < g->num_loops; ++k) {
            const loop_rec_t *lr = &g->loops[k];
            const rs_pg_edge_t *e = &g->edges[lr->edge];
            if (g->edge_remap[lr->edge] == EDGE_DEAD || (e->from != n && e->to != n)) continue;
            count++;
            if (weakest == EDGE_DEAD || lr->info_t < weakest_t) {
                weakest = lr->edge;
                weakest_t = lr->info_t;
            }
        }
        if (count <= RS_PRUNE_MAX_CLOSURES) return;
        g->edge_remap[weakest] = EDGE_DEAD;
        g->loops_dropped++;
    }
}

/* Drops dead edges and loop records, removes node k from every index, and rebuilds the adjacency. */
static void compact_after_retiring(rs_graph_t *g, uint32_t k)
{
    uint32_t w = 0;
    for (uint32_t e = 0; e < g->num_edges; ++e) {
        if (g->edge_remap[e] == EDGE_DEAD) continue;
        g->edge_remap[e] = w;
        rs_pg_edge_t ed = g->edges[e];
        if (ed.from > k) ed.from--;
        if (ed.to > k) ed.to--;
        g->edges[w] = ed;
        g->edge_kind[w] = g->edge_kind[e];
        w++;
    }
    g->num_edges = w;
    uint32_t lw = 0;
    for (uint32_t i = 0; i < g->num_loops; ++i) {
        loop_rec_t lr = g->loops[i];
        if (g->edge_remap[lr.edge] == EDGE_DEAD) continue;
        lr.edge = g->edge_remap[lr.edge];
        g->loops[lw++] = lr;
    }
    g->num_loops = lw;
    const node_t *nk = &g->nodes[k];
    const uint32_t first = nk->first_point, np = nk->num_points;
    memmove(&g->points[first], &g->points[first + np], sizeof(rs_point2f_t) * (g->points_used - first - np));
    g->points_used -= np;
    memmove(&g->nodes[k], &g->nodes[k + 1u], sizeof(node_t) * (g->num_nodes - k - 1u));
    for (uint32_t i = 0; i < g->num_nodes; ++i) g->adj_head[i] = UINT32_MAX;
    g->num_nodes--;
    for (uint32_t i = k; i < g->num_nodes; ++i) g->nodes[i].first_point -= np;
    uint32_t pw = 0;
    for (uint32_t i = 0; i < g->num_pending; ++i) {
        pending_t p = g->pending[i];
        if (p.ni == k || p.ci == k) continue;
        if (p.ni > k) p.ni--;
        if (p.ci > k) p.ci--;
        g->pending[pw++] = p;
    }
    g->num_pending = pw;
    for (uint32_t e = 0; e < g->num_edges; ++e) link_edge(g, e);
}

/* Edges a (k-1 -> k) and b (k -> k+1) of one kind become a: k-1 -> k+1 measuring z, with their
 * information composed (b's translation `step` the lever); b dies. */
static void merge_consecutive(rs_graph_t *g, uint32_t a, uint32_t b, uint32_t k, rs_pose2_t z, rs_pose2_t step)
{
    rs_pg_edge_t *ea = &g->edges[a];
    double t, r;
    compose_info(ea->info[0], ea->info[5], g->edges[b].info[0], g->edges[b].info[5], hypot(step.x_m, step.y_m), &t, &r);
    ea->to = k + 1u;
    ea->dx_m = z.x_m;
    ea->dy_m = z.y_m;
    ea->dyaw_rad = z.yaw_rad;
    set_info(ea, t, r);
    g->edge_remap[b] = EDGE_DEAD;
}

/* Retires node k (0 < k < num_nodes - 1) in favour of earlier node q; reports it in *res. */
static void retire_node(rs_graph_t *g, uint32_t k, uint32_t q, rs_scan_result_t *res)
{
    const node_t *na = &g->nodes[k - 1u], *nk = &g->nodes[k], *nb = &g->nodes[k + 1u];
    res->retired = 1;
    res->retired_index = k;
    res->retired_anchor = q;
    res->retired_in_anchor = rs_pose_between(g->nodes[q].global_pose, nk->global_pose);
    int32_t la = -1, lb = -1, oa = -1, ob = -1;
    for (uint32_t e = 0; e < g->num_edges; ++e) {
        g->edge_remap[e] = 0;
        const rs_pg_edge_t *ed = &g->edges[e];
        if (g->edge_kind[e] == EDGE_LOOP) continue;
        int32_t *before = g->edge_kind[e] == EDGE_LOCAL ? &la : &oa;
        int32_t *after = g->edge_kind[e] == EDGE_LOCAL ? &lb : &ob;
        if (ed->from == k - 1u && ed->to == k) *before = (int32_t)e;
        if (ed->from == k && ed->to == k + 1u) *after = (int32_t)e;
    }
    RS_ASSERT(la >= 0 && lb >= 0);
    /* Local SLAM: one edge k-1 -> k+1, the local poses' own relation. */
    const rs_pose2_t step = rs_pose_between(nk->local_pose, nb->local_pose);
    const double step_t = g->edges[lb].info[0], step_r = g->edges[lb].info[5];
    merge_consecutive(g, (uint32_t)la, (uint32_t)lb, k, rs_pose_between(na->local_pose, nb->local_pose), step);
    /* Odometry the same, when both steps have it. */
    if (oa >= 0 && ob >= 0) {
        merge_consecutive(g, (uint32_t)oa, (uint32_t)ob, k, rs_pose_between(na->odom, nb->odom),
                          rs_pose_between(nk->odom, nb->odom));
    } else {
        if (oa >= 0) g->edge_remap[oa] = EDGE_DEAD;
        if (ob >= 0) g->edge_remap[ob] = EDGE_DEAD;
    }
    for (uint32_t e = 0; e < g->num_edges; ++e) {
        const rs_pg_edge_t *ed = &g->edges[e];
        if (g->edge_kind[e] == EDGE_LOOP && g->edge_remap[e] != EDGE_DEAD && (ed->from == k || ed->to == k))
            carry_closure(g, e, k, step, step_t, step_r);
    }
    cap_closures(g, k + 1u);
    compact_after_retiring(g, k);
    g->nodes_retired++;
}

/* After an insertion: retires the node leaving the live window when it is redundant and the graph
 * is past pruning.start_fill. Returns 1 when a node was retired. */
static uint32_t maybe_retire(rs_graph_t *g, rs_scan_result_t *res)
{
    const rs_pruning_config_t *pc = &g->cfg.pruning;
    if (pc->redundant_distance_m <= 0.0f || fill_fraction(g) < (double)pc->start_fill) return 0;
    const uint32_t w = live_window(g);
    if (g->num_nodes < w + 2u) return 0;
    const uint32_t k = g->num_nodes - 1u - w;
    if (k == 0) return 0;
    int32_t q = redundant_with(g, k);
    if (q < 0) return 0;
    retire_node(g, k, (uint32_t)q, res);
    return 1;
}

/* ---------------------------------------------------------------------------------------------
 * Scans */

/* Stamps the last k nodes, at their local poses, into the field centred on `centre`: each point
 * spreads a Gaussian (max, not sum, so dense walls do not outweigh sparse ones). */
static void render_field(rs_graph_t *g, rs_pose2_t centre, uint32_t k)
{
    clear_centred(&g->field, centre);
    const uint32_t first = g->num_nodes > k ? g->num_nodes - k : 0;
    for (uint32_t ni = first; ni < g->num_nodes; ++ni) {
        stamp_node(g, &g->nodes[ni], g->nodes[ni].local_pose, &g->field, g->kernel, g->kernel_radius);
    }
    rs_field_build_stack(&g->field, g->field_levels, g->field_stack);
}

static rs_pose2_t predict(const rs_graph_t *g, const rs_frontend_input_t *in)
{
    if (!g->have_last) return in->has_odom ? in->odom : rs_pose_identity();
    if (in->has_odom && g->last_has_odom) {
        return rs_pose_compose(g->last_local, rs_pose_between(g->last_odom, in->odom));
    }
    /* Constant velocity from the last two scans, scaled by time. */
    if (g->prev_stamp_us < g->last_stamp_us && in->stamp_us > g->last_stamp_us) {
        rs_pose2_t d = rs_pose_between(g->prev_local, g->last_local);
        double k = (double)(in->stamp_us - g->last_stamp_us) / (double)(g->last_stamp_us - g->prev_stamp_us);
        if (k > 2.0) k = 2.0;
        rs_pose2_t step = {d.x_m * k, d.y_m * k, d.yaw_rad * k};
        return rs_pose_compose(g->last_local, step);
    }
    return g->last_local;
}

/* A sparse step (see rs_local_matcher_config_t.sparse_recent_scans): the motion predicted since the
 * last scan is longer or turns more than the sparse-step thresholds. */
static int sparse_step(const rs_graph_t *g, rs_pose2_t predicted)
{
    const rs_local_matcher_config_t *lm = &g->cfg.local;
    if (lm->sparse_recent_scans == 0 || !g->have_last) return 0;
    rs_pose2_t d = rs_pose_between(g->last_local, predicted);
    return hypot(d.x_m, d.y_m) > lm->sparse_step_translation_m || fabs(d.yaw_rad) > lm->sparse_step_rotation_rad;
}

static int motion_exceeds(const rs_graph_t *g, const rs_frontend_input_t *in, rs_pose2_t pose)
{
    if (g->num_nodes == 0) return 1;
    const node_t *last = &g->nodes[g->num_nodes - 1];
    const rs_motion_filter_config_t *m = &g->cfg.motion_filter;
    rs_pose2_t d = rs_pose_between(last->local_pose, pose);
    double dt = (double)(in->stamp_us - last->stamp_us) * 1e-6;
    return dt > m->max_time_s || hypot(d.x_m, d.y_m) > m->max_distance_m || fabs(d.yaw_rad) > m->max_angle_rad;
}

static void to_world(const rs_point2f_t *p, uint32_t n, rs_pose2_t pose, rs_point2f_t *out)
{
    double c = cos(pose.yaw_rad), s = sin(pose.yaw_rad);
    for (uint32_t i = 0; i < n; ++i) {
        out[i].x_m = (float)(pose.x_m + c * p[i].x_m - s * p[i].y_m);
        out[i].y_m = (float)(pose.y_m + s * p[i].x_m + c * p[i].y_m);
    }
}

/* Everything that can refuse the scan is checked here, before any state changes. */
static rs_status_t check_capacity(const rs_graph_t *g, uint32_t n)
{
    const rs_config_t *c = &g->cfg;
    RS_VERIFY(g->num_nodes < c->max_nodes, RS_ERR_CAPACITY);
    RS_VERIFY(g->points_used + n <= g->points_cap, RS_ERR_CAPACITY);
    RS_VERIFY(g->num_edges + 2u <= c->max_constraints, RS_ERR_CAPACITY);
    return RS_OK;
}

rs_status_t rs_graph_add(rs_graph_t *g, const rs_frontend_input_t *in, rs_scan_result_t *res)
{
    RS_VERIFY(!g->finished_trajectory, RS_ERR_STATE);
    const rs_config_t *c = &g->cfg;
    const uint32_t n = in->num_points;
    const rs_pose2_t predicted = predict(g, in);
    rs_pose2_t pose = predicted;
    float score = 0.0f;
    uint32_t matched = 0;
    int32_t os = older_slot(g);
    if (os >= 0 && g->slots[os].num_inserted > 0) {
        const rs_grid_t *gr = &g->active[os];
        const rs_local_matcher_config_t *lm = &c->local;
        const int sparse = sparse_step(g, predicted);
        const uint32_t recent = lm->recent_scans > 0 ? lm->recent_scans : (sparse ? lm->sparse_recent_scans : 0u);
        if (recent > 0 && g->num_nodes > 0) {
            render_field(g, pose, recent);
            rs_bnb_result_t r = rs_field_match(&g->field, g->field_stack, g->field_levels, in->points, n, pose,
                                               lm->linear_search_window_m, lm->angular_search_window_rad,
                                               lm->field_angular_step_rad, lm->translation_delta_cost_weight,
                                               lm->rotation_delta_cost_weight, &g->field_bnb);
            if (r.found) pose = r.pose;
        } else if (lm->linear_search_window_m > 0.0f || lm->angular_search_window_rad > 0.0f) {
            pose = rs_multires_search(gr, in->points, n, pose, lm->linear_search_window_m,
                                      lm->angular_search_window_rad, lm->translation_delta_cost_weight,
                                      lm->rotation_delta_cost_weight, g->cells, &score);
        }
        rs_refine_options_t ro = {lm->occupied_space_weight, lm->translation_weight, lm->rotation_weight,
                                  lm->max_num_iterations};
        /* Translation prior: toward the motion prediction (Cartographer; good odometry wins where
         * the scan is degenerate, e.g. along a corridor) or toward the search result (odometry
         * too poor to trust, as in the public Radish logs; on a sparse step the prediction has
         * drifted over the whole step, so the search result). */
        rs_pose2_t anchor = pose;
        if (lm->translation_anchor == RS_ANCHOR_PREDICTION && !sparse) {
            anchor.x_m = predicted.x_m;
            anchor.y_m = predicted.y_m;
        }
        pose = rs_refine_pose(rs_sample_grid16, gr, in->points, n, pose, anchor, &ro, &score);
        matched = 1;
    }
    int insert = motion_exceeds(g, in, pose);
    if (insert) {
        rs_status_t st = check_capacity(g, n);
        if (st != RS_OK) return st;
    }
    /* Committed from here on. */
    if (g->have_last) g->travel_m += hypot(pose.x_m - g->last_local.x_m, pose.y_m - g->last_local.y_m);
    g->prev_local = g->last_local;
    g->prev_stamp_us = g->last_stamp_us;
    g->last_local = pose;
    g->last_stamp_us = in->stamp_us;
    g->last_odom = in->odom;
    g->last_has_odom = in->has_odom;
    g->have_last = 1;
    memset(res, 0, sizeof *res);
    res->match_score = score;
    if (!insert) {
        const node_t *last = &g->nodes[g->num_nodes - 1];
        res->node_index = g->num_nodes - 1;
        res->pose_in_node = rs_pose_between(last->local_pose, pose);
        res->pose = rs_pose_compose(last->global_pose, res->pose_in_node);
        return 0;
    }

    /* Submap bookkeeping before insertion: start the first one. */
    if (active_count(g) == 0) start_submap(g, 0, pose);

    uint32_t ni = g->num_nodes++;
    node_t *nd = &g->nodes[ni];
    nd->stamp_us = in->stamp_us;
    nd->local_pose = pose;
    nd->global_pose = rs_pose_compose(g->global_from_local, pose);
    nd->odom = in->odom;
    nd->has_odom = in->has_odom;
    nd->searched = 0;
    nd->seq = g->num_inserted++;
    nd->travel_m = g->travel_m;
    nd->first_point = g->points_used;
    nd->num_points = n;
    memcpy(&g->points[g->points_used], in->points, sizeof(rs_point2f_t) * n);
    g->points_used += n;

    to_world(in->points, n, pose, g->world_points);
    for (int32_t slot = 0; slot < 2; ++slot) {
        if (g->active_id[slot] < 0) continue;
        uint32_t skipped = 0;
        g->points_outside += rs_grid_insert(&g->active[slot], &g->tables, pose.x_m, pose.y_m, g->world_points, n,
                                            g->touched, g->touched_cap, &skipped);
        g->slots[slot].num_inserted++;
    }
    if (matched) {
        g->scored_nodes++;
        if (score < c->health.low_score) g->low_score_nodes++;
    }
    if (ni > 0) {
        /* Consecutive nodes: the local SLAM motion, and (weaker) the odometry. */
        const node_t *prev = &g->nodes[ni - 1];
        if (nd->has_odom && prev->has_odom) {
            /* Health evidence: matching and odometry disagreeing beyond the odometry's noise model. */
            rs_pose2_t d = rs_pose_between(rs_pose_between(prev->odom, nd->odom), rs_pose_between(prev->local_pose, pose));
            double chi2 = (double)c->optimization.odometry_translation_weight * (d.x_m * d.x_m + d.y_m * d.y_m) +
                          (double)c->optimization.odometry_rotation_weight * d.yaw_rad * d.yaw_rad;
            g->odom_steps++;
            if (chi2 > c->health.odom_chi2) g->odom_disagree++;
        }
        add_edge(g, ni - 1, ni, rs_pose_between(prev->local_pose, pose), c->optimization.local_slam_translation_weight,
                 c->optimization.local_slam_rotation_weight, EDGE_LOCAL);
        if (nd->has_odom && prev->has_odom && c->optimization.odometry_translation_weight > 0.0f) {
            add_edge(g, ni - 1, ni, rs_pose_between(prev->odom, nd->odom), c->optimization.odometry_translation_weight,
                     c->optimization.odometry_rotation_weight, EDGE_ODOM);
        }
    }

    if (maybe_retire(g, res)) ni--;

    /* Submap lifecycle: a new submap every num_range_data insertions; the older one finishes. */
    uint32_t loops = 0;
    int32_t ns = newer_slot(g);
    if (g->slots[ns].num_inserted >= c->submaps.num_range_data) {
        /* The older submap is dropped (its scans live on in the nodes); a new one starts here. */
        start_submap(g, active_count(g) == 2 ? older_slot(g) : 1 - ns, pose);
    }
    if (c->optimization.optimize_every_n_nodes > 0) {
        loops += search_loops(g, ni);
        if (++g->nodes_since_optimization >= c->optimization.optimize_every_n_nodes) {
            g->nodes_since_optimization = 0;
            if (optimize(g, c->optimization.max_num_iterations) == RS_OK) {
                nd = &g->nodes[ni];
            }
        }
    }
    res->inserted = 1;
    res->node_index = ni;
    res->pose_in_node = rs_pose_identity();
    res->pose = g->nodes[ni].global_pose;
    res->loop_closures_added = loops;
    return 1;
}

rs_status_t rs_graph_finish(rs_graph_t *g)
{
    if (g->finished_trajectory) return RS_OK;
    g->finished_trajectory = 1;
    if (g->cfg.optimization.optimize_every_n_nodes == 0 || g->num_nodes == 0) return RS_OK;
    rs_status_t st = optimize(g, g->cfg.optimization.max_num_final_iterations);
    if (st == RS_OK && g->cfg.constraint_builder.final_sweep) {
        /* Final sweep: with the whole trajectory tied together, every node not searched on the way
         * is matched once against its nearest earlier pass, with the small windows of a fresh closure. */
        uint32_t added = 0;
        for (uint32_t ni = 0; ni < g->num_nodes; ++ni) {
            if (g->nodes[ni].searched) continue;
            g->travel_at_last_loop_m = g->travel_m; /* no drift to allow for: the smallest windows */
            int32_t c1 = nearest_earlier(g, ni, -1, 0, 0.0);
            if (c1 >= 0) added += try_loop_closure(g, ni, (uint32_t)c1);
        }
        if (added > 0) st = optimize(g, g->cfg.optimization.max_num_final_iterations);
    }
    return st;
}

uint32_t rs_graph_num_nodes(const rs_graph_t *g) { return g->num_nodes; }

uint32_t rs_graph_num_loops(const rs_graph_t *g) { return g->num_loops; }

rs_status_t rs_graph_loop(const rs_graph_t *g, uint32_t i, rs_loop_closure_t *out)
{
    RS_VERIFY(i < g->num_loops, RS_ERR_INVALID_ARG);
    const loop_rec_t *lr = &g->loops[i];
    const rs_pg_edge_t *e = &g->edges[lr->edge];
    out->from_node = e->from;
    out->to_node = e->to;
    out->score = lr->score;
    out->residual_m = lr->residual_m;
    out->residual_rad = lr->residual_rad;
    out->chi2 = lr->chi2;
    out->active = lr->active;
    return RS_OK;
}

rs_status_t rs_graph_node(const rs_graph_t *g, uint32_t i, uint64_t *stamp_us, rs_pose2_t *pose)
{
    RS_VERIFY(i < g->num_nodes, RS_ERR_INVALID_ARG);
    if (stamp_us) *stamp_us = g->nodes[i].stamp_us;
    if (pose) *pose = g->nodes[i].global_pose;
    return RS_OK;
}

rs_status_t rs_graph_map_bounds(const rs_graph_t *g, float res_m, uint32_t margin, rs_map_raster_t *r)
{
    rs_bounds_t b;
    rs_bounds_reset(&b);
    for (uint32_t i = 0; i < g->num_nodes; ++i) {
        const node_t *nd = &g->nodes[i];
        double c = cos(nd->global_pose.yaw_rad), s = sin(nd->global_pose.yaw_rad);
        rs_bounds_extend(&b, nd->global_pose.x_m, nd->global_pose.y_m);
        for (uint32_t k = 0; k < nd->num_points; ++k) {
            const rs_point2f_t *p = &g->points[nd->first_point + k];
            rs_bounds_extend(&b, nd->global_pose.x_m + c * p->x_m - s * p->y_m,
                             nd->global_pose.y_m + s * p->x_m + c * p->y_m);
        }
    }
    return rs_bounds_to_raster(&b, res_m, margin, r);
}

rs_status_t rs_graph_render_map(const rs_graph_t *g, rs_map_raster_t *r)
{
    rs_status_t st = rs_raster_begin(r);
    if (st != RS_OK) return st;
    for (uint32_t i = 0; i < g->num_nodes; ++i) {
        const node_t *nd = &g->nodes[i];
        rs_raster_add_scan(r, nd->global_pose, &g->points[nd->first_point], nd->num_points);
    }
    rs_raster_end(r);
    return RS_OK;
}

void rs_graph_fill_stats(const rs_graph_t *g, rs_slam_stats_t *s)
{
    s->nodes = g->num_nodes;
    s->submaps = g->num_submaps;
    s->loop_closures = g->loop_closures;
    s->loop_searches = g->loop_searches;
    s->optimizations = g->optimizations;
    s->loop_closures_skipped = g->loop_skipped_capacity;
    s->points_outside_submap = g->points_outside;
    s->loop_closures_rejected = g->loop_rejected_gate - g->loop_consensus;
    s->loop_closures_consensus = g->loop_consensus;
    s->low_score_nodes = g->low_score_nodes;
    s->scored_nodes = g->scored_nodes;
    s->odom_steps = g->odom_steps;
    s->odom_disagreements = g->odom_disagree;
    double sum2 = 0.0;
    uint32_t active = 0;
    for (uint32_t k = 0; k < g->num_loops; ++k) {
        const loop_rec_t *lr = &g->loops[k];
        if (!lr->active) {
            s->loop_closures_switched_off++;
            continue;
        }
        active++;
        sum2 += (double)lr->residual_m * lr->residual_m;
        if (lr->residual_m > s->loop_residual_max_m) s->loop_residual_max_m = lr->residual_m;
        if (lr->chi2 > s->loop_chi2_max) s->loop_chi2_max = lr->chi2;
        if (lr->chi2 > g->cfg.health.loop_chi2) s->loop_closures_strained++;
    }
    s->loop_residual_rms_m = active > 0 ? (float)sqrt(sum2 / active) : 0.0f;
    s->nodes_retired = g->nodes_retired;
    s->loop_closures_dropped = g->loops_dropped;
    s->stored_points = g->points_used;
    s->constraints = g->num_edges;
}

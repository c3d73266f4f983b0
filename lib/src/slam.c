/* rs_slam: the range filter, the per-scan checks and counters, and dispatch to a front-end. */
#include <math.h>
#include <string.h>

#include "internal/frontend.h"
#include "internal/math2d.h"

struct rs_slam {
    rs_config_t cfg;
    rs_range_filter_t filter;
    rs_point2f_t *points;
    rs_filter_counts_t counts;
    union {
        rs_graph_t *graph;
        rs_hector_t *hector;
        rs_rbpf_t *rbpf;
    } fe;
    uint32_t have_stamp;
    uint64_t last_stamp_us;
    rs_pose2_t current_pose;
    uint32_t have_last;          /* a scan has been accepted: last_result and last_odom hold */
    uint32_t last_has_odom;
    rs_scan_result_t last_result;
    rs_pose2_t last_odom;
    uint64_t scans_odometry_only;
    uint64_t scans_in;
    uint64_t scans_rejected;
    uint64_t scans_motion_filtered;
    uint32_t capacity_errors;
    size_t arena_used;
};

static size_t frontend_bytes(const rs_config_t *cfg)
{
    switch (cfg->algorithm) {
    case RS_ALGORITHM_GRAPH: return rs_graph_mem_required(cfg);
    case RS_ALGORITHM_HECTOR: return rs_hector_mem_required(cfg);
    case RS_ALGORITHM_RBPF: return rs_rbpf_mem_required(cfg);
    default: return 0;
    }
}

static rs_status_t carve_common(rs_slam_t *s, const rs_config_t *cfg, rs_arena_t *a)
{
    rs_status_t st = rs_range_filter_init(&s->filter, &cfg->filter, cfg->max_beams, a);
    if (st != RS_OK) return st;
    s->points = RS_ARENA_NEW(a, rs_point2f_t, cfg->max_beams);
    RS_VERIFY(s->points != NULL, RS_ERR_NO_MEMORY);
    return RS_OK;
}

size_t rs_slam_mem_required(const rs_config_t *cfg)
{
    if (cfg == NULL || rs_config_validate(cfg, NULL) != RS_OK) return 0;
    size_t fe = frontend_bytes(cfg);
    if (fe == 0) return 0;
    rs_arena_t a;
    rs_slam_t scratch;
    memset(&scratch, 0, sizeof scratch);
    rs_arena_measure(&a);
    if (rs_arena_alloc(&a, sizeof(rs_slam_t)) == NULL || carve_common(&scratch, cfg, &a) != RS_OK) return 0;
    return a.used + fe + 2u * RS_ARENA_ALIGN;
}

rs_status_t rs_slam_init(rs_slam_t **out, const rs_config_t *cfg, void *arena, size_t arena_bytes)
{
    RS_VERIFY(out != NULL, RS_ERR_INVALID_ARG);
    *out = NULL;
    RS_VERIFY(cfg != NULL && arena != NULL, RS_ERR_INVALID_ARG);
    RS_VERIFY(rs_config_validate(cfg, NULL) == RS_OK, RS_ERR_BAD_CONFIG);
    size_t need = rs_slam_mem_required(cfg);
    RS_VERIFY(need > 0, RS_ERR_BAD_CONFIG);
    RS_VERIFY(arena_bytes >= need, RS_ERR_NO_MEMORY);
    rs_arena_t a;
    rs_arena_init(&a, arena, arena_bytes);
    rs_slam_t *s = RS_ARENA_NEW(&a, rs_slam_t, 1);
    RS_VERIFY(s != NULL, RS_ERR_NO_MEMORY);
    s->cfg = *cfg;
    rs_status_t st = carve_common(s, cfg, &a);
    if (st == RS_OK) {
        switch (cfg->algorithm) {
        case RS_ALGORITHM_GRAPH: st = rs_graph_init(&s->fe.graph, cfg, &a); break;
        case RS_ALGORITHM_HECTOR: st = rs_hector_init(&s->fe.hector, cfg, &a); break;
        case RS_ALGORITHM_RBPF: st = rs_rbpf_init(&s->fe.rbpf, cfg, &a); break;
        default: st = RS_ERR_BAD_CONFIG; break;
        }
    }
    if (st != RS_OK) return st;
    s->arena_used = a.used;
    *out = s;
    return RS_OK;
}

static int odom_is_valid(const rs_pose2_t *o)
{
    return o != NULL && isfinite(o->x_m) && isfinite(o->y_m) && isfinite(o->yaw_rad);
}

static void add_counts(rs_filter_counts_t *sum, const rs_filter_counts_t *c)
{
    sum->beams_in += c->beams_in;
    sum->invalid += c->invalid;
    sum->no_return += c->no_return;
    sum->out_of_range += c->out_of_range;
    sum->low_amplitude += c->low_amplitude;
    sum->flying_pixel += c->flying_pixel;
    sum->voxel_merged += c->voxel_merged;
}

/* A scan with no usable return (open space, a wall out of range, every beam below the amplitude
 * threshold) says nothing about the map, but its odometry still says where it was taken: its pose
 * is the last scan's carried by the odometry delta, anchored to the last scan's node, and nothing
 * is inserted. Without odometry or a scan before it, it is refused as before. */
static rs_status_t carry_by_odometry(rs_slam_t *s, const rs_pose2_t *odom, const rs_filter_counts_t *counts,
                                     rs_scan_result_t *result)
{
    if (odom == NULL || !s->have_last || !s->last_has_odom) {
        s->scans_rejected++;
        return RS_ERR_BAD_INPUT;
    }
    rs_scan_result_t *last = &s->last_result;
    rs_pose2_t pose = rs_pose_compose(s->current_pose, rs_pose_between(s->last_odom, *odom));
    rs_scan_result_t res;
    memset(&res, 0, sizeof res);
    res.inserted = 0;
    res.node_index = last->node_index;
    res.pose = pose;
    /* node o pose_in_node = pose, as for every scan */
    res.pose_in_node = rs_pose_compose(last->pose_in_node, rs_pose_between(last->pose, pose));
    add_counts(&s->counts, counts);
    s->scans_odometry_only++;
    s->current_pose = pose;
    s->last_odom = *odom;
    s->last_result = res;
    if (result != NULL) *result = res;
    return 0;
}

rs_status_t rs_slam_add_scan(rs_slam_t *s, const rs_scan_t *scan, const rs_pose2_t *odom,
                             rs_scan_result_t *result)
{
    RS_VERIFY(s != NULL && scan != NULL, RS_ERR_INVALID_ARG);
    RS_VERIFY(scan->num_beams == 0 || scan->range_m != NULL, RS_ERR_INVALID_ARG);
    s->scans_in++;
    if (s->have_stamp && scan->stamp_us < s->last_stamp_us) {
        s->scans_rejected++;
        return RS_ERR_TIME;
    }
    if (scan->num_beams > s->cfg.max_beams || (odom != NULL && !odom_is_valid(odom))) {
        s->scans_rejected++;
        return RS_ERR_BAD_INPUT;
    }
    /* Filter into a local count first: a refused scan must leave the counters as they were. */
    rs_filter_counts_t counts;
    memset(&counts, 0, sizeof counts);
    rs_status_t n = rs_range_filter_apply(&s->filter, scan, s->points, &counts);
    if (n < 0) {
        s->scans_rejected++;
        return n;
    }
    if (n < 3) {
        if (scan->num_beams == 0) { /* a frame without beams is malformed, not an empty view */
            s->scans_rejected++;
            return RS_ERR_BAD_INPUT;
        }
        return carry_by_odometry(s, odom, &counts, result);
    }
    rs_frontend_input_t in;
    in.stamp_us = scan->stamp_us;
    in.points = s->points;
    in.num_points = (uint32_t)n;
    in.has_odom = odom != NULL;
    in.odom = odom != NULL ? *odom : rs_pose_identity();
    rs_scan_result_t local;
    rs_scan_result_t *res = result != NULL ? result : &local;
    rs_status_t st;
    switch (s->cfg.algorithm) {
    case RS_ALGORITHM_GRAPH: st = rs_graph_add(s->fe.graph, &in, res); break;
    case RS_ALGORITHM_HECTOR: st = rs_hector_add(s->fe.hector, &in, res); break;
    default: st = rs_rbpf_add(s->fe.rbpf, &in, res); break;
    }
    if (st < 0) {
        s->scans_rejected++;
        if (st == RS_ERR_CAPACITY) s->capacity_errors++;
        return st;
    }
    add_counts(&s->counts, &counts);
    if (st == 0) s->scans_motion_filtered++;
    s->have_stamp = 1;
    s->last_stamp_us = scan->stamp_us;
    s->current_pose = res->pose;
    s->have_last = 1;
    s->last_has_odom = odom != NULL;
    s->last_odom = in.odom;
    s->last_result = *res;
    return st;
}

void rs_scan_result_reanchor(const rs_scan_result_t *event, rs_scan_result_t *earlier)
{
    if (!event->retired || earlier->node_index < event->retired_index) return;
    if (earlier->node_index > event->retired_index) {
        earlier->node_index--;
        return;
    }
    earlier->node_index = event->retired_anchor;
    earlier->pose_in_node = rs_pose_compose(event->retired_in_anchor, earlier->pose_in_node);
}

rs_status_t rs_slam_finish(rs_slam_t *s)
{
    RS_VERIFY(s != NULL, RS_ERR_INVALID_ARG);
    switch (s->cfg.algorithm) {
    case RS_ALGORITHM_GRAPH: return rs_graph_finish(s->fe.graph);
    case RS_ALGORITHM_HECTOR: return rs_hector_finish(s->fe.hector);
    default: return rs_rbpf_finish(s->fe.rbpf);
    }
}

/* Grade one rate against its two thresholds: 0 ok, 1 suspect, 2 broken. */
static uint32_t grade(double rate, float suspect, float broken)
{
    return rate > (double)broken ? 2u : rate > (double)suspect ? 1u : 0u;
}

/* The verdict from the run's own evidence. Rates over few samples are not evidence: the loop rate
 * is over at least 10 closures, the others over at least 20 nodes. */
static void health_verdict(const rs_config_t *cfg, rs_slam_stats_t *st)
{
    const rs_health_config_t *h = &cfg->health;
    uint32_t closures = st->loop_closures > 10u ? st->loop_closures : 10u;
    double loops = (double)st->loop_closures_strained / closures;
    double low = st->scored_nodes >= 20u ? (double)st->low_score_nodes / st->scored_nodes : 0.0;
    double odom = st->odom_steps >= 20u ? (double)st->odom_disagreements / st->odom_steps : 0.0;
    uint32_t gl = grade(loops, h->loop_rate_suspect, h->loop_rate_broken);
    /* A few places where the map disagrees with itself are evidence however many closures agree. */
    if (gl == 0u && h->loop_count_suspect > 0u && st->loop_closures_strained >= h->loop_count_suspect) gl = 1u;
    uint32_t gs = grade(low, h->low_score_rate_suspect, h->low_score_rate_broken);
    uint32_t go = grade(odom, h->odom_rate_suspect, h->odom_rate_broken);
    /* Matches that passed min_score but that the graph refused or switched off. */
    uint32_t matches = st->loop_closures + st->loop_closures_rejected;
    uint32_t disputed = st->loop_closures_rejected + st->loop_closures_switched_off;
    double dis = (double)disputed / (matches > 10u ? matches : 10u);
    uint32_t gd = grade(dis, h->disputed_rate_suspect, h->disputed_rate_broken);
    /* RBPF: updates whose effective sample size collapsed (one hypothesis left), over at least 20. */
    double neff = st->filter_updates >= 20u ? (double)st->neff_collapses / st->filter_updates : 0.0;
    uint32_t gp = grade(neff, h->neff_rate_suspect, h->neff_rate_broken);
    /* The graph without global optimisation neither searches for loop closures nor checks any: its
     * local matching drifts unseen (no step disagrees with odometry beyond the noise model, and no
     * match looks bad, while the trajectory bends away), so past 20 nodes the map is unchecked. */
    uint32_t gu = cfg->algorithm == RS_ALGORITHM_GRAPH && cfg->optimization.optimize_every_n_nodes == 0u &&
                  st->nodes >= 20u;
    st->health_flags = (gs ? RS_HEALTH_LOW_SCORE : 0u) | (go ? RS_HEALTH_ODOMETRY : 0u) | (gl ? RS_HEALTH_LOOPS : 0u) |
                       (gd ? RS_HEALTH_DISPUTED : 0u) | (gp ? RS_HEALTH_PARTICLES : 0u) | (gu ? RS_HEALTH_UNCHECKED : 0u);
    uint32_t worst = gl > gs ? gl : gs;
    if (go > worst) worst = go;
    if (gp > worst) worst = gp;
    if (gu > worst) worst = gu;
    st->health = worst > gd ? worst : gd;
}

void rs_slam_get_stats(const rs_slam_t *s, rs_slam_stats_t *st)
{
    RS_ASSERT(s != NULL && st != NULL);
    memset(st, 0, sizeof *st);
    st->scans_in = s->scans_in;
    st->scans_rejected = s->scans_rejected;
    st->scans_motion_filtered = s->scans_motion_filtered;
    st->scans_odometry_only = s->scans_odometry_only;
    st->beams_in = s->counts.beams_in;
    st->beams_invalid = s->counts.invalid;
    st->beams_no_return = s->counts.no_return;
    st->beams_out_of_range = s->counts.out_of_range;
    st->beams_low_amplitude = s->counts.low_amplitude;
    st->beams_flying_pixel = s->counts.flying_pixel;
    st->beams_voxel_merged = s->counts.voxel_merged;
    st->capacity_errors = s->capacity_errors;
    st->arena_used_bytes = s->arena_used;
    switch (s->cfg.algorithm) {
    case RS_ALGORITHM_GRAPH: rs_graph_fill_stats(s->fe.graph, st); break;
    case RS_ALGORITHM_HECTOR: rs_hector_fill_stats(s->fe.hector, st); break;
    default: rs_rbpf_fill_stats(s->fe.rbpf, st); break;
    }
    health_verdict(&s->cfg, st);
}

rs_pose2_t rs_slam_current_pose(const rs_slam_t *s) { return s->current_pose; }

rs_graph_t *rs_slam_graph(rs_slam_t *s)
{
    return s->cfg.algorithm == RS_ALGORITHM_GRAPH ? s->fe.graph : NULL;
}

uint32_t rs_slam_num_loop_closures(const rs_slam_t *s)
{
    return s->cfg.algorithm == RS_ALGORITHM_GRAPH ? rs_graph_num_loops(s->fe.graph) : 0u;
}

rs_status_t rs_slam_loop_closure(const rs_slam_t *s, uint32_t i, rs_loop_closure_t *out)
{
    RS_VERIFY(s != NULL && out != NULL, RS_ERR_INVALID_ARG);
    RS_VERIFY(s->cfg.algorithm == RS_ALGORITHM_GRAPH, RS_ERR_INVALID_ARG);
    return rs_graph_loop(s->fe.graph, i, out);
}

uint32_t rs_slam_num_nodes(const rs_slam_t *s)
{
    switch (s->cfg.algorithm) {
    case RS_ALGORITHM_GRAPH: return rs_graph_num_nodes(s->fe.graph);
    case RS_ALGORITHM_HECTOR: return rs_hector_num_nodes(s->fe.hector);
    default: return rs_rbpf_num_nodes(s->fe.rbpf);
    }
}

rs_status_t rs_slam_node(const rs_slam_t *s, uint32_t i, uint64_t *stamp_us, rs_pose2_t *pose)
{
    RS_VERIFY(s != NULL, RS_ERR_INVALID_ARG);
    switch (s->cfg.algorithm) {
    case RS_ALGORITHM_GRAPH: return rs_graph_node(s->fe.graph, i, stamp_us, pose);
    case RS_ALGORITHM_HECTOR: return rs_hector_node(s->fe.hector, i, stamp_us, pose);
    default: return rs_rbpf_node(s->fe.rbpf, i, stamp_us, pose);
    }
}

rs_status_t rs_slam_map_bounds(const rs_slam_t *s, float resolution_m, uint32_t margin_cells,
                               rs_map_raster_t *raster)
{
    RS_VERIFY(s != NULL && raster != NULL && resolution_m > 0.0f, RS_ERR_INVALID_ARG);
    switch (s->cfg.algorithm) {
    case RS_ALGORITHM_GRAPH: return rs_graph_map_bounds(s->fe.graph, resolution_m, margin_cells, raster);
    case RS_ALGORITHM_HECTOR: return rs_hector_map_bounds(s->fe.hector, resolution_m, margin_cells, raster);
    default: return rs_rbpf_map_bounds(s->fe.rbpf, resolution_m, margin_cells, raster);
    }
}

rs_status_t rs_slam_render_map(const rs_slam_t *s, rs_map_raster_t *raster)
{
    RS_VERIFY(s != NULL && raster != NULL, RS_ERR_INVALID_ARG);
    switch (s->cfg.algorithm) {
    case RS_ALGORITHM_GRAPH: return rs_graph_render_map(s->fe.graph, raster);
    case RS_ALGORITHM_HECTOR: return rs_hector_render_map(s->fe.hector, raster);
    default: return rs_rbpf_render_map(s->fe.rbpf, raster);
    }
}

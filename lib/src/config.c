/* rangeslam — the parameter schema (one table) and its validation. */
#include "rangeslam/rs_config.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#define DEG(d) ((d) * RS_PI / 180.0)
#define F32(id, name, field, lo, hi, def, doc) \
    {id, name, RS_CONFIG_F32, (uint16_t)offsetof(rs_config_t, field), lo, hi, def, doc}
#define U32(id, name, field, lo, hi, def, doc) \
    {id, name, RS_CONFIG_U32, (uint16_t)offsetof(rs_config_t, field), lo, hi, def, doc}

/* Ids are stable: never renumber, only append. Names follow Cartographer where meaning matches. */
static const rs_config_key_t k_keys[] = {
    U32(1, "algorithm", algorithm, 0, 2, 0, "front-end: 0 graph, 1 hector, 2 rbpf"),
    U32(2, "seed", seed, 0, 4294967295.0, 1, "seed of the instance's PRNG"),
    U32(3, "capacity.max_beams", max_beams, 8, 65535, 2048, "longest scan accepted (beams)"),
    U32(4, "capacity.max_nodes", max_nodes, 16, 1000000, 4096, "trajectory nodes kept"),
    U32(5, "capacity.max_constraints", max_constraints, 64, 4000000, 16384, "pose-graph constraints kept"),
    U32(6, "capacity.max_stored_points", max_stored_points, 1024, 100000000, 1u << 20, "filtered points kept for loop closure and rendering"),
    F32(10, "min_range", filter.min_range_m, 0.0, 100.0, 0.02, "beams closer than this are dropped (m)"),
    F32(11, "max_range", filter.max_range_m, 0.05, 200.0, 30.0, "beams farther than this are dropped (m)"),
    F32(12, "voxel_filter_size", filter.voxel_filter_size_m, 0.0, 1.0, 0.025, "voxel edge for the scan point filter, 0 = off (m)"),
    F32(13, "filter.min_amplitude", filter.min_amplitude, 0.0, 65535.0, 0.0, "beams with lower amplitude are dropped, in the scan's own amplitude units, 0 = off"),
    F32(14, "filter.flying_pixel_max_jump", filter.flying_pixel_max_jump_m, 0.0, 10.0, 0.0, "mixed-pixel rejection: max range step to both neighbours, 0 = off (m)"),
    F32(20, "motion_filter.max_time_seconds", motion_filter.max_time_s, 0.0, 3600.0, 5.0, "a scan is kept at least this often (s)"),
    F32(21, "motion_filter.max_distance_meters", motion_filter.max_distance_m, 0.0, 10.0, 0.2, "or after this much travel (m)"),
    F32(22, "motion_filter.max_angle_radians", motion_filter.max_angle_rad, 0.0, 3.2, DEG(1.0), "or after this much turn (rad)"),
    F32(30, "submaps.resolution", submaps.resolution_m, 0.005, 1.0, 0.05, "grid cell edge (m)"),
    U32(31, "submaps.num_range_data", submaps.num_range_data, 2, 100000, 30, "scans per submap"),
    U32(32, "submaps.max_cells_side", submaps.max_cells_side, 32, 8192, 1024, "capacity: active submap side (cells)"),
    F32(33, "submaps.hit_probability", submaps.hit_probability, 0.5001, 0.9, 0.7, "occupancy after one hit"),
    F32(34, "submaps.miss_probability", submaps.miss_probability, 0.1, 0.4999, 0.4, "occupancy after one miss"),
    U32(37, "real_time_correlative_scan_matcher.recent_scans", local.recent_scans, 0, 256, 0, "local search target: 0 the submap, K the likelihood field of the last K nodes"),
    F32(38, "real_time_correlative_scan_matcher.field_sigma", local.field_sigma_m, 0.005, 1.0, 0.1, "likelihood field: Gaussian sigma around each point (m)"),
    F32(39, "real_time_correlative_scan_matcher.field_angular_step", local.field_angular_step_rad, 0.0005, 0.2, DEG(0.5), "likelihood field search: angular step (rad)"),
    F32(40, "real_time_correlative_scan_matcher.linear_search_window", local.linear_search_window_m, 0.0, 2.0, 0.3, "local search window +- (m)"),
    F32(41, "real_time_correlative_scan_matcher.angular_search_window", local.angular_search_window_rad, 0.0, 1.6, 0.3, "local search window +- (rad)"),
    F32(42, "real_time_correlative_scan_matcher.translation_delta_cost_weight", local.translation_delta_cost_weight, 0.0, 1e6, 2.0, "penalty on translation away from odometry"),
    F32(43, "real_time_correlative_scan_matcher.rotation_delta_cost_weight", local.rotation_delta_cost_weight, 0.0, 1e6, 2.0, "penalty on rotation away from odometry"),
    F32(44, "ceres_scan_matcher.occupied_space_weight", local.occupied_space_weight, 0.0, 1e6, 1.0, "refinement: weight of the map fit"),
    F32(45, "ceres_scan_matcher.translation_weight", local.translation_weight, 0.0, 1e6, 10.0, "refinement: pull toward the search result"),
    F32(46, "ceres_scan_matcher.rotation_weight", local.rotation_weight, 0.0, 1e6, 40.0, "refinement: pull toward the search result"),
    U32(47, "ceres_scan_matcher.max_num_iterations", local.max_num_iterations, 0, 200, 20, "refinement iterations"),
    U32(48, "ceres_scan_matcher.translation_anchor", local.translation_anchor, 0, 1, 1, "refinement's translation prior: 0 search result, 1 motion prediction"),
    U32(49, "real_time_correlative_scan_matcher.field_cells_side", local.field_cells_side, 32, 4096, 512, "capacity: side of the likelihood field (cells), at most submaps.max_cells_side"),
    F32(50, "constraint_builder.sampling_ratio", constraint_builder.sampling_ratio, 0.0, 1.0, 0.3, "fraction of nodes tried for loop closure"),
    F32(51, "constraint_builder.max_constraint_distance", constraint_builder.max_constraint_distance_m, 0.0, 1000.0, 15.0, "submaps farther than this are not searched (m)"),
    F32(52, "constraint_builder.min_score", constraint_builder.min_score, 0.1, 0.99, 0.65, "loop-closure acceptance score"),
    F32(53, "constraint_builder.fast_correlative_scan_matcher.linear_search_window", constraint_builder.linear_search_window_m, 0.1, 50.0, 7.0, "branch-and-bound window +- (m)"),
    F32(54, "constraint_builder.fast_correlative_scan_matcher.angular_search_window", constraint_builder.angular_search_window_rad, 0.0, 3.15, DEG(30.0), "branch-and-bound window +- (rad)"),
    U32(55, "constraint_builder.fast_correlative_scan_matcher.branch_and_bound_depth", constraint_builder.branch_and_bound_depth, 1, 12, 7, "max-pooled levels"),
    F32(56, "constraint_builder.loop_closure_translation_weight", constraint_builder.loop_closure_translation_weight, 0.0, 1e9, 400.0, "information (1/sigma^2, 1/m^2) of loop-closure translation"),
    F32(57, "constraint_builder.loop_closure_rotation_weight", constraint_builder.loop_closure_rotation_weight, 0.0, 1e9, 3300.0, "information (1/rad^2) of loop-closure rotation"),
    F32(59, "constraint_builder.voxel_filter_size", constraint_builder.voxel_filter_size_m, 0.0, 2.0, 0.05, "voxel edge for loop-closure points (m)"),
    U32(60, "optimize_every_n_nodes", optimization.optimize_every_n_nodes, 0, 100000, 10, "global optimisation period in nodes, 0 = off"),
    F32(61, "optimization_problem.huber_scale", optimization.huber_scale, 1e-6, 1e9, 1.0, "Huber scale of loop closures, in standard deviations"),
    F32(62, "optimization_problem.local_slam_pose_translation_weight", optimization.local_slam_translation_weight, 0.0, 1e12, 10000.0, "information (1/m^2) of consecutive-node local SLAM translation"),
    F32(63, "optimization_problem.local_slam_pose_rotation_weight", optimization.local_slam_rotation_weight, 0.0, 1e12, 100000.0, "information (1/rad^2) of consecutive-node local SLAM rotation"),
    F32(64, "optimization_problem.odometry_translation_weight", optimization.odometry_translation_weight, 0.0, 1e12, 100.0, "information (1/m^2) of consecutive-node odometry translation"),
    F32(65, "optimization_problem.odometry_rotation_weight", optimization.odometry_rotation_weight, 0.0, 1e12, 2000.0, "information (1/rad^2) of consecutive-node odometry rotation"),
    U32(66, "optimization_problem.max_num_iterations", optimization.max_num_iterations, 1, 10000, 50, "solver iterations per optimisation"),
    U32(67, "optimization_problem.max_num_final_iterations", optimization.max_num_final_iterations, 0, 10000, 200, "solver iterations of the final optimisation"),
    F32(68, "optimization_problem.loop_residual_chi2", optimization.loop_residual_chi2, 0.0, 1e9, 9.0, "after each optimisation, loop closures above this chi^2 are switched off and the graph solved again, 0 = off"),
    U32(70, "constraint_builder.chain_half_length", constraint_builder.chain_half_length, 0, 1000, 10, "earlier nodes each side of a candidate rendered as its target"),
    U32(71, "constraint_builder.min_index_gap", constraint_builder.min_index_gap, 1, 1000000, 30, "nodes closer in sequence are not loop-closure candidates"),
    U32(72, "constraint_builder.grid_size", constraint_builder.grid_size_cells, 64, 4096, 512, "capacity: side of the rendered loop-closure target (cells)"),
    U32(73, "constraint_builder.final_sweep", constraint_builder.final_sweep, 0, 1, 0, "at finish, match every node not searched on the way, then optimise again"),
    F32(74, "constraint_builder.gate_chi2", constraint_builder.gate_chi2, 0.0, 1e6, 16.0, "loop closure refused when its offset from the graph's prediction has chi^2 above this (3 dof), 0 = off"),
    F32(75, "constraint_builder.gate_translation_sigma", constraint_builder.gate_translation_sigma_m, 0.001, 100.0, 0.1, "gate: translation sigma of the prediction with no travel (m)"),
    F32(76, "constraint_builder.gate_translation_drift", constraint_builder.gate_translation_drift, 0.0, 10.0, 0.005, "gate: translation sigma added per metre travelled"),
    F32(77, "constraint_builder.gate_rotation_sigma", constraint_builder.gate_rotation_sigma_rad, 0.0001, 10.0, 0.05, "gate: rotation sigma of the prediction with no travel (rad)"),
    F32(78, "constraint_builder.gate_rotation_drift", constraint_builder.gate_rotation_drift_rad, 0.0, 10.0, 0.0005, "gate: rotation sigma added per metre travelled (rad/m)"),
    F32(79, "constraint_builder.other_pass_travel", constraint_builder.other_pass_travel_m, 0.0, 1e6, 20.0, "second loop-closure candidate: at least this much travel from the node and the first candidate, 0 = index gap only (m)"),
    F32(80, "hector.resolution", hector.resolution_m, 0.005, 1.0, 0.025, "finest grid cell (m)"),
    U32(81, "hector.map_size", hector.map_size_cells, 64, 16384, 2048, "finest grid side (cells)"),
    U32(82, "hector.map_multi_res_levels", hector.levels, 1, 6, 3, "resolution levels"),
    F32(83, "hector.update_factor_free", hector.update_factor_free, 0.01, 0.499, 0.4, "free-cell update probability"),
    F32(84, "hector.update_factor_occupied", hector.update_factor_occupied, 0.501, 0.99, 0.9, "occupied-cell update probability"),
    F32(85, "hector.map_update_distance_thresh", hector.map_update_distance_m, 0.0, 10.0, 0.4, "map update after this travel (m)"),
    F32(86, "hector.map_update_angle_thresh", hector.map_update_angle_rad, 0.0, 6.3, 0.9, "map update after this turn (rad)"),
    U32(100, "rbpf.particles", rbpf.particles, 1, 1000, 30, "particle count"),
    F32(101, "rbpf.srr", rbpf.srr, 0.0, 10.0, 0.1, "odometry error: translation from translation"),
    F32(102, "rbpf.srt", rbpf.srt, 0.0, 10.0, 0.2, "odometry error: rotation from translation"),
    F32(103, "rbpf.str", rbpf.str, 0.0, 10.0, 0.1, "odometry error: translation from rotation"),
    F32(104, "rbpf.stt", rbpf.stt, 0.0, 10.0, 0.2, "odometry error: rotation from rotation"),
    F32(105, "rbpf.linearUpdate", rbpf.linear_update_m, 0.0, 10.0, 1.0, "filter update after this travel (m)"),
    F32(106, "rbpf.angularUpdate", rbpf.angular_update_rad, 0.0, 6.3, 0.5, "filter update after this turn (rad)"),
    F32(107, "rbpf.resampleThreshold", rbpf.resample_threshold, 0.0, 1.0, 0.5, "resample when Neff/N falls below"),
    F32(108, "rbpf.sigma", rbpf.sigma, 1e-4, 10.0, 0.05, "scan-matcher endpoint sigma"),
    F32(109, "rbpf.lsigma", rbpf.lsigma, 1e-4, 10.0, 0.075, "likelihood sigma"),
    F32(110, "rbpf.ogain", rbpf.ogain, 1e-3, 1000.0, 3.0, "likelihood smoothing gain"),
    U32(111, "rbpf.kernelSize", rbpf.kernel_size, 0, 8, 1, "matcher search kernel (cells)"),
    F32(112, "rbpf.lstep", rbpf.lstep, 1e-4, 1.0, 0.05, "matcher linear step (m)"),
    F32(113, "rbpf.astep", rbpf.astep, 1e-4, 1.0, 0.05, "matcher angular step (rad)"),
    U32(114, "rbpf.iterations", rbpf.iterations, 0, 50, 5, "matcher refinements"),
    F32(115, "rbpf.delta", rbpf.resolution_m, 0.005, 1.0, 0.05, "map cell (m)"),
    U32(116, "rbpf.map_size", rbpf.map_size_cells, 64, 16384, 1600, "map side (cells)"),
    F32(117, "rbpf.minimumScore", rbpf.minimum_score, 0.0, 100000.0, 0.0, "matched pose kept only above this score (sum over beams)"),
    F32(118, "rbpf.map_pool", rbpf.map_pool, 2.0, 1000.0, 8.0, "map tiles shared by all particles, in full maps"),
    U32(119, "rbpf.trajectory", rbpf.trajectory, 0, 1, 1, "node poses: 0 best particle's history, 1 weighted mean of all particles' histories"),
    F32(130, "health.low_score", health.low_score, 0.0, 1.0, 0.1, "health: a local match scoring below this counts as low-score"),
    F32(131, "health.low_score_rate_suspect", health.low_score_rate_suspect, 0.0, 1.0, 0.05, "health: suspect above this fraction of low-score nodes"),
    F32(132, "health.low_score_rate_broken", health.low_score_rate_broken, 0.0, 1.0, 0.2, "health: broken above this fraction of low-score nodes"),
    F32(133, "health.odom_chi2", health.odom_chi2, 0.0, 1e9, 11.3, "health: an odometry step disagreeing with matching beyond this chi^2 (odometry weights)"),
    F32(134, "health.odom_rate_suspect", health.odom_rate_suspect, 0.0, 1.0, 0.03, "health: suspect above this fraction of disagreeing steps"),
    F32(135, "health.odom_rate_broken", health.odom_rate_broken, 0.0, 1.0, 0.2, "health: broken above this fraction of disagreeing steps"),
    F32(136, "health.loop_chi2", health.loop_chi2, 0.0, 1e9, 9.0, "health: an accepted loop closure above this chi^2 after optimisation is strained"),
    F32(137, "health.loop_rate_suspect", health.loop_rate_suspect, 0.0, 1.0, 0.05, "health: suspect above this fraction of strained closures"),
    F32(138, "health.loop_rate_broken", health.loop_rate_broken, 0.0, 1.0, 0.15, "health: broken above this fraction of strained closures"),
    F32(139, "health.disputed_rate_suspect", health.disputed_rate_suspect, 0.0, 1.0, 0.15, "health: suspect above this fraction of matches refused by the gate or switched off"),
    F32(140, "health.disputed_rate_broken", health.disputed_rate_broken, 0.0, 1.0, 0.3, "health: broken above this fraction of matches refused by the gate or switched off"),
    U32(141, "health.loop_count_suspect", health.loop_count_suspect, 0, 1000000, 5, "health: suspect at this many strained loop closures whatever their rate, 0 = off"),
    U32(142, "real_time_correlative_scan_matcher.sparse_recent_scans", local.sparse_recent_scans, 0, 256, 10, "a scan whose predicted step exceeds sparse_step_translation or sparse_step_rotation is searched on the likelihood field of the last K nodes and refined toward the search result, 0 = off"),
    F32(143, "real_time_correlative_scan_matcher.sparse_step_translation", local.sparse_step_translation_m, 0.0, 100.0, 0.3, "a predicted step longer than this since the last scan is a sparse step (m)"),
    F32(144, "real_time_correlative_scan_matcher.sparse_step_rotation", local.sparse_step_rotation_rad, 0.0, 6.3, 0.3, "a predicted step turning more than this since the last scan is a sparse step (rad)"),
    F32(150, "pruning.redundant_distance", pruning.redundant_distance_m, 0.0, 100.0, 0.5, "a node is redundant when an earlier node lies this close, 0 = never retire nodes (m)"),
    F32(151, "pruning.redundant_angle", pruning.redundant_angle_rad, 0.0, 3.15, 0.5, "... and heading within this (rad)"),
    F32(152, "pruning.start_fill", pruning.start_fill, 0.0, 1.0, 0.5, "redundant nodes are retired once nodes, stored points or constraints fill this fraction of their capacity, 0 = from the start"),
    F32(160, "health.neff_collapse", health.neff_collapse, 0.0, 1.0, 0.1, "health (RBPF): a filter update whose effective sample size falls below this fraction of the particles is a collapse"),
    F32(161, "health.neff_rate_suspect", health.neff_rate_suspect, 0.0, 1.0, 0.05, "health (RBPF): suspect above this fraction of collapsed updates"),
    F32(162, "health.neff_rate_broken", health.neff_rate_broken, 0.0, 1.0, 0.2, "health (RBPF): broken above this fraction of collapsed updates"),
    F32(163, "health.hector_low_score", health.hector_low_score, 0.0, 1.0, 0.5, "health (Hector): a scan whose mean occupancy at its matched points is below this counts as low-score (0.5 = unknown: the points lie where the map has seen free space)"),
};

#define NUM_KEYS ((uint32_t)(sizeof(k_keys) / sizeof(k_keys[0])))

const rs_config_key_t *rs_config_keys(uint32_t *count)
{
    if (count != NULL) {
        *count = NUM_KEYS;
    }
    return k_keys;
}

const rs_config_key_t *rs_config_find(const char *name)
{
    if (name == NULL) {
        return NULL;
    }
    for (uint32_t i = 0; i < NUM_KEYS; ++i) {
        if (strcmp(k_keys[i].name, name) == 0) {
            return &k_keys[i];
        }
    }
    return NULL;
}

const rs_config_key_t *rs_config_find_id(uint16_t id)
{
    for (uint32_t i = 0; i < NUM_KEYS; ++i) {
        if (k_keys[i].id == id) {
            return &k_keys[i];
        }
    }
    return NULL;
}

static double read_field(const rs_config_t *cfg, const rs_config_key_t *key)
{
    const uint8_t *base = (const uint8_t *)cfg + key->offset;
    if (key->type == RS_CONFIG_F32) {
        float v;
        memcpy(&v, base, sizeof v);
        return (double)v;
    }
    uint32_t u;
    memcpy(&u, base, sizeof u);
    return (double)u;
}

static void write_field(rs_config_t *cfg, const rs_config_key_t *key, double value)
{
    uint8_t *base = (uint8_t *)cfg + key->offset;
    if (key->type == RS_CONFIG_F32) {
        float v = (float)value;
        memcpy(base, &v, sizeof v);
    } else {
        uint32_t u = (uint32_t)value;
        memcpy(base, &u, sizeof u);
    }
}

void rs_config_default(rs_config_t *cfg)
{
    RS_ASSERT(cfg != NULL);
    memset(cfg, 0, sizeof *cfg);
    for (uint32_t i = 0; i < NUM_KEYS; ++i) {
        write_field(cfg, &k_keys[i], k_keys[i].default_value);
    }
}

static int value_fits(const rs_config_key_t *key, double value)
{
    if (!isfinite(value) || value < key->min_value || value > key->max_value) {
        return 0;
    }
    if (key->type == RS_CONFIG_U32 && floor(value) != value) {
        return 0;
    }
    return 1;
}

rs_status_t rs_config_set(rs_config_t *cfg, const char *name, double value)
{
    RS_VERIFY(cfg != NULL && name != NULL, RS_ERR_INVALID_ARG);
    const rs_config_key_t *key = rs_config_find(name);
    RS_VERIFY(key != NULL, RS_ERR_NOT_FOUND);
    RS_VERIFY(value_fits(key, value), RS_ERR_BAD_CONFIG);
    write_field(cfg, key, value);
    return RS_OK;
}

rs_status_t rs_config_get(const rs_config_t *cfg, const char *name, double *value)
{
    RS_VERIFY(cfg != NULL && name != NULL && value != NULL, RS_ERR_INVALID_ARG);
    const rs_config_key_t *key = rs_config_find(name);
    RS_VERIFY(key != NULL, RS_ERR_NOT_FOUND);
    *value = read_field(cfg, key);
    return RS_OK;
}

rs_status_t rs_config_validate(const rs_config_t *cfg, const char **bad_key)
{
    const char *dummy;
    const char **bad = bad_key != NULL ? bad_key : &dummy;
    *bad = NULL;
    RS_VERIFY(cfg != NULL, RS_ERR_INVALID_ARG);
    for (uint32_t i = 0; i < NUM_KEYS; ++i) {
        if (!value_fits(&k_keys[i], read_field(cfg, &k_keys[i]))) {
            *bad = k_keys[i].name;
            return RS_ERR_BAD_CONFIG;
        }
    }
    if (!(cfg->filter.min_range_m < cfg->filter.max_range_m)) {
        *bad = "min_range";
        return RS_ERR_BAD_CONFIG;
    }
    /* A submap narrower than a few metres cannot hold enough structure to match against. */
    if ((double)cfg->submaps.max_cells_side * cfg->submaps.resolution_m < 2.0) {
        *bad = "submaps.max_cells_side";
        return RS_ERR_BAD_CONFIG;
    }
    return RS_OK;
}

const char *rs_strerror(rs_status_t status)
{
    switch (status) {
    case RS_ERR_INVALID_ARG: return "invalid argument";
    case RS_ERR_NO_MEMORY: return "arena too small";
    case RS_ERR_CAPACITY: return "capacity exhausted";
    case RS_ERR_BAD_CONFIG: return "invalid configuration";
    case RS_ERR_BAD_INPUT: return "unusable input";
    case RS_ERR_TIME: return "time stamp went backwards";
    case RS_ERR_NOT_FOUND: return "not found";
    case RS_ERR_PARSE: return "malformed input";
    case RS_ERR_CRC: return "checksum mismatch";
    case RS_ERR_TRUNCATED: return "truncated input";
    case RS_ERR_UNSUPPORTED: return "not supported";
    case RS_ERR_WRONG_SENSOR: return "profile is for another sensor";
    case RS_ERR_VERSION: return "unknown format version";
    case RS_ERR_IO: return "input/output error";
    case RS_ERR_TIMEOUT: return "timed out";
    case RS_ERR_STATE: return "invalid in current state";
    case RS_ERR_DIVERGED: return "solver diverged";
    default: return status >= 0 ? "ok" : "unknown error";
    }
}

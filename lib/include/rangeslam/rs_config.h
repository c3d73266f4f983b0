/*
 * rangeslam — configuration: every tunable parameter and every capacity of the core.
 *
 * The key table (rs_config_keys) is the one definition of the parameter schema: dotted names
 * (Cartographer's where the meaning is the same), types, bounds, defaults and a one-line doc.
 * The profile format, the YAML loader and the tuner's search spaces all use these names.
 *
 * A zero-initialised rs_config_t is not valid: start from rs_config_default().
 */
#ifndef RANGESLAM_RS_CONFIG_H
#define RANGESLAM_RS_CONFIG_H

#include "rs_types.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum rs_algorithm {
    RS_ALGORITHM_GRAPH = 0,  /* submaps + pose graph with loop closure (default) */
    RS_ALGORITHM_HECTOR = 1, /* multi-resolution Gauss-Newton scan-to-map, no loop closure */
    RS_ALGORITHM_RBPF = 2    /* Rao-Blackwellized particle filter (GMapping-style) */
} rs_algorithm_t;

/* Which node poses the RBPF reports (rbpf.trajectory). */
typedef enum rs_rbpf_trajectory {
    RS_RBPF_TRAJECTORY_BEST = 0, /* the history of the particle with the highest run-long weight (GMapping) */
    RS_RBPF_TRAJECTORY_MEAN = 1  /* the weighted mean of every particle's history (default) */
} rs_rbpf_trajectory_t;

typedef struct rs_range_filter_config {
    float min_range_m;             /* beams closer than this are dropped */
    float max_range_m;             /* beams farther than this are dropped */
    float voxel_filter_size_m;     /* 0 disables; one point kept per voxel (the first seen) */
    float min_amplitude;           /* 0 disables; beams with amplitude below are dropped (scan's units) */
    float flying_pixel_max_jump_m; /* 0 disables; mixed pixels between two surfaces are dropped */
} rs_range_filter_config_t;

typedef struct rs_motion_filter_config {
    float max_time_s;     /* a scan is kept at least this often */
    float max_distance_m; /* ... or after this much travel */
    float max_angle_rad;  /* ... or after this much turn */
} rs_motion_filter_config_t;

typedef struct rs_submap_config {
    float resolution_m;
    uint32_t num_range_data;   /* scans inserted before a new submap starts */
    uint32_t max_cells_side;   /* capacity: an active submap is at most this many cells square */
    float hit_probability;
    float miss_probability;
} rs_submap_config_t;

typedef struct rs_local_matcher_config {
    float linear_search_window_m;  /* real-time correlative search, +-window */
    float angular_search_window_rad;
    float translation_delta_cost_weight;
    float rotation_delta_cost_weight;
    float occupied_space_weight;   /* Gauss-Newton refinement weights */
    float translation_weight;
    float rotation_weight;
    uint32_t max_num_iterations;
    uint32_t translation_anchor;   /* rs_translation_anchor_t */
    /* Search target: 0 = the older active submap; K > 0 = a likelihood field (Gaussian of
     * field_sigma_m around every point) of the last K nodes, searched exhaustively by
     * branch-and-bound at field_angular_step_rad, then refined on the submap. */
    uint32_t recent_scans;
    float field_sigma_m;
    float field_angular_step_rad;
    uint32_t field_cells_side;     /* capacity: side of the likelihood field (cells), at most the submap's */
    /* Sparse steps: when the motion predicted since the last scan is longer than
     * sparse_step_translation_m or turns more than sparse_step_rotation_rad, the prediction alone
     * says little about where the scan is and the submap is stretched over metres of drift, so that
     * scan is searched on the likelihood field of the last sparse_recent_scans nodes (when
     * recent_scans is 0) and refined toward the search result, not the prediction.
     * sparse_recent_scans 0 = off (every scan as configured). */
    uint32_t sparse_recent_scans;
    float sparse_step_translation_m;
    float sparse_step_rotation_rad;
} rs_local_matcher_config_t;

typedef enum rs_translation_anchor {
    RS_ANCHOR_SEARCH = 0,     /* the refinement's translation prior is the correlative search result */
    RS_ANCHOR_PREDICTION = 1  /* ... is the motion prediction (odometry), as in Cartographer */
} rs_translation_anchor_t;

typedef struct rs_constraint_builder_config {
    float sampling_ratio;           /* fraction of nodes searched against each nearby submap */
    float max_constraint_distance_m;
    float min_score;                /* branch-and-bound prunes below this */
    float linear_search_window_m;   /* fast correlative (branch-and-bound) window */
    float angular_search_window_rad;
    uint32_t branch_and_bound_depth;
    float loop_closure_translation_weight;
    float loop_closure_rotation_weight;
    float voxel_filter_size_m;           /* coarser point set for loop closure */
    uint32_t chain_half_length; /* nodes each side of a candidate rendered into its target */
    uint32_t min_index_gap;     /* nodes this close in sequence are never candidates */
    uint32_t grid_size_cells;   /* capacity: side of the rendered target grid */
    uint32_t final_sweep;       /* 1: at finish, every node not searched is matched once */
    /* Verification against the graph's prediction (docs/core.md): a match is refused when its
     * offset from where the current graph puts the node has chi^2 above gate_chi2 (0 = off), with
     * sigma = gate_*_sigma + gate_*_drift x d, d the graph distance (travel along the graph, loop
     * closures counting nothing) from the candidate to the node; the search windows are that gate. */
    float gate_chi2;
    float gate_translation_sigma_m;
    float gate_translation_drift;    /* m of sigma per m travelled */
    float gate_rotation_sigma_rad;
    float gate_rotation_drift_rad;   /* rad of sigma per m travelled */
    float other_pass_travel_m;       /* the second candidate is at least this far in travel from ni and the first */
} rs_constraint_builder_config_t;

typedef struct rs_optimization_config {
    uint32_t optimize_every_n_nodes; /* 0 disables global optimisation */
    float huber_scale;
    float local_slam_translation_weight;
    float local_slam_rotation_weight;
    float odometry_translation_weight;
    float odometry_rotation_weight;
    uint32_t max_num_iterations;
    uint32_t max_num_final_iterations;
    /* After each optimisation, loop closures whose chi^2 (in their own information) exceeds this
     * are switched off and the graph is solved again; 0 = off. */
    float loop_residual_chi2;
} rs_optimization_config_t;

typedef struct rs_hector_config {
    float resolution_m;      /* finest level */
    uint32_t map_size_cells; /* square map side at the finest level */
    uint32_t levels;
    float update_factor_free;
    float update_factor_occupied;
    float map_update_distance_m;
    float map_update_angle_rad;
} rs_hector_config_t;

typedef struct rs_rbpf_config {
    uint32_t particles;
    float srr, srt, str, stt;
    float linear_update_m;
    float angular_update_rad;
    float resample_threshold;
    float sigma;
    float lsigma;
    float ogain;
    uint32_t kernel_size;
    float lstep;
    float astep;
    uint32_t iterations;
    float resolution_m;
    uint32_t map_size_cells;
    float minimum_score;   /* a particle keeps its odometry sample when the match scores lower */
    float map_pool;        /* shared map tiles, in full maps (>= 2) */
    uint32_t trajectory;   /* rs_rbpf_trajectory_t: which node poses are reported */
} rs_rbpf_config_t;

/* Thresholds of the map-health verdict (rs_slam_stats_t.health; docs/core.md). Rates are
 * fractions of nodes (or of accepted loop closures); "suspect" at the first, "broken" at the second. */
typedef struct rs_health_config {
    float low_score;              /* a local match scoring below this is a low-score match */
    float low_score_rate_suspect;
    float low_score_rate_broken;
    float odom_chi2;              /* an odometry step disagreeing beyond this chi^2 (odometry weights) */
    float odom_rate_suspect;
    float odom_rate_broken;
    float loop_chi2;              /* an accepted closure above this chi^2 after optimisation is strained */
    float loop_rate_suspect;
    float loop_rate_broken;
    float disputed_rate_suspect;  /* matches refused or switched off, per match that passed min_score */
    float disputed_rate_broken;
    uint32_t loop_count_suspect;  /* suspect also at this many strained closures, whatever the rate; 0 = off */
    float neff_collapse;          /* RBPF: an update whose Neff / N falls below this is a collapse */
    float neff_rate_suspect;      /* ... per filter update (at least 20) */
    float neff_rate_broken;
    float hector_low_score;       /* Hector: a scan whose mean occupancy at its matched points is below this is low-score */
} rs_health_config_t;

/* Redundant-node retirement (graph front-end; docs/core.md): once the graph fills past start_fill
 * of any capacity, a node that has left the local window is retired when an earlier pass left a
 * node within redundant_distance and redundant_angle of it. Its edges are composed onto its
 * neighbours, its scans are re-anchored to that earlier node, so memory grows with the area
 * mapped, not with the time driven. */
typedef struct rs_pruning_config {
    float redundant_distance_m; /* 0 = never retire */
    float redundant_angle_rad;
    float start_fill;           /* fraction of the fullest capacity (nodes, points, constraints) */
} rs_pruning_config_t;

typedef struct rs_config {
    uint32_t algorithm; /* rs_algorithm_t */
    uint32_t seed;
    uint32_t max_beams; /* capacity: longest scan accepted */
    uint32_t max_nodes; /* capacity: trajectory nodes kept */
    uint32_t max_constraints;
    uint32_t max_stored_points; /* capacity: filtered points kept for loop closure and rendering */
    rs_range_filter_config_t filter;
    rs_motion_filter_config_t motion_filter;
    rs_submap_config_t submaps;
    rs_local_matcher_config_t local;
    rs_constraint_builder_config_t constraint_builder;
    rs_optimization_config_t optimization;
    rs_hector_config_t hector;
    rs_rbpf_config_t rbpf;
    rs_health_config_t health;
    rs_pruning_config_t pruning;
} rs_config_t;

/* FILLS *cfg with the documented defaults (see rs_config_keys). Never fails. */
void rs_config_default(rs_config_t *cfg);

/* Checks every field against its bounds and the cross-field rules (e.g. min_range < max_range).
 * Returns RS_OK or RS_ERR_BAD_CONFIG; when bad_key is not NULL it receives the offending key's
 * name (a static string). O(number of keys). */
rs_status_t rs_config_validate(const rs_config_t *cfg, const char **bad_key);

typedef enum rs_config_type {
    RS_CONFIG_F32 = 0,
    RS_CONFIG_U32 = 1
} rs_config_type_t;

/* One parameter of the schema. `id` is stable forever: the binary profile format uses it. */
typedef struct rs_config_key {
    uint16_t id;
    const char *name;
    rs_config_type_t type;
    uint16_t offset; /* byte offset in rs_config_t */
    double min_value;
    double max_value;
    double default_value;
    const char *doc;
} rs_config_key_t;

/* The schema: a static table of *count entries, sorted by id. Never NULL. */
const rs_config_key_t *rs_config_keys(uint32_t *count);

/* Looks a key up by dotted name or id; NULL when unknown. */
const rs_config_key_t *rs_config_find(const char *name);
const rs_config_key_t *rs_config_find_id(uint16_t id);

/* Sets one field from its value as a number. Returns RS_ERR_NOT_FOUND for an unknown key and
 * RS_ERR_BAD_CONFIG (cfg untouched) for a value outside the key's bounds or a fraction given to
 * an integer key. */
rs_status_t rs_config_set(rs_config_t *cfg, const char *name, double value);

/* Reads one field as a double; RS_ERR_NOT_FOUND for an unknown key. */
rs_status_t rs_config_get(const rs_config_t *cfg, const char *name, double *value);

#ifdef __cplusplus
}
#endif

#endif /* RANGESLAM_RS_CONFIG_H */

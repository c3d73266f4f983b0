/* On-device range filter: turns a raw rs_scan_t into points in the sensor frame. */
#ifndef RS_INTERNAL_RANGE_FILTER_H
#define RS_INTERNAL_RANGE_FILTER_H

#include "internal/arena.h"
#include "rangeslam/rs_config.h"

typedef struct rs_point2f {
    float x_m;
    float y_m;
} rs_point2f_t;

typedef struct rs_filter_counts {
    uint64_t beams_in;
    uint64_t invalid;      /* NaN, infinite, zero or negative range */
    uint64_t no_return;    /* at or beyond the scan's declared max_range_m */
    uint64_t out_of_range;
    uint64_t low_amplitude;
    uint64_t flying_pixel;
    uint64_t voxel_merged;
} rs_filter_counts_t;

typedef struct rs_range_filter {
    rs_range_filter_config_t cfg;
    uint32_t max_beams;
    uint32_t table_mask;  /* voxel hash table size - 1 (power of two) */
    uint64_t *table;      /* voxel keys of the current call, 0 = empty */
    uint8_t *keep;        /* per-beam scratch */
} rs_range_filter_t;

/* Reserves the filter's scratch (O(max_beams)) from the arena. RS_ERR_NO_MEMORY when short. */
rs_status_t rs_range_filter_init(rs_range_filter_t *f, const rs_range_filter_config_t *cfg,
                                 uint32_t max_beams, rs_arena_t *arena);

/* FILLS points[0..n) (capacity max_beams) with the beams that pass, in beam order, and adds to
 * *counts. Returns n, or RS_ERR_BAD_INPUT when scan has more than max_beams beams. */
rs_status_t rs_range_filter_apply(rs_range_filter_t *f, const rs_scan_t *scan,
                                  rs_point2f_t *points, rs_filter_counts_t *counts);

/* Keeps the first point of every voxel_size square, in place and in order; returns the new
 * count. Uses f's hash table; n must be <= max_beams. voxel_size <= 0 keeps all. */
uint32_t rs_voxel_filter(rs_range_filter_t *f, rs_point2f_t *points, uint32_t n, float voxel_size_m);

#endif

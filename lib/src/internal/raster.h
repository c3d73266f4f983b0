/* Rendering of a global map raster (rs_map_raster_t) from scans at their final poses:
 * log-odds accumulation in the caller's int16 scratch, then the ROS trinary threshold. */
#ifndef RS_INTERNAL_RASTER_H
#define RS_INTERNAL_RASTER_H

#include "internal/range_filter.h"
#include "rangeslam/rs_slam.h"

/* Bounds accumulator: start empty, extend with every pose and point, then size a raster. */
typedef struct rs_bounds {
    double min_x, min_y, max_x, max_y;
    uint32_t empty;
} rs_bounds_t;

void rs_bounds_reset(rs_bounds_t *b);
void rs_bounds_extend(rs_bounds_t *b, double x_m, double y_m);
/* FILLS width/height/origin/resolution of r; RS_ERR_STATE when the bounds are empty. */
rs_status_t rs_bounds_to_raster(const rs_bounds_t *b, float res_m, uint32_t margin_cells,
                                rs_map_raster_t *r);

/* Zeroes the scratch. */
rs_status_t rs_raster_begin(rs_map_raster_t *r);
/* Adds one scan (robot-frame points) seen from `pose`: misses along rays, hits at endpoints. */
void rs_raster_add_scan(rs_map_raster_t *r, rs_pose2_t pose, const rs_point2f_t *points, uint32_t n);
/* Thresholds the accumulated log-odds into r->cells (0 occupied, 254 free, 205 unknown). */
void rs_raster_end(rs_map_raster_t *r);

#endif

/*
 * rangeslam — differential-drive wheel odometry from encoder counts.
 *
 * Runs on the device and on the host: no heap, no clock, no global state; the instance is a plain
 * struct the caller owns. Each update takes the two raw counter readings, unwraps them (counters of
 * any width 1..64 bits, wrap-around in either direction), turns them into wheel arc lengths and
 * integrates the pose with the midpoint rule:
 *
 *     d_l = r * phi_l,  d_r = r * phi_r            (phi = wheel rotation in radians since last update)
 *     d   = (d_l + d_r) / 2,  dtheta = (d_r - d_l) / (2 * half_axle)
 *     x  += d * cos(theta + dtheta / 2),  y += d * sin(theta + dtheta / 2),  theta += dtheta
 *
 * Frame: x forward, y left, theta counter-clockwise; a positive count delta means the wheel rolled
 * forward (flip the sign of a counter in the caller if its encoder counts the other way).
 * Constant wheel speeds over a step give a regular polygon inscribed in the true circle of radius
 * d / (2 sin(dtheta / 2)) per step: exact at every update for straight lines and pure rotations.
 */
#ifndef RANGESLAM_RS_DIFFDRIVE_H
#define RANGESLAM_RS_DIFFDRIVE_H

#include <stdint.h>

#include "rangeslam/rs_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/*
 * The robot's geometry and encoders. Give the encoder resolution either as counts_per_rev or as
 * deg_per_count (exactly one of the two non-zero).
 */
typedef struct rs_diffdrive_config {
    double wheel_radius_m;  /* > 0 */
    double half_axle_m;     /* > 0: half the distance between the two wheels' contact points */
    double counts_per_rev;  /* encoder counts per wheel revolution, or 0 */
    double deg_per_count;   /* degrees of wheel rotation per count, or 0 */
    uint32_t counter_bits;  /* width of the hardware counter, 1..64; 0 means 32 */
} rs_diffdrive_config_t;

/* The odometry state. Fields are readable; change them only through the functions below. */
typedef struct rs_diffdrive {
    rs_diffdrive_config_t cfg;
    double rad_per_count;   /* derived from cfg at init */
    uint64_t counter_mask;  /* 2^counter_bits - 1 */
    uint64_t last_left;     /* last raw readings, masked */
    uint64_t last_right;
    uint32_t has_last;      /* 0 until the first reading */
    rs_pose2_t pose;        /* integrated pose of the axle midpoint in the odometry frame */
    double distance_m;      /* total path length of the axle midpoint (absolute, both directions) */
    uint64_t updates;       /* number of integrated steps */
} rs_diffdrive_t;

/*
 * Checks cfg and FILLS *dd with a fresh state at pose `start`. The first rs_diffdrive_update()
 * after init only latches the counters (no motion).
 * Returns RS_OK, or RS_ERR_INVALID_ARG for NULL pointers, a non-positive or non-finite radius or
 * half axle, a counter width above 64, or not exactly one valid encoder resolution; *dd is left
 * untouched on error. Cost: O(1).
 */
rs_status_t rs_diffdrive_init(rs_diffdrive_t *dd, const rs_diffdrive_config_t *cfg, rs_pose2_t start);

/*
 * Signed count difference cur - prev of a counter that is `bits` wide, unwrapped: the result lies in
 * [-2^(bits-1), 2^(bits-1)), i.e. the shorter way round. Only the low `bits` bits of prev and cur are
 * used, so sign-extended readings of narrow counters work. bits must be 1..64. Cost: O(1).
 */
int64_t rs_diffdrive_count_delta(uint64_t prev, uint64_t cur, uint32_t bits);

/*
 * Feeds one pair of raw counter readings and integrates the motion since the previous pair.
 * FILLS *pose_out with the new pose when pose_out is not NULL.
 * Returns 1 when a step was integrated, 0 for the first reading after init (counters latched only),
 * RS_ERR_INVALID_ARG when dd is NULL. Between two readings each wheel must have turned by less than
 * half the counter range (otherwise the wrap-around is ambiguous and the shorter way is taken).
 * Cost: O(1), one sin and one cos.
 */
rs_status_t rs_diffdrive_update(rs_diffdrive_t *dd, uint64_t left_counts, uint64_t right_counts,
                                rs_pose2_t *pose_out);

/*
 * Integrates one step given directly as wheel arc lengths (metres, positive forward), e.g. from a
 * motor controller that already reports distances. Same midpoint rule; FILLS *pose_out when not NULL.
 * Returns RS_OK, or RS_ERR_INVALID_ARG when dd is NULL or a distance is not finite. Cost: O(1).
 */
rs_status_t rs_diffdrive_step_m(rs_diffdrive_t *dd, double left_m, double right_m, rs_pose2_t *pose_out);

/*
 * Pure helper: the pose reached from `pose` after wheel arc lengths left_m and right_m with the given
 * half axle (midpoint rule, theta wrapped to [-pi, pi]). Cost: O(1).
 */
rs_pose2_t rs_diffdrive_integrate(rs_pose2_t pose, double left_m, double right_m, double half_axle_m);

#ifdef __cplusplus
}
#endif

#endif /* RANGESLAM_RS_DIFFDRIVE_H */

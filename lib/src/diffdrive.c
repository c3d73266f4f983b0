/* Differential-drive wheel odometry: counter unwrapping and midpoint integration. */
#include "rangeslam/rs_diffdrive.h"

#include <math.h>

#include "internal/math2d.h"

static int rs_dd_positive(double v)
{
    return isfinite(v) && v > 0.0;
}

rs_status_t rs_diffdrive_init(rs_diffdrive_t *dd, const rs_diffdrive_config_t *cfg, rs_pose2_t start)
{
    RS_VERIFY(dd != NULL && cfg != NULL, RS_ERR_INVALID_ARG);
    RS_VERIFY(rs_dd_positive(cfg->wheel_radius_m) && rs_dd_positive(cfg->half_axle_m), RS_ERR_INVALID_ARG);
    RS_VERIFY(cfg->counter_bits <= 64u, RS_ERR_INVALID_ARG);
    int has_cpr = cfg->counts_per_rev != 0.0;
    int has_dpc = cfg->deg_per_count != 0.0;
    RS_VERIFY(has_cpr != has_dpc, RS_ERR_INVALID_ARG);
    RS_VERIFY(has_cpr ? rs_dd_positive(cfg->counts_per_rev) : rs_dd_positive(cfg->deg_per_count),
              RS_ERR_INVALID_ARG);
    RS_VERIFY(isfinite(start.x_m) && isfinite(start.y_m) && isfinite(start.yaw_rad), RS_ERR_INVALID_ARG);

    rs_diffdrive_t s = {0};
    s.cfg = *cfg;
    if (s.cfg.counter_bits == 0u) {
        s.cfg.counter_bits = 32u;
    }
    s.rad_per_count = has_cpr ? 2.0 * RS_PI / cfg->counts_per_rev : cfg->deg_per_count * (RS_PI / 180.0);
    s.counter_mask = s.cfg.counter_bits == 64u ? UINT64_MAX : ((uint64_t)1 << s.cfg.counter_bits) - 1u;
    s.pose = start;
    s.pose.yaw_rad = rs_wrap_angle(start.yaw_rad);
    *dd = s;
    return RS_OK;
}

int64_t rs_diffdrive_count_delta(uint64_t prev, uint64_t cur, uint32_t bits)
{
    RS_ASSERT(bits >= 1u && bits <= 64u);
    uint64_t mask = bits == 64u ? UINT64_MAX : ((uint64_t)1 << bits) - 1u;
    /* Modular difference, then reinterpreted as a bits-wide two's complement number. */
    uint64_t d = (cur - prev) & mask;
    uint64_t half = (uint64_t)1 << (bits - 1u);
    if (d >= half) {
        /* d - 2^bits, computed without overflowing int64 */
        return -(int64_t)((mask - d)) - 1;
    }
    return (int64_t)d;
}

rs_pose2_t rs_diffdrive_integrate(rs_pose2_t pose, double left_m, double right_m, double half_axle_m)
{
    double d = 0.5 * (left_m + right_m);
    double dtheta = (right_m - left_m) / (2.0 * half_axle_m);
    double heading = pose.yaw_rad + 0.5 * dtheta;
    rs_pose2_t r = {pose.x_m + d * cos(heading), pose.y_m + d * sin(heading),
                    rs_wrap_angle(pose.yaw_rad + dtheta)};
    return r;
}

rs_status_t rs_diffdrive_step_m(rs_diffdrive_t *dd, double left_m, double right_m, rs_pose2_t *pose_out)
{
    RS_VERIFY(dd != NULL && isfinite(left_m) && isfinite(right_m), RS_ERR_INVALID_ARG);
    dd->pose = rs_diffdrive_integrate(dd->pose, left_m, right_m, dd->cfg.half_axle_m);
    dd->distance_m += fabs(0.5 * (left_m + right_m));
    dd->updates++;
    if (pose_out != NULL) {
        *pose_out = dd->pose;
    }
    return RS_OK;
}

rs_status_t rs_diffdrive_update(rs_diffdrive_t *dd, uint64_t left_counts, uint64_t right_counts,
                                rs_pose2_t *pose_out)
{
    RS_VERIFY(dd != NULL, RS_ERR_INVALID_ARG);
    left_counts &= dd->counter_mask;
    right_counts &= dd->counter_mask;
    if (!dd->has_last) {
        dd->last_left = left_counts;
        dd->last_right = right_counts;
        dd->has_last = 1u;
        if (pose_out != NULL) {
            *pose_out = dd->pose;
        }
        return 0;
    }
    int64_t dl = rs_diffdrive_count_delta(dd->last_left, left_counts, dd->cfg.counter_bits);
    int64_t dr = rs_diffdrive_count_delta(dd->last_right, right_counts, dd->cfg.counter_bits);
    dd->last_left = left_counts;
    dd->last_right = right_counts;
    double k = dd->rad_per_count * dd->cfg.wheel_radius_m;
    rs_status_t st = rs_diffdrive_step_m(dd, (double)dl * k, (double)dr * k, pose_out);
    return st < 0 ? st : 1;
}

/* Small SE(2) helpers, header-only so every module inlines them. */
#ifndef RS_INTERNAL_MATH2D_H
#define RS_INTERNAL_MATH2D_H

#include <math.h>

#include "rangeslam/rs_types.h"

static inline double rs_wrap_angle(double a)
{
    while (a > RS_PI) a -= 2.0 * RS_PI;
    while (a < -RS_PI) a += 2.0 * RS_PI;
    return a;
}

/* a * b: b expressed in a's frame, returned in a's parent frame. */
static inline rs_pose2_t rs_pose_compose(rs_pose2_t a, rs_pose2_t b)
{
    double c = cos(a.yaw_rad), s = sin(a.yaw_rad);
    rs_pose2_t r = {a.x_m + c * b.x_m - s * b.y_m, a.y_m + s * b.x_m + c * b.y_m,
                    rs_wrap_angle(a.yaw_rad + b.yaw_rad)};
    return r;
}

static inline rs_pose2_t rs_pose_inverse(rs_pose2_t a)
{
    double c = cos(a.yaw_rad), s = sin(a.yaw_rad);
    rs_pose2_t r = {-c * a.x_m - s * a.y_m, s * a.x_m - c * a.y_m, rs_wrap_angle(-a.yaw_rad)};
    return r;
}

/* a^-1 * b: b relative to a. */
static inline rs_pose2_t rs_pose_between(rs_pose2_t a, rs_pose2_t b)
{
    return rs_pose_compose(rs_pose_inverse(a), b);
}

static inline rs_pose2_t rs_pose_identity(void)
{
    rs_pose2_t r = {0.0, 0.0, 0.0};
    return r;
}

#endif

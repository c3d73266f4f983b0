/* Health evidence of the Hector and RBPF front-ends: see internal/step_evidence.h. */
#include "internal/step_evidence.h"

#include <math.h>
#include <string.h>

#include "internal/math2d.h"

void rs_step_evidence_init(rs_step_evidence_t *e, const rs_config_t *cfg, float low_score)
{
    memset(e, 0, sizeof *e);
    e->motion = cfg->motion_filter;
    e->w_t = cfg->optimization.odometry_translation_weight;
    e->w_r = cfg->optimization.odometry_rotation_weight;
    e->odom_chi2 = cfg->health.odom_chi2;
    e->low_score = low_score;
}

void rs_step_evidence_score(rs_step_evidence_t *e, float score)
{
    e->scored++;
    if (score < e->low_score) e->low++;
}

void rs_step_evidence_pose(rs_step_evidence_t *e, uint64_t stamp_us, rs_pose2_t pose, uint32_t has_odom,
                           rs_pose2_t odom)
{
    if (e->have_key) {
        const rs_pose2_t d = rs_pose_between(e->key_pose, pose);
        const double dt = (double)(stamp_us - e->key_stamp_us) * 1e-6;
        if (!(dt > e->motion.max_time_s || hypot(d.x_m, d.y_m) > e->motion.max_distance_m ||
              fabs(d.yaw_rad) > e->motion.max_angle_rad)) {
            return;
        }
        if (has_odom && e->key_has_odom) {
            const rs_pose2_t r = rs_pose_between(rs_pose_between(e->key_odom, odom), d);
            const double chi2 = e->w_t * (r.x_m * r.x_m + r.y_m * r.y_m) + e->w_r * r.yaw_rad * r.yaw_rad;
            e->steps++;
            if (chi2 > e->odom_chi2) e->disagreements++;
        }
    }
    e->have_key = 1u;
    e->key_has_odom = has_odom;
    e->key_stamp_us = stamp_us;
    e->key_pose = pose;
    e->key_odom = odom;
}

void rs_step_evidence_fill(const rs_step_evidence_t *e, rs_slam_stats_t *st)
{
    st->scored_nodes = e->scored;
    st->low_score_nodes = e->low;
    st->odom_steps = e->steps;
    st->odom_disagreements = e->disagreements;
}

/*
 * Health evidence of the front-ends without a pose graph (hector.c, rbpf.c): how often a scan's
 * match scores low, and how often the matched motion and the odometry disagree beyond the
 * odometry's noise model. The same rules as the graph front-end's own counters (graph.c), so the
 * verdict (slam.c, docs/core.md "Map health") reads every front-end alike:
 *   - a step is the motion between two poses the graph would have kept as consecutive nodes (the
 *     motion_filter.* keys, on the matched pose), because the odometry weights
 *     (optimization_problem.odometry_*_weight) are the information of one such step;
 *   - it disagrees when chi^2 = w_t |dt|^2 + w_r dyaw^2 of (odometry step)^-1 (matched step)
 *     exceeds health.odom_chi2;
 *   - a match is low-score below the front-end's threshold (its score's own scale: Hector's mean
 *     occupancy against health.hector_low_score, the RBPF's mean fit against health.low_score).
 * O(1) per call, no memory beyond the struct, deterministic.
 */
#ifndef RS_INTERNAL_STEP_EVIDENCE_H
#define RS_INTERNAL_STEP_EVIDENCE_H

#include "rangeslam/rs_config.h"
#include "rangeslam/rs_slam.h"

typedef struct rs_step_evidence {
    rs_motion_filter_config_t motion;
    double w_t, w_r;          /* odometry information per step (1/m^2, 1/rad^2) */
    double odom_chi2;
    float low_score;
    uint32_t have_key;        /* a step's start is held */
    uint32_t key_has_odom;
    uint64_t key_stamp_us;
    rs_pose2_t key_pose;      /* matched pose at the step's start */
    rs_pose2_t key_odom;
    uint32_t steps, disagreements, scored, low;
} rs_step_evidence_t;

/* FILLS *e from cfg with no evidence yet; a match scoring below low_score is low-score. */
void rs_step_evidence_init(rs_step_evidence_t *e, const rs_config_t *cfg, float low_score);

/* One matched scan's score (0..1, the front-end's own measure). */
void rs_step_evidence_score(rs_step_evidence_t *e, float score);

/* The matched pose of a scan at stamp_us and its odometry (has_odom 0: none). When the motion
 * since the step's start passes the motion filter, the step is graded and a new one starts. */
void rs_step_evidence_pose(rs_step_evidence_t *e, uint64_t stamp_us, rs_pose2_t pose, uint32_t has_odom,
                           rs_pose2_t odom);

/* Copies the counters into the stats' scored_nodes, low_score_nodes, odom_steps, odom_disagreements. */
void rs_step_evidence_fill(const rs_step_evidence_t *e, rs_slam_stats_t *st);

#endif

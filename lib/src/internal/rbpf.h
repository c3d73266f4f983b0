/* Introspection of the RBPF front-end beyond the common contract (frontend.h), for tests and
 * diagnostics. All O(1) except where noted; none changes the filter. */
#ifndef RS_INTERNAL_RBPF_H
#define RS_INTERNAL_RBPF_H

#include "internal/frontend.h"

/* Effective sample size 1 / sum(w^2) after the last filter update (particles before the first). */
double rs_rbpf_neff(const rs_rbpf_t *f);

/* Number of resamplings so far. */
uint32_t rs_rbpf_resamples(const rs_rbpf_t *f);

/* Index of the particle whose poses are the node list (highest accumulated log-likelihood). */
uint32_t rs_rbpf_best(const rs_rbpf_t *f);

/* Pre-search figures so far: scans searched, matches accepted (the odometry's prior), and
 * splits (the wide prior's match taken by alternate particles). Any pointer may be NULL. */
void rs_rbpf_search_counts(const rs_rbpf_t *f, uint32_t *searches, uint32_t *matched,
                           uint32_t *splits);

/* The shared map-tile pool: tiles it holds, the most in use after any update so far, and how
 * many particles were replaced by a copy of the best one because it ran short. Any pointer may
 * be NULL. */
void rs_rbpf_pool_counts(const rs_rbpf_t *f, uint32_t *capacity, uint32_t *peak_used,
                         uint32_t *collapses);

/* Current pose of particle i; RS_ERR_INVALID_ARG for i out of range. */
rs_status_t rs_rbpf_particle_pose(const rs_rbpf_t *f, uint32_t i, rs_pose2_t *pose);

/* Pose of particle i at node k of its own history; RS_ERR_INVALID_ARG for i or k out of range. */
rs_status_t rs_rbpf_particle_node(const rs_rbpf_t *f, uint32_t i, uint32_t k, rs_pose2_t *pose);

#endif

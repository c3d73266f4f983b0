/*
 * Local scan matching against a smooth likelihood field: a full-resolution max stack (level k
 * holds, at every cell, the max over the 2^k x 2^k cells above and right of it), so one lookup per
 * point bounds a box of offsets at any level, and an exact branch-and-bound over (yaw, x, y) with
 * the real-time correlative matcher's motion penalty.
 */
#ifndef RS_INTERNAL_FIELD_MATCH_H
#define RS_INTERNAL_FIELD_MATCH_H

#include "internal/fast_match.h"

/* Bytes of the levels 1..levels above a w x h field (level 0 is the field itself). */
size_t rs_field_stack_bytes(uint32_t w, uint32_t h, uint32_t levels);

/* Fills stack (rs_field_stack_bytes long, caller-owned) from f->cells. */
void rs_field_build_stack(const rs_grid8_t *f, uint32_t levels, uint8_t *stack);

/* Best discrete candidate over yaw = prior.yaw + a step (|a step| <= angular window) and cell
 * offsets within +- linear window: score = mean field value of the points (robot frame) that stay
 * inside the field over the whole window, times exp(-(wt |t| + wr |a step|)^2). Exact: every
 * pruned box is bounded from above. The scratch (caller-owned, from rs_bnb_scratch_init with
 * `levels`) is overwritten; nothing else is written. found = 0 when no point can be scored. */
rs_bnb_result_t rs_field_match(const rs_grid8_t *f, const uint8_t *stack, uint32_t levels,
                               const rs_point2f_t *points, uint32_t n, rs_pose2_t prior,
                               float linear_window_m, float angular_window_rad, double step,
                               float translation_cost_weight, float rotation_cost_weight,
                               rs_bnb_scratch_t *scratch);

#endif

/* A synthetic floor (line segments) and a robot driving a closed loop through it, for tests. */
#ifndef RS_TEST_SYNTH_WORLD_H
#define RS_TEST_SYNTH_WORLD_H

#include <stdint.h>

#include "rangeslam/rs_config.h"
#include "rangeslam/rs_types.h"

#define SYNTH_BEAMS 360u

typedef struct synth_scan {
    rs_scan_t scan;
    float ranges[SYNTH_BEAMS];
    rs_pose2_t truth;
    rs_pose2_t odom;
} synth_scan_t;

/* Fills scans[0..n) along a loop around an office-like floor (about 20 x 12 m), with odometry
 * noise drawn from `seed` (0 = perfect odometry). Returns n. */
uint32_t synth_make_run(synth_scan_t *scans, uint32_t n, uint32_t seed, double odom_noise);

/* FILLS *cfg with the defaults and the capacities a synthetic run needs (a laps-long floor inside
 * an 11.9 m range). */
void synth_small_config(rs_config_t *cfg);

/* Range from (x, y) along heading a to the nearest wall, or 0 when beyond max_range. */
float synth_cast(double x, double y, double a, double max_range);

#endif

/*
 * A simulated robot for hardware-free runs of the device runtime: a ~58 m2 apartment (walls and
 * furniture as line segments), a scripted loop through its rooms (drive, turn on the spot, back
 * to the start so loop closure can fire), and a 2D LiDAR ray-cast at `hz` with seeded range
 * noise. Deterministic: the same seed gives the same scans. Scans are counter-clockwise,
 * x forward, in the robot frame; the sensor sits at the robot origin.
 */
#ifndef RSHOST_SIM_WORLD_H
#define RSHOST_SIM_WORLD_H

#include "rangeslam/rs_types.h"

#ifdef __cplusplus
extern "C" {
#endif

#define RS_SIM_BEAMS 720u

typedef struct rs_sim {
    double hz;
    uint32_t laps;      /* loops of the route; 0 = for ever */
    uint32_t index;     /* scans produced */
    uint32_t rng;
    float range_noise_m;
    float max_range_m;
    float range_m[RS_SIM_BEAMS];
    double route_s;     /* duration of one lap */
} rs_sim_t;

/* FILLS *sim. hz > 0; laps 0 = endless. */
void rs_sim_init(rs_sim_t *sim, double hz, uint32_t laps, uint32_t seed);

/* Produces the next scan (FILLS *scan, which BORROWS sim's arrays until the next call) and the
 * true pose at its stamp. Returns 1, or 0 when the laps are done. O(beams x segments). */
int32_t rs_sim_next(rs_sim_t *sim, rs_scan_t *scan, rs_pose2_t *truth);

/* Total scans of the configured laps (0 when endless). */
uint32_t rs_sim_total_scans(const rs_sim_t *sim);

#ifdef __cplusplus
}
#endif

#endif /* RSHOST_SIM_WORLD_H */

/*
 * minimal_slam.c — the smallest complete use of the rangeslam core (rs_slam.h).
 *
 * A robot drives 1 m along x through a 6 m x 4 m rectangular room, one laser scan every 5 cm with
 * odometry. The program feeds the scans, finishes the trajectory and prints the final pose.
 *
 * Build against an installed rangeslam:
 *   cc -std=c11 minimal_slam.c -o minimal_slam $(pkg-config --cflags --libs rangeslam)
 * (static: add --static to pkg-config and -static to cc).
 * Exit status 0 when the estimate is within 10 cm of the truth.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include <rangeslam/rs_slam.h>

#define NUM_BEAMS 360u
#define NUM_SCANS 21u
#define STEP_M 0.05

/* Room walls: x in [-2, 4], y in [-2, 2]. Distance from (x, y) along `angle` to the first wall. */
static float wall_range_m(double x, double y, double angle)
{
    double dx = cos(angle), dy = sin(angle), best = 1e9;
    if (dx > 1e-9) best = fmin(best, (4.0 - x) / dx);
    if (dx < -1e-9) best = fmin(best, (-2.0 - x) / dx);
    if (dy > 1e-9) best = fmin(best, (2.0 - y) / dy);
    if (dy < -1e-9) best = fmin(best, (-2.0 - y) / dy);
    return (float)best;
}

int main(void)
{
    rs_config_t cfg;
    rs_config_default(&cfg);
    /* Small capacities: this run has a handful of nodes in a small room. */
    cfg.max_nodes = 64;
    cfg.max_constraints = 1024;
    cfg.max_stored_points = 20000;
    cfg.submaps.max_cells_side = 256;

    size_t need = rs_slam_mem_required(&cfg);
    if (need == 0) {
        fprintf(stderr, "invalid configuration\n");
        return 1;
    }
    void *arena = malloc(need); /* the caller owns the memory; the core never allocates */
    if (arena == NULL) {
        fprintf(stderr, "out of memory (%zu bytes)\n", need);
        return 1;
    }
    rs_slam_t *slam = NULL;
    rs_status_t st = rs_slam_init(&slam, &cfg, arena, need);
    if (st != RS_OK) {
        fprintf(stderr, "rs_slam_init: %s\n", rs_strerror(st));
        free(arena);
        return 1;
    }

    static float ranges[NUM_BEAMS];
    const float angle_min = (float)-RS_PI, increment = (float)(2.0 * RS_PI / NUM_BEAMS);
    for (uint32_t k = 0; k < NUM_SCANS; ++k) {
        double x = k * STEP_M;
        for (uint32_t i = 0; i < NUM_BEAMS; ++i) {
            ranges[i] = wall_range_m(x, 0.0, angle_min + i * (double)increment);
        }
        rs_scan_t scan = {.stamp_us = 100000ull * k, .num_beams = NUM_BEAMS, .angle_min_rad = angle_min,
                          .angle_increment_rad = increment, .range_m = ranges};
        rs_pose2_t odom = {.x_m = x, .y_m = 0.0, .yaw_rad = 0.0};
        st = rs_slam_add_scan(slam, &scan, &odom, NULL);
        if (st < 0) {
            fprintf(stderr, "scan %u: %s\n", (unsigned)k, rs_strerror(st));
            free(arena);
            return 1;
        }
    }
    st = rs_slam_finish(slam);
    if (st != RS_OK) {
        fprintf(stderr, "rs_slam_finish: %s\n", rs_strerror(st));
        free(arena);
        return 1;
    }

    rs_pose2_t pose = rs_slam_current_pose(slam);
    double truth_x = (NUM_SCANS - 1) * STEP_M;
    double err = hypot(pose.x_m - truth_x, pose.y_m);
    printf("nodes %u\n", (unsigned)rs_slam_num_nodes(slam));
    printf("pose x_m %.4f y_m %.4f yaw_rad %.4f\n", pose.x_m, pose.y_m, pose.yaw_rad);
    printf("error_m %.4f\n", err);
    free(arena);
    return err < 0.10 ? 0 : 2;
}

/* The simulated apartment, route and LiDAR of rangeslamd's sim:// sensor. */
#include <math.h>
#include <string.h>

#include "rshost/sim_world.h"

typedef struct seg {
    float x0, y0, x1, y1;
} seg_t;

/* 9 m x 6.5 m: living room west, bedroom north-east, kitchen south-east; doors 1 m wide. */
static const seg_t k_walls[] = {
    {0.0f, 0.0f, 9.0f, 0.0f}, {9.0f, 0.0f, 9.0f, 6.5f}, {9.0f, 6.5f, 0.0f, 6.5f}, {0.0f, 6.5f, 0.0f, 0.0f},
    {5.0f, 0.0f, 5.0f, 2.5f}, {5.0f, 3.5f, 5.0f, 6.5f},                       /* west | east, door y 2.5-3.5 */
    {5.0f, 3.6f, 6.5f, 3.6f}, {7.5f, 3.6f, 9.0f, 3.6f},                       /* bedroom | kitchen, door x 6.5-7.5 */
    {0.3f, 0.4f, 2.3f, 0.4f}, {2.3f, 0.4f, 2.3f, 1.2f}, {2.3f, 1.2f, 0.3f, 1.2f}, /* sofa */
    {2.0f, 4.6f, 3.2f, 4.6f}, {3.2f, 4.6f, 3.2f, 5.4f}, {3.2f, 5.4f, 2.0f, 5.4f}, {2.0f, 5.4f, 2.0f, 4.6f}, /* table */
    {8.2f, 0.0f, 8.2f, 2.2f}, {8.2f, 2.2f, 9.0f, 2.2f},                       /* kitchen counter */
    {5.6f, 5.0f, 7.2f, 5.0f}, {7.2f, 5.0f, 7.2f, 6.5f},                       /* bed */
    {4.2f, 6.5f, 4.2f, 6.0f}, {4.2f, 6.0f, 4.7f, 6.0f},                       /* shelf */
};
#define NUM_WALLS (sizeof k_walls / sizeof k_walls[0])

/* The route: waypoints driven in order at 0.35 m/s, turning on the spot at 0.8 rad/s. */
static const float k_route[][2] = {
    {1.5f, 2.6f}, {4.2f, 3.0f}, {6.0f, 3.0f}, {6.8f, 1.6f}, {7.0f, 3.0f}, {7.0f, 4.3f},
    {7.6f, 4.4f}, {7.0f, 3.0f}, {4.2f, 3.0f}, {3.0f, 3.6f}, {1.2f, 3.8f}, {1.5f, 2.6f},
};
#define NUM_ROUTE (sizeof k_route / sizeof k_route[0])
#define SPEED_M_S 0.35
#define TURN_RAD_S 0.8

static double heading(uint32_t i)
{
    return atan2((double)(k_route[i + 1][1] - k_route[i][1]), (double)(k_route[i + 1][0] - k_route[i][0]));
}

static double wrap(double a) { return atan2(sin(a), cos(a)); }

/* Phases of leg i: turn from the previous heading, then drive. */
static double leg_turn_s(uint32_t i)
{
    double prev = i == 0 ? heading(NUM_ROUTE - 2) : heading(i - 1);
    return fabs(wrap(heading(i) - prev)) / TURN_RAD_S;
}

static double leg_drive_s(uint32_t i)
{
    double dx = (double)(k_route[i + 1][0] - k_route[i][0]);
    double dy = (double)(k_route[i + 1][1] - k_route[i][1]);
    return sqrt(dx * dx + dy * dy) / SPEED_M_S;
}

static rs_pose2_t pose_at(double t)
{
    for (uint32_t i = 0; i + 1 < NUM_ROUTE; ++i) {
        double turn = leg_turn_s(i);
        double drive = leg_drive_s(i);
        double prev = i == 0 ? heading(NUM_ROUTE - 2) : heading(i - 1);
        if (t < turn) {
            double d = wrap(heading(i) - prev);
            rs_pose2_t p = {k_route[i][0], k_route[i][1], wrap(prev + d * t / turn)};
            return p;
        }
        t -= turn;
        if (t < drive || i + 2 == NUM_ROUTE) {
            double f = t < drive ? t / drive : 1.0;
            rs_pose2_t p = {k_route[i][0] + f * (k_route[i + 1][0] - k_route[i][0]),
                            k_route[i][1] + f * (k_route[i + 1][1] - k_route[i][1]), heading(i)};
            return p;
        }
        t -= drive;
    }
    rs_pose2_t p = {k_route[0][0], k_route[0][1], heading(0)};
    return p;
}

void rs_sim_init(rs_sim_t *sim, double hz, uint32_t laps, uint32_t seed)
{
    memset(sim, 0, sizeof *sim);
    sim->hz = hz > 0.0 ? hz : 10.0;
    sim->laps = laps;
    sim->rng = seed != 0u ? seed : 1u;
    sim->range_noise_m = 0.01f;
    sim->max_range_m = 12.0f;
    for (uint32_t i = 0; i + 1 < NUM_ROUTE; ++i) {
        sim->route_s += leg_turn_s(i) + leg_drive_s(i);
    }
}

uint32_t rs_sim_total_scans(const rs_sim_t *sim)
{
    return sim->laps == 0u ? 0u : (uint32_t)(sim->route_s * sim->hz) * sim->laps;
}

/* Uniform in [-1, 1) from xorshift32. */
static float noise(rs_sim_t *sim)
{
    uint32_t x = sim->rng;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    sim->rng = x;
    return (float)((double)x / 2147483648.0 - 1.0);
}

static float cast(double px, double py, double a, float max_range)
{
    double dx = cos(a);
    double dy = sin(a);
    double best = (double)max_range;
    for (uint32_t k = 0; k < NUM_WALLS; ++k) {
        double ex = (double)(k_walls[k].x1 - k_walls[k].x0);
        double ey = (double)(k_walls[k].y1 - k_walls[k].y0);
        double den = dx * ey - dy * ex;
        if (fabs(den) < 1e-12) {
            continue;
        }
        double wx = (double)k_walls[k].x0 - px;
        double wy = (double)k_walls[k].y0 - py;
        double t = (wx * ey - wy * ex) / den; /* along the ray */
        double u = (wx * dy - wy * dx) / den; /* along the wall */
        if (t > 0.0 && u >= 0.0 && u <= 1.0 && t < best) {
            best = t;
        }
    }
    return best < (double)max_range ? (float)best : 0.0f;
}

int32_t rs_sim_next(rs_sim_t *sim, rs_scan_t *scan, rs_pose2_t *truth)
{
    uint32_t total = rs_sim_total_scans(sim);
    if (total != 0u && sim->index >= total) {
        return 0;
    }
    double t = (double)sim->index / sim->hz;
    rs_pose2_t p = pose_at(fmod(t, sim->route_s));
    const float inc = (float)(2.0 * RS_PI / RS_SIM_BEAMS);
    for (uint32_t i = 0; i < RS_SIM_BEAMS; ++i) {
        float r = cast(p.x_m, p.y_m, p.yaw_rad + (double)(inc * (float)i), sim->max_range_m);
        sim->range_m[i] = r > 0.0f ? r + sim->range_noise_m * noise(sim) : 0.0f;
    }
    memset(scan, 0, sizeof *scan);
    scan->stamp_us = (uint64_t)(t * 1e6);
    scan->num_beams = RS_SIM_BEAMS;
    scan->angle_min_rad = 0.0f;
    scan->angle_increment_rad = inc;
    scan->range_m = sim->range_m;
    if (truth != NULL) {
        *truth = p;
    }
    sim->index++;
    return 1;
}

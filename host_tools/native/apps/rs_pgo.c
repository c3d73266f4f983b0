/* rs_pgo — pose-graph optimisation: optimise a g2o / TORO pose graph with the core's solver
 * (lib: rs_pgsolve.h) and print its figures. The output ("key: value" lines) is the same as ceres_pgsolve's, so the two compare line by line. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rangeslam/rs_pgsolve.h"
#include "rshost/posegraph_io.h"

static const char *usage =
    "usage: rs_pgo FILE [--format auto|g2o|toro] [--iterations N] [--huber S]\n"
    "              [--robust loops|all] [--ftol X] [--gtol X] [--ptol X] [--fill N]\n"
    "              [--repeat N] [--out FILE.g2o]\n"
    "\n"
    "Optimises the pose graph in FILE (g2o VERTEX_SE2/EDGE_SE2 or TORO VERTEX2/EDGE2) from its\n"
    "vertices as initial guess, holding the first vertex (or g2o FIX) constant, and prints the\n"
    "initial and final cost, the iterations and the median wall time of --repeat runs.\n"
    "\n"
    "  --iterations N  LM iterations, accepted or not (default 100)\n"
    "  --huber S       Huber loss of scale S on the robust edges (default: no loss)\n"
    "  --robust WHICH  robust edges: loops = ids not consecutive (default), all\n"
    "  --ftol/--gtol/--ptol  function, gradient, parameter tolerance (1e-12, 1e-10, 1e-12)\n"
    "  --fill N        off-diagonal factor blocks to reserve (default: grow until it fits)\n"
    "  --repeat N      runs to time, each from the initial guess (default 1)\n"
    "  --out FILE.g2o  write the optimised graph\n"
    "\n"
    "example:\n"
    "  rs_pgo ../shared/data/posegraphs/intel.g2o --iterations 100 --repeat 3 --out /tmp/i.g2o\n";

static int die(const char *msg, const char *arg)
{
    fprintf(stderr, "rs_pgo: %s%s%s\n", msg, arg ? " " : "", arg ? arg : "");
    return 2;
}

static int parse_u32(const char *s, uint32_t *out)
{
    char *end = NULL;
    errno = 0;
    unsigned long v = strtoul(s, &end, 10);
    if (s[0] == '-' || end == s || *end != '\0' || errno != 0 || v > UINT32_MAX) return 0;
    *out = (uint32_t)v;
    return 1;
}

static int parse_pos_double(const char *s, double *out)
{
    char *end = NULL;
    double v = strtod(s, &end);
    if (end == s || *end != '\0' || !isfinite(v) || v <= 0.0) return 0;
    *out = v;
    return 1;
}

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e3 + (double)ts.tv_nsec * 1e-6;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    const char *path = NULL, *out_path = NULL;
    rs_posegraph_format_t format = RS_POSEGRAPH_AUTO;
    rs_posegraph_robust_t robust = RS_POSEGRAPH_ROBUST_LOOPS;
    uint32_t iterations = 100, repeat = 1, fill = 0;
    double huber = 0.0, ftol = 1e-12, gtol = 1e-10, ptol = 1e-12;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            fputs(usage, stdout);
            return 0;
        }
        if (a[0] != '-') {
            if (path != NULL) return die("more than one input file:", a);
            path = a;
            continue;
        }
        if (v == NULL) return die("missing value after", a);
        int ok = 1;
        if (strcmp(a, "--format") == 0) ok = rs_posegraph_format_from_name(v, &format) == RS_OK;
        else if (strcmp(a, "--iterations") == 0) ok = parse_u32(v, &iterations) && iterations > 0;
        else if (strcmp(a, "--repeat") == 0) ok = parse_u32(v, &repeat) && repeat > 0;
        else if (strcmp(a, "--fill") == 0) ok = parse_u32(v, &fill) && fill > 0;
        else if (strcmp(a, "--huber") == 0) ok = parse_pos_double(v, &huber);
        else if (strcmp(a, "--ftol") == 0) ok = parse_pos_double(v, &ftol);
        else if (strcmp(a, "--gtol") == 0) ok = parse_pos_double(v, &gtol);
        else if (strcmp(a, "--ptol") == 0) ok = parse_pos_double(v, &ptol);
        else if (strcmp(a, "--out") == 0) out_path = v;
        else if (strcmp(a, "--robust") == 0) {
            if (strcmp(v, "loops") == 0) robust = RS_POSEGRAPH_ROBUST_LOOPS;
            else if (strcmp(v, "all") == 0) robust = RS_POSEGRAPH_ROBUST_ALL;
            else ok = 0;
        } else {
            fprintf(stderr, "%s", usage);
            return die("unknown option", a);
        }
        if (!ok) return die("bad value for", a);
        i++;
    }
    if (path == NULL) {
        fprintf(stderr, "%s", usage);
        return die("no input file", NULL);
    }

    rs_posegraph_t g;
    char err[512];
    rs_status_t st = rs_posegraph_read(path, format, &g, err, sizeof(err));
    if (st != RS_OK) return die(err, NULL);
    uint32_t num_robust = huber > 0.0 ? rs_posegraph_mark_robust(&g, robust) : 0;

    rs_pgsolve_config_t cfg;
    memset(&cfg, 0, sizeof(cfg));
    cfg.max_poses = g.num_poses;
    cfg.max_edges = g.num_edges > 0 ? g.num_edges : 1u;
    cfg.max_iterations = iterations;
    cfg.huber_scale = huber > 0.0 ? huber : 1.0;
    cfg.function_tolerance = ftol;
    cfg.gradient_tolerance = gtol;
    cfg.parameter_tolerance = ptol;
    cfg.max_fill_blocks = fill;

    rs_pose2_t *poses = malloc(sizeof(rs_pose2_t) * g.num_poses);
    double *times = malloc(sizeof(double) * repeat);
    void *arena = NULL;
    size_t arena_bytes = 0;
    rs_pgsolve_report_t rep;
    memset(&rep, 0, sizeof(rep));
    if (poses == NULL || times == NULL) return die("out of memory", NULL);
    for (uint32_t r = 0; r < repeat; r++) {
        for (;;) {
            if (arena == NULL) {
                arena_bytes = rs_pgsolve_mem_required(&cfg);
                if (arena_bytes == 0) return die("invalid solver configuration", NULL);
                arena = malloc(arena_bytes);
                if (arena == NULL) return die("out of memory", NULL);
            }
            memcpy(poses, g.poses, sizeof(rs_pose2_t) * g.num_poses);
            double t0 = now_ms();
            rs_pgsolve_t *solver = NULL;
            st = rs_pgsolve_init(&solver, &cfg, arena, arena_bytes);
            if (st == RS_OK) {
                st = rs_pgsolve_solve(solver, poses, g.num_poses, g.edges, g.num_edges, g.fixed_index,
                                      &rep);
            }
            times[r] = now_ms() - t0;
            if (st == RS_ERR_CAPACITY && fill == 0 && cfg.max_fill_blocks < UINT32_MAX / 64u) {
                /* The default budget was short for this graph: reserve more and start again. */
                cfg.max_fill_blocks = (cfg.max_fill_blocks == 0 ? 4u * cfg.max_edges + 8u * cfg.max_poses
                                                                : cfg.max_fill_blocks) * 2u;
                free(arena);
                arena = NULL;
                continue;
            }
            break;
        }
        if (st != RS_OK) {
            fprintf(stderr, "rs_pgo: %s: solve failed: %s\n", path, rs_strerror(st));
            return 1;
        }
    }
    qsort(times, repeat, sizeof(double), cmp_double);
    double median = repeat % 2u ? times[repeat / 2u] : 0.5 * (times[repeat / 2u - 1u] + times[repeat / 2u]);

    printf("solver: rangeslam\n");
    printf("file: %s\n", path);
    printf("poses: %u\n", (unsigned)g.num_poses);
    printf("edges: %u\n", (unsigned)g.num_edges);
    printf("robust_edges: %u\n", (unsigned)num_robust);
    printf("skipped_lines: %u\n", (unsigned)g.skipped_lines);
    printf("initial_cost: %.17g\n", rep.initial_cost);
    printf("final_cost: %.17g\n", rep.final_cost);
    printf("iterations: %u\n", (unsigned)rep.iterations);
    printf("successful_steps: %u\n", (unsigned)rep.successful_steps);
    printf("converged: %u\n", (unsigned)rep.converged);
    printf("factor_blocks: %u\n", (unsigned)rep.factor_blocks);
    printf("arena_bytes: %zu\n", arena_bytes);
    printf("repeat: %u\n", (unsigned)repeat);
    printf("time_ms_median: %.3f\n", median);

    int rc = 0;
    if (out_path != NULL) {
        st = rs_posegraph_write_g2o(out_path, &g, poses, err, sizeof(err));
        if (st != RS_OK) rc = die(err, NULL);
    }
    free(arena);
    free(times);
    free(poses);
    rs_posegraph_free(&g);
    return rc;
}

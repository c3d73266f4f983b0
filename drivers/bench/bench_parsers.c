/* Parser throughput against each sensor's own data rate (target: 100x), and against memcpy of
 * the same bytes as the in-process baseline. The input is each emulator's stream for 60 scans
 * of a ray-cast room. Prints medians of 7 runs. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rsdrv/rs_sensor.h"

#define SCANS 60
#define RUNS 7

typedef struct unitbuf {
    uint8_t *data;
    size_t len, cap;
    size_t *ends; /* unit boundaries, for frame sensors */
    size_t n_units, cap_units;
} unitbuf_t;

static rs_status_t collect(void *ctx, rs_unit_t unit, const uint8_t *d, size_t n)
{
    (void)unit;
    unitbuf_t *b = ctx;
    if (b->len + n > b->cap) {
        b->cap = (b->len + n) * 2;
        b->data = realloc(b->data, b->cap);
    }
    if (b->n_units == b->cap_units) {
        b->cap_units = b->cap_units ? 2 * b->cap_units : 1024;
        b->ends = realloc(b->ends, b->cap_units * sizeof *b->ends);
    }
    memcpy(b->data + b->len, d, n);
    b->len += n;
    b->ends[b->n_units++] = b->len;
    return RS_OK;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static float room(double a)
{
    /* distance to a 6 x 4 m room's walls from (1, 0.5) */
    double dx = cos(a), dy = sin(a), t = 1e9;
    if (dx > 1e-9) t = fmin(t, (4.0 - 1.0) / dx);
    if (dx < -1e-9) t = fmin(t, (-2.0 - 1.0) / dx);
    if (dy > 1e-9) t = fmin(t, (2.0 - 0.5) / dy);
    if (dy < -1e-9) t = fmin(t, (-2.0 - 0.5) / dy);
    return (float)t;
}

int main(void)
{
    static float ranges[720];
    for (int i = 0; i < 720; i++) {
        ranges[i] = room(i * RS_PI / 360.0);
    }
    rs_scan_t scan = {0, 720, (float)-RS_PI, (float)(RS_PI / 360.0), ranges, NULL, NULL, 0.0f};
    printf("%-16s %12s %14s %12s %10s %10s\n", "parser", "MB/s", "sensor kB/s", "x sensor", "x memcpy", "target");
    int all_ok = 1;
    for (uint32_t s = 0; rs_sensors[s]; s++) {
        const rs_sensor_desc_t *d = rs_sensors[s];
        unitbuf_t b;
        memset(&b, 0, sizeof b);
        void *enc = calloc(1, d->enc_state_bytes);
        d->enc_init(enc, 10.0f);
        for (int k = 0; k < SCANS; k++) {
            d->encode(enc, &scan, collect, &b);
        }
        free(enc);
        void *st = malloc(d->state_bytes);
        uint8_t *copy = malloc(b.len);
        double t_parse[RUNS], t_copy[RUNS];
        uint64_t scans_seen = 0;
        for (int r = 0; r < RUNS; r++) {
            d->init(st);
            double t0 = now_s();
            size_t start = 0;
            for (size_t u = 0; u < b.n_units; u++) {
                size_t end = b.ends[u], off = start;
                do {
                    size_t used = 0;
                    rs_status_t k = d->feed(st, d->unit, b.data + off, end - off, 0, &used);
                    off += used;
                    scans_seen += k == 1;
                    if (d->unit == RS_UNIT_CAN_FRAME) {
                        break;
                    }
                } while (off < end);
                start = end;
            }
            t_parse[r] = now_s() - t0;
            t0 = now_s();
            memcpy(copy, b.data, b.len);
            t_copy[r] = now_s() - t0;
        }
        qsort(t_parse, RUNS, sizeof(double), cmp);
        qsort(t_copy, RUNS, sizeof(double), cmp);
        double mbps = (double)b.len / t_parse[RUNS / 2] / 1e6;
        double ratio = (double)b.len / t_parse[RUNS / 2] / d->line_bytes_per_s;
        double vs_copy = t_parse[RUNS / 2] / (t_copy[RUNS / 2] > 0 ? t_copy[RUNS / 2] : 1e-9);
        int ok = ratio >= 100.0 && scans_seen > 0;
        all_ok &= ok;
        printf("%-16s %12.1f %14.1f %12.0f %9.1fx %10s\n", d->name, mbps, d->line_bytes_per_s / 1e3, ratio, vs_copy,
               ok ? ">=100x ok" : "MISSED");
        free(st);
        free(copy);
        free(b.data);
        free(b.ends);
    }
    printf("bench-parsers: %s (x memcpy = parse time / memcpy time of the same bytes)\n",
           all_ok ? "every parser >= 100x its sensor's data rate" : "some parser below 100x");
    return all_ok ? 0 : 1;
}

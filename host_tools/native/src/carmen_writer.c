/* CARMEN ROBOTLASER1 writer (see rshost/carmen_writer.h). */
#include "rshost/carmen_writer.h"

#include <math.h>
#include <stdlib.h>

rs_status_t rs_carmen_write_robotlaser(FILE *out, const rs_scan_t *scan, float max_range_m)
{
    if (!out || !scan || !scan->range_m) {
        return RS_ERR_INVALID_ARG;
    }
    uint32_t n = scan->num_beams;
    if (n == 0) {
        return RS_ERR_BAD_INPUT;
    }
    float amin = scan->angle_min_rad, ainc = scan->angle_increment_rad;
    float *r = calloc(n, sizeof *r);
    float *a = calloc(n, sizeof *a);
    if (!r || !a) {
        free(r);
        free(a);
        return RS_ERR_NO_MEMORY;
    }
    if (scan->angle_rad) {
        float lo = INFINITY, hi = -INFINITY;
        for (uint32_t i = 0; i < n; i++) {
            if (scan->angle_rad[i] < lo) {
                lo = scan->angle_rad[i];
            }
            if (scan->angle_rad[i] > hi) {
                hi = scan->angle_rad[i];
            }
        }
        amin = lo;
        ainc = n > 1 ? (hi - lo) / (float)(n - 1) : 0.0f;
        for (uint32_t i = 0; i < n; i++) {
            float v = scan->range_m[i];
            if (!isfinite(v) || v <= 0.0f) {
                continue;
            }
            uint32_t k = ainc > 0.0f ? (uint32_t)lrintf((scan->angle_rad[i] - lo) / ainc) : 0u;
            if (k >= n) {
                k = n - 1;
            }
            if (r[k] == 0.0f || v < r[k]) {
                r[k] = v;
                a[k] = scan->amplitude ? scan->amplitude[i] : 0.0f;
            }
        }
    } else {
        for (uint32_t i = 0; i < n; i++) {
            float v = scan->range_m[i];
            r[i] = (isfinite(v) && v > 0.0f) ? v : 0.0f;
            a[i] = scan->amplitude ? scan->amplitude[i] : 0.0f;
        }
    }
    double t = (double)scan->stamp_us * 1e-6;
    int ok = fprintf(out, "ROBOTLASER1 0 %.6f %.6f %.9f %.3f 0.01 0 %u", (double)amin,
                     (double)(ainc * (float)(n > 0 ? n - 1 : 0)), (double)ainc, (double)max_range_m, n) > 0;
    for (uint32_t i = 0; ok && i < n; i++) {
        ok = fprintf(out, " %.3f", (double)r[i]) > 0;
    }
    if (scan->amplitude) {
        ok = ok && fprintf(out, " %u", n) > 0;
        for (uint32_t i = 0; ok && i < n; i++) {
            /* %.9g: a float read back bit-exactly; integral counts print as integers */
            ok = fprintf(out, " %.9g", isfinite(a[i]) ? (double)a[i] : 0.0) > 0;
        }
    } else {
        ok = ok && fprintf(out, " 0") > 0;
    }
    ok = ok && fprintf(out, " 0 0 0 0 0 0 0 0 0 0 0 %.6f rangeslam %.6f\n", t, t) > 0;
    free(r);
    free(a);
    return ok ? RS_OK : RS_ERR_IO;
}

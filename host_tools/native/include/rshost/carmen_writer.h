/*
 * rshost — writing scans as CARMEN ROBOTLASER1 lines (what `rangeslam decode --out` produces and
 * `rangeslam run --log` reads). Scans with per-beam angles are resampled to the regular fan
 * CARMEN needs: one bin per input beam between the smallest and largest angle, each bin keeping
 * the nearest return that falls into it; empty bins and non-finite ranges are written as 0 (no
 * return). Host code: stdio, heap for the resampling buffers.
 */
#ifndef RSHOST_CARMEN_WRITER_H
#define RSHOST_CARMEN_WRITER_H

#include <stdio.h>

#include "rangeslam/rs_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Writes one ROBOTLASER1 line for *scan (BORROWED) with max_range_m declared. Poses are
 * written as zero (a decoded capture has none). Returns 0, RS_ERR_BAD_INPUT for an empty scan,
 * RS_ERR_NO_MEMORY or RS_ERR_IO. O(beams log beams). */
rs_status_t rs_carmen_write_robotlaser(FILE *out, const rs_scan_t *scan, float max_range_m);

#ifdef __cplusplus
}
#endif

#endif

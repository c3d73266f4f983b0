/*
 * rshost — scans from a log or from a capture, behind one interface.
 *
 * A capture (docs/formats/capture.md, recognised by its magic bytes) is read the way the device
 * reads its sensor: the replay transport delivers its received records one by one and each goes
 * through the sensor's driver parser with rs_sensor_feed_unit(), the loop rangeslamd runs. So
 * `rs_run --log X.cap` maps exactly the rs_scan_t that rangeslamd maps from `replay://X.cap`:
 * the parser's per-beam angles, its amplitudes (raw counts, as floats) and its max_range_m (0: the
 * protocols encode no return as 0), with the record stamps. Any other file goes to the log reader
 * (rshost/log_reader.h) unchanged. A path `raw://FILE[?baud=..]` is a plain byte dump of a serial
 * port, read like a capture through the raw transport (its stamps synthesised, rs_transport.h).
 *
 * For a capture: no odometry (has_odom 0), sensor_offset identity, line_number the 1-based
 * index of the record that completed the scan, stamps as the parser gives them (never
 * synthesised); options.declared_max_range_m > 0 sets every scan's max_range_m, < 0 or 0 keeps
 * the parser's; options.max_beams refuses a longer scan at open (RS_ERR_CAPACITY), as the log
 * reader does. stats: format RS_LOG_FORMAT_AUTO, time_policy STAMPS, scans, max_beams_seen,
 * scans_without_odom (all), scans_range_declared and no_return_ranges (ranges at or beyond a
 * declared maximum, or <= 0: the protocols' no return); the other counters are 0.
 *
 * Host code (heap, stdio). Cost: open decodes the whole capture and keeps its scans (O(beams)
 * memory); next is O(1).
 */
#ifndef RSHOST_CAPTURE_SOURCE_H
#define RSHOST_CAPTURE_SOURCE_H

#include "rshost/log_reader.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct rs_scan_source rs_scan_source_t;

/* 1 when the file at path starts with the capture magic, 0 otherwise (unreadable included). */
int rs_capture_probe(const char *path);

/*
 * Opens path: a capture through the parser of `sensor` (a driver name, rs_sensor_find(); NULL
 * picks the one registered parser that decodes the capture's first records cleanly, and fails
 * naming the candidates when none or several do), else a log through rs_log_open(path, opts).
 * opts may be NULL; err may be NULL, else FILLED on failure. On success *src is owned by the
 * caller until rs_scan_source_close(). Returns RS_OK or the log reader's codes, plus
 * RS_ERR_NOT_FOUND (unknown or undetectable sensor) and RS_ERR_UNSUPPORTED (the sensor does not
 * take the capture's units). On failure *src is NULL and nothing stays allocated.
 */
rs_status_t rs_scan_source_open(rs_scan_source_t **src, const char *path, const char *sensor,
                                const rs_log_options_t *opts, rs_log_error_t *err);

/* As rs_log_next(): 1 with *out FILLED (arrays LENT until the next call or close), 0 at the end,
 * negative on error. For a capture angle_rad holds the parser's per-beam angles. */
rs_status_t rs_scan_source_next(rs_scan_source_t *src, rs_log_scan_t *out);

/* FILLS *stats (see above for a capture). */
void rs_scan_source_get_stats(const rs_scan_source_t *src, rs_log_stats_t *stats);

/* The last error of rs_scan_source_next() as text ("" when none); LENT until the next call. */
const char *rs_scan_source_last_error(const rs_scan_source_t *src);

/* The driver parser a capture was read with ("" for a log); static storage. */
const char *rs_scan_source_sensor(const rs_scan_source_t *src);

/* Frees everything; src may be NULL. */
void rs_scan_source_close(rs_scan_source_t *src);

#ifdef __cplusplus
}
#endif

#endif /* RSHOST_CAPTURE_SOURCE_H */

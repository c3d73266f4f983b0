/*
 * rangeslam drivers — the sensor registry: every protocol parser and its emulator behind one
 * small ops table, so tools, fuzzers and tests drive any sensor by name.
 *
 * Feeding contract (all parsers): feed() consumes bytes until a scan completes or the input
 * ends. It FILLS *consumed with the bytes used and returns 1 when a scan is ready (read it with
 * get_scan() before the next feed; feed the remaining bytes afterwards), 0 when every byte was
 * consumed without completing a scan, RS_ERR_UNSUPPORTED for a unit the sensor does not take,
 * RS_ERR_INVALID_ARG for NULL pointers. Bad bytes never fail a call: they are counted in the
 * parser's stats and skipped. Cost: O(len) plus O(beams) per completed scan.
 *
 * OS-free; the state lives in caller memory of state_bytes (aligned for any type).
 */
#ifndef RSDRV_RS_SENSOR_H
#define RSDRV_RS_SENSOR_H

#include "rs_drv.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Receives each unit an emulator produces. BORROWS data for the call. Returns 0 or a negative
 * error, which aborts the encode with that error. */
typedef rs_status_t (*rs_emit_fn)(void *ctx, rs_unit_t unit, const uint8_t *data, size_t len);

typedef struct rs_sensor_desc {
    const char *name;        /* "ld06", "rplidar", "rplidar_express", ...: a model's name is its
                                profile sensor name (rs_profile_sensors()), e.g. "ydlidar_x4" */
    const char *summary;     /* one line for --help */
    rs_unit_t unit;          /* what its transport delivers */
    uint32_t default_baud;   /* serial sensors; 0 otherwise */
    const uint8_t *start_cmd;/* bytes to write after open (NULL: the sensor streams on its own) */
    size_t start_cmd_len;
    size_t state_bytes;      /* parser state */
    size_t enc_state_bytes;  /* emulator state */
    double line_bytes_per_s; /* the sensor's nominal data rate, for benchmarks */

    /* FILLS the parser state with its defaults. */
    void (*init)(void *state);
    rs_status_t (*feed)(void *state, rs_unit_t unit, const uint8_t *data, size_t len,
                        uint64_t stamp_us, size_t *consumed);
    /* FILLS *scan, which BORROWS the parser's buffers until the next feed. */
    void (*get_scan)(const void *state, rs_scan_t *scan);
    const rs_parser_stats_t *(*stats)(const void *state);

    /* Emulator: FILLS enc state; scan_hz is the rotation/frame rate to emulate. */
    void (*enc_init)(void *enc, float scan_hz);
    /* Turns one scan into the sensor's wire units (BORROWS scan). Returns 0 or emit's error. */
    rs_status_t (*encode)(void *enc, const rs_scan_t *scan, rs_emit_fn emit, void *emit_ctx);
} rs_sensor_desc_t;

/* The registry glue every byte-stream parser needs, once: PREFIX_feed (refuses units other than
 * RS_UNIT_STREAM, or ALSO), PREFIX_scan and PREFIX_stats over TYPE's `stats` member. */
#define RS_SENSOR_STREAM_GLUE(prefix, type, also_unit, feed_fn, get_scan_fn)                          \
    static rs_status_t prefix##_feed(void *s, rs_unit_t unit, const uint8_t *d, size_t n, uint64_t t, \
                                     size_t *c)                                                      \
    {                                                                                                 \
        RS_VERIFY(unit == RS_UNIT_STREAM || unit == (also_unit), RS_ERR_UNSUPPORTED);                 \
        return feed_fn((type *)s, d, n, t, c);                                                        \
    }                                                                                                 \
    static void prefix##_scan(const void *s, rs_scan_t *scan) { get_scan_fn((const type *)s, scan); } \
    static const rs_parser_stats_t *prefix##_stats(const void *s) { return &((const type *)s)->stats; }

/* The descriptor fields that glue and a start command give, for a designated initializer. */
#define RS_SENSOR_STREAM_FIELDS(prefix, cmd) \
    .start_cmd = (cmd), .start_cmd_len = sizeof(cmd), .feed = prefix##_feed, .get_scan = prefix##_scan, \
    .stats = prefix##_stats

/* The registry, terminated by a NULL name. Static const data. */
extern const rs_sensor_desc_t *const rs_sensors[];

/* Looks a sensor up by name; NULL when unknown. The drivers' old spellings "ydlidar-x4",
 * "tf03" and "rplidar-express" are accepted as aliases of "ydlidar_x4", "tf03_can" and
 * "rplidar_express" (the profiles' spelling), so existing scripts and board files keep working.
 * O(number of sensors). */
const rs_sensor_desc_t *rs_sensor_find(const char *name);

/* Receives each scan rs_sensor_feed_unit() completes; the scan BORROWS the parser's buffers
 * for the call. */
typedef void (*rs_scan_fn)(void *ctx, const rs_scan_t *scan);

/*
 * Feeds one received unit (stamped stamp_us) to the parser `state` of sensor d, calling
 * on_scan for every scan it completes, until the unit is used up. Every host of a parser runs
 * this one loop (rangeslamd, rs_run on a capture), so they assemble the same scans from the
 * same bytes. Returns RS_OK or the first negative error of feed(). O(len) plus on_scan.
 */
rs_status_t rs_sensor_feed_unit(const rs_sensor_desc_t *d, void *state, rs_unit_t unit, const uint8_t *data,
                                size_t len, uint64_t stamp_us, rs_scan_fn on_scan, void *ctx);

#ifdef __cplusplus
}
#endif

#endif /* RSDRV_RS_SENSOR_H */

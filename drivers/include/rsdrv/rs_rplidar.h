/*
 * Slamtec RPLIDAR (A1/A2/A3/C1/S): the standard scan (5-byte nodes, reply type 0x81) and the
 * express scan (84-byte capsules, type 0x82), assembled into 360° scans with per-beam angles.
 * Spec: docs/protocols/rplidar.md. OS-free, per-instance state, no heap.
 */
#ifndef RSDRV_RS_RPLIDAR_H
#define RSDRV_RS_RPLIDAR_H

#include "rs_drv.h"
#include "rs_sensor.h"

#ifdef __cplusplus
extern "C" {
#endif

#define RS_RPLIDAR_NODE_BYTES 5u
#define RS_RPLIDAR_CAPSULE_BYTES 84u
#define RS_RPLIDAR_DESC_BYTES 7u

typedef enum rs_rplidar_mode {
    RS_RPLIDAR_STANDARD = 0,
    RS_RPLIDAR_EXPRESS = 1
} rs_rplidar_mode_t;

typedef struct rs_rplidar {
    rs_parser_stats_t stats;
    rs_rplidar_mode_t mode;   /* switched by a scan reply descriptor in the stream */
    uint8_t win[2 * RS_RPLIDAR_CAPSULE_BYTES];
    uint32_t have;
    uint32_t synced;          /* standard: the previous node was valid, so alignment is known */
    uint32_t ready;
    uint32_t have_prev;       /* express: a capsule waits for its successor */
    uint8_t prev[RS_RPLIDAR_CAPSULE_BYTES];
    uint64_t prev_stamp_us;
    float last_angle_deg;     /* express: previous sample angle, to find the wrap */
    rs_scan_buf_t scan;
    uint32_t carry_n;
    uint64_t carry_stamp_us;
    float carry_angle[32];
    float carry_range[32];
    uint16_t carry_amp[32];
} rs_rplidar_t;

/* FILLS *p; mode is the one assumed until a reply descriptor says otherwise. */
void rs_rplidar_init(rs_rplidar_t *p, rs_rplidar_mode_t mode);
/* The feeding contract of rs_sensor.h, for a byte stream. */
rs_status_t rs_rplidar_feed(rs_rplidar_t *p, const uint8_t *data, size_t len, uint64_t stamp_us,
                            size_t *consumed);
/* FILLS *scan (BORROWS p's buffers until the next feed); angles ccw in [0, 2pi). */
void rs_rplidar_get_scan(const rs_rplidar_t *p, rs_scan_t *scan);

/* Request encoding: A5 cmd, or A5 cmd size payload xor-checksum when len > 0 (cmd | 0x80 is
 * the caller's). Returns the bytes written or RS_ERR_CAPACITY when cap is short. O(len). */
rs_status_t rs_rplidar_request(uint8_t cmd, const uint8_t *payload, uint8_t len, uint8_t *out, size_t cap);

/* Checksum of an express capsule: XOR of bytes 2..83. */
uint8_t rs_rplidar_capsule_checksum(const uint8_t capsule[RS_RPLIDAR_CAPSULE_BYTES]);

extern const rs_sensor_desc_t rs_sensor_rplidar;
extern const rs_sensor_desc_t rs_sensor_rplidar_express;

#ifdef __cplusplus
}
#endif

#endif /* RSDRV_RS_RPLIDAR_H */

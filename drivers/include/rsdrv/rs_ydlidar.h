/*
 * YDLIDAR X4 (triangulation, 128000 baud, packets AA 55 CT LSN FSA LSA CS + 2-byte samples),
 * assembled into 360° scans with per-beam angles and the X4's angle correction.
 * Spec: docs/protocols/ydlidar_x4.md. OS-free, per-instance state, no heap.
 */
#ifndef RSDRV_RS_YDLIDAR_H
#define RSDRV_RS_YDLIDAR_H

#include "rs_drv.h"
#include "rs_sensor.h"

#ifdef __cplusplus
extern "C" {
#endif

#define RS_YDLIDAR_HEADER_BYTES 10u
#define RS_YDLIDAR_MAX_SAMPLES 80u /* the SDK's TRI_PACKMAXNODES; the X4 sends 40 */

typedef struct rs_ydlidar {
    rs_parser_stats_t stats;
    uint8_t win[RS_YDLIDAR_HEADER_BYTES + 2 * RS_YDLIDAR_MAX_SAMPLES];
    uint32_t have;
    uint32_t ready;
    float scan_hz;            /* from the last start packet's CT, 0 until seen */
    rs_scan_buf_t scan;
    uint32_t carry_n;
    uint64_t carry_stamp_us;
    float carry_angle[RS_YDLIDAR_MAX_SAMPLES];
    float carry_range[RS_YDLIDAR_MAX_SAMPLES];
} rs_ydlidar_t;

void rs_ydlidar_init(rs_ydlidar_t *p);
/* The feeding contract of rs_sensor.h, for a byte stream. */
rs_status_t rs_ydlidar_feed(rs_ydlidar_t *p, const uint8_t *data, size_t len, uint64_t stamp_us,
                            size_t *consumed);
/* FILLS *scan (BORROWS p's buffers until the next feed); angles ccw in [0, 2pi). */
void rs_ydlidar_get_scan(const rs_ydlidar_t *p, rs_scan_t *scan);
/* The packet check code: XOR of every 16-bit little-endian word except CS itself.
 * pkt holds 10 + 2*LSN bytes. */
uint16_t rs_ydlidar_checksum(const uint8_t *pkt, uint32_t lsn);
/* The X4 angle correction in degrees for a distance in mm (0 for d = 0). */
float rs_ydlidar_correction_deg(float distance_mm);

extern const rs_sensor_desc_t rs_sensor_ydlidar_x4;

#ifdef __cplusplus
}
#endif

#endif /* RSDRV_RS_YDLIDAR_H */

/*
 * LDROBOT LD06 / LD19 (and the STL-19P family): 47-byte packets of 12 points streamed at
 * 230400 8N1, assembled here into 360° scans with per-beam angles. Spec: docs/protocols/ld06.md.
 * OS-free, per-instance state, no heap.
 */
#ifndef RSDRV_RS_LD06_H
#define RSDRV_RS_LD06_H

#include "rs_drv.h"
#include "rs_sensor.h"

#ifdef __cplusplus
extern "C" {
#endif

#define RS_LD06_PACKET_BYTES 47u
#define RS_LD06_POINTS 12u

typedef struct rs_ld06_config {
    uint32_t point_rate_hz; /* 4500 for LD06/LD19; the packet span check uses it */
    uint32_t clockwise;     /* 1: device angles grow clockwise seen from above (LD06), 0: not */
} rs_ld06_config_t;

/* One decoded packet. */
typedef struct rs_ld06_packet {
    uint16_t speed_deg_s;
    uint16_t start_angle_cdeg;
    uint16_t end_angle_cdeg;
    uint16_t timestamp_ms;
    uint16_t distance_mm[RS_LD06_POINTS];
    uint8_t intensity[RS_LD06_POINTS];
} rs_ld06_packet_t;

typedef struct rs_ld06 {
    rs_ld06_config_t cfg;
    rs_parser_stats_t stats;
    uint8_t win[RS_LD06_PACKET_BYTES]; /* candidate packet being collected */
    uint32_t have;
    uint32_t ready;                    /* scan holds a completed revolution */
    int32_t last_start_cdeg;           /* -1 before the first packet */
    rs_scan_buf_t scan;
    uint32_t carry_n;                  /* points of the packet that began the next turn */
    uint64_t carry_stamp_us;
    float carry_angle[RS_LD06_POINTS];
    float carry_range[RS_LD06_POINTS];
    uint16_t carry_amp[RS_LD06_POINTS];
} rs_ld06_t;

/* FILLS *cfg with the LD06 defaults (4500 Hz, clockwise). */
void rs_ld06_config_default(rs_ld06_config_t *cfg);
/* FILLS *p; BORROWS cfg (copied), NULL for the defaults. */
void rs_ld06_init(rs_ld06_t *p, const rs_ld06_config_t *cfg);
/* The feeding contract of rs_sensor.h, for a byte stream. */
rs_status_t rs_ld06_feed(rs_ld06_t *p, const uint8_t *data, size_t len, uint64_t stamp_us,
                         size_t *consumed);
/* FILLS *scan; it BORROWS p's buffers until the next feed. Angles in [0, 2pi), counter-
 * clockwise, in arrival order (decreasing for a clockwise device). */
void rs_ld06_get_scan(const rs_ld06_t *p, rs_scan_t *scan);

/* Decodes one 47-byte packet. Returns 0, RS_ERR_PARSE (header), RS_ERR_CRC. O(47). */
rs_status_t rs_ld06_decode_packet(const uint8_t pkt[RS_LD06_PACKET_BYTES], rs_ld06_packet_t *out);
/* Writes one packet (CRC included) into out. O(47). */
void rs_ld06_encode_packet(const rs_ld06_packet_t *in, uint8_t out[RS_LD06_PACKET_BYTES]);

extern const rs_sensor_desc_t rs_sensor_ld06;

#ifdef __cplusplus
}
#endif

#endif /* RSDRV_RS_LD06_H */

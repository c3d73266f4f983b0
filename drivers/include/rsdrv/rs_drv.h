/*
 * rangeslam drivers — shared definitions of the pure protocol layer.
 *
 * Everything declared under rsdrv/ except rs_transport.h is OS-free C11: it compiles for a
 * microcontroller as well as for the host. Parsers keep all their state in a caller-owned
 * struct (no heap, no globals), are fed bytes in chunks of any size, resynchronise after
 * garbage and count what they drop in rs_parser_stats_t.
 */
#ifndef RSDRV_RS_DRV_H
#define RSDRV_RS_DRV_H

#include "rangeslam/rs_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Capacity of one assembled scan. A board may override it; 2048 beams hold one 360° turn of
 * an LD06 at 2 Hz or an RPLIDAR A3 at 10 Hz. Costs 10 bytes per beam per parser instance. */
#ifndef RS_DRV_MAX_BEAMS
#define RS_DRV_MAX_BEAMS 2048u
#endif

/* What one transport read or one capture record carries. */
typedef enum rs_unit {
    RS_UNIT_STREAM = 0,   /* a chunk of a byte stream: boundaries mean nothing */
    RS_UNIT_CAN_FRAME = 1,/* exactly one CAN / CAN FD frame, encoded as in rs_can.h */
    RS_UNIT_DATAGRAM = 2  /* one whole message (ISO-TP PDU, USB bulk transfer) */
} rs_unit_t;

/* Counters every parser keeps; never reset except by its init. */
typedef struct rs_parser_stats {
    uint64_t bytes_in;
    uint64_t bytes_skipped;   /* garbage discarded while looking for a packet start */
    uint64_t packets_ok;
    uint64_t crc_errors;      /* packets whose checksum did not match */
    uint64_t length_errors;   /* packets with an impossible length or count field */
    uint64_t packets_dropped; /* well-formed packets refused (span check, wrong id, ...) */
    uint64_t points_out;
    uint64_t points_overflow; /* points lost because a scan exceeded RS_DRV_MAX_BEAMS */
    uint64_t scans_out;
} rs_parser_stats_t;

/* One assembled scan with per-beam angles; the storage an rs_scan_t borrows. */
typedef struct rs_scan_buf {
    uint64_t stamp_us;
    uint32_t num_beams;
    float range_m[RS_DRV_MAX_BEAMS];
    float angle_rad[RS_DRV_MAX_BEAMS];
    float amplitude[RS_DRV_MAX_BEAMS]; /* the sensor's raw intensity counts */
} rs_scan_buf_t;

/* FILLS *scan so that it BORROWS buf's arrays (valid until buf changes). angle_min_rad is the
 * first beam's angle and angle_increment_rad the mean step; the per-beam angles rule. O(1). */
void rs_scan_buf_view(const rs_scan_buf_t *buf, int has_amplitude, rs_scan_t *scan);

/* Appends one beam; returns 0, or RS_ERR_CAPACITY (and counts it in stats) when full. O(1). */
rs_status_t rs_scan_buf_push(rs_scan_buf_t *buf, float angle_rad, float range_m,
                             float amplitude, rs_parser_stats_t *stats);

/* The range of the beam of *scan nearest to angle_rad (any multiple of 2pi apart), when it lies
 * within tol_rad; 0 (no return) otherwise. FILLS *amplitude when not NULL (0 without
 * amplitudes). Used by the emulators. O(beams). */
float rs_scan_lookup(const rs_scan_t *scan, float angle_rad, float tol_rad, float *amplitude);

/* Wraps an angle into [0, 2pi). */
float rs_wrap_2pi(float angle_rad);

/* Little-endian field access, alignment-free. */
static inline uint16_t rs_le16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }
static inline uint32_t rs_le32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}
static inline uint64_t rs_le64(const uint8_t *p)
{
    return (uint64_t)rs_le32(p) | ((uint64_t)rs_le32(p + 4) << 32);
}
static inline void rs_put_le16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }
static inline void rs_put_le32(uint8_t *p, uint32_t v)
{
    rs_put_le16(p, (uint16_t)v);
    rs_put_le16(p + 2, (uint16_t)(v >> 16));
}
static inline void rs_put_le64(uint8_t *p, uint64_t v)
{
    rs_put_le32(p, (uint32_t)v);
    rs_put_le32(p + 4, (uint32_t)(v >> 32));
}

/* Checksums used by the wire formats. All O(len), no tables beyond static const data. */
/* LD06/LD19: poly 0x4D, init 0, MSB first, no reflection, no xorout. */
uint8_t rs_crc8_ld06(const uint8_t *data, size_t len);
/* IEEE 802.3 / zlib CRC-32 (check value 0xCBF43926); pass 0 to start, chain the result. */
uint32_t rs_crc32_update(uint32_t crc, const uint8_t *data, size_t len);
/* CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF (check value 0x29B1); chainable. */
uint16_t rs_crc16_ccitt_update(uint16_t crc, const uint8_t *data, size_t len);

#ifdef __cplusplus
}
#endif

#endif /* RSDRV_RS_DRV_H */

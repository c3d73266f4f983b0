/*
 * iToF depth frames over a USB vendor-class bulk endpoint, in the rangeslam framing (header
 * with intrinsics and a header CRC, depth + amplitude per pixel, payload check sums), turned into a
 * planar scan by the depth-image-to-laser-scan method: per column, the nearest valid range in
 * a band of rows around the optical centre, after amplitude and flying-pixel rejection.
 * Spec: docs/protocols/itof_usb.md. OS-free, streaming (no frame buffer), no heap.
 */
#ifndef RSDRV_RS_ITOF_H
#define RSDRV_RS_ITOF_H

#include "rs_drv.h"
#include "rs_sensor.h"

#ifdef __cplusplus
extern "C" {
#endif

#define RS_ITOF_HEADER_BYTES 40u
#define RS_ITOF_TRAILER_BYTES 8u  /* payload check: two u32 sums (see rs_itof_checksum_update) */
#define RS_ITOF_MAX_WIDTH 1024u
#define RS_ITOF_MAX_HEIGHT 1024u
#define RS_ITOF_FORMAT_DEPTH_AMP 1u /* per pixel: u16 depth mm (0 = invalid), u16 amplitude */
#define RS_ITOF_USB_VID 0x1209u     /* pid.codes test VID, used by the emulated device */
#define RS_ITOF_USB_PID 0x0001u
#define RS_ITOF_EP_IN 0x81u

typedef struct rs_itof_frame_header {
    uint16_t width;
    uint16_t height;
    uint16_t pixel_format;
    uint32_t seq;
    uint64_t device_stamp_us;
    float fx_px; /* carried as q24.8 fixed point */
    float cx_px;
    float cy_px;
} rs_itof_frame_header_t;

typedef struct rs_itof_config {
    uint32_t scan_height_rows;    /* band of rows around cy (depthimage_to_laserscan scan_height) */
    float range_min_m;
    float range_max_m;
    uint16_t min_amplitude_lsb;   /* pixels below are rejected; 0 keeps all */
    float flying_jump_m;          /* a pixel differing from both row neighbours by more is dropped; 0 off */
} rs_itof_config_t;

typedef struct rs_itof_stats {
    uint64_t pixels_invalid;      /* depth 0 */
    uint64_t pixels_low_amplitude;
    uint64_t pixels_flying;
    uint64_t pixels_out_of_range;
    uint64_t frames_truncated;    /* a new header appeared inside a frame's payload */
} rs_itof_stats_t;

typedef struct rs_itof {
    rs_itof_config_t cfg;
    rs_parser_stats_t stats;
    rs_itof_stats_t pix;
    uint32_t state;               /* 0 header, 1 payload, 2 trailer */
    uint8_t hdr[RS_ITOF_HEADER_BYTES];
    uint32_t have;
    rs_itof_frame_header_t fh;
    uint32_t pos;                 /* payload bytes seen */
    uint32_t payload_bytes;
    uint32_t sum1, sum2;          /* payload check so far */
    uint8_t wbuf[4];              /* a payload word split across feeds */
    uint32_t wfill;
    uint8_t pixel[4];
    uint32_t row_lo, row_hi;      /* band [row_lo, row_hi) */
    uint16_t prev_depth, prev2_depth, prev_amp; /* row neighbours for the flying-pixel test */
    uint32_t side_have;           /* bytes of a candidate header found inside the payload */
    uint8_t side[RS_ITOF_HEADER_BYTES];
    rs_itof_frame_header_t fh_next; /* that candidate, once valid */
    uint8_t trailer[RS_ITOF_TRAILER_BYTES];
    uint32_t ready;
    float col_factor[RS_ITOF_MAX_WIDTH]; /* r = depth * factor */
    float col_best[RS_ITOF_MAX_WIDTH];
    uint16_t col_amp[RS_ITOF_MAX_WIDTH];
    rs_scan_buf_t scan;
} rs_itof_t;

/* FILLS *cfg with defaults: 8 rows, 0.1..8 m, amplitude >= 20, flying jump 0.15 m. */
void rs_itof_config_default(rs_itof_config_t *cfg);
/* FILLS *p; BORROWS cfg (copied), NULL for the defaults. */
void rs_itof_init(rs_itof_t *p, const rs_itof_config_t *cfg);
/* The feeding contract of rs_sensor.h, for the bulk byte stream. A scan is published only
 * after the frame's payload check matched. Columns without a valid pixel are NaN. */
rs_status_t rs_itof_feed(rs_itof_t *p, const uint8_t *data, size_t len, uint64_t stamp_us,
                         size_t *consumed);
/* FILLS *scan (BORROWS p's buffers until the next feed): one beam per column, angles
 * increasing (rightmost column first), x forward, y left. */
void rs_itof_get_scan(const rs_itof_t *p, rs_scan_t *scan);

/* Frame encoding for emulators and tests: FILLS the 40-byte header. */
void rs_itof_encode_header(const rs_itof_frame_header_t *h, uint8_t out[RS_ITOF_HEADER_BYTES]);
/* The payload check, Fletcher-style over little-endian u32 words, modulo 2^32:
 * s1 += w; s2 += s1, from s1 = s2 = 0. Every single-bit error changes s1. USB bulk packets
 * carry their own CRC-16; this guards the frame against lost or reordered packets at a cost
 * close to memory speed. len must be a multiple of 4 (payloads are whole pixels). */
void rs_itof_checksum_update(uint32_t sums[2], const uint8_t *data, size_t len);
/* Parses and checks a header. Returns 0, RS_ERR_PARSE, RS_ERR_CRC or RS_ERR_UNSUPPORTED. */
rs_status_t rs_itof_decode_header(const uint8_t in[RS_ITOF_HEADER_BYTES], rs_itof_frame_header_t *h);

extern const rs_sensor_desc_t rs_sensor_itof;

#ifdef __cplusplus
}
#endif

#endif /* RSDRV_RS_ITOF_H */

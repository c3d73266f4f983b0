/*
 * Profile link framing for byte streams (UART, USB bulk): COBS (Cheshire & Baker 1999) over
 * message || CRC-32 LE, terminated by one 0x00. A receiver that joins mid-stream or sees
 * corruption loses at most the frame in progress: the next 0x00 resynchronises it.
 * Pure C, no OS, no heap; bytes in, bytes out. Spec: docs/protocols/profile-link.md.
 */
#ifndef RSDRV_RS_LINK_FRAME_H
#define RSDRV_RS_LINK_FRAME_H

#include "rangeslam/rs_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Largest message (type, token, body) carried by one frame or one ISO-TP PDU. */
#define RS_LINK_MAX_MESSAGE 256u
/* COBS adds one byte per 254 and the delimiter; plus the CRC. */
#define RS_LINK_MAX_FRAME (RS_LINK_MAX_MESSAGE + 4u + (RS_LINK_MAX_MESSAGE + 4u) / 254u + 2u)

/* COBS-encodes len bytes of src into dst (no delimiter). BORROWS both. Returns the encoded
 * length (at most len + len / 254 + 1) or RS_ERR_CAPACITY when cap is short. O(len). */
rs_status_t rs_cobs_encode(const uint8_t *src, size_t len, uint8_t *dst, size_t cap);

/* Decodes one COBS block (without delimiter). Returns the decoded length, RS_ERR_PARSE for a
 * zero byte or a code that runs past the end, RS_ERR_CAPACITY when cap is short. O(len). */
rs_status_t rs_cobs_decode(const uint8_t *src, size_t len, uint8_t *dst, size_t cap);

/* FILLS dst with a complete frame for msg: COBS(msg || crc32) 0x00. Returns its length or
 * RS_ERR_CAPACITY / RS_ERR_INVALID_ARG (msg longer than RS_LINK_MAX_MESSAGE). O(len). */
rs_status_t rs_link_frame_encode(const uint8_t *msg, size_t len, uint8_t *dst, size_t cap);

typedef struct rs_link_deframer_stats {
    uint64_t bytes_in;
    uint64_t frames_ok;
    uint64_t frames_bad_crc;  /* decoded, but the CRC-32 did not match */
    uint64_t frames_bad_cobs; /* not valid COBS, or shorter than a message plus CRC */
    uint64_t frames_overflow; /* longer than RS_LINK_MAX_FRAME: dropped up to the next 0x00 */
} rs_link_deframer_stats_t;

typedef struct rs_link_deframer {
    uint8_t buf[RS_LINK_MAX_FRAME];
    uint32_t len;
    int32_t overflow;
    rs_link_deframer_stats_t stats;
} rs_link_deframer_t;

void rs_link_deframer_init(rs_link_deframer_t *d);

/* Consumes bytes from *data (up to *len) until one whole valid message is found: then FILLS
 * msg (cap >= RS_LINK_MAX_MESSAGE), advances *data / *len past the consumed bytes and returns
 * the message length. Returns 0 when all input was consumed without completing a message.
 * Bad frames are dropped and counted, never returned. O(bytes consumed). */
rs_status_t rs_link_deframer_feed(rs_link_deframer_t *d, const uint8_t **data, size_t *len, uint8_t *msg,
                                  size_t cap);

#ifdef __cplusplus
}
#endif

#endif /* RSDRV_RS_LINK_FRAME_H */

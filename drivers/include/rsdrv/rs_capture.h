/*
 * The rangeslam capture format: timestamped records of what a transport delivered (or was
 * sent), as written by `rangeslam record` and read by the replay transport and the decoder.
 * Byte layout: docs/formats/capture.md. OS-free encoder and incremental reader.
 */
#ifndef RSDRV_RS_CAPTURE_H
#define RSDRV_RS_CAPTURE_H

#include "rs_drv.h"

#ifdef __cplusplus
extern "C" {
#endif

#define RS_CAPTURE_FILE_HEADER 16u
#define RS_CAPTURE_RECORD_HEADER 24u
#define RS_CAPTURE_RECORD_TRAILER 4u
#define RS_CAPTURE_VERSION 1u
#define RS_CAPTURE_RECORD_MAGIC 0x31525352u /* "RSR1" little-endian */

enum rs_capture_dir { RS_CAPTURE_RX = 0, RS_CAPTURE_TX = 1 };

typedef struct rs_capture_record {
    uint64_t stamp_us;
    uint8_t unit;  /* rs_unit_t */
    uint8_t dir;   /* rs_capture_dir */
    uint32_t len;
    const uint8_t *data; /* LENT by the reader until its next feed */
} rs_capture_record_t;

/* FILLS the 16-byte file header. */
void rs_capture_file_header(uint8_t out[RS_CAPTURE_FILE_HEADER]);
/* Encodes one record (header, data, CRC). Returns the bytes written (28 + len) or
 * RS_ERR_CAPACITY / RS_ERR_INVALID_ARG. O(len). */
rs_status_t rs_capture_encode_record(uint64_t stamp_us, rs_unit_t unit, uint8_t dir,
                                     const uint8_t *data, uint32_t len, uint8_t *out, size_t cap);

typedef struct rs_capture_reader {
    rs_parser_stats_t stats; /* packets_ok = records; length_errors counts records over buf_cap */
    uint32_t file_header_done;
    uint32_t version_error;  /* the file header announced an unknown major version */
    uint8_t hdr[RS_CAPTURE_RECORD_HEADER + 4];
    uint32_t have;           /* header bytes collected */
    uint32_t in_body;        /* collecting data + CRC */
    uint32_t body_need;
    uint32_t body_got;
    uint8_t *buf;            /* BORROWED from the caller for the reader's lifetime */
    size_t buf_cap;
    uint32_t ready;
} rs_capture_reader_t;

/* FILLS *r. BORROWS buf (records longer than cap - 4 are refused and counted). */
void rs_capture_reader_init(rs_capture_reader_t *r, uint8_t *buf, size_t cap);
/* Consumes bytes until one record completes. FILLS *consumed; returns 1 with *rec filled
 * (data LENT until the next feed), 0 when all bytes were used, RS_ERR_VERSION for a file of an
 * unknown major version, RS_ERR_INVALID_ARG. Corrupt records are counted and skipped; the
 * reader resynchronises on the next record header. O(len). */
rs_status_t rs_capture_reader_feed(rs_capture_reader_t *r, const uint8_t *data, size_t len,
                                   size_t *consumed, rs_capture_record_t *rec);

#ifdef __cplusplus
}
#endif

#endif /* RSDRV_RS_CAPTURE_H */

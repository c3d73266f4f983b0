/*
 * CAN frames without OS headers: one struct, its compact wire record (what CAN transports
 * deliver per read and captures store per record), ISO-TP (ISO 15765-2) segmentation and
 * reassembly, and the can-utils `candump -l` log line format. Spec: docs/protocols/can.md.
 * OS-free, no heap.
 */
#ifndef RSDRV_RS_CAN_H
#define RSDRV_RS_CAN_H

#include "rs_drv.h"

#ifdef __cplusplus
extern "C" {
#endif

enum rs_can_flag {
    RS_CAN_EXT = 0x01, /* 29-bit identifier */
    RS_CAN_RTR = 0x02, /* remote request (classic only) */
    RS_CAN_FD = 0x04,  /* CAN FD frame (FDF) */
    RS_CAN_BRS = 0x08, /* FD bit-rate switch */
    RS_CAN_ESI = 0x10  /* FD error state indicator */
};

typedef struct rs_can_frame {
    uint32_t id;
    uint8_t flags;
    uint8_t len; /* data bytes: 0..8 classic, 0..8,12,16,20,24,32,48,64 FD */
    uint8_t data[64];
} rs_can_frame_t;

#define RS_CAN_RECORD_HEADER 6u
#define RS_CAN_RECORD_MAX (RS_CAN_RECORD_HEADER + 64u)

/* 1 when len is a valid data length for the frame kind. */
int rs_can_len_valid(uint8_t flags, uint8_t len);

/* Record: u32 LE id, u8 flags, u8 len, data. Returns bytes written (6 + len) or
 * RS_ERR_CAPACITY / RS_ERR_INVALID_ARG. O(len). */
rs_status_t rs_can_record_encode(const rs_can_frame_t *f, uint8_t *out, size_t cap);
/* Parses exactly one record of n bytes. Returns 0, RS_ERR_TRUNCATED (n disagrees with len),
 * RS_ERR_PARSE (bad id, flags or length). O(len). */
rs_status_t rs_can_record_decode(const uint8_t *rec, size_t n, rs_can_frame_t *f);

/* ---- candump -l / -L lines: "(1700000000.123456) can0 123#DEADBEEF" ---- */
/* Parses one line (no newline needed). FILLS *f, *stamp_us and iface (NUL-terminated, at most
 * iface_cap-1 chars; iface may be NULL). Returns 0 or RS_ERR_PARSE. O(line length). */
rs_status_t rs_candump_parse_line(const char *line, size_t n, rs_can_frame_t *f, uint64_t *stamp_us,
                                  char *iface, size_t iface_cap);
/* Formats one line with '\n'. Returns characters written or RS_ERR_CAPACITY (needs <= 200). */
rs_status_t rs_candump_format_line(const rs_can_frame_t *f, uint64_t stamp_us, const char *iface,
                                   char *out, size_t cap);

/* ---- ISO-TP, normal addressing ---- */
#define RS_ISOTP_SNIFF_MAX_PDU 4095u

typedef struct rs_isotp_sniff_stats {
    uint64_t frames_in;
    uint64_t frames_ignored;   /* other identifiers, flow control, padding-only */
    uint64_t sequence_errors;  /* CF with the wrong sequence number or no FF before it */
    uint64_t length_errors;    /* SF/FF lengths that cannot be */
    uint64_t aborted;          /* a new SF/FF arrived while a PDU was incomplete */
    uint64_t pdus_out;
} rs_isotp_sniff_stats_t;

typedef struct rs_isotp_sniff {
    uint32_t rx_id;      /* frames from this identifier are reassembled */
    uint8_t rx_ext;      /* 1: rx_id is 29-bit */
    uint32_t expected;   /* PDU length announced by the FF, 0 when idle */
    uint32_t got;
    uint8_t next_sn;
    uint32_t ready_len;  /* length of the PDU in buf when one is complete */
    rs_isotp_sniff_stats_t stats;
    uint8_t buf[RS_ISOTP_SNIFF_MAX_PDU];
} rs_isotp_sniff_t;

void rs_isotp_sniff_init(rs_isotp_sniff_t *rx, uint32_t rx_id, uint8_t rx_ext);
/* Feeds one frame. Returns the PDU length (> 0) when a PDU completed (read rx->buf before
 * the next call), 0 otherwise. Bad frames are counted, never fatal. O(len). */
rs_status_t rs_isotp_sniff_feed(rs_isotp_sniff_t *rx, const rs_can_frame_t *f);

/* Receives each frame of a segmented PDU; BORROWS f for the call. */
typedef rs_status_t (*rs_can_emit_fn)(void *ctx, const rs_can_frame_t *f);
/* Splits a PDU into classic 8-byte SF / FF / CF frames from tx_id (no flow control waited
 * for: the emitter paces). Returns 0, RS_ERR_INVALID_ARG (len 0 or > 4095) or emit's error. */
rs_status_t rs_can_isotp_segment(const uint8_t *pdu, size_t len, uint32_t tx_id, uint8_t tx_ext,
                             rs_can_emit_fn emit, void *ctx);

#ifdef __cplusplus
}
#endif

#endif /* RSDRV_RS_CAN_H */

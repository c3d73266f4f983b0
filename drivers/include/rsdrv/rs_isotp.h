/*
 * ISO-TP (ISO 15765-2) over classic CAN, normal addressing: one endpoint that receives PDUs on
 * rx_id and sends on tx_id (the profile link over CAN). SF / FF / CF / FC with block size and
 * STmin in both directions, sequence-number checking and N_Bs / N_Cr timeouts. Frames are
 * padded to 8 bytes. Pure C, no OS, no heap: frames go out through the emit callback and time
 * comes in as now_us. PDUs up to RS_ISOTP_MAX_PDU bytes (the 12-bit length form only).
 */
#ifndef RSDRV_RS_ISOTP_H
#define RSDRV_RS_ISOTP_H

#include "rangeslam/rs_types.h"
#include "rsdrv/rs_link_frame.h"

#ifdef __cplusplus
extern "C" {
#endif

#define RS_ISOTP_MAX_PDU RS_LINK_MAX_MESSAGE
#define RS_ISOTP_PAD 0xCCu

/* Sends one 8-byte classic CAN frame (standard id when can_id <= 0x7FF). Returns RS_OK or a
 * negative error (the transfer in progress is then aborted and counted). */
typedef rs_status_t (*rs_isotp_emit_fn)(void *context, uint32_t can_id, const uint8_t *data, uint8_t len);

typedef struct rs_isotp_config {
    uint32_t tx_id;
    uint32_t rx_id;
    uint8_t block_size;  /* CFs the peer may send per flow control, 0 = all */
    uint8_t st_min;      /* separation the peer must keep, ISO-TP encoding (0x00-0x7F ms, 0xF1-0xF9 x100 us) */
    uint32_t timeout_us; /* N_Bs / N_Cr; 0 = 1 s */
    rs_isotp_emit_fn emit;
    void *context;
} rs_isotp_config_t;

typedef struct rs_isotp_stats {
    uint64_t frames_in;
    uint64_t frames_other_id; /* not for rx_id: ignored */
    uint64_t frames_bad;      /* unknown PCI, short frame, unexpected CF or FC */
    uint64_t sequence_errors; /* CF out of order: the PDU in progress is dropped */
    uint64_t timeouts;
    uint64_t overflows;       /* peer announced a PDU above RS_ISOTP_MAX_PDU (answered with FC OVFLW) */
    uint64_t emit_errors;
    uint64_t pdus_in;
    uint64_t pdus_out;
    uint64_t tx_aborted; /* transmissions dropped by rs_isotp_abort_tx */
} rs_isotp_stats_t;

typedef enum rs_isotp_tx_state { RS_ISOTP_TX_IDLE = 0, RS_ISOTP_TX_WAIT_FC = 1, RS_ISOTP_TX_SENDING = 2 } rs_isotp_tx_state_t;

typedef struct rs_isotp {
    rs_isotp_config_t cfg;
    uint8_t rx[RS_ISOTP_MAX_PDU];
    uint32_t rx_total;
    uint32_t rx_got;
    uint8_t rx_sn;
    uint8_t rx_block_left;
    int32_t rx_active;
    uint64_t rx_deadline_us;
    uint8_t tx[RS_ISOTP_MAX_PDU];
    uint32_t tx_total;
    uint32_t tx_sent;
    uint8_t tx_sn;
    uint8_t tx_block_left; /* 0 with tx_block_size 0 means unlimited */
    uint8_t tx_block_size;
    uint32_t tx_gap_us;
    rs_isotp_tx_state_t tx_state;
    uint64_t tx_next_us;
    uint64_t tx_deadline_us;
    rs_isotp_stats_t stats;
} rs_isotp_t;

/* BORROWS cfg (copied). RS_ERR_INVALID_ARG without emit. O(1). */
rs_status_t rs_isotp_init(rs_isotp_t *t, const rs_isotp_config_t *cfg);

/* Feeds one received CAN frame. FILLS pdu (cap >= RS_ISOTP_MAX_PDU) and returns its length
 * when a PDU completes, else 0. Flow-control frames for our own transmission are consumed
 * here. May emit a flow-control frame. O(len). */
rs_status_t rs_isotp_on_frame(rs_isotp_t *t, uint32_t can_id, const uint8_t *data, uint8_t len, uint64_t now_us,
                              uint8_t *pdu, size_t cap);

/* Starts sending pdu (copied). Returns RS_OK, RS_ERR_STATE while a transmission is in
 * progress, RS_ERR_INVALID_ARG for an empty or too long pdu, or the emit error. Single
 * frames go out at once; longer PDUs continue in rs_isotp_poll. */
rs_status_t rs_isotp_send(rs_isotp_t *t, const uint8_t *pdu, size_t len, uint64_t now_us);

/* Sends the consecutive frames now allowed by flow control and STmin, and expires timeouts.
 * Call it whenever time passes. Returns RS_OK, or RS_ERR_TIMEOUT once when a transfer expired. */
rs_status_t rs_isotp_poll(rs_isotp_t *t, uint64_t now_us);

/* Drops the transmission in progress, if any (counted in tx_aborted), so the next rs_isotp_send
 * starts at once; the peer sees the new First or Single Frame and drops its partial reception.
 * For a request/response server: a resent request means the peer gave up on the answer in
 * progress (its flow control or a frame was lost), and the new answer is the one it waits for,
 * not one second of N_Bs later. O(1). */
void rs_isotp_abort_tx(rs_isotp_t *t);

#ifdef __cplusplus
}
#endif

#endif /* RSDRV_RS_ISOTP_H */

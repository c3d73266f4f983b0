/*
 * CAN range sensors:
 *  - Benewake TF03-CAN: one range per frame from transmit id 0x003 (defaults of the TF03
 *    manual), distance cm and strength little-endian. Each frame becomes a one-beam scan at
 *    angle 0. Spec: docs/protocols/tf03_can.md.
 *  - rangeslam multi-beam scan over ISO-TP: one PDU per scan in our documented framing.
 *    Spec: docs/protocols/can_scan_isotp.md.
 * OS-free, per-instance state, no heap.
 */
#ifndef RSDRV_RS_CANRANGE_H
#define RSDRV_RS_CANRANGE_H

#include "rs_can.h"
#include "rs_drv.h"
#include "rs_sensor.h"

#ifdef __cplusplus
extern "C" {
#endif

#define RS_TF03_DEFAULT_TX_ID 0x003u

typedef struct rs_tf03 {
    uint32_t tx_id;          /* the sensor's transmit identifier (11-bit) */
    uint16_t min_strength;   /* readings below are reported as no return; 0 keeps all */
    rs_parser_stats_t stats;
    uint32_t ready;
    uint16_t last_distance_cm;
    uint16_t last_strength;
    rs_scan_buf_t scan;      /* one beam */
} rs_tf03_t;

void rs_tf03_init(rs_tf03_t *p, uint32_t tx_id, uint16_t min_strength);
/* One frame. Returns 1 when it was a range frame (read the one-beam scan), 0 otherwise. */
rs_status_t rs_tf03_feed_frame(rs_tf03_t *p, const rs_can_frame_t *f, uint64_t stamp_us);
void rs_tf03_get_scan(const rs_tf03_t *p, rs_scan_t *scan);

/* ---- multi-beam scan PDU ---- */
#define RS_CANSCAN_DEFAULT_TX_ID 0x3E0u
#define RS_CANSCAN_HEADER 16u
#define RS_CANSCAN_MAX_BEAMS 1024u
#define RS_CANSCAN_FLAG_AMPLITUDE 0x01u

typedef struct rs_canscan {
    rs_isotp_sniff_t isotp;     /* reassembles PDUs when fed raw frames */
    rs_parser_stats_t stats;
    uint32_t ready;
    uint16_t last_seq;
    uint32_t have_seq;
    uint64_t seq_gaps;       /* scans lost between two received ones */
    rs_scan_buf_t scan;
} rs_canscan_t;

void rs_canscan_init(rs_canscan_t *p, uint32_t tx_id);
/* One raw frame (ISO-TP reassembled here). Returns 1 when a scan completed. */
rs_status_t rs_canscan_feed_frame(rs_canscan_t *p, const rs_can_frame_t *f, uint64_t stamp_us);
/* One reassembled PDU (from a kernel ISO-TP socket). Returns 1 for a valid scan, 0 when it was
 * refused (counted). */
rs_status_t rs_canscan_feed_pdu(rs_canscan_t *p, const uint8_t *pdu, size_t len, uint64_t stamp_us);
void rs_canscan_get_scan(const rs_canscan_t *p, rs_scan_t *scan);
/* Encodes a scan PDU (BORROWS scan; needs a regular fan or per-beam angles that are one). Returns
 * the PDU length, RS_ERR_CAPACITY when cap is short, RS_ERR_INVALID_ARG for 0 or too many beams. */
rs_status_t rs_canscan_encode(const rs_scan_t *scan, uint16_t seq, uint32_t device_stamp_us,
                              uint8_t *out, size_t cap);

extern const rs_sensor_desc_t rs_sensor_tf03;
extern const rs_sensor_desc_t rs_sensor_canscan;

#ifdef __cplusplus
}
#endif

#endif /* RSDRV_RS_CANRANGE_H */

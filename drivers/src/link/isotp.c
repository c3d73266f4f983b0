/* ISO-TP over classic CAN (normal addressing) for the profile link. */
#include <string.h>

#include "rsdrv/rs_isotp.h"

#define PCI_SF 0x0u
#define PCI_FF 0x1u
#define PCI_CF 0x2u
#define PCI_FC 0x3u
#define FC_CTS 0u
#define FC_WAIT 1u
#define FC_OVFLW 2u

static uint32_t timeout_us(const rs_isotp_t *t) { return t->cfg.timeout_us != 0u ? t->cfg.timeout_us : 1000000u; }

static rs_status_t emit(rs_isotp_t *t, const uint8_t *data, uint8_t len)
{
    uint8_t frame[8];
    memset(frame, RS_ISOTP_PAD, sizeof frame);
    memcpy(frame, data, len);
    rs_status_t st = t->cfg.emit(t->cfg.context, t->cfg.tx_id, frame, 8);
    if (st < 0) {
        t->stats.emit_errors++;
    }
    return st;
}

static rs_status_t send_fc(rs_isotp_t *t, uint8_t status)
{
    uint8_t fc[3] = {(uint8_t)(PCI_FC << 4 | status), t->cfg.block_size, t->cfg.st_min};
    return emit(t, fc, 3);
}

/* STmin to microseconds; reserved values count as the maximum, as the standard asks. */
static uint32_t st_min_us(uint8_t v)
{
    if (v <= 0x7Fu) {
        return (uint32_t)v * 1000u;
    }
    if (v >= 0xF1u && v <= 0xF9u) {
        return (uint32_t)(v - 0xF0u) * 100u;
    }
    return 127000u;
}

rs_status_t rs_isotp_init(rs_isotp_t *t, const rs_isotp_config_t *cfg)
{
    RS_VERIFY(t != NULL && cfg != NULL && cfg->emit != NULL, RS_ERR_INVALID_ARG);
    memset(t, 0, sizeof *t);
    t->cfg = *cfg;
    return RS_OK;
}

static void on_fc(rs_isotp_t *t, const uint8_t *data, uint8_t len, uint64_t now_us)
{
    if (t->tx_state != RS_ISOTP_TX_WAIT_FC || len < 3u) {
        t->stats.frames_bad++;
        return;
    }
    uint8_t status = data[0] & 0x0Fu;
    if (status == FC_WAIT) {
        t->tx_deadline_us = now_us + timeout_us(t);
        return;
    }
    if (status != FC_CTS) { /* overflow or reserved: the peer cannot take this PDU */
        t->tx_state = RS_ISOTP_TX_IDLE;
        t->stats.frames_bad += status != FC_OVFLW;
        return;
    }
    t->tx_block_size = data[1];
    t->tx_block_left = data[1];
    t->tx_gap_us = st_min_us(data[2]);
    t->tx_state = RS_ISOTP_TX_SENDING;
    t->tx_next_us = now_us;
}

rs_status_t rs_isotp_on_frame(rs_isotp_t *t, uint32_t can_id, const uint8_t *data, uint8_t len, uint64_t now_us,
                              uint8_t *pdu, size_t cap)
{
    RS_VERIFY(t != NULL && data != NULL && pdu != NULL && cap >= RS_ISOTP_MAX_PDU, RS_ERR_INVALID_ARG);
    t->stats.frames_in++;
    if (can_id != t->cfg.rx_id) {
        t->stats.frames_other_id++;
        return 0;
    }
    if (len < 1u) {
        t->stats.frames_bad++;
        return 0;
    }
    uint8_t pci = data[0] >> 4;
    if (pci == PCI_FC) {
        on_fc(t, data, len, now_us);
        return 0;
    }
    if (pci == PCI_SF) {
        uint8_t n = data[0] & 0x0Fu;
        if (n == 0u || n > 7u || n + 1u > len) {
            t->stats.frames_bad++;
            return 0;
        }
        t->rx_active = 0; /* a new PDU replaces one in progress */
        memcpy(pdu, data + 1, n);
        t->stats.pdus_in++;
        return n;
    }
    if (pci == PCI_FF) {
        uint32_t total = ((uint32_t)(data[0] & 0x0Fu) << 8) | (len > 1u ? data[1] : 0u);
        if (len < 8u || total < 8u) {
            t->stats.frames_bad++;
            return 0;
        }
        if (total > RS_ISOTP_MAX_PDU) {
            t->stats.overflows++;
            t->rx_active = 0;
            (void)send_fc(t, FC_OVFLW);
            return 0;
        }
        memcpy(t->rx, data + 2, 6);
        t->rx_total = total;
        t->rx_got = 6;
        t->rx_sn = 1;
        t->rx_block_left = t->cfg.block_size;
        t->rx_active = 1;
        t->rx_deadline_us = now_us + timeout_us(t);
        if (send_fc(t, FC_CTS) < 0) {
            t->rx_active = 0;
        }
        return 0;
    }
    if (pci == PCI_CF) {
        if (!t->rx_active) {
            t->stats.frames_bad++;
            return 0;
        }
        if ((data[0] & 0x0Fu) != t->rx_sn) {
            t->stats.sequence_errors++;
            t->rx_active = 0;
            return 0;
        }
        uint32_t n = t->rx_total - t->rx_got;
        n = n < 7u ? n : 7u;
        if (len < n + 1u) {
            t->stats.frames_bad++;
            t->rx_active = 0;
            return 0;
        }
        memcpy(t->rx + t->rx_got, data + 1, n);
        t->rx_got += n;
        t->rx_sn = (uint8_t)((t->rx_sn + 1u) & 0x0Fu);
        t->rx_deadline_us = now_us + timeout_us(t);
        if (t->rx_got == t->rx_total) {
            t->rx_active = 0;
            memcpy(pdu, t->rx, t->rx_total);
            t->stats.pdus_in++;
            return (rs_status_t)t->rx_total;
        }
        if (t->cfg.block_size != 0u && --t->rx_block_left == 0u) {
            t->rx_block_left = t->cfg.block_size;
            if (send_fc(t, FC_CTS) < 0) {
                t->rx_active = 0;
            }
        }
        return 0;
    }
    t->stats.frames_bad++;
    return 0;
}

rs_status_t rs_isotp_send(rs_isotp_t *t, const uint8_t *pdu, size_t len, uint64_t now_us)
{
    RS_VERIFY(t != NULL && pdu != NULL && len > 0u && len <= RS_ISOTP_MAX_PDU, RS_ERR_INVALID_ARG);
    RS_VERIFY(t->tx_state == RS_ISOTP_TX_IDLE, RS_ERR_STATE);
    if (len <= 7u) {
        uint8_t sf[8];
        sf[0] = (uint8_t)len;
        memcpy(sf + 1, pdu, len);
        rs_status_t st = emit(t, sf, (uint8_t)(len + 1u));
        if (st < 0) {
            return st;
        }
        t->stats.pdus_out++;
        return RS_OK;
    }
    memcpy(t->tx, pdu, len);
    t->tx_total = (uint32_t)len;
    uint8_t ff[8] = {(uint8_t)(PCI_FF << 4 | (len >> 8)), (uint8_t)len};
    memcpy(ff + 2, pdu, 6);
    rs_status_t st = emit(t, ff, 8);
    if (st < 0) {
        return st;
    }
    t->tx_sent = 6;
    t->tx_sn = 1;
    t->tx_state = RS_ISOTP_TX_WAIT_FC;
    t->tx_deadline_us = now_us + timeout_us(t);
    return RS_OK;
}

rs_status_t rs_isotp_poll(rs_isotp_t *t, uint64_t now_us)
{
    RS_VERIFY(t != NULL, RS_ERR_INVALID_ARG);
    rs_status_t result = RS_OK;
    if (t->rx_active && now_us > t->rx_deadline_us) {
        t->rx_active = 0;
        t->stats.timeouts++;
        result = RS_ERR_TIMEOUT;
    }
    if (t->tx_state == RS_ISOTP_TX_WAIT_FC && now_us > t->tx_deadline_us) {
        t->tx_state = RS_ISOTP_TX_IDLE;
        t->stats.timeouts++;
        result = RS_ERR_TIMEOUT;
    }
    while (t->tx_state == RS_ISOTP_TX_SENDING && now_us >= t->tx_next_us) {
        uint8_t cf[8];
        uint32_t n = t->tx_total - t->tx_sent;
        n = n < 7u ? n : 7u;
        cf[0] = (uint8_t)(PCI_CF << 4 | t->tx_sn);
        memcpy(cf + 1, t->tx + t->tx_sent, n);
        if (emit(t, cf, (uint8_t)(n + 1u)) < 0) {
            t->tx_state = RS_ISOTP_TX_IDLE;
            return RS_ERR_IO;
        }
        t->tx_sent += n;
        t->tx_sn = (uint8_t)((t->tx_sn + 1u) & 0x0Fu);
        if (t->tx_sent == t->tx_total) {
            t->tx_state = RS_ISOTP_TX_IDLE;
            t->stats.pdus_out++;
            break;
        }
        if (t->tx_block_size != 0u && --t->tx_block_left == 0u) {
            t->tx_state = RS_ISOTP_TX_WAIT_FC;
            t->tx_deadline_us = now_us + timeout_us(t);
            break;
        }
        if (t->tx_gap_us != 0u) {
            t->tx_next_us = now_us + t->tx_gap_us;
        }
    }
    return result;
}

void rs_isotp_abort_tx(rs_isotp_t *t)
{
    RS_ASSERT(t != NULL);
    if (t->tx_state != RS_ISOTP_TX_IDLE) {
        t->tx_state = RS_ISOTP_TX_IDLE;
        t->stats.tx_aborted++;
    }
}

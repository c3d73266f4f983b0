/* Benewake TF03-CAN and the ISO-TP multi-beam scan (docs/protocols/tf03_can.md,
 * docs/protocols/can_scan_isotp.md). OS-free. */
#include "rsdrv/rs_canrange.h"

#include <math.h>
#include <string.h>

void rs_tf03_init(rs_tf03_t *p, uint32_t tx_id, uint16_t min_strength)
{
    memset(p, 0, sizeof *p);
    p->tx_id = tx_id;
    p->min_strength = min_strength;
}

rs_status_t rs_tf03_feed_frame(rs_tf03_t *p, const rs_can_frame_t *f, uint64_t stamp_us)
{
    RS_VERIFY(p && f, RS_ERR_INVALID_ARG);
    p->ready = 0;
    p->stats.bytes_in += f->len;
    if (f->id != p->tx_id || (f->flags & (RS_CAN_EXT | RS_CAN_RTR))) {
        p->stats.packets_dropped++;
        return 0;
    }
    if (f->len < 4) {
        p->stats.length_errors++;
        return 0;
    }
    p->stats.packets_ok++;
    p->last_distance_cm = rs_le16(f->data);
    p->last_strength = rs_le16(f->data + 2);
    int valid = p->last_distance_cm != 0 && p->last_strength >= p->min_strength;
    p->scan.num_beams = 1;
    p->scan.stamp_us = stamp_us;
    p->scan.angle_rad[0] = 0.0f;
    p->scan.range_m[0] = valid ? (float)p->last_distance_cm * 0.01f : 0.0f;
    p->scan.amplitude[0] = (float)p->last_strength;
    p->stats.points_out++;
    p->stats.scans_out++;
    p->ready = 1;
    return 1;
}

void rs_tf03_get_scan(const rs_tf03_t *p, rs_scan_t *scan)
{
    rs_scan_buf_view(&p->scan, 1, scan);
    if (!p->ready) {
        scan->num_beams = 0;
    }
}

/* ---- multi-beam PDU ---- */

void rs_canscan_init(rs_canscan_t *p, uint32_t tx_id)
{
    memset(p, 0, sizeof *p);
    rs_isotp_sniff_init(&p->isotp, tx_id, 0);
}

rs_status_t rs_canscan_feed_pdu(rs_canscan_t *p, const uint8_t *pdu, size_t len, uint64_t stamp_us)
{
    RS_VERIFY(p && (pdu || len == 0), RS_ERR_INVALID_ARG);
    p->ready = 0;
    p->stats.bytes_in += len;
    if (len < RS_CANSCAN_HEADER + 2 || pdu[0] != 'R' || pdu[1] != 'S' || pdu[2] != 1) {
        p->stats.length_errors++;
        return 0;
    }
    uint32_t n = rs_le16(pdu + 6);
    uint32_t amp = (pdu[3] & RS_CANSCAN_FLAG_AMPLITUDE) ? 1u : 0u;
    size_t need = RS_CANSCAN_HEADER + (size_t)n * 2u * (1u + amp) + 2u;
    if (n == 0 || n > RS_CANSCAN_MAX_BEAMS || need != len || (pdu[3] & ~RS_CANSCAN_FLAG_AMPLITUDE)) {
        p->stats.length_errors++;
        return 0;
    }
    if (rs_crc16_ccitt_update(0xFFFF, pdu, len - 2) != rs_le16(pdu + len - 2)) {
        p->stats.crc_errors++;
        return 0;
    }
    uint16_t seq = rs_le16(pdu + 4);
    if (p->have_seq && seq != (uint16_t)(p->last_seq + 1u)) {
        p->seq_gaps += (uint16_t)(seq - p->last_seq - 1u);
    }
    p->last_seq = seq;
    p->have_seq = 1;
    float amin = (float)(int16_t)rs_le16(pdu + 12) * 1e-4f;
    float ainc = (float)(int16_t)rs_le16(pdu + 14) * 1e-5f;
    p->scan.num_beams = 0;
    p->scan.stamp_us = stamp_us;
    for (uint32_t i = 0; i < n; i++) {
        uint16_t mm = rs_le16(pdu + RS_CANSCAN_HEADER + 2 * i);
        uint16_t a = amp ? rs_le16(pdu + RS_CANSCAN_HEADER + 2 * n + 2 * i) : 0;
        (void)rs_scan_buf_push(&p->scan, amin + ainc * (float)i, (float)mm * 0.001f, a, &p->stats);
    }
    p->stats.packets_ok++;
    p->stats.points_out += n;
    p->stats.scans_out++;
    p->ready = 1 + amp; /* remembers whether amplitudes came along */
    return 1;
}

rs_status_t rs_canscan_feed_frame(rs_canscan_t *p, const rs_can_frame_t *f, uint64_t stamp_us)
{
    RS_VERIFY(p && f, RS_ERR_INVALID_ARG);
    p->ready = 0;
    const rs_isotp_sniff_stats_t *is = &p->isotp.stats;
    uint64_t bad_before = is->sequence_errors + is->length_errors + is->aborted;
    rs_status_t n = rs_isotp_sniff_feed(&p->isotp, f);
    /* a broken transfer is a length error of the scan it carried */
    p->stats.length_errors += is->sequence_errors + is->length_errors + is->aborted - bad_before;
    if (n <= 0) {
        return 0;
    }
    return rs_canscan_feed_pdu(p, p->isotp.buf, (size_t)n, stamp_us);
}

void rs_canscan_get_scan(const rs_canscan_t *p, rs_scan_t *scan)
{
    rs_scan_buf_view(&p->scan, p->ready == 2, scan);
    if (!p->ready) {
        scan->num_beams = 0;
    }
}

rs_status_t rs_canscan_encode(const rs_scan_t *scan, uint16_t seq, uint32_t device_stamp_us,
                              uint8_t *out, size_t cap)
{
    RS_VERIFY(scan && out && scan->num_beams > 0 && scan->num_beams <= RS_CANSCAN_MAX_BEAMS,
              RS_ERR_INVALID_ARG);
    uint32_t n = scan->num_beams;
    uint32_t amp = scan->amplitude ? 1u : 0u;
    size_t need = RS_CANSCAN_HEADER + (size_t)n * 2u * (1u + amp) + 2u;
    RS_VERIFY(need <= RS_ISOTP_SNIFF_MAX_PDU, RS_ERR_INVALID_ARG);
    RS_VERIFY(cap >= need, RS_ERR_CAPACITY);
    float amin = scan->angle_rad ? scan->angle_rad[0] : scan->angle_min_rad;
    float ainc = scan->angle_rad ? (n > 1 ? (scan->angle_rad[n - 1] - scan->angle_rad[0]) / (float)(n - 1) : 0.0f)
                                 : scan->angle_increment_rad;
    out[0] = 'R';
    out[1] = 'S';
    out[2] = 1;
    out[3] = amp ? RS_CANSCAN_FLAG_AMPLITUDE : 0;
    rs_put_le16(out + 4, seq);
    rs_put_le16(out + 6, (uint16_t)n);
    rs_put_le32(out + 8, device_stamp_us);
    rs_put_le16(out + 12, (uint16_t)(int16_t)lrintf(amin * 1e4f));
    rs_put_le16(out + 14, (uint16_t)(int16_t)lrintf(ainc * 1e5f));
    for (uint32_t i = 0; i < n; i++) {
        float r = scan->range_m[i];
        uint16_t mm = (isfinite(r) && r > 0.0f && r < 65.0f) ? (uint16_t)(r * 1000.0f + 0.5f) : 0u;
        rs_put_le16(out + RS_CANSCAN_HEADER + 2 * i, mm);
        if (amp) {
            float a = scan->amplitude[i];
            uint16_t lsb = a >= 65535.0f ? 65535u : (a > 0.0f ? (uint16_t)lrintf(a) : 0u); /* NaN -> 0 */
            rs_put_le16(out + RS_CANSCAN_HEADER + 2 * n + 2 * i, lsb);
        }
    }
    rs_put_le16(out + need - 2, rs_crc16_ccitt_update(0xFFFF, out, need - 2));
    return (rs_status_t)need;
}

/* ---- registry glue: CAN sensors take one frame record per feed ---- */

static rs_status_t frame_of(rs_unit_t unit, const uint8_t *d, size_t n, rs_can_frame_t *f,
                            rs_parser_stats_t *st)
{
    RS_VERIFY(unit == RS_UNIT_CAN_FRAME, RS_ERR_UNSUPPORTED);
    if (rs_can_record_decode(d, n, f) != RS_OK) {
        st->length_errors++;
        st->bytes_in += n;
        return 0;
    }
    return 1;
}

static void tf03_init_any(void *s) { rs_tf03_init(s, RS_TF03_DEFAULT_TX_ID, 0); }
static rs_status_t tf03_feed_any(void *s, rs_unit_t unit, const uint8_t *d, size_t n, uint64_t t, size_t *c)
{
    rs_tf03_t *p = s;
    RS_VERIFY(c && (d || n == 0), RS_ERR_INVALID_ARG);
    rs_can_frame_t f;
    p->ready = 0;
    rs_status_t st = frame_of(unit, d, n, &f, &p->stats);
    if (st <= 0) {
        *c = st < 0 ? 0 : n;
        return st;
    }
    *c = n;
    return rs_tf03_feed_frame(p, &f, t);
}
static void tf03_scan_any(const void *s, rs_scan_t *scan) { rs_tf03_get_scan(s, scan); }
static const rs_parser_stats_t *tf03_stats_any(const void *s) { return &((const rs_tf03_t *)s)->stats; }

typedef struct can_enc {
    float scan_hz;
    uint32_t seq;
    uint64_t t_us;
    rs_emit_fn emit;
    void *ctx;
} can_enc_t;

static void can_enc_init(void *enc, float scan_hz)
{
    can_enc_t *e = enc;
    memset(e, 0, sizeof *e);
    e->scan_hz = scan_hz > 0.0f ? scan_hz : 10.0f;
}

static rs_status_t emit_frame(can_enc_t *e, const rs_can_frame_t *f)
{
    uint8_t rec[RS_CAN_RECORD_MAX];
    rs_status_t n = rs_can_record_encode(f, rec, sizeof rec);
    if (n < 0) {
        return n;
    }
    return e->emit(e->ctx, RS_UNIT_CAN_FRAME, rec, (size_t)n);
}

/* TF03: the beam nearest to straight ahead, one frame per scan. */
static rs_status_t tf03_encode(void *enc, const rs_scan_t *scan, rs_emit_fn emit, void *ctx)
{
    can_enc_t *e = enc;
    float r = rs_scan_lookup(scan, 0.0f, 0.05f, NULL);
    rs_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = RS_TF03_DEFAULT_TX_ID;
    f.len = 8;
    uint16_t cm = (r > 0.0f && r < 180.0f) ? (uint16_t)(r * 100.0f + 0.5f) : 0u;
    rs_put_le16(f.data, cm);
    rs_put_le16(f.data + 2, cm ? 1000u : 0u);
    e->emit = emit;
    e->ctx = ctx;
    return emit_frame(e, &f);
}

static rs_status_t isotp_emit(void *ctx, const rs_can_frame_t *f) { return emit_frame(ctx, f); }

/* Multi-beam: one ISO-TP PDU per scan, frames back to back (a sniffer needs no flow control). */
static rs_status_t canscan_encode_any(void *enc, const rs_scan_t *scan, rs_emit_fn emit, void *ctx)
{
    can_enc_t *e = enc;
    uint8_t pdu[RS_ISOTP_SNIFF_MAX_PDU];
    rs_status_t n = rs_canscan_encode(scan, (uint16_t)e->seq++, (uint32_t)e->t_us, pdu, sizeof pdu);
    if (n < 0) {
        return n;
    }
    e->t_us += (uint64_t)(1e6f / e->scan_hz);
    e->emit = emit;
    e->ctx = ctx;
    return rs_can_isotp_segment(pdu, (size_t)n, RS_CANSCAN_DEFAULT_TX_ID, 0, isotp_emit, e);
}

static void canscan_init_any(void *s) { rs_canscan_init(s, RS_CANSCAN_DEFAULT_TX_ID); }
static rs_status_t canscan_feed_any(void *s, rs_unit_t unit, const uint8_t *d, size_t n, uint64_t t,
                                    size_t *c)
{
    rs_canscan_t *p = s;
    RS_VERIFY(c && (d || n == 0), RS_ERR_INVALID_ARG);
    if (unit == RS_UNIT_DATAGRAM) {
        *c = n;
        return rs_canscan_feed_pdu(p, d, n, t);
    }
    rs_can_frame_t f;
    p->ready = 0;
    rs_status_t st = frame_of(unit, d, n, &f, &p->stats);
    if (st <= 0) {
        *c = st < 0 ? 0 : n;
        return st;
    }
    *c = n;
    return rs_canscan_feed_frame(p, &f, t);
}
static void canscan_scan_any(const void *s, rs_scan_t *scan) { rs_canscan_get_scan(s, scan); }
static const rs_parser_stats_t *canscan_stats_any(const void *s) { return &((const rs_canscan_t *)s)->stats; }

const rs_sensor_desc_t rs_sensor_tf03 = {
    .name = "tf03_can",
    .summary = "Benewake TF03-CAN (std id 0x003, distance cm + strength, 1 Mbit/s)",
    .unit = RS_UNIT_CAN_FRAME,
    .state_bytes = sizeof(rs_tf03_t),
    .enc_state_bytes = sizeof(can_enc_t),
    .line_bytes_per_s = 100.0 * 14.0, /* ~100 frames/s of 6+8-byte records */
    .init = tf03_init_any,
    .feed = tf03_feed_any,
    .get_scan = tf03_scan_any,
    .stats = tf03_stats_any,
    .enc_init = can_enc_init,
    .encode = tf03_encode,
};

const rs_sensor_desc_t rs_sensor_canscan = {
    .name = "canscan",
    .summary = "rangeslam multi-beam scan, one ISO-TP PDU per scan (id 0x3E0)",
    .unit = RS_UNIT_CAN_FRAME,
    .state_bytes = sizeof(rs_canscan_t),
    .enc_state_bytes = sizeof(can_enc_t),
    .line_bytes_per_s = 1e6 / 130.0 * 14.0, /* a saturated 1 Mbit/s bus, ~130 bit per frame */
    .init = canscan_init_any,
    .feed = canscan_feed_any,
    .get_scan = canscan_scan_any,
    .stats = canscan_stats_any,
    .enc_init = can_enc_init,
    .encode = canscan_encode_any,
};

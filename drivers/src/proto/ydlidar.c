/* YDLIDAR X4 packet parser and emulator (docs/protocols/ydlidar_x4.md). OS-free. */
#include "rsdrv/rs_ydlidar.h"

#include <math.h>
#include <string.h>

#define DEG2RAD ((float)(RS_PI / 180.0))

static const uint8_t cmd_scan[2] = {0xA5, 0x60};

void rs_ydlidar_init(rs_ydlidar_t *p)
{
    memset(p, 0, sizeof *p);
}

uint16_t rs_ydlidar_checksum(const uint8_t *pkt, uint32_t lsn)
{
    uint16_t cs = (uint16_t)(rs_le16(pkt) ^ rs_le16(pkt + 2) ^ rs_le16(pkt + 4) ^ rs_le16(pkt + 6));
    for (uint32_t i = 0; i < lsn; i++) {
        cs ^= rs_le16(pkt + RS_YDLIDAR_HEADER_BYTES + 2 * i);
    }
    return cs;
}

float rs_ydlidar_correction_deg(float distance_mm)
{
    if (distance_mm <= 0.0f) {
        return 0.0f;
    }
    return atanf(21.8f * (155.3f - distance_mm) / (155.3f * distance_mm)) / DEG2RAD;
}

static void shift(rs_ydlidar_t *p)
{
    uint32_t k = 1;
    while (k < p->have && p->win[k] != 0xAA) {
        k++;
    }
    p->stats.bytes_skipped += k;
    memmove(p->win, p->win + k, p->have - k);
    p->have -= k;
}

static void carry_take(rs_ydlidar_t *p)
{
    p->scan.num_beams = 0;
    p->scan.stamp_us = p->carry_stamp_us;
    for (uint32_t i = 0; i < p->carry_n; i++) {
        (void)rs_scan_buf_push(&p->scan, p->carry_angle[i], p->carry_range[i], 0, &p->stats);
    }
    p->carry_n = 0;
}

/* A verified packet: returns 1 when it closed a turn. */
static int add_packet(rs_ydlidar_t *p, const uint8_t *pkt, uint64_t stamp_us)
{
    uint8_t ct = pkt[2];
    uint32_t lsn = pkt[3];
    float fsa = (float)(rs_le16(pkt + 4) >> 1) / 64.0f;
    float lsa = (float)(rs_le16(pkt + 6) >> 1) / 64.0f;
    float diff = lsa - fsa;
    if (diff < 0.0f) {
        diff += 360.0f;
    }
    int start = ct & 1u;
    if (start && (ct >> 1)) {
        p->scan_hz = (float)(ct >> 1) / 10.0f;
    }
    for (uint32_t i = 0; i < lsn; i++) {
        float mm = (float)rs_le16(pkt + RS_YDLIDAR_HEADER_BYTES + 2 * i) / 4.0f;
        float deg = fsa + (lsn > 1 ? diff * (float)i / (float)(lsn - 1) : 0.0f);
        deg += rs_ydlidar_correction_deg(mm);
        float ang = rs_wrap_2pi(-deg * DEG2RAD); /* device angles grow clockwise */
        p->stats.points_out++;
        if (start) {
            if (p->carry_n == 0) {
                p->carry_stamp_us = stamp_us;
            }
            p->carry_angle[p->carry_n] = ang;
            p->carry_range[p->carry_n] = mm * 0.001f;
            p->carry_n++;
        } else {
            if (p->scan.num_beams == 0) {
                p->scan.stamp_us = stamp_us;
            }
            (void)rs_scan_buf_push(&p->scan, ang, mm * 0.001f, 0, &p->stats);
        }
    }
    if (!start) {
        return 0;
    }
    if (p->scan.num_beams == 0) {
        if (p->carry_n == 0) {
            p->carry_stamp_us = stamp_us;
        }
        carry_take(p);
        return 0;
    }
    return 1;
}

/* Verifies whole packets at the window's start; returns 1 when one closed a turn. */
static int process(rs_ydlidar_t *p, uint64_t stamp_us)
{
    for (;;) {
        if (p->have >= 1 && p->win[0] != 0xAA) {
            shift(p);
            continue;
        }
        if (p->have >= 2 && p->win[1] != 0x55) {
            shift(p);
            continue;
        }
        if (p->have >= 4 && (p->win[3] == 0 || p->win[3] > RS_YDLIDAR_MAX_SAMPLES)) {
            p->stats.length_errors++;
            shift(p);
            continue;
        }
        if (p->have < 4 || p->have < RS_YDLIDAR_HEADER_BYTES + 2u * p->win[3]) {
            return 0;
        }
        uint32_t lsn = p->win[3];
        uint32_t n = RS_YDLIDAR_HEADER_BYTES + 2u * lsn;
        if (rs_ydlidar_checksum(p->win, lsn) != rs_le16(p->win + 8)) {
            p->stats.crc_errors++;
            shift(p);
            continue;
        }
        uint8_t pkt[sizeof p->win];
        memcpy(pkt, p->win, n);
        memmove(p->win, p->win + n, p->have - n);
        p->have -= n;
        p->stats.packets_ok++;
        if (add_packet(p, pkt, stamp_us)) {
            p->ready = 1;
            p->stats.scans_out++;
            return 1;
        }
    }
}

rs_status_t rs_ydlidar_feed(rs_ydlidar_t *p, const uint8_t *data, size_t len, uint64_t stamp_us,
                            size_t *consumed)
{
    RS_VERIFY(p && consumed && (data || len == 0), RS_ERR_INVALID_ARG);
    *consumed = 0;
    if (p->ready) {
        p->ready = 0;
        carry_take(p);
        /* bytes kept after the packet that closed the last turn come first */
        if (process(p, stamp_us)) {
            return 1;
        }
    }
    size_t i = 0;
    while (i < len) {
        uint8_t b = data[i++];
        p->stats.bytes_in++;
        if (p->have == 0 && b != 0xAA) {
            p->stats.bytes_skipped++;
            continue;
        }
        p->win[p->have++] = b;
        if (process(p, stamp_us)) {
            *consumed = i;
            return 1;
        }
    }
    *consumed = i;
    return 0;
}

void rs_ydlidar_get_scan(const rs_ydlidar_t *p, rs_scan_t *scan)
{
    rs_scan_buf_view(&p->scan, 0, scan);
    if (!p->ready) {
        scan->num_beams = 0;
    }
}

/* ---- emulator: a start packet, then 40-sample packets; 5000 samples/s ---- */

typedef struct yd_enc {
    float scan_hz;
} yd_enc_t;

static void yd_enc_init(void *enc, float scan_hz)
{
    ((yd_enc_t *)enc)->scan_hz = scan_hz > 0.0f ? scan_hz : 7.0f;
}

/* The distance a sample at raw angle deg reports, with the decoder's correction undone. */
static uint16_t yd_sample(const rs_scan_t *scan, float deg, float tol)
{
    float mm = rs_scan_lookup(scan, -deg * DEG2RAD, tol, NULL) * 1000.0f;
    for (int it = 0; it < 3; it++) {
        float c = rs_ydlidar_correction_deg(mm);
        mm = rs_scan_lookup(scan, -(deg + c) * DEG2RAD, tol, NULL) * 1000.0f;
    }
    return (mm > 0.0f && mm < 16000.0f) ? (uint16_t)(mm * 4.0f + 0.5f) : 0u;
}

static rs_status_t yd_emit(const uint8_t ct, uint32_t lsn, float fsa, float lsa, const rs_scan_t *scan,
                           float tol, rs_emit_fn emit, void *ctx)
{
    uint8_t pkt[RS_YDLIDAR_HEADER_BYTES + 2 * RS_YDLIDAR_MAX_SAMPLES];
    pkt[0] = 0xAA;
    pkt[1] = 0x55;
    pkt[2] = ct;
    pkt[3] = (uint8_t)lsn;
    rs_put_le16(pkt + 4, (uint16_t)(((uint32_t)(fsa * 64.0f + 0.5f) << 1) | 1u));
    rs_put_le16(pkt + 6, (uint16_t)(((uint32_t)(lsa * 64.0f + 0.5f) << 1) | 1u));
    float f = (float)(rs_le16(pkt + 4) >> 1) / 64.0f;
    float l = (float)(rs_le16(pkt + 6) >> 1) / 64.0f;
    float diff = l - f;
    if (diff < 0.0f) {
        diff += 360.0f;
    }
    for (uint32_t i = 0; i < lsn; i++) {
        float deg = f + (lsn > 1 ? diff * (float)i / (float)(lsn - 1) : 0.0f);
        rs_put_le16(pkt + RS_YDLIDAR_HEADER_BYTES + 2 * i, yd_sample(scan, deg, tol));
    }
    rs_put_le16(pkt + 8, rs_ydlidar_checksum(pkt, lsn));
    return emit(ctx, RS_UNIT_STREAM, pkt, RS_YDLIDAR_HEADER_BYTES + 2 * lsn);
}

static rs_status_t yd_encode(void *enc, const rs_scan_t *scan, rs_emit_fn emit, void *ctx)
{
    yd_enc_t *e = enc;
    uint32_t per = 40;
    uint32_t n = (uint32_t)(5000.0f / e->scan_hz / (float)per + 0.5f) * per;
    float step = 360.0f / (float)(n + 1);
    float tol = step * DEG2RAD + 0.02f;
    uint32_t hz10 = (uint32_t)(e->scan_hz * 10.0f + 0.5f);
    uint8_t ct0 = (uint8_t)(1u | ((hz10 > 127 ? 127 : hz10) << 1));
    rs_status_t st = yd_emit(ct0, 1, 0.0f, 0.0f, scan, tol, emit, ctx);
    for (uint32_t b = 0; st >= 0 && b < n; b += per) {
        float fsa = step * (float)(b + 1);
        float lsa = step * (float)(b + per);
        st = yd_emit(0, per, fsa, lsa, scan, tol, emit, ctx);
    }
    return st < 0 ? st : RS_OK;
}

static void init_any(void *s) { rs_ydlidar_init(s); }
RS_SENSOR_STREAM_GLUE(ydlidar, rs_ydlidar_t, RS_UNIT_STREAM, rs_ydlidar_feed, rs_ydlidar_get_scan)

const rs_sensor_desc_t rs_sensor_ydlidar_x4 = {
    .name = "ydlidar_x4",
    .summary = "YDLIDAR X4 (A5 60; AA 55 packets, 128000 baud via termios2)",
    .unit = RS_UNIT_STREAM,
    RS_SENSOR_STREAM_FIELDS(ydlidar, cmd_scan),
    .default_baud = 128000,
    .state_bytes = sizeof(rs_ydlidar_t),
    .enc_state_bytes = sizeof(yd_enc_t),
    .line_bytes_per_s = 128000.0 / 10.0,
    .init = init_any,
    .enc_init = yd_enc_init,
    .encode = yd_encode,
};

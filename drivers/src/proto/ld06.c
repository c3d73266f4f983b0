/* LD06 / LD19 packet parser and emulator (docs/protocols/ld06.md). OS-free. */
#include "rsdrv/rs_ld06.h"

#include <math.h>
#include <string.h>

#define LD06_HEADER 0x54u
#define LD06_VER_LEN 0x2Cu
#define DEG2RAD ((float)(RS_PI / 180.0))

void rs_ld06_config_default(rs_ld06_config_t *cfg)
{
    cfg->point_rate_hz = 4500;
    cfg->clockwise = 1;
}

void rs_ld06_init(rs_ld06_t *p, const rs_ld06_config_t *cfg)
{
    memset(p, 0, sizeof *p);
    if (cfg) {
        p->cfg = *cfg;
    } else {
        rs_ld06_config_default(&p->cfg);
    }
    if (p->cfg.point_rate_hz == 0) {
        p->cfg.point_rate_hz = 4500;
    }
    p->last_start_cdeg = -1;
}

rs_status_t rs_ld06_decode_packet(const uint8_t pkt[RS_LD06_PACKET_BYTES], rs_ld06_packet_t *out)
{
    RS_VERIFY(pkt[0] == LD06_HEADER && pkt[1] == LD06_VER_LEN, RS_ERR_PARSE);
    RS_VERIFY(rs_crc8_ld06(pkt, RS_LD06_PACKET_BYTES - 1) == pkt[RS_LD06_PACKET_BYTES - 1], RS_ERR_CRC);
    out->speed_deg_s = rs_le16(pkt + 2);
    out->start_angle_cdeg = rs_le16(pkt + 4);
    for (uint32_t i = 0; i < RS_LD06_POINTS; i++) {
        out->distance_mm[i] = rs_le16(pkt + 6 + 3 * i);
        out->intensity[i] = pkt[8 + 3 * i];
    }
    out->end_angle_cdeg = rs_le16(pkt + 42);
    out->timestamp_ms = rs_le16(pkt + 44);
    return RS_OK;
}

void rs_ld06_encode_packet(const rs_ld06_packet_t *in, uint8_t out[RS_LD06_PACKET_BYTES])
{
    out[0] = LD06_HEADER;
    out[1] = LD06_VER_LEN;
    rs_put_le16(out + 2, in->speed_deg_s);
    rs_put_le16(out + 4, in->start_angle_cdeg);
    for (uint32_t i = 0; i < RS_LD06_POINTS; i++) {
        rs_put_le16(out + 6 + 3 * i, in->distance_mm[i]);
        out[8 + 3 * i] = in->intensity[i];
    }
    rs_put_le16(out + 42, in->end_angle_cdeg);
    rs_put_le16(out + 44, in->timestamp_ms);
    out[46] = rs_crc8_ld06(out, RS_LD06_PACKET_BYTES - 1);
}

/* Drops the window's first byte and realigns on the next header byte. */
static void ld06_shift(rs_ld06_t *p)
{
    uint32_t k = 1;
    while (k < p->have && p->win[k] != LD06_HEADER) {
        k++;
    }
    p->stats.bytes_skipped += k;
    memmove(p->win, p->win + k, p->have - k);
    p->have -= k;
}

static float ld06_angle_rad(const rs_ld06_t *p, uint32_t cdeg)
{
    float a = (float)cdeg * (DEG2RAD / 100.0f);
    return p->cfg.clockwise ? rs_wrap_2pi(-a) : rs_wrap_2pi(a);
}

/* Moves the points of the packet that opened this turn into the (empty) scan buffer. */
static void ld06_take_carry(rs_ld06_t *p)
{
    p->scan.num_beams = 0;
    p->scan.stamp_us = p->carry_stamp_us;
    for (uint32_t i = 0; i < p->carry_n; i++) {
        (void)rs_scan_buf_push(&p->scan, p->carry_angle[i], p->carry_range[i], p->carry_amp[i], &p->stats);
    }
    p->carry_n = 0;
}

/* Adds a decoded packet; returns 1 when it closed a revolution. */
static int ld06_add_packet(rs_ld06_t *p, const rs_ld06_packet_t *k, uint64_t stamp_us)
{
    uint32_t diff = ((uint32_t)k->end_angle_cdeg + 36000u - k->start_angle_cdeg) % 36000u;
    /* The vendor SDK refuses a packet spanning over 1.5x the angle 12 points should cover. */
    float max_span_cdeg = (float)k->speed_deg_s * 100.0f * (float)RS_LD06_POINTS /
                          (float)p->cfg.point_rate_hz * 1.5f;
    if (k->start_angle_cdeg >= 36000u || k->end_angle_cdeg >= 36000u || (float)diff > max_span_cdeg) {
        p->stats.packets_dropped++;
        return 0;
    }
    p->stats.packets_ok++;
    int closed = 0;
    if (p->last_start_cdeg >= 0 && (int32_t)k->start_angle_cdeg < p->last_start_cdeg &&
        p->scan.num_beams > 0) {
        closed = 1; /* the start angle wrapped: the previous turn is complete */
    }
    p->last_start_cdeg = k->start_angle_cdeg;
    if (p->scan.num_beams == 0 && !closed) {
        p->scan.stamp_us = stamp_us;
    }
    float step_cdeg = (float)diff / (float)(RS_LD06_POINTS - 1);
    for (uint32_t i = 0; i < RS_LD06_POINTS; i++) {
        float cdeg = (float)k->start_angle_cdeg + step_cdeg * (float)i;
        int next_turn = closed;
        if (cdeg >= 36000.0f) {
            cdeg -= 36000.0f;
            next_turn = 1; /* points past 360 deg belong to the next turn */
        }
        float range = (float)k->distance_mm[i] * 0.001f;
        float ang = ld06_angle_rad(p, (uint32_t)(cdeg + 0.5f) % 36000u);
        if (next_turn) {
            if (p->carry_n == 0) {
                p->carry_stamp_us = stamp_us;
            }
            p->carry_angle[p->carry_n] = ang;
            p->carry_range[p->carry_n] = range;
            p->carry_amp[p->carry_n] = k->intensity[i];
            p->carry_n++;
        } else {
            (void)rs_scan_buf_push(&p->scan, ang, range, k->intensity[i], &p->stats);
        }
        p->stats.points_out++;
    }
    if (!closed && p->carry_n > 0) {
        closed = 1; /* the packet itself crossed 360 deg */
    }
    if (closed && p->scan.num_beams == 0) {
        ld06_take_carry(p); /* nothing to close yet */
        closed = 0;
    }
    return closed;
}

rs_status_t rs_ld06_feed(rs_ld06_t *p, const uint8_t *data, size_t len, uint64_t stamp_us,
                         size_t *consumed)
{
    RS_VERIFY(p && consumed && (data || len == 0), RS_ERR_INVALID_ARG);
    if (p->ready) {
        p->ready = 0;
        ld06_take_carry(p);
    }
    size_t i = 0;
    while (i < len) {
        uint8_t b = data[i++];
        p->stats.bytes_in++;
        if (p->have == 0 && b != LD06_HEADER) {
            p->stats.bytes_skipped++;
            continue;
        }
        p->win[p->have++] = b;
        if (p->have == 2 && b != LD06_VER_LEN) {
            p->stats.length_errors++;
            do {
                ld06_shift(p);
            } while (p->have >= 2 && p->win[1] != LD06_VER_LEN);
            continue;
        }
        while (p->have == RS_LD06_PACKET_BYTES) {
            rs_ld06_packet_t k;
            if (rs_ld06_decode_packet(p->win, &k) != RS_OK) {
                p->stats.crc_errors++;
                ld06_shift(p);
                /* The shifted window may hold a misaligned header pair: recheck it. */
                while (p->have >= 2 && p->win[1] != LD06_VER_LEN) {
                    ld06_shift(p);
                }
                continue;
            }
            p->have = 0;
            if (ld06_add_packet(p, &k, stamp_us)) {
                p->ready = 1;
                p->stats.scans_out++;
                *consumed = i;
                return 1;
            }
        }
    }
    *consumed = i;
    return 0;
}

void rs_ld06_get_scan(const rs_ld06_t *p, rs_scan_t *scan)
{
    rs_scan_buf_view(&p->scan, 1, scan);
    if (!p->ready) {
        scan->num_beams = 0;
    }
}

/* ---- emulator ---- */

typedef struct ld06_enc {
    float scan_hz;
    uint32_t point_index; /* points emitted so far */
    uint32_t time_ms;
} ld06_enc_t;

static void ld06_enc_init(void *enc, float scan_hz)
{
    ld06_enc_t *e = enc;
    memset(e, 0, sizeof *e);
    e->scan_hz = scan_hz > 0.0f ? scan_hz : 10.0f;
}

/* One turn: round(4500 / scan_hz) points, clockwise from 0 deg, in whole packets. */
static rs_status_t ld06_encode(void *enc, const rs_scan_t *scan, rs_emit_fn emit, void *ctx)
{
    ld06_enc_t *e = enc;
    uint32_t per_turn = (uint32_t)(4500.0f / e->scan_hz + 0.5f);
    per_turn = (per_turn + RS_LD06_POINTS - 1) / RS_LD06_POINTS * RS_LD06_POINTS;
    float step_cdeg = 36000.0f / (float)per_turn;
    float tol = step_cdeg * 0.5f * (DEG2RAD / 100.0f) + 0.02f;
    uint16_t speed = (uint16_t)(e->scan_hz * 360.0f + 0.5f);
    for (uint32_t base = 0; base < per_turn; base += RS_LD06_POINTS) {
        rs_ld06_packet_t k;
        uint8_t out[RS_LD06_PACKET_BYTES];
        k.speed_deg_s = speed;
        k.start_angle_cdeg = (uint16_t)((uint32_t)((float)base * step_cdeg + 0.5f) % 36000u);
        k.end_angle_cdeg = (uint16_t)((uint32_t)((float)(base + RS_LD06_POINTS - 1) * step_cdeg + 0.5f) % 36000u);
        k.timestamp_ms = (uint16_t)(e->time_ms % 30000u);
        float span = (float)(((uint32_t)k.end_angle_cdeg + 36000u - k.start_angle_cdeg) % 36000u) /
                     (float)(RS_LD06_POINTS - 1);
        for (uint32_t i = 0; i < RS_LD06_POINTS; i++) {
            float cdeg = (float)k.start_angle_cdeg + span * (float)i;
            float amp = 0.0f;
            float r = rs_scan_lookup(scan, -cdeg * (DEG2RAD / 100.0f), tol, &amp);
            uint32_t mm = (r > 0.0f && r < 65.0f) ? (uint32_t)(r * 1000.0f + 0.5f) : 0u;
            k.distance_mm[i] = (uint16_t)mm;
            uint8_t lsb = amp >= 255.0f ? 255u : (amp >= 1.0f ? (uint8_t)lrintf(amp) : 0u);
            k.intensity[i] = (uint8_t)(mm ? (lsb ? lsb : 200u) : 0u);
        }
        rs_ld06_encode_packet(&k, out);
        rs_status_t st = emit(ctx, RS_UNIT_STREAM, out, sizeof out);
        if (st < 0) {
            return st;
        }
        e->point_index += RS_LD06_POINTS;
        e->time_ms = (uint32_t)((float)e->point_index * 1000.0f / 4500.0f);
    }
    return RS_OK;
}

static void ld06_init_any(void *s) { rs_ld06_init(s, NULL); }
static rs_status_t ld06_feed_any(void *s, rs_unit_t unit, const uint8_t *d, size_t n, uint64_t t, size_t *c)
{
    RS_VERIFY(unit == RS_UNIT_STREAM, RS_ERR_UNSUPPORTED);
    return rs_ld06_feed(s, d, n, t, c);
}
static void ld06_scan_any(const void *s, rs_scan_t *scan) { rs_ld06_get_scan(s, scan); }
static const rs_parser_stats_t *ld06_stats_any(const void *s) { return &((const rs_ld06_t *)s)->stats; }

const rs_sensor_desc_t rs_sensor_ld06 = {
    .name = "ld06",
    .summary = "LDROBOT LD06/LD19 (47-byte packets, 230400 baud, streams on power-up)",
    .unit = RS_UNIT_STREAM,
    .default_baud = 230400,
    .state_bytes = sizeof(rs_ld06_t),
    .enc_state_bytes = sizeof(ld06_enc_t),
    .line_bytes_per_s = 230400.0 / 10.0,
    .init = ld06_init_any,
    .feed = ld06_feed_any,
    .get_scan = ld06_scan_any,
    .stats = ld06_stats_any,
    .enc_init = ld06_enc_init,
    .encode = ld06_encode,
};

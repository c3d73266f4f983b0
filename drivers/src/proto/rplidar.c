/* RPLIDAR standard and express scan parser and emulator (docs/protocols/rplidar.md). OS-free. */
#include "rsdrv/rs_rplidar.h"

#include <string.h>

#define DEG2RAD ((float)(RS_PI / 180.0))

static const uint8_t desc_standard[RS_RPLIDAR_DESC_BYTES] = {0xA5, 0x5A, 0x05, 0x00, 0x00, 0x40, 0x81};
static const uint8_t desc_express[RS_RPLIDAR_DESC_BYTES] = {0xA5, 0x5A, 0x54, 0x00, 0x00, 0x40, 0x82};
static const uint8_t cmd_scan[2] = {0xA5, 0x20};
static const uint8_t cmd_express[9] = {0xA5, 0x82, 0x05, 0x00, 0x00, 0x00, 0x00, 0x00, 0x22};

void rs_rplidar_init(rs_rplidar_t *p, rs_rplidar_mode_t mode)
{
    memset(p, 0, sizeof *p);
    p->mode = mode;
    p->last_angle_deg = -1.0f;
}

rs_status_t rs_rplidar_request(uint8_t cmd, const uint8_t *payload, uint8_t len, uint8_t *out, size_t cap)
{
    size_t need = len ? 4u + len : 2u;
    RS_VERIFY(out && (payload || len == 0), RS_ERR_INVALID_ARG);
    RS_VERIFY(cap >= need, RS_ERR_CAPACITY);
    out[0] = 0xA5;
    out[1] = cmd;
    if (len == 0) {
        return 2;
    }
    out[2] = len;
    uint8_t chk = (uint8_t)(0xA5 ^ cmd ^ len);
    for (uint8_t i = 0; i < len; i++) {
        out[3 + i] = payload[i];
        chk ^= payload[i];
    }
    out[3 + len] = chk;
    return (rs_status_t)need;
}

uint8_t rs_rplidar_capsule_checksum(const uint8_t capsule[RS_RPLIDAR_CAPSULE_BYTES])
{
    uint8_t chk = 0;
    for (uint32_t i = 2; i < RS_RPLIDAR_CAPSULE_BYTES; i++) {
        chk ^= capsule[i];
    }
    return chk;
}

static void drop(rs_rplidar_t *p, uint32_t k)
{
    memmove(p->win, p->win + k, p->have - k);
    p->have -= k;
}

static void carry_take(rs_rplidar_t *p)
{
    p->scan.num_beams = 0;
    p->scan.stamp_us = p->carry_stamp_us;
    for (uint32_t i = 0; i < p->carry_n; i++) {
        (void)rs_scan_buf_push(&p->scan, p->carry_angle[i], p->carry_range[i], p->carry_amp[i], &p->stats);
    }
    p->carry_n = 0;
}

/* Adds one sample; new_turn puts it (and the rest of this unit) into the next scan. */
static void add_sample(rs_rplidar_t *p, float deg, float range_m, uint16_t quality, int new_turn,
                       uint64_t stamp_us)
{
    float ang = rs_wrap_2pi(-deg * DEG2RAD); /* device angles grow clockwise */
    p->stats.points_out++;
    if (new_turn || p->carry_n > 0) {
        if (p->carry_n == 0) {
            p->carry_stamp_us = stamp_us;
        }
        if (p->carry_n < 32) {
            p->carry_angle[p->carry_n] = ang;
            p->carry_range[p->carry_n] = range_m;
            p->carry_amp[p->carry_n] = quality;
            p->carry_n++;
        }
        return;
    }
    if (p->scan.num_beams == 0) {
        p->scan.stamp_us = stamp_us;
    }
    (void)rs_scan_buf_push(&p->scan, ang, range_m, quality, &p->stats);
}

/* After a unit: a turn is complete when samples were carried over and the scan is not empty. */
static int close_turn(rs_rplidar_t *p)
{
    if (p->carry_n == 0) {
        return 0;
    }
    if (p->scan.num_beams == 0) {
        carry_take(p);
        return 0;
    }
    p->ready = 1;
    p->stats.scans_out++;
    return 1;
}

static int node_valid(const uint8_t *n)
{
    return ((n[0] ^ (n[0] >> 1)) & 1u) && (n[1] & 1u);
}

static int standard_node(rs_rplidar_t *p, const uint8_t *n, uint64_t stamp_us)
{
    uint32_t start = n[0] & 1u;
    uint16_t quality = (uint16_t)(n[0] >> 2);
    float deg = (float)(rs_le16(n + 1) >> 1) / 64.0f;
    float range = (float)rs_le16(n + 3) / 4.0f * 0.001f;
    add_sample(p, deg, range, quality, (int)start, stamp_us);
    return close_turn(p);
}

/* Decodes capsule prev with the start angle of its successor cur (the SDK's method). */
static int express_pair(rs_rplidar_t *p, const uint8_t *prev, const uint8_t *cur, uint64_t stamp_us)
{
    int32_t start_prev = rs_le16(prev + 2) & 0x7FFF;
    int32_t start_cur = rs_le16(cur + 2) & 0x7FFF;
    int32_t diff_q8 = (start_cur << 2) - (start_prev << 2);
    if (start_prev > start_cur) {
        diff_q8 += 360 << 8;
    }
    int32_t inc_q16 = diff_q8 << 3;
    int32_t raw_q16 = start_prev << 10;
    int wrapped = 0;
    for (uint32_t c = 0; c < 16; c++) {
        const uint8_t *cab = prev + 4 + 5 * c;
        uint16_t d[2] = {rs_le16(cab), rs_le16(cab + 2)};
        int32_t off[2] = {(int32_t)((cab[4] & 0xFu) | ((d[0] & 3u) << 4)),
                          (int32_t)((cab[4] >> 4) | ((d[1] & 3u) << 4))};
        for (uint32_t k = 0; k < 2; k++) {
            int32_t a_q6 = (raw_q16 - (off[k] << 13)) >> 10;
            raw_q16 += inc_q16;
            while (a_q6 < 0) {
                a_q6 += 360 << 6;
            }
            while (a_q6 >= (360 << 6)) {
                a_q6 -= 360 << 6;
            }
            float deg = (float)a_q6 / 64.0f;
            if (p->last_angle_deg >= 0.0f && p->last_angle_deg - deg > 180.0f) {
                wrapped = 1;
            }
            p->last_angle_deg = deg;
            add_sample(p, deg, (float)(d[k] & 0xFFFCu) / 4.0f * 0.001f, 0, wrapped, stamp_us);
        }
    }
    return close_turn(p);
}

static int try_descriptor(rs_rplidar_t *p)
{
    if (memcmp(p->win, desc_standard, RS_RPLIDAR_DESC_BYTES) == 0) {
        p->mode = RS_RPLIDAR_STANDARD;
    } else if (memcmp(p->win, desc_express, RS_RPLIDAR_DESC_BYTES) == 0) {
        p->mode = RS_RPLIDAR_EXPRESS;
    } else {
        return 0;
    }
    drop(p, RS_RPLIDAR_DESC_BYTES);
    p->synced = 0;
    p->have_prev = 0;
    p->last_angle_deg = -1.0f;
    return 1;
}

/* Consumes whole units from the window; returns 1 when a scan completed. */
static int process(rs_rplidar_t *p, uint64_t stamp_us)
{
    for (;;) {
        if (p->have >= 2 && p->win[0] == 0xA5 && p->win[1] == 0x5A) {
            if (p->have < RS_RPLIDAR_DESC_BYTES) {
                return 0;
            }
            if (try_descriptor(p)) {
                continue;
            }
        }
        if (p->mode == RS_RPLIDAR_STANDARD) {
            /* No checksum in a node: after losing alignment, demand two valid nodes in a row. */
            uint32_t need = p->synced ? RS_RPLIDAR_NODE_BYTES : 2 * RS_RPLIDAR_NODE_BYTES;
            if (p->have < need) {
                return 0;
            }
            if (node_valid(p->win) && (p->synced || node_valid(p->win + RS_RPLIDAR_NODE_BYTES))) {
                uint8_t node[RS_RPLIDAR_NODE_BYTES];
                memcpy(node, p->win, sizeof node);
                drop(p, RS_RPLIDAR_NODE_BYTES);
                p->synced = 1;
                p->stats.packets_ok++;
                if (standard_node(p, node, stamp_us)) {
                    return 1;
                }
            } else {
                if (p->synced) {
                    p->stats.crc_errors++; /* the node's check bits are its only checksum */
                }
                p->synced = 0;
                p->stats.bytes_skipped++;
                drop(p, 1);
            }
        } else {
            if (p->have >= 1 && (p->win[0] >> 4) != 0xA) {
                p->stats.bytes_skipped++;
                drop(p, 1);
                continue;
            }
            if (p->have >= 2 && (p->win[1] >> 4) != 0x5) {
                p->stats.bytes_skipped++;
                drop(p, 1);
                continue;
            }
            if (p->have < RS_RPLIDAR_CAPSULE_BYTES) {
                return 0;
            }
            uint8_t chk = (uint8_t)((p->win[0] & 0xFu) | ((p->win[1] & 0xFu) << 4));
            if (chk != rs_rplidar_capsule_checksum(p->win)) {
                p->stats.crc_errors++;
                p->stats.bytes_skipped++;
                drop(p, 1);
                continue;
            }
            uint8_t cur[RS_RPLIDAR_CAPSULE_BYTES];
            memcpy(cur, p->win, sizeof cur);
            drop(p, RS_RPLIDAR_CAPSULE_BYTES);
            if ((rs_le16(cur + 2) & 0x7FFFu) >= 360u * 64u) {
                p->stats.packets_dropped++; /* a start angle past 360 deg: checksum luck, not data */
                p->have_prev = 0;
                continue;
            }
            p->stats.packets_ok++;
            int closed = 0;
            if (rs_le16(cur + 2) & 0x8000u) {
                p->have_prev = 0; /* new-scan flag: the stream restarted */
                p->last_angle_deg = -1.0f;
            } else if (p->have_prev) {
                closed = express_pair(p, p->prev, cur, p->prev_stamp_us);
            }
            memcpy(p->prev, cur, sizeof cur);
            p->prev_stamp_us = stamp_us;
            p->have_prev = 1;
            if (closed) {
                return 1;
            }
        }
    }
}

/* After a delivered scan, the units held back come first: 1 when they close another scan. */
static int resume(rs_rplidar_t *p, uint64_t stamp_us)
{
    if (!p->ready) {
        return 0;
    }
    p->ready = 0;
    carry_take(p);
    return process(p, stamp_us);
}

rs_status_t rs_rplidar_feed(rs_rplidar_t *p, const uint8_t *data, size_t len, uint64_t stamp_us,
                            size_t *consumed)
{
    RS_VERIFY(p && consumed && (data || len == 0), RS_ERR_INVALID_ARG);
    *consumed = 0;
    if (resume(p, stamp_us)) {
        return 1;
    }
    size_t i = 0;
    while (i < len) {
        p->win[p->have++] = data[i++];
        p->stats.bytes_in++;
        if (process(p, stamp_us)) {
            *consumed = i;
            return 1;
        }
    }
    *consumed = i;
    return 0;
}

void rs_rplidar_get_scan(const rs_rplidar_t *p, rs_scan_t *scan)
{
    rs_scan_buf_view(&p->scan, p->mode == RS_RPLIDAR_STANDARD, scan);
    if (!p->ready) {
        scan->num_beams = 0;
    }
}

/* ---- emulators ---- */

typedef struct rplidar_enc {
    float scan_hz;
    uint32_t express;
    uint32_t started;
    uint32_t capsules;
} rplidar_enc_t;

static void enc_init_std(void *enc, float scan_hz)
{
    rplidar_enc_t *e = enc;
    memset(e, 0, sizeof *e);
    e->scan_hz = scan_hz > 0.0f ? scan_hz : 10.0f;
}

static void enc_init_exp(void *enc, float scan_hz)
{
    enc_init_std(enc, scan_hz);
    ((rplidar_enc_t *)enc)->express = 1;
}

static uint16_t to_q2(float r)
{
    return (r > 0.0f && r < 16000.0f) ? (uint16_t)(r * 4000.0f + 0.5f) : 0u;
}

/* Standard: 2000 samples/s (A1), nodes clockwise from 0 deg, S set on the first of a turn. */
static rs_status_t encode_std(rplidar_enc_t *e, const rs_scan_t *scan, rs_emit_fn emit, void *ctx)
{
    uint32_t n = (uint32_t)(2000.0f / e->scan_hz + 0.5f);
    float tol = 180.0f / (float)n * DEG2RAD + 0.02f;
    for (uint32_t i = 0; i < n; i++) {
        uint32_t q6 = (uint32_t)((float)i * 360.0f * 64.0f / (float)n + 0.5f) % (360u * 64u);
        float r = rs_scan_lookup(scan, -(float)q6 / 64.0f * DEG2RAD, tol, NULL);
        uint16_t d = to_q2(r);
        uint8_t node[RS_RPLIDAR_NODE_BYTES];
        uint8_t quality = d ? 47 : 0;
        node[0] = (uint8_t)((quality << 2) | (i == 0 ? 0x1u : 0x2u));
        rs_put_le16(node + 1, (uint16_t)((q6 << 1) | 1u));
        rs_put_le16(node + 3, d);
        rs_status_t st = emit(ctx, RS_UNIT_STREAM, node, sizeof node);
        if (st < 0) {
            return st;
        }
    }
    return RS_OK;
}

/* Express: 32 samples per capsule, 4000 samples/s, offsets 0. */
static rs_status_t encode_exp(rplidar_enc_t *e, const rs_scan_t *scan, rs_emit_fn emit, void *ctx)
{
    uint32_t caps = (uint32_t)(4000.0f / e->scan_hz / 32.0f + 0.5f);
    if (caps < 2) {
        caps = 2;
    }
    uint32_t n = caps * 32;
    float tol = 180.0f / (float)n * DEG2RAD + 0.02f;
    for (uint32_t c = 0; c < caps; c++) {
        uint8_t cap[RS_RPLIDAR_CAPSULE_BYTES];
        uint32_t start_q6 = (uint32_t)((float)(c * 32) * 360.0f * 64.0f / (float)n + 0.5f) % (360u * 64u);
        rs_put_le16(cap + 2, (uint16_t)(start_q6 | (e->capsules == 0 ? 0x8000u : 0u)));
        for (uint32_t k = 0; k < 16; k++) {
            for (uint32_t j = 0; j < 2; j++) {
                float deg = (float)(c * 32 + 2 * k + j) * 360.0f / (float)n;
                uint16_t d = (uint16_t)(to_q2(rs_scan_lookup(scan, -deg * DEG2RAD, tol, NULL)) & 0xFFFCu);
                rs_put_le16(cap + 4 + 5 * k + 2 * j, d);
            }
            cap[4 + 5 * k + 4] = 0;
        }
        uint8_t chk = rs_rplidar_capsule_checksum(cap);
        cap[0] = (uint8_t)(0xA0u | (chk & 0xFu));
        cap[1] = (uint8_t)(0x50u | (chk >> 4));
        e->capsules++;
        rs_status_t st = emit(ctx, RS_UNIT_STREAM, cap, sizeof cap);
        if (st < 0) {
            return st;
        }
    }
    return RS_OK;
}

static rs_status_t rplidar_encode(void *enc, const rs_scan_t *scan, rs_emit_fn emit, void *ctx)
{
    rplidar_enc_t *e = enc;
    if (!e->started) {
        const uint8_t *d = e->express ? desc_express : desc_standard;
        rs_status_t st = emit(ctx, RS_UNIT_STREAM, d, RS_RPLIDAR_DESC_BYTES);
        if (st < 0) {
            return st;
        }
        e->started = 1;
    }
    return e->express ? encode_exp(e, scan, emit, ctx) : encode_std(e, scan, emit, ctx);
}

static void init_std(void *s) { rs_rplidar_init(s, RS_RPLIDAR_STANDARD); }
static void init_exp(void *s) { rs_rplidar_init(s, RS_RPLIDAR_EXPRESS); }
RS_SENSOR_STREAM_GLUE(rplidar, rs_rplidar_t, RS_UNIT_STREAM, rs_rplidar_feed, rs_rplidar_get_scan)

const rs_sensor_desc_t rs_sensor_rplidar = {
    .name = "rplidar",
    .summary = "Slamtec RPLIDAR standard scan (A5 20; 5-byte nodes, 115200 baud for A1/A2M8)",
    .unit = RS_UNIT_STREAM,
    RS_SENSOR_STREAM_FIELDS(rplidar, cmd_scan),
    .default_baud = 115200,
    .state_bytes = sizeof(rs_rplidar_t),
    .enc_state_bytes = sizeof(rplidar_enc_t),
    .line_bytes_per_s = 115200.0 / 10.0,
    .init = init_std,
    .enc_init = enc_init_std,
    .encode = rplidar_encode,
};

const rs_sensor_desc_t rs_sensor_rplidar_express = {
    .name = "rplidar_express",
    .summary = "Slamtec RPLIDAR express scan (A5 82; 84-byte capsules, 256000 baud for A2M7/A3)",
    .unit = RS_UNIT_STREAM,
    RS_SENSOR_STREAM_FIELDS(rplidar, cmd_express),
    .default_baud = 256000,
    .state_bytes = sizeof(rs_rplidar_t),
    .enc_state_bytes = sizeof(rplidar_enc_t),
    .line_bytes_per_s = 256000.0 / 10.0,
    .init = init_exp,
    .enc_init = enc_init_exp,
    .encode = rplidar_encode,
};

/* iToF depth-frame stream parser, depth-to-scan conversion and emulator
 * (docs/protocols/itof_usb.md). OS-free, streaming: only one row band is ever looked at. */
#include "rsdrv/rs_itof.h"

#include <math.h>
#include <string.h>

#define ITOF_MAGIC_LE 0x46545352u /* "RSTF" as a little-endian word */

enum { ST_HEADER = 0, ST_PAYLOAD = 1, ST_TRAILER = 2 };

void rs_itof_config_default(rs_itof_config_t *cfg)
{
    cfg->scan_height_rows = 8;
    cfg->range_min_m = 0.1f;
    cfg->range_max_m = 8.0f;
    cfg->min_amplitude_lsb = 20;
    cfg->flying_jump_m = 0.15f;
}

void rs_itof_init(rs_itof_t *p, const rs_itof_config_t *cfg)
{
    memset(p, 0, sizeof *p);
    if (cfg) {
        p->cfg = *cfg;
    } else {
        rs_itof_config_default(&p->cfg);
    }
    if (p->cfg.scan_height_rows == 0) {
        p->cfg.scan_height_rows = 1;
    }
}

void rs_itof_encode_header(const rs_itof_frame_header_t *h, uint8_t out[RS_ITOF_HEADER_BYTES])
{
    out[0] = 'R';
    out[1] = 'S';
    out[2] = 'T';
    out[3] = 'F';
    out[4] = 1;
    out[5] = RS_ITOF_HEADER_BYTES;
    rs_put_le16(out + 6, h->width);
    rs_put_le16(out + 8, h->height);
    rs_put_le16(out + 10, h->pixel_format);
    rs_put_le32(out + 12, h->seq);
    rs_put_le64(out + 16, h->device_stamp_us);
    rs_put_le32(out + 24, (uint32_t)lrintf(h->fx_px * 256.0f));
    rs_put_le32(out + 28, (uint32_t)lrintf(h->cx_px * 256.0f));
    rs_put_le32(out + 32, (uint32_t)lrintf(h->cy_px * 256.0f));
    rs_put_le32(out + 36, rs_crc32_update(0, out, 36));
}

rs_status_t rs_itof_decode_header(const uint8_t in[RS_ITOF_HEADER_BYTES], rs_itof_frame_header_t *h)
{
    RS_VERIFY(in[0] == 'R' && in[1] == 'S' && in[2] == 'T' && in[3] == 'F', RS_ERR_PARSE);
    RS_VERIFY(rs_crc32_update(0, in, 36) == rs_le32(in + 36), RS_ERR_CRC);
    RS_VERIFY(in[4] == 1 && in[5] == RS_ITOF_HEADER_BYTES, RS_ERR_UNSUPPORTED);
    rs_itof_frame_header_t g;
    g.width = rs_le16(in + 6);
    g.height = rs_le16(in + 8);
    g.pixel_format = rs_le16(in + 10);
    g.seq = rs_le32(in + 12);
    g.device_stamp_us = rs_le64(in + 16);
    g.fx_px = (float)rs_le32(in + 24) / 256.0f;
    g.cx_px = (float)rs_le32(in + 28) / 256.0f;
    g.cy_px = (float)rs_le32(in + 32) / 256.0f;
    RS_VERIFY(g.pixel_format == RS_ITOF_FORMAT_DEPTH_AMP, RS_ERR_UNSUPPORTED);
    RS_VERIFY(g.width > 0 && g.width <= RS_ITOF_MAX_WIDTH && g.height > 0 && g.height <= RS_ITOF_MAX_HEIGHT &&
                  g.fx_px >= 1.0f,
              RS_ERR_PARSE);
    *h = g;
    return RS_OK;
}

/* Starts a frame whose header is valid. */
static void begin_frame(rs_itof_t *p, const rs_itof_frame_header_t *h)
{
    p->fh = *h;
    p->state = ST_PAYLOAD;
    p->pos = 0;
    p->payload_bytes = (uint32_t)h->width * h->height * 4u;
    p->sum1 = 0;
    p->sum2 = 0;
    p->wfill = 0;
    p->side_have = 0;
    int32_t lo = (int32_t)h->cy_px - (int32_t)(p->cfg.scan_height_rows / 2);
    if (lo < 0) {
        lo = 0;
    }
    uint32_t hi = (uint32_t)lo + p->cfg.scan_height_rows;
    if (hi > h->height) {
        hi = h->height;
    }
    p->row_lo = (uint32_t)lo < h->height ? (uint32_t)lo : h->height;
    p->row_hi = hi;
    for (uint32_t u = 0; u < h->width; u++) {
        float x = ((float)u - h->cx_px) / h->fx_px;
        p->col_factor[u] = sqrtf(1.0f + x * x) * 0.001f;
        p->col_best[u] = INFINITY;
        p->col_amp[u] = 0;
    }
}

static void judge(rs_itof_t *p, uint32_t u, uint16_t d, uint16_t amp, uint16_t dl, uint16_t dr)
{
    if (d == 0) {
        p->pix.pixels_invalid++;
        return;
    }
    if (amp < p->cfg.min_amplitude_lsb) {
        p->pix.pixels_low_amplitude++;
        return;
    }
    if (p->cfg.flying_jump_m > 0.0f && dl && dr) {
        float jump_mm = p->cfg.flying_jump_m * 1000.0f;
        float a = fabsf((float)d - (float)dl);
        float b = fabsf((float)d - (float)dr);
        if (a > jump_mm && b > jump_mm) {
            p->pix.pixels_flying++;
            return;
        }
    }
    float r = (float)d * p->col_factor[u];
    if (r < p->cfg.range_min_m || r > p->cfg.range_max_m) {
        p->pix.pixels_out_of_range++;
        return;
    }
    if (r < p->col_best[u]) {
        p->col_best[u] = r;
        p->col_amp[u] = amp;
    }
}

/* One band pixel at column u arrived: judge its left neighbour (and itself at the row end). */
static void band_pixel(rs_itof_t *p, uint32_t u, uint16_t d, uint16_t amp)
{
    if (u > 0) {
        judge(p, u - 1, p->prev_depth, p->prev_amp, u > 1 ? p->prev2_depth : 0, d);
    }
    if (u + 1 == p->fh.width) {
        judge(p, u, d, amp, u > 0 ? p->prev_depth : 0, 0);
    }
    p->prev2_depth = p->prev_depth;
    p->prev_depth = d;
    p->prev_amp = amp;
}

static void publish(rs_itof_t *p, uint64_t stamp_us)
{
    p->scan.num_beams = 0;
    p->scan.stamp_us = stamp_us;
    for (uint32_t k = 0; k < p->fh.width; k++) {
        uint32_t u = p->fh.width - 1u - k; /* rightmost column = smallest angle */
        float x = ((float)u - p->fh.cx_px) / p->fh.fx_px;
        float r = isinf(p->col_best[u]) ? NAN : p->col_best[u];
        (void)rs_scan_buf_push(&p->scan, -atanf(x), r, p->col_amp[u], &p->stats);
    }
    p->stats.points_out += p->fh.width;
    p->stats.scans_out++;
    p->ready = 1;
}

static void header_shift(rs_itof_t *p)
{
    uint32_t k = 1;
    while (k < p->have && p->hdr[k] != 'R') {
        k++;
    }
    p->stats.bytes_skipped += k;
    memmove(p->hdr, p->hdr + k, p->have - k);
    p->have -= k;
}

void rs_itof_checksum_update(uint32_t sums[2], const uint8_t *data, size_t len)
{
    uint32_t a = sums[0], b = sums[1];
    for (size_t k = 0; k + 4 <= len; k += 4) {
        a += rs_le32(data + k);
        b += a;
    }
    sums[0] = a;
    sums[1] = b;
}

/* Adds one payload word; a word equal to the magic starts a candidate header. */
static void add_word(rs_itof_t *p, uint32_t w)
{
    p->sum1 += w;
    p->sum2 += p->sum1;
    if (!p->side_have && w == ITOF_MAGIC_LE) {
        rs_put_le32(p->side, w);
        p->side_have = 4;
    }
}

/* Runs the payload checksum over s[0, n) and watches for a header at word alignment (frames are
 * whole words and USB loses whole packets, so a cut frame's successor stays aligned). Returns
 * the bytes consumed; *switched is 1 when a valid header ended there (the new frame's payload
 * follows). The aligned bulk runs in a tight loop: this is the parser's hot path. */
static size_t payload_take(rs_itof_t *p, const uint8_t *s, size_t n, int *switched)
{
    size_t j = 0;
    *switched = 0;
    while (j < n) {
        if (p->wfill == 0 && !p->side_have) {
            uint32_t a = p->sum1, b = p->sum2;
            size_t k = j;
            for (; k + 4 <= n; k += 4) {
                uint32_t w = rs_le32(s + k);
                a += w;
                b += a;
                if (w == ITOF_MAGIC_LE) {
                    rs_put_le32(p->side, w);
                    p->side_have = 4;
                    k += 4;
                    break;
                }
            }
            p->sum1 = a;
            p->sum2 = b;
            j = k;
            if (j >= n) {
                break;
            }
            /* fewer than four bytes left, or a candidate header started: byte by byte */
        }
        uint8_t byte = s[j++];
        p->wbuf[p->wfill++] = byte;
        if (p->side_have) {
            if (p->side_have < RS_ITOF_HEADER_BYTES) {
                p->side[p->side_have++] = byte;
            }
            if (p->side_have == RS_ITOF_HEADER_BYTES) {
                p->side_have = 0;
                if (rs_itof_decode_header(p->side, &p->fh_next) == RS_OK) {
                    *switched = 1;
                    return j;
                }
            }
        }
        if (p->wfill == 4) {
            p->wfill = 0;
            add_word(p, rs_le32(p->wbuf));
        }
    }
    return n;
}

rs_status_t rs_itof_feed(rs_itof_t *p, const uint8_t *data, size_t len, uint64_t stamp_us,
                         size_t *consumed)
{
    RS_VERIFY(p && consumed && (data || len == 0), RS_ERR_INVALID_ARG);
    p->ready = 0;
    size_t i = 0;
    while (i < len) {
        if (p->state == ST_HEADER) {
            uint8_t b = data[i++];
            p->stats.bytes_in++;
            if (p->have == 0 && b != 'R') {
                p->stats.bytes_skipped++;
                continue;
            }
            p->hdr[p->have++] = b;
            while (p->have > 0 && p->have <= 4 && memcmp(p->hdr, "RSTF", p->have) != 0) {
                header_shift(p);
            }
            if (p->have == RS_ITOF_HEADER_BYTES) {
                rs_itof_frame_header_t h;
                rs_status_t st = rs_itof_decode_header(p->hdr, &h);
                if (st == RS_OK) {
                    p->have = 0;
                    begin_frame(p, &h);
                } else {
                    if (st == RS_ERR_CRC) {
                        p->stats.crc_errors++;
                    } else {
                        p->stats.length_errors++;
                    }
                    header_shift(p);
                }
            }
            continue;
        }
        if (p->state == ST_TRAILER) {
            p->trailer[p->have++] = data[i++];
            p->stats.bytes_in++;
            if (p->have < RS_ITOF_TRAILER_BYTES) {
                continue;
            }
            p->have = 0;
            p->state = ST_HEADER;
            if (rs_le32(p->trailer) != p->sum1 || rs_le32(p->trailer + 4) != p->sum2) {
                p->stats.crc_errors++;
                continue;
            }
            p->stats.packets_ok++;
            publish(p, stamp_us);
            *consumed = i;
            return 1;
        }
        /* payload */
        size_t take = p->payload_bytes - p->pos;
        if (take > len - i) {
            take = len - i;
        }
        const uint8_t *s = data + i;
        /* A header inside the payload means this frame was cut short: switch to the new one. */
        int switched = 0;
        size_t used = payload_take(p, s, take, &switched);
        if (switched) {
            p->pix.frames_truncated++;
            p->stats.length_errors++;
            p->stats.bytes_in += used;
            i += used;
            begin_frame(p, &p->fh_next);
            continue;
        }
        {
            uint32_t row_bytes = (uint32_t)p->fh.width * 4u;
            uint32_t band_lo = p->row_lo * row_bytes;
            uint32_t band_hi = p->row_hi * row_bytes;
            uint32_t a = p->pos > band_lo ? p->pos : band_lo;
            uint32_t b = p->pos + (uint32_t)take < band_hi ? p->pos + (uint32_t)take : band_hi;
            for (uint32_t q = a; q < b; q++) {
                p->pixel[q & 3u] = s[q - p->pos];
                if ((q & 3u) == 3u) {
                    uint32_t k = q / 4u;
                    band_pixel(p, k % p->fh.width, rs_le16(p->pixel), rs_le16(p->pixel + 2));
                }
            }
        }
        p->pos += (uint32_t)take;
        p->stats.bytes_in += take;
        i += take;
        if (p->pos == p->payload_bytes) {
            p->state = ST_TRAILER;
            p->have = 0;
        }
    }
    *consumed = i;
    return 0;
}

void rs_itof_get_scan(const rs_itof_t *p, rs_scan_t *scan)
{
    rs_scan_buf_view(&p->scan, 1, scan);
    if (!p->ready) {
        scan->num_beams = 0;
    }
}

/* ---- emulator: a 224 x 172 camera (pico flexx geometry) seeing the scan's walls ---- */

typedef struct itof_enc {
    float scan_hz;
    uint32_t seq;
    uint64_t t_us;
} itof_enc_t;

static void itof_enc_init(void *enc, float scan_hz)
{
    itof_enc_t *e = enc;
    memset(e, 0, sizeof *e);
    e->scan_hz = scan_hz > 0.0f ? scan_hz : 15.0f;
}

#define EMU_W 224u
#define EMU_H 172u
#define EMU_FX 210.0f

/* Every row sees the same depth per column (a wall of infinite height); amplitude 800. Emits
 * the frame in 16 KiB chunks as bulk transfers would carry it. */
static rs_status_t itof_encode(void *enc, const rs_scan_t *scan, rs_emit_fn emit, void *ctx)
{
    itof_enc_t *e = enc;
    rs_itof_frame_header_t h = {EMU_W, EMU_H, RS_ITOF_FORMAT_DEPTH_AMP, e->seq++, e->t_us,
                                EMU_FX, (EMU_W - 1) / 2.0f, (EMU_H - 1) / 2.0f};
    e->t_us += (uint64_t)(1e6f / e->scan_hz);
    uint8_t hdr[RS_ITOF_HEADER_BYTES];
    rs_itof_encode_header(&h, hdr);
    rs_status_t st = emit(ctx, RS_UNIT_STREAM, hdr, sizeof hdr);
    uint8_t row[EMU_W * 4];
    for (uint32_t u = 0; u < EMU_W; u++) {
        float x = ((float)u - h.cx_px) / h.fx_px;
        float th = -atanf(x);
        float r = rs_scan_lookup(scan, th, 0.5f / EMU_FX + 0.01f, NULL);
        float z_mm = (isfinite(r) && r > 0.0f) ? r / sqrtf(1.0f + x * x) * 1000.0f : 0.0f;
        uint16_t d = (z_mm > 0.0f && z_mm < 65535.0f) ? (uint16_t)(z_mm + 0.5f) : 0u;
        rs_put_le16(row + 4 * u, d);
        rs_put_le16(row + 4 * u + 2, d ? 800u : 0u);
    }
    uint32_t sums[2] = {0, 0};
    for (uint32_t v = 0; st >= 0 && v < EMU_H; v++) {
        rs_itof_checksum_update(sums, row, sizeof row);
        st = emit(ctx, RS_UNIT_STREAM, row, sizeof row);
    }
    uint8_t tr[RS_ITOF_TRAILER_BYTES];
    rs_put_le32(tr, sums[0]);
    rs_put_le32(tr + 4, sums[1]);
    if (st >= 0) {
        st = emit(ctx, RS_UNIT_STREAM, tr, sizeof tr);
    }
    return st < 0 ? st : RS_OK;
}

/* "RSGO" on the bulk OUT endpoint starts the stream (docs/protocols/itof_usb.md). */
static const uint8_t cmd_start[4] = {'R', 'S', 'G', 'O'};

static void init_any(void *s) { rs_itof_init(s, NULL); }
RS_SENSOR_STREAM_GLUE(itof, rs_itof_t, RS_UNIT_DATAGRAM, rs_itof_feed, rs_itof_get_scan)

const rs_sensor_desc_t rs_sensor_itof = {
    .name = "itof",
    .summary = "iToF depth frames over USB bulk (rangeslam framing), depth-to-scan per column",
    .unit = RS_UNIT_DATAGRAM,
    RS_SENSOR_STREAM_FIELDS(itof, cmd_start),
    .state_bytes = sizeof(rs_itof_t),
    .enc_state_bytes = sizeof(itof_enc_t),
    .line_bytes_per_s = 224.0 * 172.0 * 4.0 * 30.0, /* 224 x 172 at 30 fps */
    .init = init_any,
    .enc_init = itof_enc_init,
    .encode = itof_encode,
};

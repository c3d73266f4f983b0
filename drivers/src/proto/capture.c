/* Capture format encoder and incremental reader (docs/formats/capture.md). OS-free. */
#include "rsdrv/rs_capture.h"

#include <string.h>

static const uint8_t file_magic[8] = {'R', 'S', 'C', 'A', 'P', '\r', '\n', 0x1A};

void rs_capture_file_header(uint8_t out[RS_CAPTURE_FILE_HEADER])
{
    memcpy(out, file_magic, 8);
    rs_put_le16(out + 8, RS_CAPTURE_VERSION);
    rs_put_le16(out + 10, RS_CAPTURE_FILE_HEADER);
    rs_put_le32(out + 12, 0);
}

rs_status_t rs_capture_encode_record(uint64_t stamp_us, rs_unit_t unit, uint8_t dir,
                                     const uint8_t *data, uint32_t len, uint8_t *out, size_t cap)
{
    RS_VERIFY(out && (data || len == 0) && (uint32_t)unit <= RS_UNIT_DATAGRAM && dir <= 1,
              RS_ERR_INVALID_ARG);
    size_t total = (size_t)RS_CAPTURE_RECORD_HEADER + len + RS_CAPTURE_RECORD_TRAILER;
    RS_VERIFY(cap >= total && len <= 0x7FFFFFFFu, RS_ERR_CAPACITY);
    rs_put_le32(out, RS_CAPTURE_RECORD_MAGIC);
    rs_put_le64(out + 4, stamp_us);
    out[12] = (uint8_t)unit;
    out[13] = dir;
    rs_put_le16(out + 14, 0);
    rs_put_le32(out + 16, len);
    rs_put_le32(out + 20, rs_crc32_update(0, out, 20));
    if (len) {
        memcpy(out + RS_CAPTURE_RECORD_HEADER, data, len);
    }
    rs_put_le32(out + RS_CAPTURE_RECORD_HEADER + len, rs_crc32_update(0, data, len));
    return (rs_status_t)total;
}

void rs_capture_reader_init(rs_capture_reader_t *r, uint8_t *buf, size_t cap)
{
    memset(r, 0, sizeof *r);
    r->buf = buf;
    r->buf_cap = cap;
}

/* Drops the first header byte and realigns on the next 'R' (the magic's first byte). */
static void shift(rs_capture_reader_t *r)
{
    uint32_t k = 1;
    while (k < r->have && r->hdr[k] != 'R') {
        k++;
    }
    r->stats.bytes_skipped += k;
    memmove(r->hdr, r->hdr + k, r->have - k);
    r->have -= k;
}

rs_status_t rs_capture_reader_feed(rs_capture_reader_t *r, const uint8_t *data, size_t len,
                                   size_t *consumed, rs_capture_record_t *rec)
{
    RS_VERIFY(r && consumed && rec && (data || len == 0), RS_ERR_INVALID_ARG);
    RS_VERIFY(!r->version_error, RS_ERR_VERSION);
    r->ready = 0;
    size_t i = 0;
    while (i < len) {
        if (r->in_body) {
            size_t take = r->body_need - r->body_got;
            if (take > len - i) {
                take = len - i;
            }
            memcpy(r->buf + r->body_got, data + i, take);
            r->body_got += (uint32_t)take;
            r->stats.bytes_in += take;
            i += take;
            if (r->body_got < r->body_need) {
                break;
            }
            r->in_body = 0;
            uint32_t n = r->body_need - RS_CAPTURE_RECORD_TRAILER;
            if (rs_crc32_update(0, r->buf, n) != rs_le32(r->buf + n)) {
                r->stats.crc_errors++;
                continue;
            }
            r->stats.packets_ok++;
            rec->stamp_us = rs_le64(r->hdr + 4);
            rec->unit = r->hdr[12];
            rec->dir = r->hdr[13];
            rec->len = n;
            rec->data = r->buf;
            r->ready = 1;
            *consumed = i;
            return 1;
        }
        r->hdr[r->have++] = data[i++];
        r->stats.bytes_in++;
        if (!r->file_header_done) {
            if (r->have < RS_CAPTURE_FILE_HEADER && memcmp(r->hdr, file_magic, r->have < 8 ? r->have : 8) == 0) {
                continue;
            }
            if (r->have == RS_CAPTURE_FILE_HEADER) {
                r->file_header_done = 1;
                if (rs_le16(r->hdr + 8) != RS_CAPTURE_VERSION) {
                    r->version_error = 1;
                    *consumed = i;
                    return RS_ERR_VERSION;
                }
                r->have = 0;
                continue;
            }
            /* No file header: count it and look for records anyway. */
            r->file_header_done = 1;
            r->stats.length_errors++;
        }
        for (;;) {
            if (r->have == 0) {
                break;
            }
            if (memcmp(r->hdr, "RSR1", r->have < 4 ? r->have : 4) != 0) {
                shift(r);
                continue;
            }
            if (r->have < RS_CAPTURE_RECORD_HEADER) {
                break;
            }
            uint32_t n = rs_le32(r->hdr + 16);
            if (rs_crc32_update(0, r->hdr, 20) != rs_le32(r->hdr + 20) || r->hdr[12] > RS_UNIT_DATAGRAM ||
                r->hdr[13] > 1) {
                r->stats.crc_errors++;
                shift(r);
                continue;
            }
            if ((uint64_t)n + RS_CAPTURE_RECORD_TRAILER > r->buf_cap) {
                r->stats.length_errors++;
                shift(r);
                continue;
            }
            r->have = 0;
            r->in_body = 1;
            r->body_need = n + RS_CAPTURE_RECORD_TRAILER;
            r->body_got = 0;
            break;
        }
    }
    *consumed = i;
    return 0;
}

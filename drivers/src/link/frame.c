/* COBS + CRC-32 framing of profile-link messages for byte streams. */
#include <string.h>

#include "rangeslam/rs_crc32.h"
#include "rsdrv/rs_link_frame.h"

rs_status_t rs_cobs_encode(const uint8_t *src, size_t len, uint8_t *dst, size_t cap)
{
    RS_VERIFY((src != NULL || len == 0u) && dst != NULL, RS_ERR_INVALID_ARG);
    size_t out = 1; /* dst[code_at] is the pending code byte */
    size_t code_at = 0;
    uint8_t code = 1;
    RS_VERIFY(cap >= 1u, RS_ERR_CAPACITY);
    for (size_t i = 0; i < len; ++i) {
        if (src[i] == 0u) {
            dst[code_at] = code;
            code = 1;
            RS_VERIFY(out < cap, RS_ERR_CAPACITY);
            code_at = out++;
            continue;
        }
        RS_VERIFY(out < cap, RS_ERR_CAPACITY);
        dst[out++] = src[i];
        if (++code == 0xFFu) {
            dst[code_at] = code;
            code = 1;
            /* a full block ending exactly at the input's end needs no extra code byte */
            if (i + 1u == len) {
                return (rs_status_t)out;
            }
            RS_VERIFY(out < cap, RS_ERR_CAPACITY);
            code_at = out++;
        }
    }
    dst[code_at] = code;
    return (rs_status_t)out;
}

rs_status_t rs_cobs_decode(const uint8_t *src, size_t len, uint8_t *dst, size_t cap)
{
    RS_VERIFY((src != NULL || len == 0u) && dst != NULL, RS_ERR_INVALID_ARG);
    size_t out = 0;
    size_t i = 0;
    while (i < len) {
        uint8_t code = src[i++];
        RS_VERIFY(code != 0u, RS_ERR_PARSE);
        RS_VERIFY((size_t)(code - 1u) <= len - i, RS_ERR_PARSE);
        RS_VERIFY((size_t)(code - 1u) <= cap - out, RS_ERR_CAPACITY);
        for (uint8_t k = 1; k < code; ++k) {
            RS_VERIFY(src[i] != 0u, RS_ERR_PARSE);
            dst[out++] = src[i++];
        }
        if (code != 0xFFu && i < len) {
            RS_VERIFY(out < cap, RS_ERR_CAPACITY);
            dst[out++] = 0u;
        }
    }
    return (rs_status_t)out;
}

rs_status_t rs_link_frame_encode(const uint8_t *msg, size_t len, uint8_t *dst, size_t cap)
{
    RS_VERIFY(msg != NULL && dst != NULL && len <= RS_LINK_MAX_MESSAGE, RS_ERR_INVALID_ARG);
    uint8_t raw[RS_LINK_MAX_MESSAGE + 4u];
    memcpy(raw, msg, len);
    uint32_t crc = rs_crc32(0, msg, len);
    for (uint32_t k = 0; k < 4u; ++k) {
        raw[len + k] = (uint8_t)(crc >> (8u * k));
    }
    RS_VERIFY(cap >= 1u, RS_ERR_CAPACITY);
    rs_status_t n = rs_cobs_encode(raw, len + 4u, dst, cap - 1u);
    if (n < 0) {
        return n;
    }
    dst[n] = 0u;
    return n + 1;
}

void rs_link_deframer_init(rs_link_deframer_t *d)
{
    memset(d, 0, sizeof *d);
}

/* One complete frame in d->buf: the message length, or 0 when it was dropped. */
static rs_status_t finish(rs_link_deframer_t *d, uint8_t *msg, size_t cap)
{
    uint8_t raw[RS_LINK_MAX_MESSAGE + 4u];
    rs_status_t n = rs_cobs_decode(d->buf, d->len, raw, sizeof raw);
    if (n < 6) { /* type + token + CRC at least */
        d->stats.frames_bad_cobs++;
        return 0;
    }
    size_t body = (size_t)n - 4u;
    uint32_t crc = (uint32_t)raw[body] | ((uint32_t)raw[body + 1] << 8) | ((uint32_t)raw[body + 2] << 16) |
                   ((uint32_t)raw[body + 3] << 24);
    if (rs_crc32(0, raw, body) != crc) {
        d->stats.frames_bad_crc++;
        return 0;
    }
    if (body > cap) {
        d->stats.frames_overflow++;
        return 0;
    }
    memcpy(msg, raw, body);
    d->stats.frames_ok++;
    return (rs_status_t)body;
}

rs_status_t rs_link_deframer_feed(rs_link_deframer_t *d, const uint8_t **data, size_t *len, uint8_t *msg,
                                  size_t cap)
{
    RS_VERIFY(d != NULL && data != NULL && len != NULL && msg != NULL, RS_ERR_INVALID_ARG);
    while (*len > 0u) {
        uint8_t b = **data;
        (*data)++;
        (*len)--;
        d->stats.bytes_in++;
        if (b != 0u) {
            if (d->len < sizeof d->buf) {
                d->buf[d->len++] = b;
            } else if (!d->overflow) {
                d->overflow = 1;
                d->stats.frames_overflow++;
            }
            continue;
        }
        if (d->overflow || d->len == 0u) { /* empty frames are keep-alives / resync bytes */
            d->overflow = 0;
            d->len = 0;
            continue;
        }
        rs_status_t n = finish(d, msg, cap);
        d->len = 0;
        if (n > 0) {
            return n;
        }
    }
    return 0;
}

/* loop:// — the in-memory link with reproducible fault injection. OS-free. */
#include <string.h>

#include "rsdrv/rs_transport.h"

static uint32_t xorshift32(uint32_t *s)
{
    uint32_t x = *s;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    *s = x;
    return x;
}

void rs_loop_init(rs_loop_t *l, uint8_t *buf, size_t cap, uint32_t seed)
{
    memset(l, 0, sizeof *l);
    l->buf = buf;
    l->cap = cap;
    l->rng = seed ? seed : 1u;
}

rs_status_t rs_loop_inject(rs_loop_t *l, const uint8_t *data, size_t len)
{
    RS_VERIFY(l && (data || len == 0), RS_ERR_INVALID_ARG);
    RS_VERIFY(len <= l->cap - l->count, RS_ERR_CAPACITY);
    for (size_t i = 0; i < len; i++) {
        l->buf[(l->head + l->count + i) % l->cap] = data[i];
    }
    l->count += len;
    return (rs_status_t)len;
}

rs_status_t rs_loop_read(rs_loop_t *l, uint8_t *buf, size_t cap, uint64_t *stamp_us)
{
    RS_VERIFY(l && buf && stamp_us, RS_ERR_INVALID_ARG);
    *stamp_us = l->delivered * l->us_per_byte;
    size_t n = 0;
    while (n < cap && l->count > 0) {
        if (l->fail_after && l->delivered >= l->fail_after) {
            break;
        }
        uint8_t b = l->buf[l->head];
        l->head = (l->head + 1) % l->cap;
        l->count--;
        if (l->drop_ppm && xorshift32(&l->rng) % 1000000u < l->drop_ppm) {
            l->dropped++;
            continue;
        }
        if (l->flip_ppm && xorshift32(&l->rng) % 1000000u < l->flip_ppm) {
            b ^= (uint8_t)(1u << (xorshift32(&l->rng) & 7u));
            l->flipped++;
        }
        buf[n++] = b;
        l->delivered++;
    }
    if (n == 0 && l->fail_after && l->delivered >= l->fail_after) {
        return RS_ERR_IO;
    }
    return (rs_status_t)n;
}

static rs_status_t loop_read(rs_transport_t *t, uint8_t *buf, size_t cap, int32_t timeout_ms, uint64_t *stamp_us)
{
    (void)timeout_ms; /* nothing can arrive while the caller waits: empty means the end */
    return rs_loop_read(t->ctx, buf, cap, stamp_us);
}

static rs_status_t loop_write(rs_transport_t *t, const uint8_t *buf, size_t len)
{
    return rs_loop_inject(t->ctx, buf, len);
}

static void loop_close(rs_transport_t *t) { t->ctx = NULL; }

const rs_transport_ops_t rs_loop_ops = {
    .scheme = "loop",
    .open = NULL, /* the host registry opens loop:// with heap storage (transport.c) */
    .read = loop_read,
    .write = loop_write,
    .close = loop_close,
};

void rs_loop_transport(rs_loop_t *l, rs_transport_t *t)
{
    t->ops = &rs_loop_ops;
    t->ctx = l;
    t->unit = RS_UNIT_STREAM;
}

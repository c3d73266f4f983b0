/* Transport registry and URL dispatch (host). */
#include <stdlib.h>
#include <string.h>

#include "host.h"

/* loop:// on the host: heap storage sized by ?size= (default 1 MiB). */
typedef struct host_loop {
    rs_loop_t loop;
    uint8_t storage[];
} host_loop_t;

static rs_status_t loop_open(rs_transport_t *t, const rs_url_t *url)
{
    uint32_t size, drop, flip, fail, seed, upb;
    RS_VERIFY(rs_url_param_u32(url, "size", 1u << 20, &size) == RS_OK && size > 0, RS_ERR_PARSE);
    RS_VERIFY(rs_url_param_u32(url, "drop_ppm", 0, &drop) == RS_OK, RS_ERR_PARSE);
    RS_VERIFY(rs_url_param_u32(url, "flip_ppm", 0, &flip) == RS_OK, RS_ERR_PARSE);
    RS_VERIFY(rs_url_param_u32(url, "fail_after", 0, &fail) == RS_OK, RS_ERR_PARSE);
    RS_VERIFY(rs_url_param_u32(url, "seed", 1, &seed) == RS_OK, RS_ERR_PARSE);
    RS_VERIFY(rs_url_param_u32(url, "us_per_byte", 10, &upb) == RS_OK, RS_ERR_PARSE);
    RS_VERIFY(drop <= 1000000u && flip <= 1000000u, RS_ERR_PARSE);
    host_loop_t *h = malloc(sizeof *h + size);
    RS_VERIFY(h, RS_ERR_NO_MEMORY);
    rs_loop_init(&h->loop, h->storage, size, seed);
    h->loop.drop_ppm = drop;
    h->loop.flip_ppm = flip;
    h->loop.fail_after = fail;
    h->loop.us_per_byte = upb;
    rs_loop_transport(&h->loop, t);
    return RS_OK;
}

static void loop_close_heap(rs_transport_t *t)
{
    free(t->ctx); /* the rs_loop_t is the first member of host_loop_t */
    t->ctx = NULL;
}

static rs_status_t loop_read_fwd(rs_transport_t *t, uint8_t *b, size_t c, int32_t to, uint64_t *s)
{
    return rs_loop_ops.read(t, b, c, to, s);
}

static rs_status_t loop_write_fwd(rs_transport_t *t, const uint8_t *b, size_t n)
{
    return rs_loop_ops.write(t, b, n);
}

static const rs_transport_ops_t host_loop_ops = {
    .scheme = "loop", .open = loop_open, .read = loop_read_fwd, .write = loop_write_fwd, .close = loop_close_heap,
};

const rs_transport_ops_t *const rs_transports[] = {
    &rs_serial_ops, &rs_usb_ops, &rs_can_ops, &rs_replay_ops, &rs_candump_ops, &rs_raw_ops, &host_loop_ops,
    NULL,
};

rs_status_t rs_transport_open(rs_transport_t *t, const char *url)
{
    RS_VERIFY(t && url, RS_ERR_INVALID_ARG);
    memset(t, 0, sizeof *t);
    rs_url_t u;
    rs_status_t st = rs_url_parse(url, &u);
    if (st != RS_OK) {
        return st;
    }
    for (uint32_t i = 0; rs_transports[i]; i++) {
        if (strcmp(rs_transports[i]->scheme, u.scheme) == 0) {
            const rs_transport_ops_t *ops = rs_transports[i];
            if (!ops->open) {
                return RS_ERR_UNSUPPORTED;
            }
            st = ops->open(t, &u);
            if (st != RS_OK) {
                if (t->ctx && ops->close) {
                    ops->close(t);
                }
                memset(t, 0, sizeof *t);
                return st;
            }
            t->ops = ops;
            return RS_OK;
        }
    }
    return RS_ERR_NOT_FOUND;
}

rs_status_t rs_transport_read(rs_transport_t *t, uint8_t *buf, size_t cap, int32_t timeout_ms,
                              uint64_t *stamp_us)
{
    RS_VERIFY(t && t->ops && t->ops->read && buf && stamp_us, RS_ERR_INVALID_ARG);
    return t->ops->read(t, buf, cap, timeout_ms, stamp_us);
}

rs_status_t rs_transport_write(rs_transport_t *t, const uint8_t *buf, size_t len)
{
    RS_VERIFY(t && t->ops && (buf || len == 0), RS_ERR_INVALID_ARG);
    RS_VERIFY(t->ops->write, RS_ERR_UNSUPPORTED);
    return t->ops->write(t, buf, len);
}

void rs_transport_close(rs_transport_t *t)
{
    if (t && t->ops && t->ops->close) {
        t->ops->close(t);
    }
    if (t) {
        t->ops = NULL;
        t->ctx = NULL;
    }
}

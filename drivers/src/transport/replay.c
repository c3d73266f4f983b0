/* replay:// (our capture format), candump:// (can-utils logs) and raw:// (a plain byte dump of a
 * serial port): recorded traffic played back as fast as possible or, with ?pace=1, at the recorded
 * (for raw://, the synthesised) pace. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "host.h"
#include "rsdrv/rs_can.h"
#include "rsdrv/rs_capture.h"

#define REPLAY_MAX_RECORD (4u << 20)

typedef struct replay_ctx {
    FILE *f;
    int pace;
    int have_first;
    uint64_t first_stamp_us;
    uint64_t wall_start_us;
    /* capture reader state */
    rs_capture_reader_t reader;
    uint8_t chunk[65536];
    size_t chunk_len, chunk_pos;
    int peeked;                 /* a record read at open to learn the unit */
    rs_capture_record_t peek;
    uint64_t lines_bad;         /* candump lines that did not parse */
    uint8_t *record_buf;
    /* raw:// */
    uint32_t raw_chunk;         /* bytes per read */
    uint32_t raw_baud;          /* line rate the stamps are synthesised at */
    uint64_t raw_bytes;         /* bytes delivered so far */
} replay_ctx_t;

static void pace_to(replay_ctx_t *c, uint64_t stamp_us)
{
    if (!c->have_first) {
        c->have_first = 1;
        c->first_stamp_us = stamp_us;
        c->wall_start_us = rs_host_now_us();
        return;
    }
    if (!c->pace || stamp_us < c->first_stamp_us) {
        return;
    }
    uint64_t due = c->wall_start_us + (stamp_us - c->first_stamp_us);
    uint64_t now = rs_host_now_us();
    if (due > now) {
        struct timespec ts = {(time_t)((due - now) / 1000000u), (long)((due - now) % 1000000u) * 1000L};
        while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
        }
    }
}

static rs_status_t open_file(rs_transport_t *t, const rs_url_t *url, replay_ctx_t **out)
{
    uint32_t pace;
    RS_VERIFY(url->path[0], RS_ERR_PARSE);
    RS_VERIFY(rs_url_param_u32(url, "pace", 0, &pace) == RS_OK, RS_ERR_PARSE);
    replay_ctx_t *c = calloc(1, sizeof *c);
    RS_VERIFY(c, RS_ERR_NO_MEMORY);
    t->ctx = c;
    c->pace = pace != 0;
    c->f = fopen(url->path, "rb");
    if (!c->f) {
        return errno == ENOENT ? RS_ERR_NOT_FOUND : RS_ERR_IO;
    }
    *out = c;
    return RS_OK;
}

/* Next received record of the capture; 0 at the end. */
static rs_status_t next_record(replay_ctx_t *c, rs_capture_record_t *rec)
{
    for (;;) {
        if (c->chunk_pos == c->chunk_len) {
            c->chunk_len = fread(c->chunk, 1, sizeof c->chunk, c->f);
            c->chunk_pos = 0;
            if (c->chunk_len == 0) {
                return ferror(c->f) ? RS_ERR_IO : 0;
            }
        }
        size_t used = 0;
        rs_status_t st = rs_capture_reader_feed(&c->reader, c->chunk + c->chunk_pos, c->chunk_len - c->chunk_pos,
                                                &used, rec);
        c->chunk_pos += used;
        if (st < 0) {
            return st;
        }
        if (st == 1 && rec->dir == RS_CAPTURE_RX) {
            return 1;
        }
    }
}

static rs_status_t replay_open(rs_transport_t *t, const rs_url_t *url)
{
    replay_ctx_t *c = NULL;
    rs_status_t st = open_file(t, url, &c);
    if (st != RS_OK) {
        return st;
    }
    c->record_buf = malloc(REPLAY_MAX_RECORD);
    RS_VERIFY(c->record_buf, RS_ERR_NO_MEMORY);
    rs_capture_reader_init(&c->reader, c->record_buf, REPLAY_MAX_RECORD);
    st = next_record(c, &c->peek);
    if (st < 0) {
        return st;
    }
    /* The first record tells the unit; an empty capture is a stream that ends at once. */
    c->peeked = st == 1;
    t->unit = c->peeked ? (rs_unit_t)c->peek.unit : RS_UNIT_STREAM;
    return RS_OK;
}

static rs_status_t replay_read(rs_transport_t *t, uint8_t *buf, size_t cap, int32_t timeout_ms, uint64_t *stamp_us)
{
    (void)timeout_ms; /* a file never keeps the caller waiting beyond its pace */
    replay_ctx_t *c = t->ctx;
    rs_capture_record_t rec;
    if (c->peeked) {
        rec = c->peek;
        c->peeked = 0;
    } else {
        rs_status_t st = next_record(c, &rec);
        if (st <= 0) {
            return st;
        }
    }
    RS_VERIFY(rec.len <= cap, RS_ERR_CAPACITY);
    pace_to(c, rec.stamp_us);
    memcpy(buf, rec.data, rec.len);
    *stamp_us = rec.stamp_us;
    return (rs_status_t)rec.len;
}

static rs_status_t replay_write(rs_transport_t *t, const uint8_t *buf, size_t len)
{
    (void)t;
    (void)buf;
    return (rs_status_t)len; /* commands to a recorded device are accepted and dropped */
}

static void replay_close(rs_transport_t *t)
{
    replay_ctx_t *c = t->ctx;
    if (c) {
        if (c->f) {
            fclose(c->f);
        }
        free(c->record_buf);
        free(c);
    }
    t->ctx = NULL;
}

const rs_transport_ops_t rs_replay_ops = {
    .scheme = "replay", .open = replay_open, .read = replay_read, .write = replay_write, .close = replay_close,
};

/* ---- candump:// ---- */

static rs_status_t candump_open(rs_transport_t *t, const rs_url_t *url)
{
    replay_ctx_t *c = NULL;
    rs_status_t st = open_file(t, url, &c);
    t->unit = RS_UNIT_CAN_FRAME;
    return st;
}

static rs_status_t candump_read(rs_transport_t *t, uint8_t *buf, size_t cap, int32_t timeout_ms, uint64_t *stamp_us)
{
    (void)timeout_ms;
    replay_ctx_t *c = t->ctx;
    char line[512];
    while (fgets(line, sizeof line, c->f)) {
        size_t n = strlen(line);
        while (n && (line[n - 1] == '\n' || line[n - 1] == '\r')) {
            n--;
        }
        if (n == 0) {
            continue;
        }
        rs_can_frame_t f;
        uint64_t stamp;
        if (rs_candump_parse_line(line, n, &f, &stamp, NULL, 0) != RS_OK) {
            c->lines_bad++;
            continue;
        }
        pace_to(c, stamp);
        *stamp_us = stamp;
        return rs_can_record_encode(&f, buf, cap);
    }
    return ferror(c->f) ? RS_ERR_IO : 0;
}

const rs_transport_ops_t rs_candump_ops = {
    .scheme = "candump", .open = candump_open, .read = candump_read, .write = replay_write, .close = replay_close,
};

/* ---- raw:// ---- */
/* A dump has no arrival times: each chunk of ?chunk= bytes (default 256) is stamped with the time its
 * last byte arrives on a ?baud= line (default 230400, the LD06's; 8N1 is 10 bits a byte), counted
 * from 0. The same bytes in a capture with these chunks and stamps decode to the same scans. */
static rs_status_t raw_open(rs_transport_t *t, const rs_url_t *url)
{
    replay_ctx_t *c = NULL;
    uint32_t chunk, baud;
    RS_VERIFY(rs_url_param_u32(url, "chunk", 256, &chunk) == RS_OK, RS_ERR_PARSE);
    RS_VERIFY(rs_url_param_u32(url, "baud", 230400, &baud) == RS_OK, RS_ERR_PARSE);
    RS_VERIFY(chunk > 0 && chunk <= sizeof c->chunk && baud > 0, RS_ERR_INVALID_ARG);
    rs_status_t st = open_file(t, url, &c);
    t->unit = RS_UNIT_STREAM;
    if (st != RS_OK) {
        return st;
    }
    c->raw_chunk = chunk;
    c->raw_baud = baud;
    return RS_OK;
}

static rs_status_t raw_read(rs_transport_t *t, uint8_t *buf, size_t cap, int32_t timeout_ms, uint64_t *stamp_us)
{
    (void)timeout_ms;
    replay_ctx_t *c = t->ctx;
    size_t want = cap < c->raw_chunk ? cap : c->raw_chunk;
    size_t n = fread(buf, 1, want, c->f);
    if (n == 0) {
        return ferror(c->f) ? RS_ERR_IO : 0;
    }
    c->raw_bytes += n;
    *stamp_us = c->raw_bytes * 10000000ull / c->raw_baud;
    pace_to(c, *stamp_us);
    return (rs_status_t)n;
}

const rs_transport_ops_t rs_raw_ops = {
    .scheme = "raw", .open = raw_open, .read = raw_read, .write = replay_write, .close = replay_close,
};

/* Scans from a capture through the device's driver parser, or from a log; see capture_source.h. */
#include "rshost/capture_source.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rsdrv/rs_sensor.h"
#include "rsdrv/rs_transport.h"

#define RECORD_BYTES (1u << 20)
#define PROBE_RECORDS 512u /* enough for a few turns of any of the parsers */

typedef struct held_scan {
    rs_scan_t scan;
    uint32_t record; /* 1-based record that completed it */
    float *data;     /* range, angle, amplitude: 3 * num_beams floats */
} held_scan_t;

struct rs_scan_source {
    rs_log_t *log; /* a log: everything goes to the log reader */
    const rs_sensor_desc_t *sensor;
    held_scan_t *scans;
    uint32_t count, cap, next;
    uint32_t record;
    float declared_m;
    uint32_t max_beams;
    rs_status_t failed; /* first error while collecting */
    rs_log_stats_t stats;
    char error[320];
};

static void set_err(rs_log_error_t *err, const char *fmt, ...)
{
    if (err == NULL) {
        return;
    }
    err->line_number = 0;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err->message, sizeof err->message, fmt, ap);
    va_end(ap);
}

int rs_capture_probe(const char *path)
{
    static const uint8_t magic[8] = {0x52, 0x53, 0x43, 0x41, 0x50, 0x0D, 0x0A, 0x1A};
    uint8_t head[8];
    FILE *f = path != NULL ? fopen(path, "rb") : NULL;
    if (f == NULL) {
        return 0;
    }
    size_t n = fread(head, 1, sizeof head, f);
    fclose(f);
    return n == sizeof head && memcmp(head, magic, sizeof magic) == 0;
}

static void keep_scan(void *ctx, const rs_scan_t *scan)
{
    rs_scan_source_t *s = ctx;
    if (s->failed < 0) {
        return;
    }
    if (s->max_beams > 0 && scan->num_beams > s->max_beams) {
        s->failed = RS_ERR_CAPACITY;
        snprintf(s->error, sizeof s->error, "scan %u (record %u) has %u beams, more than max_beams = %u",
                 s->count, s->record, scan->num_beams, s->max_beams);
        return;
    }
    if (s->count == s->cap) {
        uint32_t cap = s->cap ? 2 * s->cap : 1024;
        held_scan_t *grown = realloc(s->scans, cap * sizeof *grown);
        if (grown == NULL) {
            s->failed = RS_ERR_NO_MEMORY;
            return;
        }
        s->scans = grown;
        s->cap = cap;
    }
    uint32_t n = scan->num_beams;
    held_scan_t *h = &s->scans[s->count];
    h->data = malloc(3 * sizeof(float) * (n ? n : 1));
    if (h->data == NULL) {
        s->failed = RS_ERR_NO_MEMORY;
        return;
    }
    h->scan = *scan;
    h->record = s->record;
    float *r = h->data, *a = h->data + n, *e = h->data + 2 * n;
    memcpy(r, scan->range_m, n * sizeof(float));
    h->scan.range_m = r;
    if (scan->angle_rad != NULL) {
        memcpy(a, scan->angle_rad, n * sizeof(float));
        h->scan.angle_rad = a;
    }
    if (scan->amplitude != NULL) {
        memcpy(e, scan->amplitude, n * sizeof(float));
        h->scan.amplitude = e;
    }
    if (s->declared_m > 0.0f) {
        h->scan.max_range_m = s->declared_m;
    }
    s->count++;
}

/* A raw://FILE URL: a plain byte dump, read through the raw transport (rs_transport.h). */
static int is_raw(const char *path)
{
    return strncmp(path, "raw://", 6) == 0;
}

/* Runs the replay of path through sensor d; with limit > 0 stops after that many records.
 * FILLS *stats with the parser's counters. */
static rs_status_t decode(rs_scan_source_t *s, const char *path, const rs_sensor_desc_t *d, uint32_t limit,
                          rs_parser_stats_t *stats)
{
    char url[1100];
    int len = snprintf(url, sizeof url, "%s%s", is_raw(path) ? "" : "replay://", path);
    RS_VERIFY(len > 0 && (size_t)len < sizeof url, RS_ERR_INVALID_ARG);
    rs_transport_t t;
    rs_status_t st = rs_transport_open(&t, url);
    if (st != RS_OK) {
        snprintf(s->error, sizeof s->error, "cannot open %.260s: %s", url, rs_strerror(st));
        return st;
    }
    void *state = calloc(1, d->state_bytes);
    uint8_t *buf = malloc(RECORD_BYTES);
    if (state == NULL || buf == NULL) {
        free(state);
        free(buf);
        rs_transport_close(&t);
        return RS_ERR_NO_MEMORY;
    }
    d->init(state);
    if (t.unit != d->unit) {
        st = RS_ERR_UNSUPPORTED;
        snprintf(s->error, sizeof s->error, "sensor %s takes %s units, the capture holds unit %d", d->name,
                 d->unit == RS_UNIT_STREAM ? "byte-stream" : d->unit == RS_UNIT_CAN_FRAME ? "CAN frame" : "datagram",
                 (int)t.unit);
    }
    s->record = 0;
    while (st == RS_OK && s->failed == RS_OK && (limit == 0 || s->record < limit)) {
        uint64_t stamp = 0;
        rs_status_t n = rs_transport_read(&t, buf, RECORD_BYTES, 0, &stamp);
        if (n == 0) {
            break;
        }
        if (n < 0) {
            st = n;
            snprintf(s->error, sizeof s->error, "%.260s: record %u: %s", path, s->record + 1, rs_strerror(n));
            break;
        }
        s->record++;
        /* The device feeds its sensor's unit whatever the transport says; so does this. */
        st = rs_sensor_feed_unit(d, state, d->unit, buf, (size_t)n, stamp, keep_scan, s);
        if (st < 0) {
            snprintf(s->error, sizeof s->error, "sensor %s refused record %u: %s", d->name, s->record,
                     rs_strerror(st));
        }
    }
    *stats = *d->stats(state);
    free(state);
    free(buf);
    rs_transport_close(&t);
    return st < 0 ? st : s->failed;
}

static void drop_scans(rs_scan_source_t *s)
{
    for (uint32_t i = 0; i < s->count; ++i) {
        free(s->scans[i].data);
    }
    s->count = 0;
}

/* A parser "decodes cleanly" the first records when it assembles a scan without a checksum error
 * and skips under 5 % of the bytes; a capture of one sensor is garbage to the others. */
static rs_status_t detect(rs_scan_source_t *s, const char *path, rs_log_error_t *err)
{
    const rs_sensor_desc_t *best = NULL;
    uint64_t best_skipped = 0;
    uint32_t clean = 0, tied = 0;
    char names[200] = "";
    for (uint32_t i = 0; rs_sensors[i] != NULL; ++i) {
        rs_parser_stats_t ps;
        memset(&ps, 0, sizeof ps);
        uint32_t max_beams = s->max_beams;
        s->max_beams = 0;
        rs_status_t st = decode(s, path, rs_sensors[i], PROBE_RECORDS, &ps);
        s->max_beams = max_beams;
        uint32_t scans = s->count;
        drop_scans(s);
        s->failed = RS_OK;
        if (st == RS_ERR_IO || st == RS_ERR_NOT_FOUND || st == RS_ERR_VERSION) {
            set_err(err, "%s", s->error);
            return st;
        }
        if (st < 0 || scans == 0 || ps.crc_errors > 0 || ps.bytes_skipped * 20u > ps.bytes_in) {
            continue;
        }
        size_t used = strlen(names);
        snprintf(names + used, sizeof names - used, "%s%s", used ? ", " : "", rs_sensors[i]->name);
        clean++;
        if (best == NULL || ps.bytes_skipped < best_skipped) {
            best = rs_sensors[i];
            best_skipped = ps.bytes_skipped;
            tied = 0;
        } else if (ps.bytes_skipped == best_skipped) {
            tied = 1;
        }
    }
    if (best == NULL) {
        set_err(err, "%s: no sensor parser decodes this capture; name one with --sensor", path);
        return RS_ERR_NOT_FOUND;
    }
    if (clean > 1 && tied) {
        set_err(err, "%s: several sensor parsers decode this capture (%s); name one with --sensor", path, names);
        return RS_ERR_NOT_FOUND;
    }
    s->sensor = best;
    return RS_OK;
}

static void fill_stats(rs_scan_source_t *s)
{
    rs_log_stats_t *st = &s->stats;
    memset(st, 0, sizeof *st);
    st->format = RS_LOG_FORMAT_AUTO;
    st->time_policy = RS_LOG_TIME_STAMPS;
    st->lines = s->record;
    st->scans = s->count;
    st->scans_without_odom = s->count;
    for (uint32_t i = 0; i < s->count; ++i) {
        const rs_scan_t *sc = &s->scans[i].scan;
        if (sc->num_beams > st->max_beams_seen) {
            st->max_beams_seen = sc->num_beams;
        }
        if (sc->max_range_m > 0.0f) {
            if (st->scans_range_declared++ == 0 || sc->max_range_m < st->declared_max_range_min_m) {
                st->declared_max_range_min_m = sc->max_range_m;
            }
            if (sc->max_range_m > st->declared_max_range_max_m) {
                st->declared_max_range_max_m = sc->max_range_m;
            }
        }
        for (uint32_t k = 0; k < sc->num_beams; ++k) {
            float r = sc->range_m[k];
            st->no_return_ranges += r <= 0.0f || (sc->max_range_m > 0.0f && r >= sc->max_range_m);
        }
    }
}

rs_status_t rs_scan_source_open(rs_scan_source_t **src, const char *path, const char *sensor,
                                const rs_log_options_t *opts, rs_log_error_t *err)
{
    RS_VERIFY(src != NULL && path != NULL, RS_ERR_INVALID_ARG);
    *src = NULL;
    rs_scan_source_t *s = calloc(1, sizeof *s);
    RS_VERIFY(s != NULL, RS_ERR_NO_MEMORY);
    rs_status_t st;
    if (!is_raw(path) && !rs_capture_probe(path)) {
        st = rs_log_open(&s->log, path, opts, err);
        if (st != RS_OK) {
            free(s);
            return st;
        }
        *src = s;
        return RS_OK;
    }
    if (opts != NULL) {
        s->declared_m = opts->declared_max_range_m > 0.0f ? opts->declared_max_range_m : 0.0f;
        s->max_beams = opts->max_beams;
    }
    if (sensor != NULL) {
        s->sensor = rs_sensor_find(sensor);
        st = s->sensor != NULL ? RS_OK : RS_ERR_NOT_FOUND;
        if (st != RS_OK) {
            set_err(err, "unknown sensor '%s'", sensor);
        }
    } else {
        st = detect(s, path, err);
    }
    rs_parser_stats_t ps;
    if (st == RS_OK) {
        st = decode(s, path, s->sensor, 0, &ps);
        if (st != RS_OK) {
            set_err(err, "%s", s->error);
        }
    }
    if (st == RS_OK && s->count == 0) {
        st = RS_ERR_BAD_INPUT;
        set_err(err, "%s: the %s parser assembled no scan from %u records", path, s->sensor->name, s->record);
    }
    if (st != RS_OK) {
        rs_scan_source_close(s);
        return st;
    }
    fill_stats(s);
    *src = s;
    return RS_OK;
}

rs_status_t rs_scan_source_next(rs_scan_source_t *src, rs_log_scan_t *out)
{
    RS_VERIFY(src != NULL && out != NULL, RS_ERR_INVALID_ARG);
    if (src->log != NULL) {
        return rs_log_next(src->log, out);
    }
    if (src->next >= src->count) {
        return 0;
    }
    const held_scan_t *h = &src->scans[src->next];
    memset(out, 0, sizeof *out);
    out->scan = h->scan;
    out->odom.yaw_rad = 0.0;
    out->max_range_m = h->scan.max_range_m;
    out->max_range_source = src->declared_m > 0.0f ? RS_LOG_RANGE_OPTION : RS_LOG_RANGE_NONE;
    out->line_number = h->record;
    out->scan_index = src->next;
    out->source_stamp_us = h->scan.stamp_us;
    src->next++;
    return 1;
}

void rs_scan_source_get_stats(const rs_scan_source_t *src, rs_log_stats_t *stats)
{
    if (src->log != NULL) {
        rs_log_get_stats(src->log, stats);
    } else {
        *stats = src->stats;
    }
}

const char *rs_scan_source_last_error(const rs_scan_source_t *src)
{
    return src->log != NULL ? rs_log_last_error(src->log) : "";
}

const char *rs_scan_source_sensor(const rs_scan_source_t *src)
{
    return src->sensor != NULL ? src->sensor->name : "";
}

void rs_scan_source_close(rs_scan_source_t *src)
{
    if (src == NULL) {
        return;
    }
    rs_log_close(src->log);
    drop_scans(src);
    free(src->scans);
    free(src);
}

/* rs_emulate — plays a sensor: turns a scan log into that sensor's wire traffic.
 *
 *   rs_emulate --sensor NAME --log LOG (--out FILE | --link URL) [--rate HZ] [--pace] [--limit N]
 *
 * LOG: anything the log reader takes (CARMEN FLASER/ROBOTLASER1, plain or gzip; Hokuyo .dat).
 * --out FILE writes a capture (docs/formats/capture.md), or a `candump -l` log when FILE ends in
 * .log (CAN sensors), or the bare byte stream when FILE ends in .bin (stream sensors).
 * --link URL writes the units to a transport (e.g. serial:///dev/pts/3?baud=230400).
 * --rate is the rotation/frame rate (default 10 Hz); --pace sleeps 1/rate between scans. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rshost/log_reader.h"
#include "rsdrv/rs_can.h"
#include "rsdrv/rs_capture.h"
#include "rsdrv/rs_sensor.h"
#include "rsdrv/rs_transport.h"

enum sink_kind { SINK_CAPTURE, SINK_CANDUMP, SINK_RAW, SINK_LINK };

typedef struct sink {
    enum sink_kind kind;
    FILE *f;
    rs_transport_t link;
    uint64_t stamp_us;
    double us_per_byte;
    uint64_t units, bytes;
    uint8_t rec[RS_CAPTURE_RECORD_HEADER + 65536 + 8];
} sink_t;

static rs_status_t emit(void *ctx, rs_unit_t unit, const uint8_t *data, size_t len)
{
    sink_t *s = ctx;
    s->units++;
    s->bytes += len;
    uint64_t stamp = s->stamp_us;
    s->stamp_us += (uint64_t)((double)len * s->us_per_byte);
    switch (s->kind) {
    case SINK_CAPTURE: {
        rs_status_t n = rs_capture_encode_record(stamp, unit, RS_CAPTURE_RX, data, (uint32_t)len, s->rec, sizeof s->rec);
        if (n < 0) {
            return n;
        }
        return fwrite(s->rec, 1, (size_t)n, s->f) == (size_t)n ? RS_OK : RS_ERR_IO;
    }
    case SINK_CANDUMP: {
        rs_can_frame_t f;
        char line[256];
        rs_status_t st = rs_can_record_decode(data, len, &f);
        if (st != RS_OK) {
            return st;
        }
        rs_status_t n = rs_candump_format_line(&f, stamp, "can0", line, sizeof line);
        if (n < 0) {
            return n;
        }
        return fputs(line, s->f) >= 0 ? RS_OK : RS_ERR_IO;
    }
    case SINK_RAW:
        return fwrite(data, 1, len, s->f) == len ? RS_OK : RS_ERR_IO;
    case SINK_LINK: {
        rs_status_t n = rs_transport_write(&s->link, data, len);
        return n < 0 ? n : RS_OK;
    }
    }
    return RS_ERR_INVALID_ARG;
}

static int ends_with(const char *s, const char *suffix)
{
    size_t a = strlen(s), b = strlen(suffix);
    return a >= b && strcmp(s + a - b, suffix) == 0;
}

static int usage(void)
{
    fprintf(stderr, "usage: rs_emulate --sensor NAME --log LOG (--out FILE | --link URL) [--rate HZ] [--pace] [--limit N]\n");
    return 2;
}

int main(int argc, char **argv)
{
    const char *sensor = NULL, *logpath = NULL, *out = NULL, *url = NULL;
    float rate = 10.0f;
    int pace = 0;
    long limit = -1;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--sensor") && i + 1 < argc) {
            sensor = argv[++i];
        } else if (!strcmp(argv[i], "--log") && i + 1 < argc) {
            logpath = argv[++i];
        } else if (!strcmp(argv[i], "--out") && i + 1 < argc) {
            out = argv[++i];
        } else if (!strcmp(argv[i], "--link") && i + 1 < argc) {
            url = argv[++i];
        } else if (!strcmp(argv[i], "--rate") && i + 1 < argc) {
            rate = (float)atof(argv[++i]);
        } else if (!strcmp(argv[i], "--pace")) {
            pace = 1;
        } else if (!strcmp(argv[i], "--limit") && i + 1 < argc) {
            limit = atol(argv[++i]);
        } else {
            return usage();
        }
    }
    if (!sensor || !logpath || (!out == !url) || !(rate > 0.0f && rate <= 100.0f)) {
        return usage();
    }
    const rs_sensor_desc_t *d = rs_sensor_find(sensor);
    if (!d) {
        fprintf(stderr, "rs_emulate: unknown sensor '%s'\n", sensor);
        return 2;
    }
    rs_log_t *log = NULL;
    rs_log_error_t err;
    rs_log_options_t opts;
    rs_log_options_default(&opts);
    opts.quiet = 1;
    rs_status_t st = rs_log_open(&log, logpath, &opts, &err);
    if (st != RS_OK) {
        fprintf(stderr, "rs_emulate: %s\n", err.message);
        return 1;
    }
    sink_t *s = calloc(1, sizeof *s);
    if (!s) {
        return 1;
    }
    s->us_per_byte = d->line_bytes_per_s > 0 ? 1e6 / d->line_bytes_per_s : 0.0;
    if (url) {
        s->kind = SINK_LINK;
        if ((st = rs_transport_open(&s->link, url)) != RS_OK) {
            fprintf(stderr, "rs_emulate: cannot open %s: %s\n", url, rs_strerror(st));
            return 1;
        }
    } else {
        s->kind = ends_with(out, ".log") ? SINK_CANDUMP : (ends_with(out, ".bin") ? SINK_RAW : SINK_CAPTURE);
        if (s->kind == SINK_CANDUMP && d->unit != RS_UNIT_CAN_FRAME) {
            fprintf(stderr, "rs_emulate: a candump log needs a CAN sensor, %s is not one\n", sensor);
            return 2;
        }
        if (s->kind == SINK_RAW && d->unit == RS_UNIT_CAN_FRAME) {
            fprintf(stderr, "rs_emulate: %s sends CAN frames; write a capture or a .log\n", sensor);
            return 2;
        }
        if (!(s->f = fopen(out, "wb"))) {
            fprintf(stderr, "rs_emulate: cannot write %s\n", out);
            return 1;
        }
        if (s->kind == SINK_CAPTURE) {
            uint8_t hdr[RS_CAPTURE_FILE_HEADER];
            rs_capture_file_header(hdr);
            fwrite(hdr, 1, sizeof hdr, s->f);
        }
    }
    void *enc = calloc(1, d->enc_state_bytes ? d->enc_state_bytes : 1);
    d->enc_init(enc, rate);
    rs_log_scan_t ls;
    long n_scans = 0;
    int rc = 0;
    while ((limit < 0 || n_scans < limit) && (st = rs_log_next(log, &ls)) == 1) {
        if (s->stamp_us < ls.scan.stamp_us) {
            s->stamp_us = ls.scan.stamp_us;
        }
        if ((st = d->encode(enc, &ls.scan, emit, s)) < 0) {
            fprintf(stderr, "rs_emulate: encoding scan %ld failed: %s\n", n_scans, rs_strerror(st));
            rc = 1;
            break;
        }
        n_scans++;
        if (pace) {
            struct timespec ts = {0, (long)(1e9f / rate)};
            nanosleep(&ts, NULL);
        }
    }
    if (st < 0 && rc == 0) {
        fprintf(stderr, "rs_emulate: reading %s: %s\n", logpath, rs_log_last_error(log));
        rc = 1;
    }
    if (s->f && fclose(s->f) != 0) {
        rc = 1;
    }
    if (s->kind == SINK_LINK) {
        rs_transport_close(&s->link);
    }
    fprintf(stderr, "rs_emulate: %ld scans -> %llu units, %llu bytes (%s)\n", n_scans,
            (unsigned long long)s->units, (unsigned long long)s->bytes, sensor);
    rs_log_close(log);
    free(enc);
    free(s);
    return rc;
}

/* rs_record — records any transport into a capture (docs/formats/capture.md).
 *
 *   rs_record --link URL --out FILE [--sensor NAME] [--seconds S] [--max-bytes N] [--quiet]
 *
 * --sensor sends that sensor's start command after opening (and records it as TX). Stops at
 * the end of the stream, after S seconds, after N bytes, or on Ctrl-C. */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rsdrv/rs_capture.h"
#include "rsdrv/rs_sensor.h"
#include "rsdrv/rs_transport.h"

static volatile sig_atomic_t stop_flag;
static void on_signal(int sig) { (void)sig; stop_flag = 1; }

static uint64_t now_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

static int usage(void)
{
    fprintf(stderr, "usage: rs_record --link URL --out FILE [--sensor NAME] [--seconds S] [--max-bytes N] [--quiet]\n");
    return 2;
}

static int write_record(FILE *f, uint64_t stamp, rs_unit_t unit, uint8_t dir, const uint8_t *d, uint32_t n,
                        uint8_t *rec, size_t cap)
{
    rs_status_t k = rs_capture_encode_record(stamp, unit, dir, d, n, rec, cap);
    return k > 0 && fwrite(rec, 1, (size_t)k, f) == (size_t)k;
}

int main(int argc, char **argv)
{
    const char *url = NULL, *out = NULL, *sensor = NULL;
    double seconds = 0;
    unsigned long long max_bytes = 0;
    int quiet = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--link") && i + 1 < argc) {
            url = argv[++i];
        } else if (!strcmp(argv[i], "--out") && i + 1 < argc) {
            out = argv[++i];
        } else if (!strcmp(argv[i], "--sensor") && i + 1 < argc) {
            sensor = argv[++i];
        } else if (!strcmp(argv[i], "--seconds") && i + 1 < argc) {
            seconds = atof(argv[++i]);
        } else if (!strcmp(argv[i], "--max-bytes") && i + 1 < argc) {
            max_bytes = strtoull(argv[++i], NULL, 10);
        } else if (!strcmp(argv[i], "--quiet")) {
            quiet = 1;
        } else {
            return usage();
        }
    }
    if (!url || !out) {
        return usage();
    }
    const rs_sensor_desc_t *sd = NULL;
    if (sensor && !(sd = rs_sensor_find(sensor))) {
        fprintf(stderr, "rs_record: unknown sensor '%s'\n", sensor);
        return 2;
    }
    rs_transport_t t;
    rs_status_t st = rs_transport_open(&t, url);
    if (st != RS_OK) {
        fprintf(stderr, "rs_record: cannot open %s: %s\n", url, rs_strerror(st));
        return 1;
    }
    FILE *f = fopen(out, "wb");
    if (!f) {
        fprintf(stderr, "rs_record: cannot write %s\n", out);
        rs_transport_close(&t);
        return 1;
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    uint8_t hdr[RS_CAPTURE_FILE_HEADER];
    rs_capture_file_header(hdr);
    fwrite(hdr, 1, sizeof hdr, f);
    size_t cap = 1u << 20;
    uint8_t *buf = malloc(cap), *rec = malloc(cap + 64);
    if (!buf || !rec) {
        return 1;
    }
    if (sd && sd->start_cmd) {
        if (rs_transport_write(&t, sd->start_cmd, sd->start_cmd_len) < 0) {
            fprintf(stderr, "rs_record: sending the start command failed\n");
        }
        write_record(f, now_us(), RS_UNIT_STREAM, RS_CAPTURE_TX, sd->start_cmd, (uint32_t)sd->start_cmd_len, rec,
                     cap + 64);
    }
    uint64_t t0 = now_us(), bytes = 0, records = 0;
    int rc = 0;
    while (!stop_flag) {
        if (seconds > 0 && (double)(now_us() - t0) * 1e-6 >= seconds) {
            break;
        }
        if (max_bytes && bytes >= max_bytes) {
            break;
        }
        uint64_t stamp;
        rs_status_t n = rs_transport_read(&t, buf, cap, 200, &stamp);
        if (n == RS_ERR_TIMEOUT) {
            continue;
        }
        if (n == 0) {
            break;
        }
        if (n < 0) {
            fprintf(stderr, "rs_record: read failed: %s\n", rs_strerror(n));
            rc = 1;
            break;
        }
        if (!write_record(f, stamp, t.unit, RS_CAPTURE_RX, buf, (uint32_t)n, rec, cap + 64)) {
            fprintf(stderr, "rs_record: writing %s failed\n", out);
            rc = 1;
            break;
        }
        bytes += (uint64_t)n;
        records++;
    }
    if (fclose(f) != 0) {
        rc = 1;
    }
    rs_transport_close(&t);
    free(buf);
    free(rec);
    if (!quiet) {
        fprintf(stderr, "rs_record: %llu records, %llu bytes -> %s\n", (unsigned long long)records,
                (unsigned long long)bytes, out);
    }
    return rc;
}

/* rs_decode — turns recorded sensor traffic into scans.
 *
 *   rs_decode --sensor NAME [--out LOG] [--max-range M] [--json] [--digest] INPUT
 *
 * INPUT: a capture (replay://, recognised by its magic), a `candump -l` log (its first character
 * '('), a plain byte dump of a serial port (raw://, anything else), or any transport URL. LOG gets one CARMEN ROBOTLASER1 line per scan. --json prints the parser's
 * counters on stdout; --digest adds an FNV-1a hash of every scan's bits (equal digests = bit-
 * identical decodes). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rshost/carmen_writer.h"
#include "rsdrv/rs_sensor.h"
#include "rsdrv/rs_transport.h"

static uint64_t fnv(uint64_t h, const void *p, size_t n)
{
    const uint8_t *b = p;
    for (size_t i = 0; i < n; i++) {
        h = (h ^ b[i]) * 1099511628211ull;
    }
    return h;
}

static int usage(void)
{
    fprintf(stderr, "usage: rs_decode --sensor NAME [--out LOG] [--max-range M] [--json] [--digest] INPUT\n"
                    "sensors:");
    for (uint32_t i = 0; rs_sensors[i]; i++) {
        fprintf(stderr, " %s", rs_sensors[i]->name);
    }
    fprintf(stderr, "\n");
    return 2;
}

int main(int argc, char **argv)
{
    const char *sensor = NULL, *out = NULL, *input = NULL;
    float max_range = 12.0f;
    int json = 0, digest = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--sensor") && i + 1 < argc) {
            sensor = argv[++i];
        } else if (!strcmp(argv[i], "--out") && i + 1 < argc) {
            out = argv[++i];
        } else if (!strcmp(argv[i], "--max-range") && i + 1 < argc) {
            max_range = (float)atof(argv[++i]);
        } else if (!strcmp(argv[i], "--json")) {
            json = 1;
        } else if (!strcmp(argv[i], "--digest")) {
            digest = 1;
        } else if (argv[i][0] != '-' && !input) {
            input = argv[i];
        } else {
            return usage();
        }
    }
    if (!sensor || !input) {
        return usage();
    }
    const rs_sensor_desc_t *d = rs_sensor_find(sensor);
    if (!d) {
        fprintf(stderr, "rs_decode: unknown sensor '%s'\n", sensor);
        return usage();
    }
    char url[512];
    if (strstr(input, "://")) {
        snprintf(url, sizeof url, "%s", input);
    } else {
        FILE *probe = fopen(input, "rb");
        if (!probe) {
            fprintf(stderr, "rs_decode: cannot read %s\n", input);
            return 1;
        }
        char head[8] = {0};
        size_t got = fread(head, 1, sizeof head, probe);
        fclose(probe);
        /* the capture magic, a candump line, else a plain dump of a serial port */
        const char *scheme = got >= 5 && !memcmp(head, "RSCAP", 5) ? "replay" : (got && head[0] == '(' ? "candump" : "raw");
        snprintf(url, sizeof url, "%s://%s", scheme, input);
    }
    rs_transport_t t;
    rs_status_t st = rs_transport_open(&t, url);
    if (st != RS_OK) {
        fprintf(stderr, "rs_decode: cannot open %s: %s\n", url, rs_strerror(st));
        return 1;
    }
    FILE *log = NULL;
    if (out && !(log = fopen(out, "w"))) {
        fprintf(stderr, "rs_decode: cannot write %s\n", out);
        return 1;
    }
    void *state = calloc(1, d->state_bytes);
    size_t cap = 1u << 20;
    uint8_t *buf = malloc(cap);
    if (!state || !buf) {
        return 1;
    }
    d->init(state);
    uint64_t h = 1469598103934665603ull, scans = 0, beams = 0, units = 0;
    int rc = 0;
    for (;;) {
        uint64_t stamp;
        rs_status_t n = rs_transport_read(&t, buf, cap, 1000, &stamp);
        if (n == RS_ERR_TIMEOUT) {
            continue;
        }
        if (n < 0) {
            fprintf(stderr, "rs_decode: read failed: %s\n", rs_strerror(n));
            rc = 1;
        }
        if (n <= 0) {
            break;
        }
        units++;
        size_t off = 0;
        do {
            size_t used = 0;
            rs_status_t k = d->feed(state, t.unit, buf + off, (size_t)n - off, stamp, &used);
            if (k < 0) {
                fprintf(stderr, "rs_decode: sensor %s cannot take %s units: %s\n", sensor,
                        t.unit == RS_UNIT_CAN_FRAME ? "CAN frame" : (t.unit == RS_UNIT_DATAGRAM ? "datagram" : "stream"),
                        rs_strerror(k));
                rc = 1;
                goto done;
            }
            off += used;
            if (k == 1) {
                rs_scan_t s;
                d->get_scan(state, &s);
                scans++;
                beams += s.num_beams;
                if (digest) {
                    h = fnv(h, &s.stamp_us, sizeof s.stamp_us);
                    h = fnv(h, s.range_m, s.num_beams * sizeof(float));
                    if (s.angle_rad) {
                        h = fnv(h, s.angle_rad, s.num_beams * sizeof(float));
                    }
                }
                if (log && rs_carmen_write_robotlaser(log, &s, max_range) != RS_OK) {
                    fprintf(stderr, "rs_decode: writing %s failed\n", out);
                    rc = 1;
                    goto done;
                }
            }
            if (t.unit == RS_UNIT_CAN_FRAME) {
                break;
            }
        } while (off < (size_t)n);
    }
done:;
    const rs_parser_stats_t *ps = d->stats(state);
    if (json) {
        printf("{\"sensor\": \"%s\", \"units\": %llu, \"scans\": %llu, \"beams\": %llu, \"bytes_in\": %llu, "
               "\"bytes_skipped\": %llu, \"packets_ok\": %llu, \"crc_errors\": %llu, \"length_errors\": %llu, "
               "\"packets_dropped\": %llu, \"points_overflow\": %llu",
               d->name, (unsigned long long)units, (unsigned long long)scans, (unsigned long long)beams,
               (unsigned long long)ps->bytes_in, (unsigned long long)ps->bytes_skipped,
               (unsigned long long)ps->packets_ok, (unsigned long long)ps->crc_errors,
               (unsigned long long)ps->length_errors, (unsigned long long)ps->packets_dropped,
               (unsigned long long)ps->points_overflow);
        if (digest) {
            printf(", \"digest\": \"%016llx\"", (unsigned long long)h);
        }
        printf("}\n");
    } else {
        fprintf(stderr, "rs_decode: %llu scans (%llu beams) from %llu units; %llu CRC errors, %llu length errors, "
                        "%llu bytes skipped\n",
                (unsigned long long)scans, (unsigned long long)beams, (unsigned long long)units,
                (unsigned long long)ps->crc_errors, (unsigned long long)ps->length_errors,
                (unsigned long long)ps->bytes_skipped);
        if (digest) {
            printf("%016llx\n", (unsigned long long)h);
        }
    }
    if (log && fclose(log) != 0) {
        rc = 1;
    }
    rs_transport_close(&t);
    free(state);
    free(buf);
    return rc;
}

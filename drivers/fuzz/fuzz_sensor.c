/* libFuzzer harness for one sensor parser (FUZZ_SENSOR names it), through the registry.
 * Stream sensors: the first input byte picks the chunk size, the rest is the byte stream.
 * Frame/datagram sensors: the input is a sequence of [u8 length][unit] records.
 * Checks the feeding contract on every call, not just the absence of crashes. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "rsdrv/rs_sensor.h"

#ifndef FUZZ_SENSOR
#error "build with -DFUZZ_SENSOR=\"name\""
#endif

static void check_scan(const rs_sensor_desc_t *d, void *st)
{
    rs_scan_t s;
    d->get_scan(st, &s);
    if (s.num_beams > RS_DRV_MAX_BEAMS || (s.num_beams && !s.range_m)) {
        abort();
    }
    volatile float sink = 0;
    for (uint32_t i = 0; i < s.num_beams; i++) {
        sink += s.range_m[i]; /* ASan sees any read past the buffers */
        if (s.angle_rad) {
            sink += s.angle_rad[i];
        }
    }
    (void)sink;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const rs_sensor_desc_t *d = rs_sensor_find(FUZZ_SENSOR);
    if (!d || size < 1) {
        return 0;
    }
    void *st = malloc(d->state_bytes);
    d->init(st);
    if (d->unit == RS_UNIT_STREAM) {
        size_t chunk = (size_t)data[0] + 1;
        size_t off = 1;
        while (off < size) {
            size_t n = size - off < chunk ? size - off : chunk;
            size_t left = n;
            const uint8_t *p = data + off;
            while (left) {
                size_t used = 0;
                rs_status_t k = d->feed(st, RS_UNIT_STREAM, p, left, off, &used);
                if (k < 0 || used > left || (used == 0 && k != 1)) {
                    abort();
                }
                if (k == 1) {
                    check_scan(d, st);
                }
                p += used;
                left -= used;
            }
            off += n;
        }
        /* flush whatever whole units are still buffered */
        size_t used = 0;
        while (d->feed(st, RS_UNIT_STREAM, NULL, 0, size, &used) == 1) {
            check_scan(d, st);
        }
    } else {
        size_t off = 0;
        while (off < size) {
            size_t n = data[off++];
            if (n > size - off) {
                n = size - off;
            }
            size_t used = 0;
            rs_status_t k = d->feed(st, d->unit, data + off, n, off, &used);
            if (k < 0 || used > n) {
                abort();
            }
            if (k == 1) {
                check_scan(d, st);
            }
            off += n;
        }
    }
    free(st);
    return 0;
}

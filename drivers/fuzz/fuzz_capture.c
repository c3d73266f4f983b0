/* libFuzzer harness for the capture reader (what replay:// parses): any bytes, any chunking. */
#include <stdint.h>
#include <stdlib.h>

#include "rsdrv/rs_capture.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1) {
        return 0;
    }
    static uint8_t buf[4096];
    rs_capture_reader_t r;
    rs_capture_reader_init(&r, buf, sizeof buf);
    size_t chunk = (size_t)data[0] * 3 + 1, off = 1;
    while (off < size) {
        size_t n = size - off < chunk ? size - off : chunk, left = n;
        const uint8_t *p = data + off;
        while (left) {
            size_t used = 0;
            rs_capture_record_t rec;
            rs_status_t k = rs_capture_reader_feed(&r, p, left, &used, &rec);
            if (k == RS_ERR_VERSION) {
                return 0;
            }
            if (k < 0 || used > left || (used == 0 && k != 1)) {
                abort();
            }
            if (k == 1) {
                if (rec.len > sizeof buf) {
                    abort();
                }
                volatile uint8_t s = 0;
                for (uint32_t i = 0; i < rec.len; i++) {
                    s ^= rec.data[i];
                }
                (void)s;
            }
            p += used;
            left -= used;
        }
        off += n;
    }
    return 0;
}

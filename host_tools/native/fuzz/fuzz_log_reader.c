/* libFuzzer harness for the log reader: any bytes as a log file, opened with the first byte choosing
 * the format, time policy and declared-range option, then streamed to the end. The reader must
 * fail cleanly or yield scans whose arrays and stamps keep its documented promises. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include "rshost/log_reader.h"

static void quiet(void *ctx, const char *msg)
{
    (void)ctx;
    (void)msg;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1) {
        return 0;
    }
    static char path[64];
    if (path[0] == '\0') {
        snprintf(path, sizeof path, "/tmp/rs_fuzz_log_%ld", (long)getpid());
    }
    FILE *f = fopen(path, "wb");
    if (f == NULL || fwrite(data + 1, 1, size - 1, f) != size - 1) {
        abort();
    }
    fclose(f);
    rs_log_options_t o;
    rs_log_options_default(&o);
    o.format = (rs_log_format_t)(data[0] % 3u);
    o.time_policy = (rs_log_time_policy_t)((data[0] / 3u) % 3u);
    o.declared_max_range_m = (data[0] & 0x40u) ? 5.0f : ((data[0] & 0x80u) ? -1.0f : 0.0f);
    o.max_beams = 4096;
    o.warn = quiet;
    rs_log_t *log = NULL;
    rs_log_error_t err;
    if (rs_log_open(&log, path, &o, &err) != RS_OK) {
        if (log != NULL) {
            abort();
        }
        return 0;
    }
    rs_log_scan_t s;
    uint64_t last = 0;
    rs_status_t st;
    while ((st = rs_log_next(log, &s)) == 1) {
        if (s.scan.stamp_us <= last || s.scan.num_beams == 0 || s.scan.num_beams > 4096 ||
            s.scan.range_m == NULL || !(s.scan.max_range_m >= 0.0f)) {
            abort();
        }
        last = s.scan.stamp_us;
        volatile float sum = 0.0f; /* touch every lent element: ASan checks the bounds */
        for (uint32_t i = 0; i < s.scan.num_beams; i++) {
            sum += s.scan.range_m[i];
            if (s.scan.amplitude != NULL && !(s.scan.amplitude[i] >= 0.0f)) {
                abort();
            }
        }
        (void)sum;
    }
    rs_log_close(log);
    return 0;
}

/* Writes the fuzzers' seed corpora from the golden captures: mkseeds OUTDIR. */
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "../golden/rs_golden.h"
#include "rsdrv/rs_capture.h"

static void put(const char *dir, const char *name, const uint8_t *d, size_t n)
{
    char path[512];
    mkdir(dir, 0755);
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "wb");
    if (f) {
        fwrite(d, 1, n, f);
        fclose(f);
    }
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: mkseeds OUTDIR\n");
        return 2;
    }
    static uint8_t buf[1 << 16];
    static uint8_t cap[1 << 17];
    size_t cap_len = RS_CAPTURE_FILE_HEADER;
    rs_capture_file_header(cap);
    mkdir(argv[1], 0755);
    for (size_t i = 0; i < RS_NUM_GOLDENS; i++) {
        const rs_golden_t *g = &rs_goldens[i];
        char dir[512];
        snprintf(dir, sizeof dir, "%s/%s", argv[1], g->sensor);
        size_t n = 0;
        if (g->unit == 0) {
            buf[n++] = 0xFF; /* chunk byte: whole */
            memcpy(buf + n, g->bytes, g->len);
            n += g->len;
            put(dir, "golden", buf, n);
            buf[0] = 6; /* small chunks */
            put(dir, "golden_chunked", buf, n);
        } else {
            size_t off = 0;
            for (size_t u = 0; u < g->num_units; u++) {
                buf[n++] = (uint8_t)g->unit_lens[u];
                memcpy(buf + n, g->bytes + off, g->unit_lens[u]);
                n += g->unit_lens[u];
                off += g->unit_lens[u];
            }
            put(dir, "golden", buf, n);
        }
        /* the capture reader's corpus: every golden as records */
        size_t off = 0;
        for (size_t u = 0; u < g->num_units; u++) {
            rs_status_t k = rs_capture_encode_record(1000 * u, (rs_unit_t)g->unit, 0, g->bytes + off,
                                                     g->unit_lens[u], cap + cap_len, sizeof cap - cap_len);
            if (k > 0) {
                cap_len += (size_t)k;
            }
            off += g->unit_lens[u];
        }
    }
    char dir[512];
    snprintf(dir, sizeof dir, "%s/capture", argv[1]);
    uint8_t one[1 + sizeof cap];
    one[0] = 0x40;
    memcpy(one + 1, cap, cap_len);
    put(dir, "goldens", one, cap_len + 1);
    snprintf(dir, sizeof dir, "%s/candump", argv[1]);
    static const char lines[] = "(1797082483.731957) vcan0 123#DEADBEEF\n"
                                "(1797082483.732001) vcan0 00090002#03E8000000000000\n"
                                "(1797082483.732100) vcan0 456##5000102030405060708090A0B0C0D0E0F\n"
                                "(1797082483.732200) vcan0 3E0#1017525301000700\n"
                                "(1797082483.732300) vcan0 3E0#2140E20100F0D8\n"
                                "(1797082483.732400) vcan0 123#R\n";
    put(dir, "vm_lines", (const uint8_t *)lines, sizeof lines - 1);
    return 0;
}

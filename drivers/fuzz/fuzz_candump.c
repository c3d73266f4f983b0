/* libFuzzer harness for candump log lines (what candump:// parses) and the ISO-TP sniffer fed
 * with the frames they give; a line that parses must format and parse back to the same frame. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "rsdrv/rs_can.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static rs_isotp_sniff_t rx;
    rs_isotp_sniff_init(&rx, 0x3E0, 0);
    const char *s = (const char *)data;
    size_t start = 0;
    for (size_t i = 0; i <= size; i++) {
        if (i < size && data[i] != '\n') {
            continue;
        }
        rs_can_frame_t f, g;
        uint64_t stamp, stamp2;
        char iface[20], line[256];
        if (rs_candump_parse_line(s + start, i - start, &f, &stamp, iface, sizeof iface) == RS_OK) {
            if (stamp < 1000000000000000000ull) {
                rs_status_t n = rs_candump_format_line(&f, stamp, iface, line, sizeof line);
                if (n <= 0 || rs_candump_parse_line(line, (size_t)n, &g, &stamp2, NULL, 0) != RS_OK ||
                    stamp2 != stamp || g.id != f.id || g.len != f.len || g.flags != f.flags ||
                    memcmp(g.data, f.data, f.len) != 0) {
                    abort();
                }
            }
            f.id = 0x3E0;
            f.flags &= (uint8_t)~RS_CAN_EXT;
            rs_status_t k = rs_isotp_sniff_feed(&rx, &f);
            if (k < 0 || k > (rs_status_t)RS_ISOTP_SNIFF_MAX_PDU) {
                abort();
            }
        }
        start = i + 1;
    }
    return 0;
}

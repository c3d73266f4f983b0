/* Runs inside the QEMU VM (tests/hil/can_vm.sh) on a real kernel with vcan + can-isotp: the
 * rangeslam SocketCAN backend (can://) carries TF03 frames, a CAN FD frame and a multi-beam
 * scan over kernel ISO-TP, decoded by the real parsers. Prints "N passed, M failed". */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "rsdrv/rs_can.h"
#include "rsdrv/rs_canrange.h"
#include "rsdrv/rs_transport.h"

static int passed, failed;
#define CHECK(cond, what)                                   \
    do {                                                    \
        if (cond) {                                         \
            passed++;                                       \
            printf("PASS %s\n", what);                      \
        } else {                                            \
            failed++;                                       \
            printf("FAIL %s (line %d)\n", what, __LINE__);  \
        }                                                   \
    } while (0)

static rs_status_t send_frame(rs_transport_t *t, const rs_can_frame_t *f)
{
    uint8_t rec[RS_CAN_RECORD_MAX];
    rs_status_t n = rs_can_record_encode(f, rec, sizeof rec);
    return n < 0 ? n : rs_transport_write(t, rec, (size_t)n);
}

int main(void)
{
    rs_transport_t tx, rx;
    CHECK(rs_transport_open(&tx, "can://vcan0") == RS_OK, "open can://vcan0 (sender)");
    CHECK(rs_transport_open(&rx, "can://vcan0") == RS_OK, "open can://vcan0 (receiver)");
    CHECK(rx.unit == RS_UNIT_CAN_FRAME, "raw socket delivers frame records");

    /* TF03: 10.00 m and 2.50 m, little-endian cm, std id 0x003 */
    rs_tf03_t tf;
    rs_tf03_init(&tf, RS_TF03_DEFAULT_TX_ID, 0);
    const uint16_t cm[2] = {1000, 250};
    float got_m[2] = {0, 0};
    for (int i = 0; i < 2; i++) {
        rs_can_frame_t f = {.id = 0x003, .flags = 0, .len = 8, .data = {(uint8_t)cm[i], (uint8_t)(cm[i] >> 8), 0x10, 0x27}};
        CHECK(send_frame(&tx, &f) > 0, "write a TF03 frame");
        uint8_t buf[RS_CAN_RECORD_MAX];
        uint64_t stamp;
        rs_status_t n = rs_transport_read(&rx, buf, sizeof buf, 1000, &stamp);
        rs_can_frame_t g;
        CHECK(n > 0 && rs_can_record_decode(buf, (size_t)n, &g) == RS_OK, "read the TF03 frame back");
        if (rs_tf03_feed_frame(&tf, &g, stamp) == 1) {
            got_m[i] = tf.scan.range_m[0];
        }
    }
    CHECK(fabsf(got_m[0] - 10.0f) < 1e-6f && fabsf(got_m[1] - 2.5f) < 1e-6f, "TF03 ranges 10.00 m and 2.50 m");
    CHECK(tf.last_strength == 10000, "TF03 strength 10000");

    /* 29-bit id */
    rs_can_frame_t e = {.id = 0x00090002, .flags = RS_CAN_EXT, .len = 2, .data = {0x03, 0xE8}};
    CHECK(send_frame(&tx, &e) > 0, "write an extended-id frame");
    {
        uint8_t buf[RS_CAN_RECORD_MAX];
        uint64_t stamp;
        rs_can_frame_t g;
        rs_status_t n = rs_transport_read(&rx, buf, sizeof buf, 1000, &stamp);
        CHECK(n > 0 && rs_can_record_decode(buf, (size_t)n, &g) == RS_OK && (g.flags & RS_CAN_EXT) &&
                  g.id == 0x00090002,
              "extended id 0x00090002 round trip");
    }
    rs_transport_close(&tx);
    rs_transport_close(&rx);

    /* CAN FD, 64 bytes with bit-rate switch */
    CHECK(rs_transport_open(&tx, "can://vcan0?fd=1") == RS_OK, "open can://vcan0?fd=1 (sender)");
    CHECK(rs_transport_open(&rx, "can://vcan0?fd=1") == RS_OK, "open can://vcan0?fd=1 (receiver)");
    rs_can_frame_t fd = {.id = 0x456, .flags = RS_CAN_FD | RS_CAN_BRS, .len = 64};
    for (int i = 0; i < 64; i++) {
        fd.data[i] = (uint8_t)i;
    }
    CHECK(send_frame(&tx, &fd) > 0, "write a 64-byte CAN FD frame");
    {
        uint8_t buf[RS_CAN_RECORD_MAX];
        uint64_t stamp;
        rs_can_frame_t g;
        rs_status_t n = rs_transport_read(&rx, buf, sizeof buf, 1000, &stamp);
        CHECK(n > 0 && rs_can_record_decode(buf, (size_t)n, &g) == RS_OK && g.len == 64 && g.data[63] == 63 &&
                  (g.flags & RS_CAN_FD) && (g.flags & RS_CAN_BRS),
              "CAN FD frame read back with FDF|BRS");
    }
    rs_transport_close(&tx);
    rs_transport_close(&rx);

    /* a 360-beam scan over kernel ISO-TP: sensor 0x3E0 -> host, host flow control on 0x3E8 */
    rs_transport_t sensor, host;
    CHECK(rs_transport_open(&sensor, "can://vcan0?isotp_rx=0x3E8&isotp_tx=0x3E0") == RS_OK, "open ISO-TP sensor side");
    CHECK(rs_transport_open(&host, "can://vcan0?isotp_rx=0x3E0&isotp_tx=0x3E8") == RS_OK, "open ISO-TP host side");
    CHECK(host.unit == RS_UNIT_DATAGRAM, "ISO-TP socket delivers whole PDUs");
    static float ranges[360];
    for (int i = 0; i < 360; i++) {
        ranges[i] = 1.0f + 0.01f * (float)i;
    }
    rs_scan_t scan = {0, 360, -3.14f, 0.0174f, ranges, NULL, NULL, 0.0f};
    static uint8_t pdu[RS_ISOTP_SNIFF_MAX_PDU], got[RS_ISOTP_SNIFF_MAX_PDU];
    rs_status_t len = rs_canscan_encode(&scan, 9, 777, pdu, sizeof pdu);
    CHECK(len == 16 + 720 + 2, "scan PDU is 738 bytes");
    CHECK(rs_transport_write(&sensor, pdu, (size_t)len) == len, "ISO-TP write of the scan PDU");
    uint64_t stamp;
    rs_status_t n = rs_transport_read(&host, got, sizeof got, 2000, &stamp);
    CHECK(n == len && memcmp(got, pdu, (size_t)len) == 0, "ISO-TP PDU reassembled by the kernel");
    rs_canscan_t cs;
    rs_canscan_init(&cs, RS_CANSCAN_DEFAULT_TX_ID);
    CHECK(n > 0 && rs_canscan_feed_pdu(&cs, got, (size_t)n, stamp) == 1, "scan PDU decodes");
    int same = cs.scan.num_beams == 360;
    for (int i = 0; same && i < 360; i++) {
        same = fabsf(cs.scan.range_m[i] - ranges[i]) < 0.0006f;
    }
    CHECK(same, "360 ranges within a millimetre");
    rs_transport_close(&sensor);
    rs_transport_close(&host);

    printf("%d passed, %d failed\n", passed, failed);
    return failed != 0;
}

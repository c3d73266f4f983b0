/* CAN without a kernel: candump log lines (as the VM captured them), the candump:// and
 * replay:// transports, the passive ISO-TP reassembler, URL parsing and the capture reader's
 * resynchronisation. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <cmocka.h>

#include "rsdrv/rs_can.h"
#include "rsdrv/rs_canrange.h"
#include "rsdrv/rs_capture.h"
#include "rsdrv/rs_transport.h"

static void test_candump_lines_from_a_real_capture_parse(void **state)
{
    (void)state;
    rs_can_frame_t f;
    uint64_t t;
    char iface[20];
    const char *l1 = "(1797082483.731957) vcan0 123#DEADBEEF";
    assert_int_equal(rs_candump_parse_line(l1, strlen(l1), &f, &t, iface, sizeof iface), RS_OK);
    assert_int_equal(t, 1797082483731957ull);
    assert_string_equal(iface, "vcan0");
    assert_int_equal(f.id, 0x123);
    assert_int_equal(f.flags, 0);
    assert_int_equal(f.len, 4);
    assert_int_equal(f.data[3], 0xEF);
    const char *l2 = "(1797082483.732001) vcan0 00090002#03E8000000000000";
    assert_int_equal(rs_candump_parse_line(l2, strlen(l2), &f, &t, NULL, 0), RS_OK);
    assert_int_equal(f.id, 0x00090002);
    assert_int_equal(f.flags, RS_CAN_EXT);
    assert_int_equal(f.len, 8);
    assert_int_equal(f.data[1], 0xE8);
    const char *l3 = "(1797082483.732100) vcan0 456##5000102030405060708090A0B0C0D0E0F";
    assert_int_equal(rs_candump_parse_line(l3, strlen(l3), &f, &t, NULL, 0), RS_OK);
    assert_int_equal(f.flags, RS_CAN_FD | RS_CAN_BRS);
    assert_int_equal(f.len, 16);
    assert_int_equal(f.data[15], 0x0F);
    const char *l4 = "(1797082483.732200) vcan0 123#R";
    assert_int_equal(rs_candump_parse_line(l4, strlen(l4), &f, &t, NULL, 0), RS_OK);
    assert_int_equal(f.flags, RS_CAN_RTR);
    /* bad lines are refused, not misread */
    const char *bad[] = {"(1797082483.73195) vcan0 123#00", "(1.000000) vcan0 1234#00", "(1.000000) vcan0 800#00",
                         "(1.000000) vcan0 123#001", "(1.000000) vcan0 123#000102030405060708", "1.000000 vcan0 123#00",
                         "(1.000000) vcan0 123##5" "00112233445566778899"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        assert_int_equal(rs_candump_parse_line(bad[i], strlen(bad[i]), &f, &t, NULL, 0), RS_ERR_PARSE);
    }
    /* found by fuzzing: an RTR keeps its requested length through format and parse; interface
     * names with control characters are refused */
    const char *rtr = "(1.000000) vcan0 123#R4";
    assert_int_equal(rs_candump_parse_line(rtr, strlen(rtr), &f, &t, NULL, 0), RS_OK);
    assert_int_equal(f.len, 4);
    char out[256];
    assert_true(rs_candump_format_line(&f, t, "vcan0", out, sizeof out) > 0);
    assert_string_equal(out, "(1.000000) vcan0 123#R4\n");
    const char ctl[] = "(1.000000) vc\001n0 123#00";
    assert_int_equal(rs_candump_parse_line(ctl, sizeof ctl - 1, &f, &t, NULL, 0), RS_ERR_PARSE);
    /* format -> parse round trip, FD included */
    char line[256];
    rs_can_frame_t g = {.id = 0x456, .flags = RS_CAN_FD | RS_CAN_BRS, .len = 12};
    for (int i = 0; i < 12; i++) {
        g.data[i] = (uint8_t)(0xA0 + i);
    }
    rs_status_t n = rs_candump_format_line(&g, 42000001, "can0", line, sizeof line);
    assert_string_equal(line, "(42.000001) can0 456##5A0A1A2A3A4A5A6A7A8A9AAAB\n");
    assert_int_equal(rs_candump_parse_line(line, (size_t)n, &f, &t, NULL, 0), RS_OK);
    assert_int_equal(t, 42000001);
    assert_memory_equal(f.data, g.data, 12);
}

static char *write_tmp(const char *text)
{
    static char path[64];
    strcpy(path, "/tmp/rs_candump_XXXXXX");
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    assert_int_equal(write(fd, text, strlen(text)), (ssize_t)strlen(text));
    close(fd);
    return path;
}

static void test_candump_replay_feeds_tf03_and_the_isotp_scan(void **state)
{
    (void)state;
    /* TF03 10.00 m, 2.50 m; an ISO-TP scan of 3 beams (0.5, 0.6, 0.7 m) split over FF + CF, with the
     * host's flow control and an unrelated FD frame in between; a garbage line is skipped. */
    uint8_t pdu[64];
    float r[3] = {0.5f, 0.6f, 0.7f};
    rs_scan_t s = {0, 3, -0.1f, 0.1f, r, NULL, NULL, 0.0f};
    rs_status_t len = rs_canscan_encode(&s, 5, 0, pdu, sizeof pdu);
    assert_int_equal(len, 16 + 6 + 2);
    char text[2048] = "(100.000000) can0 003#E803102700000000\nthis is not a frame\n";
    char line[256];
    rs_can_frame_t ff = {.id = 0x3E0, .len = 8};
    ff.data[0] = 0x10;
    ff.data[1] = (uint8_t)len;
    memcpy(ff.data + 2, pdu, 6);
    rs_candump_format_line(&ff, 100010000, "can0", line, sizeof line);
    strcat(text, line);
    strcat(text, "(100.010100) can0 3E8#300000\n(100.010200) can0 456##1" "00112233445566778899AABB\n");
    uint8_t sn = 1;
    for (int off = 6; off < len; off += 7, sn++) {
        rs_can_frame_t cf = {.id = 0x3E0, .len = (uint8_t)(1 + (len - off < 7 ? len - off : 7))};
        cf.data[0] = (uint8_t)(0x20 | sn);
        memcpy(cf.data + 1, pdu + off, (size_t)cf.len - 1);
        rs_candump_format_line(&cf, 100010300u + sn, "can0", line, sizeof line);
        strcat(text, line);
    }
    strcat(text, "(100.020000) can0 003#FA00200300000000\n");
    char url[96];
    snprintf(url, sizeof url, "candump://%s", write_tmp(text));
    rs_transport_t t;
    assert_int_equal(rs_transport_open(&t, url), RS_OK);
    assert_int_equal(t.unit, RS_UNIT_CAN_FRAME);
    rs_tf03_t *tf = malloc(sizeof *tf);
    rs_canscan_t *cs = malloc(sizeof *cs);
    rs_tf03_init(tf, RS_TF03_DEFAULT_TX_ID, 0);
    rs_canscan_init(cs, RS_CANSCAN_DEFAULT_TX_ID);
    float tf_m[4];
    int tf_n = 0, scans = 0;
    uint64_t first_stamp = 0;
    for (;;) {
        uint8_t rec[RS_CAN_RECORD_MAX];
        uint64_t stamp;
        rs_status_t n = rs_transport_read(&t, rec, sizeof rec, 0, &stamp);
        assert_true(n >= 0);
        if (n == 0) {
            break;
        }
        if (!first_stamp) {
            first_stamp = stamp;
        }
        rs_can_frame_t f;
        assert_int_equal(rs_can_record_decode(rec, (size_t)n, &f), RS_OK);
        if (rs_tf03_feed_frame(tf, &f, stamp) == 1 && tf_n < 4) {
            tf_m[tf_n++] = tf->scan.range_m[0];
        }
        if (rs_canscan_feed_frame(cs, &f, stamp) == 1) {
            scans++;
            rs_scan_t out;
            rs_canscan_get_scan(cs, &out);
            assert_int_equal(out.num_beams, 3);
            assert_float_equal(out.range_m[1], 0.6f, 1e-6);
            assert_float_equal(out.angle_rad[2], 0.1f, 1e-5);
        }
    }
    rs_transport_close(&t);
    assert_int_equal(first_stamp, 100000000u);
    assert_int_equal(tf_n, 2);
    assert_float_equal(tf_m[0], 10.0f, 1e-6);
    assert_float_equal(tf_m[1], 2.5f, 1e-6);
    assert_int_equal(scans, 1);
    assert_int_equal(cs->last_seq, 5);
    assert_int_equal(cs->isotp.stats.sequence_errors, 0);
    free(tf);
    free(cs);
}

typedef struct sniff_ctx {
    rs_isotp_sniff_t *rx;
    int frames;
    rs_status_t last;
} sniff_ctx_t;

/* Feeds each segmented frame straight into the sniffer. */
static rs_status_t sniff_emit(void *ctx, const rs_can_frame_t *f)
{
    sniff_ctx_t *c = ctx;
    c->frames++;
    c->last = rs_isotp_sniff_feed(c->rx, f);
    return RS_OK;
}

static void test_isotp_sniffer_counts_broken_transfers(void **state)
{
    (void)state;
    rs_isotp_sniff_t *rx = malloc(sizeof *rx);
    rs_isotp_sniff_init(rx, 0x7E0, 0);
    rs_can_frame_t ff = {.id = 0x7E0, .len = 8, .data = {0x10, 20, 1, 2, 3, 4, 5, 6}};
    rs_can_frame_t cf2 = {.id = 0x7E0, .len = 8, .data = {0x22, 7, 8, 9, 10, 11, 12, 13}};
    assert_int_equal(rs_isotp_sniff_feed(rx, &ff), 0);
    assert_int_equal(rs_isotp_sniff_feed(rx, &cf2), 0); /* CF 1 is missing */
    assert_int_equal(rx->stats.sequence_errors, 1);
    rs_can_frame_t sf = {.id = 0x7E0, .len = 4, .data = {0x03, 0xAA, 0xBB, 0xCC}};
    assert_int_equal(rs_isotp_sniff_feed(rx, &sf), 3);
    assert_int_equal(rx->buf[2], 0xCC);
    rs_can_frame_t bad_sf = {.id = 0x7E0, .len = 3, .data = {0x05, 1, 2}};
    assert_int_equal(rs_isotp_sniff_feed(rx, &bad_sf), 0);
    assert_int_equal(rx->stats.length_errors, 1);
    /* segment -> sniff round trip of 400 bytes: 1 FF + 57 CF, as the VM measured */
    static uint8_t pdu[400];
    for (int i = 0; i < 400; i++) {
        pdu[i] = (uint8_t)(i * 7);
    }
    rs_isotp_sniff_init(rx, 0x7E0, 0);
    assert_int_equal(rx->stats.pdus_out, 0);
    sniff_ctx_t c = {rx, 0, 0};
    assert_int_equal(rs_can_isotp_segment(pdu, sizeof pdu, 0x7E0, 0, sniff_emit, &c), RS_OK);
    assert_int_equal(c.frames, 58);
    assert_int_equal(c.last, 400);
    assert_memory_equal(rx->buf, pdu, 400);
    free(rx);
}

static void test_urls_parse_and_refuse(void **state)
{
    (void)state;
    rs_url_t u;
    assert_int_equal(rs_url_parse("serial:///dev/ttyUSB0?baud=230400&dtr=0", &u), RS_OK);
    assert_string_equal(u.scheme, "serial");
    assert_string_equal(u.path, "/dev/ttyUSB0");
    uint32_t v;
    assert_int_equal(rs_url_param_u32(&u, "baud", 0, &v), RS_OK);
    assert_int_equal(v, 230400);
    assert_int_equal(rs_url_param_u32(&u, "dtr", 1, &v), RS_OK);
    assert_int_equal(v, 0);
    assert_int_equal(rs_url_parse("can://can0?isotp_rx=0x3E0&isotp_tx=0x3E8", &u), RS_OK);
    assert_int_equal(rs_url_param_u32(&u, "isotp_rx", 0, &v), RS_OK);
    assert_int_equal(v, 0x3E0);
    assert_int_equal(rs_url_parse("loop://", &u), RS_OK);
    assert_string_equal(u.path, "");
    assert_int_equal(rs_url_parse("usb://1209:0001?fast", &u), RS_OK);
    assert_string_equal(rs_url_param(&u, "fast"), "1");
    assert_int_equal(rs_url_parse("/dev/ttyUSB0", &u), RS_ERR_PARSE);
    assert_int_equal(rs_url_parse("://x", &u), RS_ERR_PARSE);
    assert_int_equal(rs_url_parse("a://b?=1", &u), RS_ERR_PARSE);
    assert_int_equal(rs_url_parse("a://b?k=1&k=2&k=3&k=4&k=5&k=6&k=7&k=8&k=9", &u), RS_ERR_PARSE);
    assert_int_equal(rs_url_parse("a://b?baud=12x", &u), RS_OK);
    assert_int_equal(rs_url_param_u32(&u, "baud", 0, &v), RS_ERR_PARSE);
    rs_transport_t t;
    assert_int_equal(rs_transport_open(&t, "nosuch://x"), RS_ERR_NOT_FOUND);
    assert_int_equal(rs_transport_open(&t, "replay:///nonexistent/file.cap"), RS_ERR_NOT_FOUND);
    assert_int_equal(rs_transport_open(&t, "serial:///dev/ttyUSB0?baud=fast"), RS_ERR_PARSE);
    assert_int_equal(rs_transport_open(&t, "usb://zz:01"), RS_ERR_PARSE);
}

static void test_capture_reader_resyncs_after_a_damaged_length(void **state)
{
    (void)state;
    uint8_t file[512];
    size_t n = RS_CAPTURE_FILE_HEADER;
    rs_capture_file_header(file);
    const uint8_t a[5] = {1, 2, 3, 4, 5}, b[3] = {9, 8, 7};
    n += (size_t)rs_capture_encode_record(10, RS_UNIT_STREAM, 0, a, 5, file + n, sizeof file - n);
    size_t second = n;
    n += (size_t)rs_capture_encode_record(20, RS_UNIT_STREAM, 0, b, 3, file + n, sizeof file - n);
    n += (size_t)rs_capture_encode_record(30, RS_UNIT_DATAGRAM, 1, a, 2, file + n, sizeof file - n);
    file[RS_CAPTURE_FILE_HEADER + 16] ^= 0x40; /* the first record's length: 5 -> 69 */
    uint8_t buf[256];
    rs_capture_reader_t r;
    rs_capture_reader_init(&r, buf, sizeof buf);
    rs_capture_record_t rec;
    uint64_t stamps[4];
    int got = 0;
    size_t off = 0;
    while (off < n) {
        size_t used;
        rs_status_t k = rs_capture_reader_feed(&r, file + off, n - off, &used, &rec);
        assert_true(k >= 0);
        off += used;
        if (k == 1) {
            stamps[got++] = rec.stamp_us;
        }
    }
    assert_int_equal(got, 2);
    assert_int_equal(stamps[0], 20);
    assert_int_equal(stamps[1], 30);
    assert_int_equal(r.stats.crc_errors, 1);
    assert_int_equal(r.stats.bytes_skipped, second - RS_CAPTURE_FILE_HEADER);
    /* an unknown major version is refused */
    rs_capture_reader_init(&r, buf, sizeof buf);
    file[8] = 2;
    size_t used;
    assert_int_equal(rs_capture_reader_feed(&r, file, n, &used, &rec), RS_ERR_VERSION);
}

/* replay:// keeps the recorded stamps; with ?pace=1 it also keeps their spacing. */
static void test_replay_keeps_stamps_and_paces_on_request(void **state)
{
    (void)state;
    char path[] = "/tmp/rs_replay_XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    uint8_t file[256];
    size_t n = RS_CAPTURE_FILE_HEADER;
    rs_capture_file_header(file);
    const uint8_t d[2] = {0x54, 0x2C};
    for (int k = 0; k < 3; k++) {
        n += (size_t)rs_capture_encode_record(5000000u + 30000u * (uint64_t)k, RS_UNIT_STREAM, 0, d, 2, file + n,
                                              sizeof file - n);
    }
    n += (size_t)rs_capture_encode_record(9000000u, RS_UNIT_STREAM, RS_CAPTURE_TX, d, 1, file + n, sizeof file - n);
    assert_int_equal(write(fd, file, n), (ssize_t)n);
    close(fd);
    for (int pace = 0; pace < 2; pace++) {
        char url[64];
        snprintf(url, sizeof url, "replay://%s%s", path, pace ? "?pace=1" : "");
        rs_transport_t t;
        assert_int_equal(rs_transport_open(&t, url), RS_OK);
        struct timespec a, b;
        clock_gettime(CLOCK_MONOTONIC, &a);
        uint64_t stamps[3];
        for (int k = 0; k < 3; k++) {
            uint8_t buf[8];
            assert_int_equal(rs_transport_read(&t, buf, sizeof buf, 0, &stamps[k]), 2);
        }
        uint8_t buf[8];
        uint64_t st;
        assert_int_equal(rs_transport_read(&t, buf, sizeof buf, 0, &st), 0); /* the TX record is not replayed */
        clock_gettime(CLOCK_MONOTONIC, &b);
        rs_transport_close(&t);
        assert_int_equal(stamps[0], 5000000u);
        assert_int_equal(stamps[2], 5060000u);
        double ms = (double)(b.tv_sec - a.tv_sec) * 1e3 + (double)(b.tv_nsec - a.tv_nsec) * 1e-6;
        if (pace) {
            assert_true(ms >= 59.0); /* 60 ms of recorded spacing, never less */
        }
    }
    unlink(path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_candump_lines_from_a_real_capture_parse),
        cmocka_unit_test(test_candump_replay_feeds_tf03_and_the_isotp_scan),
        cmocka_unit_test(test_isotp_sniffer_counts_broken_transfers),
        cmocka_unit_test(test_urls_parse_and_refuse),
        cmocka_unit_test(test_capture_reader_resyncs_after_a_damaged_length),
        cmocka_unit_test(test_replay_keeps_stamps_and_paces_on_request),
    };
    return cmocka_run_group_tests_name("drivers CAN and replay", tests, NULL, NULL);
}

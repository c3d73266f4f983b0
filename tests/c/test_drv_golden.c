/* Sensor parsers against golden captures built from the public specs
 * (drivers/golden/make_golden.py): decoded values, truncation at every length, a bit flip at
 * every bit of every byte, chunking, and the failing link at every byte count. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "../../drivers/golden/rs_golden.h"
#include "rsdrv/rs_canrange.h"
#include "rsdrv/rs_itof.h"
#include "rsdrv/rs_rplidar.h"
#include "rsdrv/rs_sensor.h"
#include "rsdrv/rs_transport.h"
#include "rsdrv/rs_ydlidar.h"

#define DEG (RS_PI / 180.0)

typedef struct run {
    uint32_t scans;
    uint32_t first_beams;
    float first_range[64];
    float first_angle[64];
    uint16_t first_amp[64];
    int first_has_amp;
    rs_parser_stats_t stats;
} run_t;

static void take_scan(const rs_sensor_desc_t *d, void *st, run_t *r)
{
    rs_scan_t scan;
    d->get_scan(st, &scan);
    if (r->scans == 0) {
        r->first_beams = scan.num_beams;
        r->first_has_amp = scan.amplitude != NULL;
        for (uint32_t i = 0; i < scan.num_beams && i < 64; i++) {
            r->first_range[i] = scan.range_m[i];
            r->first_angle[i] = scan.angle_rad[i];
            r->first_amp[i] = scan.amplitude ? (uint16_t)scan.amplitude[i] : 0;
        }
    }
    r->scans++;
}

/* Feeds bytes as one unit (frame records) or in chunks of `chunk` bytes (streams). */
static void feed_all(const rs_sensor_desc_t *d, void *st, rs_unit_t unit, const uint8_t *b, size_t n,
                     size_t chunk, run_t *r)
{
    size_t off = 0;
    while (off < n) {
        size_t len = (unit == RS_UNIT_CAN_FRAME) ? n : (n - off < chunk ? n - off : chunk);
        const uint8_t *p = b + off;
        size_t left = len;
        while (left > 0) {
            size_t used = 0;
            rs_status_t s = d->feed(st, unit, p, left, 1000, &used);
            assert_true(s >= 0);
            assert_true(used <= left);
            if (s == 1) {
                take_scan(d, st, r);
            }
            if (unit == RS_UNIT_CAN_FRAME) {
                break;
            }
            assert_true(used > 0 || s == 1);
            p += used;
            left -= used;
        }
        off += len;
    }
}

static void *new_state(const rs_sensor_desc_t *d)
{
    void *st = malloc(d->state_bytes);
    assert_non_null(st);
    d->init(st);
    return st;
}

/* Runs a golden (optionally with bytes [0, cut) only and one bit flipped) through its parser;
 * `again` appends that many intact copies, as a stream that goes on would. */
static run_t run_golden_x(const rs_golden_t *g, size_t cut, long flip_bit, size_t chunk, int again)
{
    const rs_sensor_desc_t *d = rs_sensor_find(g->sensor);
    assert_non_null(d);
    void *st = new_state(d);
    uint8_t *b = malloc((size_t)(again + 1) * g->len);
    for (int c = 0; c <= again; c++) {
        memcpy(b + (size_t)c * g->len, g->bytes, g->len);
    }
    if (flip_bit >= 0) {
        b[flip_bit / 8] ^= (uint8_t)(1u << (flip_bit % 8));
    }
    run_t r;
    memset(&r, 0, sizeof r);
    for (int copy = 0; copy <= again; copy++) {
        const uint8_t *base = b + (size_t)copy * g->len;
        size_t end = copy ? g->len : cut;
        if (g->unit == RS_UNIT_CAN_FRAME) {
            size_t off = 0;
            for (size_t u = 0; u < g->num_units && off < end; u++) {
                size_t n = g->unit_lens[u];
                if (off + n > end) {
                    n = end - off;
                }
                feed_all(d, st, RS_UNIT_CAN_FRAME, base + off, n, n, &r);
                off += g->unit_lens[u];
            }
        } else {
            feed_all(d, st, (rs_unit_t)g->unit, base, end, chunk, &r);
        }
    }
    r.stats = *d->stats(st);
    free(b);
    free(st);
    return r;
}

static run_t run_golden(const rs_golden_t *g, size_t cut, long flip_bit, size_t chunk)
{
    return run_golden_x(g, cut, flip_bit, chunk, 0);
}

static const rs_golden_t *golden(const char *name)
{
    for (size_t i = 0; i < RS_NUM_GOLDENS; i++) {
        if (strcmp(rs_goldens[i].name, name) == 0) {
            return &rs_goldens[i];
        }
    }
    fail_msg("no golden %s", name);
    return NULL;
}

static void test_every_golden_decodes_to_its_scans(void **state)
{
    (void)state;
    for (size_t i = 0; i < RS_NUM_GOLDENS; i++) {
        const rs_golden_t *g = &rs_goldens[i];
        run_t r = run_golden(g, g->len, -1, 4096);
        assert_int_equal(r.scans, g->scans);
        assert_int_equal(r.first_beams, g->beams);
        assert_int_equal(r.stats.crc_errors, 0);
        assert_int_equal(r.stats.length_errors, 0);
        assert_int_equal(r.stats.packets_ok, g->packets);
    }
}

static void test_ld06_golden_values(void **state)
{
    (void)state;
    run_t r = run_golden(golden("ld06"), golden("ld06")->len, -1, 4096);
    /* packet 1: 300.00 deg + i, 1000 + 10 i mm; clockwise device angle -> ccw 60 - i deg */
    for (int i = 0; i < 12; i++) {
        assert_float_equal(r.first_range[i], 1.0f + 0.01f * (float)i, 1e-6);
        assert_float_equal(r.first_angle[i], (float)((60.0 - i) * DEG), 1e-5);
        assert_int_equal(r.first_amp[i], 200);
    }
    assert_float_equal(r.first_range[12], 2.0f, 1e-6);
    assert_float_equal(r.first_angle[12], (float)(40.0 * DEG), 1e-5);
}

static void test_rplidar_golden_values(void **state)
{
    (void)state;
    run_t r = run_golden(golden("rplidar"), golden("rplidar")->len, -1, 3);
    for (int k = 0; k < 4; k++) {
        assert_float_equal(r.first_range[k], 1.0f + 0.1f * (float)k, 1e-6);
        assert_float_equal(r.first_angle[k], (float)((270.0 - k) * DEG), 1e-5);
        assert_int_equal(r.first_amp[k], 15);
    }
    run_t e = run_golden(golden("rplidar_express"), golden("rplidar_express")->len, -1, 4096);
    /* capsule 300 deg, 32 samples over 40 deg: sample j at 300 + 1.25 j, 1000 + j mm */
    for (int j = 0; j < 48; j++) {
        float mm = j < 32 ? 1000.0f + (float)j : 2000.0f + (float)(j - 32);
        assert_float_equal(e.first_range[j], mm * 0.001f, 1e-6);
        assert_float_equal(e.first_angle[j], (float)((60.0 - 1.25 * j) * DEG), 1e-4);
    }
}

static void test_ydlidar_golden_values(void **state)
{
    (void)state;
    run_t r = run_golden(golden("ydlidar"), golden("ydlidar")->len, -1, 5);
    /* the doc's start packet: FSA 0xAE53 -> 348.640625 deg, distance 0 */
    assert_float_equal(r.first_range[0], 0.0f, 0);
    assert_float_equal(r.first_angle[0], (float)((360.0 - 348.640625) * DEG), 1e-5);
    /* 1000 mm at 10 deg, corrected by atan(21.8 (155.3 - d) / (155.3 d)) */
    double corr = atan(21.8 * (155.3 - 1000.0) / (155.3 * 1000.0)) / DEG;
    assert_float_equal(r.first_range[1], 1.0f, 1e-6);
    assert_float_equal(r.first_angle[1], (float)((360.0 - (10.0 + corr)) * DEG), 1e-4);
    assert_float_equal(r.first_range[6], 2.2f, 1e-6);
    assert_int_equal(rs_ydlidar_checksum(golden("ydlidar")->bytes, 1), 0x54AB);
}

static void test_can_goldens_values(void **state)
{
    (void)state;
    run_t t = run_golden(golden("tf03"), golden("tf03")->len, -1, 0);
    assert_float_equal(t.first_range[0], 10.0f, 1e-6);
    assert_int_equal(t.first_amp[0], 10000);
    assert_int_equal(t.stats.packets_dropped, 1); /* the 0x3003 frame */
    run_t c = run_golden(golden("canscan"), golden("canscan")->len, -1, 0);
    for (int i = 0; i < 20; i++) {
        assert_float_equal(c.first_range[i], 0.5f + 0.025f * (float)i, 1e-6);
        assert_float_equal(c.first_angle[i], -1.0f + 0.1f * (float)i, 1e-5);
    }
    /* the same PDU handed over whole, as a kernel ISO-TP socket delivers it */
    rs_canscan_t *p = malloc(sizeof *p);
    rs_canscan_init(p, RS_CANSCAN_DEFAULT_TX_ID);
    assert_int_equal(rs_canscan_feed_pdu(p, golden_canscan_pdu, sizeof golden_canscan_pdu, 5), 1);
    rs_scan_t s;
    rs_canscan_get_scan(p, &s);
    assert_int_equal(s.num_beams, 20);
    assert_int_equal(p->last_seq, 7);
    free(p);
}

static void test_itof_golden_values(void **state)
{
    (void)state;
    run_t r = run_golden(golden("itof"), golden("itof")->len, -1, 7);
    /* beam k is column 7 - k; fx 4, cx 3.5: r = depth * sqrt(1 + ((u - cx)/fx)^2) */
    for (int k = 0; k < 8; k++) {
        int u = 7 - k;
        double x = (u - 3.5) / 4.0;
        double depth = (u == 4 || u == 5) ? 1.0 : 2.0;
        assert_float_equal(r.first_angle[k], (float)-atan(x), 1e-6);
        if (u == 2) {
            assert_true(isnan(r.first_range[k])); /* amplitude 5 < 20 in every row */
        } else {
            assert_float_equal(r.first_range[k], (float)(depth * sqrt(1.0 + x * x)), 1e-5);
        }
    }
}

/* Found by fuzzing: a capsule whose start angle reads past 360 deg is dropped, not decoded. */
static void test_rplidar_express_drops_a_capsule_past_360_degrees(void **state)
{
    (void)state;
    uint8_t caps[3][RS_RPLIDAR_CAPSULE_BYTES];
    const uint16_t start_q6[3] = {100 * 64, 0x7FFF, 110 * 64};
    for (int c = 0; c < 3; c++) {
        memset(caps[c], 0, sizeof caps[c]);
        caps[c][2] = (uint8_t)start_q6[c];
        caps[c][3] = (uint8_t)(start_q6[c] >> 8);
        uint8_t chk = rs_rplidar_capsule_checksum(caps[c]);
        caps[c][0] = (uint8_t)(0xA0 | (chk & 0xF));
        caps[c][1] = (uint8_t)(0x50 | (chk >> 4));
    }
    rs_rplidar_t *p = malloc(sizeof *p);
    rs_rplidar_init(p, RS_RPLIDAR_EXPRESS);
    size_t used;
    assert_int_equal(rs_rplidar_feed(p, caps[0], sizeof caps, 0, &used), 0);
    assert_int_equal(used, sizeof caps);
    assert_int_equal(p->stats.packets_ok, 2);
    assert_int_equal(p->stats.packets_dropped, 1);
    assert_int_equal(p->stats.points_out, 0); /* the chain restarted after the bad capsule */
    free(p);
}

/* A mixed pixel between a wall at 2 m and one at 1 m is dropped and counted; edges are kept. */
static void test_itof_rejects_a_flying_pixel_and_counts_it(void **state)
{
    (void)state;
    const uint16_t depth[8] = {2000, 2000, 2000, 1400, 1000, 1000, 1000, 1000};
    uint8_t frame[RS_ITOF_HEADER_BYTES + 8 * 4 + RS_ITOF_TRAILER_BYTES];
    rs_itof_frame_header_t h = {8, 1, RS_ITOF_FORMAT_DEPTH_AMP, 0, 0, 4.0f, 3.5f, 0.0f};
    rs_itof_encode_header(&h, frame);
    uint8_t *px = frame + RS_ITOF_HEADER_BYTES;
    for (int u = 0; u < 8; u++) {
        px[4 * u] = (uint8_t)depth[u];
        px[4 * u + 1] = (uint8_t)(depth[u] >> 8);
        px[4 * u + 2] = 100;
        px[4 * u + 3] = 0;
    }
    uint32_t sums[2] = {0, 0};
    rs_itof_checksum_update(sums, px, 32);
    for (int b = 0; b < 8; b++) {
        px[32 + b] = (uint8_t)(sums[b / 4] >> (8 * (b % 4)));
    }
    rs_itof_t *p = malloc(sizeof *p);
    rs_itof_init(p, NULL);
    size_t used;
    assert_int_equal(rs_itof_feed(p, frame, sizeof frame, 77, &used), 1);
    assert_int_equal(used, sizeof frame);
    rs_scan_t s;
    rs_itof_get_scan(p, &s);
    assert_int_equal(s.stamp_us, 77);
    assert_true(isnan(s.range_m[7 - 3]));
    assert_int_equal(p->pix.pixels_flying, 1);
    double x2 = (2 - 3.5) / 4.0, x4 = (4 - 3.5) / 4.0;
    assert_float_equal(s.range_m[7 - 2], (float)(2.0 * sqrt(1 + x2 * x2)), 1e-5);
    assert_float_equal(s.range_m[7 - 4], (float)(1.0 * sqrt(1 + x4 * x4)), 1e-5);
    free(p);
}

/* Every prefix: no crash, and exactly the packets complete in the prefix decode. */
static void test_truncation_at_every_length_decodes_the_complete_packets(void **state)
{
    (void)state;
    for (size_t i = 0; i < RS_NUM_GOLDENS; i++) {
        const rs_golden_t *g = &rs_goldens[i];
        if (!g->checked) {
            continue;
        }
        for (size_t cut = 0; cut <= g->len; cut++) {
            run_t r = run_golden(g, cut, -1, 4096);
            /* count the whole checksummed units in the prefix */
            uint32_t whole = 0;
            size_t off = 0;
            for (size_t u = 0; u < g->num_units; u++) {
                off += g->unit_lens[u];
                if (off <= cut && !(strcmp(g->sensor, "rplidar_express") == 0 && u == 0)) {
                    whole++;
                }
            }
            if (strcmp(g->sensor, "itof") == 0) {
                whole = cut == g->len ? 1 : 0;
            }
            assert_int_equal(r.stats.packets_ok, whole);
            assert_int_equal(r.stats.crc_errors, 0);
        }
    }
}

/* A flipped bit costs exactly the packet it hit: counted, and the stream decodes again within
 * one packet (an intact copy follows, as a live stream would go on). */
static void test_bit_flip_at_every_position_loses_one_packet_and_is_counted(void **state)
{
    (void)state;
    for (size_t i = 0; i < RS_NUM_GOLDENS; i++) {
        const rs_golden_t *g = &rs_goldens[i];
        for (long bit = 0; bit < (long)g->len * 8; bit++) {
            /* enough intact bytes after the flip to outlast the longest packet a damaged length
             * field can announce */
            int again = 1 + (int)(200 / g->len);
            uint32_t copies = (uint32_t)again + 1u;
            run_t r = run_golden_x(g, g->len, bit, 4096, again);
            uint64_t errors = r.stats.crc_errors + r.stats.length_errors + r.stats.bytes_skipped +
                              r.stats.packets_dropped;
            if (g->checked) {
                size_t byte = (size_t)bit / 8;
                int in_descriptor = strcmp(g->sensor, "rplidar_express") == 0 && byte < 7;
                /* a damaged reply descriptor costs no capsule: the parser was told to expect them */
                uint32_t expect = copies * g->packets - (in_descriptor ? 0u : 1u);
                if (errors == 0 || r.stats.packets_ok != expect) {
                    fail_msg("%s: bit %ld: %llu errors, %llu of %u packets", g->name, bit,
                             (unsigned long long)errors, (unsigned long long)r.stats.packets_ok, expect);
                }
            } else if (strcmp(g->sensor, "canscan") == 0) {
                /* CRC-16 over the PDU: the damaged scan is lost (or, for a flip in a bit the
                 * framing ignores, kept intact), the next one decodes */
                assert_true(r.scans + 1 >= copies && r.scans <= copies);
                assert_true(r.scans == copies || errors > 0);
            } else {
                /* no checksum on the wire (RPLIDAR nodes, TF03 frames): no crash, and the intact
                 * copy decodes in full after at most one lost unit */
                assert_true(r.stats.packets_ok + 2 >= copies * g->packets);
            }
        }
    }
}

static void test_chunking_does_not_change_the_result(void **state)
{
    (void)state;
    for (size_t i = 0; i < RS_NUM_GOLDENS; i++) {
        const rs_golden_t *g = &rs_goldens[i];
        if (g->unit == RS_UNIT_CAN_FRAME) {
            continue;
        }
        run_t whole = run_golden(g, g->len, -1, g->len);
        for (size_t chunk = 1; chunk <= 64; chunk++) {
            run_t r = run_golden(g, g->len, -1, chunk);
            assert_int_equal(r.scans, whole.scans);
            assert_int_equal(r.first_beams, whole.first_beams);
            assert_memory_equal(r.first_range, whole.first_range, sizeof r.first_range);
            assert_memory_equal(r.first_angle, whole.first_angle, sizeof r.first_angle);
        }
    }
}

/* A link that fails after N bytes, for every N: the parser keeps what arrived, nothing more. */
static void test_link_failing_after_every_byte_count(void **state)
{
    (void)state;
    const rs_golden_t *g = golden("ld06");
    const rs_sensor_desc_t *d = rs_sensor_find("ld06");
    for (size_t n = 1; n <= g->len; n++) {
        uint8_t ring[512];
        rs_loop_t loop;
        rs_transport_t t;
        rs_loop_init(&loop, ring, sizeof ring, 7);
        loop.fail_after = n;
        rs_loop_transport(&loop, &t);
        assert_int_equal(rs_transport_write(&t, g->bytes, g->len), (rs_status_t)g->len);
        void *st = new_state(d);
        size_t got = 0;
        for (;;) {
            uint8_t buf[10];
            uint64_t stamp;
            rs_status_t k = rs_transport_read(&t, buf, sizeof buf, 0, &stamp);
            if (k == RS_ERR_IO) {
                break;
            }
            assert_true(k > 0);
            got += (size_t)k;
            size_t off = 0;
            while (off < (size_t)k) {
                size_t used;
                assert_true(d->feed(st, RS_UNIT_STREAM, buf + off, (size_t)k - off, stamp, &used) >= 0);
                off += used;
            }
        }
        assert_int_equal(got, n);
        assert_int_equal(d->stats(st)->packets_ok, n / 47);
        free(st);
    }
}

static void test_loop_faults_are_reproducible_and_counted(void **state)
{
    (void)state;
    uint8_t ring[4096], out_a[4096], out_b[4096];
    uint8_t data[3000];
    for (size_t i = 0; i < sizeof data; i++) {
        data[i] = (uint8_t)(i * 13);
    }
    size_t na = 0, nb = 0;
    uint64_t dropped = 0, flipped = 0;
    for (int pass = 0; pass < 2; pass++) {
        rs_loop_t l;
        rs_loop_init(&l, ring, sizeof ring, 99);
        l.drop_ppm = 10000;
        l.flip_ppm = 10000;
        assert_int_equal(rs_loop_inject(&l, data, sizeof data), (rs_status_t)sizeof data);
        uint64_t stamp;
        rs_status_t n = rs_loop_read(&l, pass ? out_b : out_a, sizeof out_a, &stamp);
        assert_true(n > 0);
        if (pass) {
            nb = (size_t)n;
        } else {
            na = (size_t)n;
            dropped = l.dropped;
            flipped = l.flipped;
        }
        assert_int_equal(l.dropped + (uint64_t)n, sizeof data);
    }
    assert_int_equal(na, nb);
    assert_memory_equal(out_a, out_b, na);
    assert_true(dropped > 10 && dropped < 60); /* 1% of 3000 */
    assert_true(flipped > 10 && flipped < 60);
}

/* The host's loop:// (profiles/transports.py LoopStream) draws the same faults: both tests pin
 * this digest (tests/python/test_profiles_transports.py). */
static void test_loop_faults_match_the_hosts_loop(void **state)
{
    (void)state;
    static uint8_t ring[8192], data[4096], out[4096];
    for (size_t i = 0; i < sizeof data; i++) {
        data[i] = (uint8_t)(i * 7);
    }
    rs_loop_t l;
    rs_loop_init(&l, ring, sizeof ring, 7);
    l.drop_ppm = 20000;
    l.flip_ppm = 30000;
    assert_int_equal(rs_loop_inject(&l, data, sizeof data), (rs_status_t)sizeof data);
    size_t n = 0;
    for (;;) {
        uint64_t stamp;
        rs_status_t k = rs_loop_read(&l, out + n, 100, &stamp);
        if (k <= 0) {
            break;
        }
        n += (size_t)k;
    }
    assert_int_equal(n, 4014);
    assert_int_equal(l.dropped, 82);
    assert_int_equal(l.flipped, 111);
    assert_int_equal(rs_crc32_update(0, out, n), 0x9c2f12e8u);
}

/* One spelling per sensor (the profiles'); the drivers' old ones are aliases. */
static void test_sensor_names_are_the_profiles_and_old_spellings_alias(void **state)
{
    (void)state;
    assert_string_equal(rs_sensor_find("ydlidar_x4")->name, "ydlidar_x4");
    assert_string_equal(rs_sensor_find("tf03_can")->name, "tf03_can");
    assert_ptr_equal(rs_sensor_find("ydlidar-x4"), rs_sensor_find("ydlidar_x4"));
    assert_ptr_equal(rs_sensor_find("tf03"), rs_sensor_find("tf03_can"));
    assert_ptr_equal(rs_sensor_find("rplidar-express"), rs_sensor_find("rplidar_express"));
    assert_null(rs_sensor_find("ydlidar"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_golden_decodes_to_its_scans),
        cmocka_unit_test(test_ld06_golden_values),
        cmocka_unit_test(test_rplidar_golden_values),
        cmocka_unit_test(test_ydlidar_golden_values),
        cmocka_unit_test(test_can_goldens_values),
        cmocka_unit_test(test_itof_golden_values),
        cmocka_unit_test(test_itof_rejects_a_flying_pixel_and_counts_it),
        cmocka_unit_test(test_rplidar_express_drops_a_capsule_past_360_degrees),
        cmocka_unit_test(test_truncation_at_every_length_decodes_the_complete_packets),
        cmocka_unit_test(test_bit_flip_at_every_position_loses_one_packet_and_is_counted),
        cmocka_unit_test(test_chunking_does_not_change_the_result),
        cmocka_unit_test(test_link_failing_after_every_byte_count),
        cmocka_unit_test(test_loop_faults_are_reproducible_and_counted),
        cmocka_unit_test(test_loop_faults_match_the_hosts_loop),
        cmocka_unit_test(test_sensor_names_are_the_profiles_and_old_spellings_alias),
    };
    return cmocka_run_group_tests_name("drivers golden", tests, NULL, NULL);
}

/* Profile link, device side: COBS framing, ISO-TP, and the request handler's ACKs and NACKs. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "rangeslam/rs_config.h"
#include "rangeslam/rs_crc32.h"
#include "rangeslam/rs_profile.h"
#include "rsdrv/rs_isotp.h"
#include "rsdrv/rs_link_frame.h"
#include "rsdrv/rs_profile_link.h"

static uint16_t le16(const uint8_t *p) { return (uint16_t)(p[0] | p[1] << 8); }
static uint32_t le32(const uint8_t *p) { return (uint32_t)le16(p) | (uint32_t)le16(p + 2) << 16; }

/* ---- COBS and frames ---- */

static void cobs_round_trip(const uint8_t *src, size_t n)
{
    uint8_t enc[600];
    uint8_t dec[600];
    rs_status_t e = rs_cobs_encode(src, n, enc, sizeof enc);
    assert_true(e >= (rs_status_t)n + 1 && e <= (rs_status_t)(n + n / 254u + 1u));
    for (rs_status_t i = 0; i < e; ++i) {
        assert_int_not_equal(enc[i], 0);
    }
    assert_int_equal(rs_cobs_decode(enc, (size_t)e, dec, sizeof dec), (rs_status_t)n);
    assert_memory_equal(dec, src, n);
}

static void test_cobs_round_trips_edge_cases(void **state)
{
    (void)state;
    uint8_t buf[520] = {0};
    cobs_round_trip(buf, 0);
    const uint8_t z[3] = {0, 0, 0};
    cobs_round_trip(z, 3);
    uint8_t enc[8];
    assert_int_equal(rs_cobs_encode(z, 1, enc, sizeof enc), 2);
    assert_int_equal(enc[0], 1);
    assert_int_equal(enc[1], 1);
    for (size_t n = 250; n <= 510; ++n) {
        for (size_t i = 0; i < n; ++i) {
            buf[i] = (uint8_t)(1u + i % 255u);
        }
        cobs_round_trip(buf, n);
        buf[n / 2] = 0;
        cobs_round_trip(buf, n);
    }
    assert_int_equal(rs_cobs_encode(buf, 300, enc, sizeof enc), RS_ERR_CAPACITY);
    const uint8_t bad[3] = {5, 1, 2}; /* code runs past the end */
    assert_int_equal(rs_cobs_decode(bad, 3, buf, sizeof buf), RS_ERR_PARSE);
}

static void test_deframer_resyncs_after_garbage_and_drops_corrupt_frames(void **state)
{
    (void)state;
    const uint8_t msg[5] = {RS_LINK_INFO, 7, 0, 1, 2};
    uint8_t frame[RS_LINK_MAX_FRAME];
    rs_status_t fl = rs_link_frame_encode(msg, sizeof msg, frame, sizeof frame);
    assert_true(fl > 0);
    uint8_t stream[3 * RS_LINK_MAX_FRAME];
    size_t n = 0;
    const uint8_t junk[4] = {0x55, 0x13, 0x00, 0x99};
    memcpy(stream + n, junk, sizeof junk);
    n += sizeof junk;
    memcpy(stream + n, frame, (size_t)fl); /* corrupted copy */
    stream[n + 3] ^= 0x40;
    n += (size_t)fl;
    memcpy(stream + n, frame, (size_t)fl);
    n += (size_t)fl;

    rs_link_deframer_t d;
    rs_link_deframer_init(&d);
    uint8_t out[RS_LINK_MAX_MESSAGE];
    const uint8_t *p = stream;
    size_t left = n;
    /* fed one byte at a time, as a UART delivers it */
    rs_status_t got = 0;
    while (left > 0 && got == 0) {
        size_t one = 1;
        got = rs_link_deframer_feed(&d, &p, &one, out, sizeof out);
        left--;
    }
    assert_int_equal(got, (rs_status_t)sizeof msg);
    assert_memory_equal(out, msg, sizeof msg);
    assert_int_equal(left, 0);
    assert_int_equal(d.stats.frames_ok, 1);
    assert_int_equal(d.stats.frames_bad_crc + d.stats.frames_bad_cobs, 2); /* junk frame + corrupted */
}

/* ---- the request handler ---- */

typedef struct device {
    uint8_t running[RS_PROFILE_MAX_BYTES];
    uint32_t running_len;
    uint32_t source;
    rs_status_t commit_result;
    uint32_t commits;
    rs_config_t last_cfg;
} device_t;

static rs_status_t dev_commit(void *ctx, const uint8_t *blob, size_t len, const rs_config_t *cfg, uint16_t *detail)
{
    device_t *d = (device_t *)ctx;
    (void)detail;
    if (d->commit_result < 0) {
        return d->commit_result;
    }
    memcpy(d->running, blob, len);
    d->running_len = (uint32_t)len;
    d->source = RS_LINK_SOURCE_STORED;
    d->last_cfg = *cfg;
    d->commits++;
    return RS_OK;
}

static rs_status_t dev_running(void *ctx, const uint8_t **blob, uint32_t *source)
{
    device_t *d = (device_t *)ctx;
    *blob = d->running;
    *source = d->source;
    return (rs_status_t)d->running_len;
}

static device_t g_dev;
static rs_link_server_t g_srv;
static uint8_t g_rsp[RS_LINK_MAX_MESSAGE];

static void setup_device(void)
{
    memset(&g_dev, 0, sizeof g_dev);
    rs_config_t cfg;
    rs_config_default(&cfg);
    g_dev.running_len = (uint32_t)rs_profile_encode(&cfg, RS_SENSOR_LD06, 0, 0, g_dev.running, sizeof g_dev.running);
    g_dev.source = RS_LINK_SOURCE_DEFAULT;
    rs_link_device_ops_t ops = {&g_dev, NULL, dev_commit, dev_running, NULL, NULL};
    assert_int_equal(rs_link_server_init(&g_srv, &ops, RS_SENSOR_LD06, RS_LINK_CAP_AB_STORE), RS_OK);
}

static rs_status_t request(const uint8_t *req, size_t len, uint64_t now_us)
{
    return rs_link_server_handle(&g_srv, req, len, now_us, g_rsp, sizeof g_rsp);
}

static rs_status_t put(uint8_t token, uint16_t offset, uint16_t total, const uint8_t *data, size_t n, uint64_t now)
{
    uint8_t req[RS_LINK_MAX_MESSAGE];
    req[0] = RS_LINK_PUT;
    req[1] = token;
    req[2] = (uint8_t)offset;
    req[3] = (uint8_t)(offset >> 8);
    req[4] = (uint8_t)total;
    req[5] = (uint8_t)(total >> 8);
    memcpy(req + 6, data, n);
    return request(req, 6 + n, now);
}

static rs_status_t commit(uint8_t token, const uint8_t *blob, uint16_t total, uint64_t now)
{
    uint32_t crc = rs_crc32(0, blob, total);
    uint8_t req[8] = {RS_LINK_COMMIT, token, (uint8_t)total, (uint8_t)(total >> 8),
                      (uint8_t)crc, (uint8_t)(crc >> 8), (uint8_t)(crc >> 16), (uint8_t)(crc >> 24)};
    return request(req, sizeof req, now);
}

/* PUT in 128-byte chunks then COMMIT; returns the COMMIT response length. */
static rs_status_t push(const uint8_t *blob, size_t len, uint64_t now)
{
    for (size_t off = 0; off < len; off += RS_LINK_MAX_CHUNK) {
        size_t n = len - off < RS_LINK_MAX_CHUNK ? len - off : RS_LINK_MAX_CHUNK;
        rs_status_t r = put(1, (uint16_t)off, (uint16_t)len, blob + off, n, now);
        assert_int_equal(g_rsp[0], RS_LINK_PUT | RS_LINK_RESPONSE);
        assert_int_equal(r, 6);
        assert_int_equal(le16(g_rsp + 2), off + n);
    }
    return commit(2, blob, (uint16_t)len, now);
}

static size_t tuned_blob(uint8_t *buf, uint32_t seq, uint32_t sensor, int all)
{
    rs_config_t cfg;
    rs_config_default(&cfg);
    cfg.filter.max_range_m = 4.0f;
    cfg.submaps.num_range_data = 77;
    return (size_t)rs_profile_encode(&cfg, sensor, seq, all ? RS_PROFILE_FLAG_ALL_KEYS : 0, buf, RS_PROFILE_MAX_BYTES);
}

static void assert_nack(uint8_t req_type, uint8_t code)
{
    assert_int_equal(g_rsp[0], RS_LINK_NACK);
    assert_int_equal(g_rsp[2], req_type);
    assert_int_equal(g_rsp[3], code);
}

static void test_info_reports_sensor_sequence_and_limits(void **state)
{
    (void)state;
    setup_device();
    const uint8_t req[2] = {RS_LINK_INFO, 0x5A};
    assert_int_equal(request(req, 2, 0), 26);
    assert_int_equal(g_rsp[0], RS_LINK_INFO | RS_LINK_RESPONSE);
    assert_int_equal(g_rsp[1], 0x5A);
    assert_int_equal(g_rsp[2], RS_LINK_PROTOCOL_VERSION);
    assert_int_equal(g_rsp[5], RS_LINK_SOURCE_DEFAULT);
    assert_int_equal(le32(g_rsp + 6), RS_SENSOR_LD06);
    assert_int_equal(le32(g_rsp + 10), 0);
    assert_int_equal(le32(g_rsp + 14), le32(g_dev.running + g_dev.running_len - 4));
    assert_int_equal(le16(g_rsp + 18), RS_PROFILE_MAX_BYTES);
    assert_int_equal(le16(g_rsp + 20), RS_LINK_MAX_CHUNK);
    assert_int_equal(le32(g_rsp + 22), RS_LINK_CAP_AB_STORE | RS_LINK_CAP_GET);
}

static void test_put_commit_applies_and_retried_commit_is_idempotent(void **state)
{
    (void)state;
    setup_device();
    uint8_t blob[RS_PROFILE_MAX_BYTES];
    size_t n = tuned_blob(blob, 1, RS_SENSOR_LD06, 1); /* ~570 bytes: five chunks */
    assert_int_equal(push(blob, n, 0), 7);
    assert_int_equal(g_rsp[0], RS_LINK_COMMIT | RS_LINK_RESPONSE);
    assert_int_equal(le32(g_rsp + 2), 1);
    assert_int_equal(g_rsp[6], 1);
    assert_int_equal(g_dev.commits, 1);
    assert_float_equal(g_dev.last_cfg.filter.max_range_m, 4.0f, 0.0f);
    assert_int_equal(g_dev.last_cfg.submaps.num_range_data, 77);
    /* the COMMIT_R was lost: the host sends COMMIT again */
    assert_int_equal(commit(3, blob, (uint16_t)n, 1000), 7);
    assert_int_equal(g_rsp[6], 0);
    assert_int_equal(g_dev.commits, 1);
    assert_int_equal(g_srv.stats.commit_repeats, 1);
    /* a resent chunk (lost PUT_R) rewrites the same bytes */
    assert_int_equal(put(4, 0, (uint16_t)n, blob, 128, 2000), 6);
    assert_int_equal(put(5, 0, (uint16_t)n, blob, 128, 2000), 6);
    assert_int_equal(le16(g_rsp + 2), 128);
}

static void test_bad_profiles_get_their_specific_nack_and_change_nothing(void **state)
{
    (void)state;
    setup_device();
    uint8_t blob[RS_PROFILE_MAX_BYTES];
    uint32_t before_len = g_dev.running_len;

    size_t n = tuned_blob(blob, 1, RS_SENSOR_RPLIDAR_A1, 0);
    push(blob, n, 0);
    assert_nack(RS_LINK_COMMIT, RS_LINK_NACK_WRONG_SENSOR);

    n = tuned_blob(blob, 1, RS_SENSOR_LD06, 0);
    blob[n - 1] ^= 1; /* the profile's own CRC */
    push(blob, n, 0);
    assert_nack(RS_LINK_COMMIT, RS_LINK_NACK_PROFILE_CRC);

    n = tuned_blob(blob, 1, RS_SENSOR_LD06, 0);
    blob[4] = 9; /* major version 9 */
    uint32_t crc = rs_crc32(0, blob, n - 4);
    memcpy(blob + n - 4, &crc, 4);
    push(blob, n, 0);
    assert_nack(RS_LINK_COMMIT, RS_LINK_NACK_VERSION);
    assert_int_equal(le16(g_rsp + 4), 9);

    n = tuned_blob(blob, 1, RS_SENSOR_LD06, 0);
    float bad = 500.0f; /* max_range TLV is the first field: value at offset 24 */
    assert_int_equal(le16(blob + 20), 11);
    memcpy(blob + 24, &bad, 4);
    crc = rs_crc32(0, blob, n - 4);
    memcpy(blob + n - 4, &crc, 4);
    push(blob, n, 0);
    assert_nack(RS_LINK_COMMIT, RS_LINK_NACK_BAD_VALUE);
    assert_int_equal(le16(g_rsp + 4), 11);

    n = tuned_blob(blob, 1, RS_SENSOR_LD06, 0);
    push(blob, n - 6, 0); /* a profile cut short */
    assert_nack(RS_LINK_COMMIT, RS_LINK_NACK_TRUNCATED);

    g_dev.commit_result = RS_ERR_NO_MEMORY;
    push(blob, n, 0);
    assert_nack(RS_LINK_COMMIT, RS_LINK_NACK_NO_MEMORY);
    g_dev.commit_result = RS_ERR_IO;
    push(blob, n, 0);
    assert_nack(RS_LINK_COMMIT, RS_LINK_NACK_STORAGE);

    assert_int_equal(g_dev.commits, 0);
    assert_int_equal(g_dev.running_len, before_len);
    assert_int_equal(g_dev.source, RS_LINK_SOURCE_DEFAULT);

    g_dev.commit_result = RS_OK;
    n = tuned_blob(blob, 5, RS_SENSOR_LD06, 0);
    push(blob, n, 0);
    assert_int_equal(g_dev.commits, 1);
    n = tuned_blob(blob, 4, RS_SENSOR_LD06, 1); /* older sequence, other bytes */
    push(blob, n, 0);
    assert_nack(RS_LINK_COMMIT, RS_LINK_NACK_STALE);
    assert_int_equal(le16(g_rsp + 4), 5);
}

static void test_transfer_errors_are_nacked(void **state)
{
    (void)state;
    setup_device();
    uint8_t blob[RS_PROFILE_MAX_BYTES];
    size_t n = tuned_blob(blob, 1, RS_SENSOR_LD06, 1);
    put(1, 0, (uint16_t)n, blob, 128, 0);
    put(2, 256, (uint16_t)n, blob + 256, 128, 0); /* chunk 128..255 missing */
    assert_nack(RS_LINK_PUT, RS_LINK_NACK_OFFSET);
    assert_int_equal(le16(g_rsp + 4), 128);
    commit(3, blob, (uint16_t)n, 0);
    assert_nack(RS_LINK_COMMIT, RS_LINK_NACK_INCOMPLETE);
    assert_int_equal(le16(g_rsp + 4), 128);
    put(4, 0, 2000, blob, 16, 0);
    assert_nack(RS_LINK_PUT, RS_LINK_NACK_TOO_LARGE);
    put(5, 0, 20, blob, 30, 0); /* chunk beyond its declared total */
    assert_nack(RS_LINK_PUT, RS_LINK_NACK_BAD_REQUEST);

    /* every chunk arrived, but the COMMIT names other bytes */
    push(blob, n, 0);
    assert_int_equal(g_dev.commits, 1);
    size_t m = tuned_blob(blob, 2, RS_SENSOR_LD06, 0);
    put(6, 0, (uint16_t)m, blob, m, 0);
    blob[30] ^= 1;
    commit(7, blob, (uint16_t)m, 0);
    assert_nack(RS_LINK_COMMIT, RS_LINK_NACK_TRANSFER_CRC);

    /* a transfer left idle past the timeout is dropped */
    blob[30] ^= 1;
    put(8, 0, (uint16_t)m, blob, 20, 1000);
    put(9, 20, (uint16_t)m, blob + 20, m - 20, 1000 + RS_LINK_STAGING_TIMEOUT_US + 1);
    assert_nack(RS_LINK_PUT, RS_LINK_NACK_OFFSET);
    assert_int_equal(g_srv.stats.transfers_timed_out, 1);

    const uint8_t unknown[2] = {0x42, 1};
    request(unknown, 2, 0);
    assert_nack(0x42, RS_LINK_NACK_BAD_REQUEST);
    const uint8_t status[2] = {RS_LINK_STATUS, 1};
    request(status, 2, 0);
    assert_nack(RS_LINK_STATUS, RS_LINK_NACK_UNSUPPORTED);
    assert_int_equal(request(unknown, 1, 0), 0); /* no token: no answer */
}

static void test_get_returns_the_running_blob_in_chunks(void **state)
{
    (void)state;
    setup_device();
    uint8_t blob[RS_PROFILE_MAX_BYTES];
    size_t n = tuned_blob(blob, 9, RS_SENSOR_LD06, 1);
    push(blob, n, 0);
    uint8_t got[RS_PROFILE_MAX_BYTES];
    size_t have = 0;
    while (have < n) {
        uint8_t req[6] = {RS_LINK_GET, 3, (uint8_t)have, (uint8_t)(have >> 8), 200, 0};
        rs_status_t r = request(req, sizeof req, 0);
        assert_int_equal(g_rsp[0], RS_LINK_GET | RS_LINK_RESPONSE);
        assert_int_equal(le16(g_rsp + 4), n);
        size_t k = (size_t)r - 6u;
        assert_true(k <= RS_LINK_MAX_CHUNK && k > 0);
        memcpy(got + have, g_rsp + 6, k);
        have += k;
    }
    assert_memory_equal(got, blob, n);
}

/* ---- ISO-TP ---- */

typedef struct bus {
    uint32_t id[512];
    uint8_t data[512][8];
    uint32_t count;
    int32_t fail_at; /* emit fails on this frame index, -1 never */
} bus_t;

static rs_status_t bus_emit(void *ctx, uint32_t id, const uint8_t *data, uint8_t len)
{
    bus_t *b = (bus_t *)ctx;
    assert_int_equal(len, 8);
    if ((int32_t)b->count == b->fail_at || b->count >= 512u) {
        return RS_ERR_IO;
    }
    b->id[b->count] = id;
    memcpy(b->data[b->count], data, 8);
    b->count++;
    return RS_OK;
}

/* Moves frames a->b until both are quiet; returns the PDU b completed (0 if none). */
static rs_status_t pump(rs_isotp_t *a, bus_t *ab, rs_isotp_t *b, bus_t *ba, uint8_t *pdu, uint64_t *now)
{
    rs_status_t got = 0;
    uint32_t ia = 0;
    uint32_t ib = 0;
    for (int round = 0; round < 2000; ++round) {
        *now += 100;
        rs_isotp_poll(a, *now);
        rs_isotp_poll(b, *now);
        int moved = 0;
        while (ia < ab->count) {
            rs_status_t r = rs_isotp_on_frame(b, ab->id[ia], ab->data[ia], 8, *now, pdu, RS_ISOTP_MAX_PDU);
            ia++;
            moved = 1;
            if (r > 0) {
                got = r;
            }
        }
        uint8_t sink[RS_ISOTP_MAX_PDU];
        while (ib < ba->count) {
            assert_int_equal(rs_isotp_on_frame(a, ba->id[ib], ba->data[ib], 8, *now, sink, sizeof sink), 0);
            ib++;
            moved = 1;
        }
        if (!moved && a->tx_state == RS_ISOTP_TX_IDLE) {
            break;
        }
    }
    return got;
}

static void test_isotp_round_trips_every_length_with_flow_control(void **state)
{
    (void)state;
    static bus_t ab;
    static bus_t ba;
    rs_isotp_t a;
    rs_isotp_t b;
    rs_isotp_config_t ca = {0x7E0, 0x7E8, 0, 0, 0, bus_emit, &ab};
    rs_isotp_config_t cb = {0x7E8, 0x7E0, 4, 0xF3, 0, bus_emit, &ba}; /* BS 4, STmin 300 us */
    uint8_t msg[RS_ISOTP_MAX_PDU];
    for (uint32_t i = 0; i < sizeof msg; ++i) {
        msg[i] = (uint8_t)(i * 7u + 3u);
    }
    uint64_t now = 0;
    for (size_t len = 1; len <= RS_ISOTP_MAX_PDU; ++len) {
        memset(&ab, 0, sizeof ab);
        memset(&ba, 0, sizeof ba);
        ab.fail_at = ba.fail_at = -1;
        assert_int_equal(rs_isotp_init(&a, &ca), RS_OK);
        assert_int_equal(rs_isotp_init(&b, &cb), RS_OK);
        assert_int_equal(rs_isotp_send(&a, msg, len, now), RS_OK);
        uint8_t pdu[RS_ISOTP_MAX_PDU];
        assert_int_equal(pump(&a, &ab, &b, &ba, pdu, &now), (rs_status_t)len);
        assert_memory_equal(pdu, msg, len);
        /* frames: 1 SF, or 1 FF + ceil((len-6)/7) CF; b sends 1 + floor((CFs-1)/4) FCs */
        uint32_t cfs = len <= 7 ? 0u : (uint32_t)((len - 6u + 6u) / 7u);
        assert_int_equal(ab.count, 1u + cfs);
        assert_int_equal(ba.count, len <= 7 ? 0u : 1u + (cfs - 1u) / 4u);
        assert_int_equal(b.stats.sequence_errors, 0);
    }
}

static void test_isotp_drops_out_of_order_frames_and_times_out(void **state)
{
    (void)state;
    static bus_t ab;
    static bus_t ba;
    memset(&ab, 0, sizeof ab);
    memset(&ba, 0, sizeof ba);
    ab.fail_at = ba.fail_at = -1;
    rs_isotp_t a;
    rs_isotp_t b;
    rs_isotp_config_t ca = {0x7E0, 0x7E8, 0, 0, 0, bus_emit, &ab};
    rs_isotp_config_t cb = {0x7E8, 0x7E0, 0, 0, 0, bus_emit, &ba};
    assert_int_equal(rs_isotp_init(&a, &ca), RS_OK);
    assert_int_equal(rs_isotp_init(&b, &cb), RS_OK);
    uint8_t msg[40];
    memset(msg, 0xA5, sizeof msg);
    uint8_t pdu[RS_ISOTP_MAX_PDU];
    assert_int_equal(rs_isotp_send(&a, msg, sizeof msg, 0), RS_OK);
    assert_int_equal(rs_isotp_send(&a, msg, sizeof msg, 0), RS_ERR_STATE);
    assert_int_equal(rs_isotp_on_frame(&b, ab.id[0], ab.data[0], 8, 0, pdu, sizeof pdu), 0); /* FF */
    assert_int_equal(rs_isotp_on_frame(&a, ba.id[0], ba.data[0], 8, 0, pdu, sizeof pdu), 0); /* FC */
    assert_int_equal(rs_isotp_poll(&a, 10), RS_OK);
    assert_int_equal(ab.count, 1u + 5u);
    /* CF 2 is lost: CF 3 breaks the sequence and the PDU is dropped */
    assert_int_equal(rs_isotp_on_frame(&b, ab.id[1], ab.data[1], 8, 10, pdu, sizeof pdu), 0);
    assert_int_equal(rs_isotp_on_frame(&b, ab.id[3], ab.data[3], 8, 10, pdu, sizeof pdu), 0);
    assert_int_equal(b.stats.sequence_errors, 1);
    assert_int_equal(rs_isotp_on_frame(&b, ab.id[4], ab.data[4], 8, 10, pdu, sizeof pdu), 0);
    assert_int_equal(b.stats.frames_bad, 1);
    /* a frame for another id is ignored */
    assert_int_equal(rs_isotp_on_frame(&b, 0x123, ab.data[0], 8, 10, pdu, sizeof pdu), 0);
    assert_int_equal(b.stats.frames_other_id, 1);
    /* the sender waits for a flow control that never comes */
    memset(&ab, 0, sizeof ab);
    ab.fail_at = -1;
    assert_int_equal(rs_isotp_send(&a, msg, sizeof msg, 100), RS_OK);
    assert_int_equal(rs_isotp_poll(&a, 100 + 999999), RS_OK);
    assert_int_equal(rs_isotp_poll(&a, 100 + 1000001), RS_ERR_TIMEOUT);
    assert_int_equal(a.tx_state, RS_ISOTP_TX_IDLE);
    /* ... unless a newer answer replaces it: abort, and the new First Frame goes out at once */
    memset(&ab, 0, sizeof ab);
    ab.fail_at = -1;
    assert_int_equal(rs_isotp_send(&a, msg, sizeof msg, 150), RS_OK);
    assert_int_equal(rs_isotp_send(&a, msg, sizeof msg, 160), RS_ERR_STATE);
    rs_isotp_abort_tx(&a);
    rs_isotp_abort_tx(&a); /* idle: nothing to count */
    assert_int_equal(a.stats.tx_aborted, 1);
    assert_int_equal(rs_isotp_send(&a, msg, sizeof msg, 160), RS_OK);
    assert_int_equal(ab.count, 2u);
    assert_memory_equal(ab.data[1], ab.data[0], 8); /* the same FF again */
    rs_isotp_abort_tx(&a);
    /* the receiver too */
    assert_int_equal(rs_isotp_on_frame(&b, ab.id[0], ab.data[0], 8, 200, pdu, sizeof pdu), 0);
    assert_int_equal(b.rx_active, 1);
    assert_int_equal(rs_isotp_poll(&b, 200 + 1000001), RS_ERR_TIMEOUT);
    assert_int_equal(b.rx_active, 0);
    /* a PDU longer than the buffer is refused with FC overflow */
    uint8_t ff[8] = {0x1F, 0xFF, 1, 2, 3, 4, 5, 6};
    uint32_t before = ba.count;
    assert_int_equal(rs_isotp_on_frame(&b, 0x7E0, ff, 8, 300, pdu, sizeof pdu), 0);
    assert_int_equal(b.stats.overflows, 1);
    assert_int_equal(ba.data[before][0], 0x32);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cobs_round_trips_edge_cases),
        cmocka_unit_test(test_deframer_resyncs_after_garbage_and_drops_corrupt_frames),
        cmocka_unit_test(test_info_reports_sensor_sequence_and_limits),
        cmocka_unit_test(test_put_commit_applies_and_retried_commit_is_idempotent),
        cmocka_unit_test(test_bad_profiles_get_their_specific_nack_and_change_nothing),
        cmocka_unit_test(test_transfer_errors_are_nacked),
        cmocka_unit_test(test_get_returns_the_running_blob_in_chunks),
        cmocka_unit_test(test_isotp_round_trips_every_length_with_flow_control),
        cmocka_unit_test(test_isotp_drops_out_of_order_frames_and_times_out),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

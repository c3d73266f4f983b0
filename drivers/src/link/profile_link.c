/* The profile link's device side: one request message in, one response message out. */
#include <string.h>

#include "rangeslam/rs_crc32.h"
#include "rsdrv/rs_drv.h"
#include "rsdrv/rs_profile_link.h"
#include "rsdrv/rs_signature.h"

rs_status_t rs_link_server_init(rs_link_server_t *srv, const rs_link_device_ops_t *ops, uint32_t sensor_id,
                                uint32_t caps)
{
    RS_VERIFY(srv != NULL && ops != NULL && ops->commit != NULL && ops->running != NULL, RS_ERR_INVALID_ARG);
    memset(srv, 0, sizeof *srv);
    srv->ops = *ops;
    srv->sensor_id = sensor_id;
    srv->caps = caps | RS_LINK_CAP_GET | (ops->status != NULL ? RS_LINK_CAP_STATUS : 0u) |
                (ops->provision != NULL ? RS_LINK_CAP_SIGNED : 0u);
    return RS_OK;
}

rs_status_t rs_link_server_set_key(rs_link_server_t *srv, const uint8_t key[RS_SIG_KEY_BYTES])
{
    RS_VERIFY(srv != NULL && key != NULL, RS_ERR_INVALID_ARG);
    RS_VERIFY(srv->ops.provision != NULL, RS_ERR_UNSUPPORTED);
    memcpy(srv->key, key, RS_SIG_KEY_BYTES);
    srv->has_key = 1;
    srv->caps |= RS_LINK_CAP_KEY_SET;
    return RS_OK;
}

uint8_t rs_link_nack_code(rs_status_t status)
{
    switch (status) {
    case RS_ERR_CRC: return RS_LINK_NACK_PROFILE_CRC;
    case RS_ERR_TRUNCATED: return RS_LINK_NACK_TRUNCATED;
    case RS_ERR_VERSION: return RS_LINK_NACK_VERSION;
    case RS_ERR_PARSE: return RS_LINK_NACK_PARSE;
    case RS_ERR_WRONG_SENSOR: return RS_LINK_NACK_WRONG_SENSOR;
    case RS_ERR_BAD_CONFIG: return RS_LINK_NACK_BAD_VALUE;
    case RS_ERR_STATE: return RS_LINK_NACK_STALE;
    case RS_ERR_NO_MEMORY: return RS_LINK_NACK_NO_MEMORY;
    case RS_ERR_IO: return RS_LINK_NACK_STORAGE;
    case RS_ERR_CAPACITY: return RS_LINK_NACK_TOO_LARGE;
    case RS_ERR_UNSUPPORTED: return RS_LINK_NACK_UNSUPPORTED;
    default: return RS_LINK_NACK_BAD_REQUEST;
    }
}

static rs_status_t nack(rs_link_server_t *srv, const uint8_t *req, uint8_t code, uint16_t detail, uint8_t *rsp)
{
    srv->stats.nacks++;
    rsp[0] = RS_LINK_NACK;
    rsp[1] = req[1];
    rsp[2] = req[0];
    rsp[3] = code;
    rs_put_le16(rsp + 4, detail);
    return 6;
}

static rs_status_t reply_header(const uint8_t *req, uint8_t *rsp)
{
    rsp[0] = (uint8_t)(req[0] | RS_LINK_RESPONSE);
    rsp[1] = req[1];
    return 2;
}

/* The running blob and its checked header; length 0 when the device has none. */
static uint32_t running_blob(rs_link_server_t *srv, const uint8_t **blob, uint32_t *source, rs_profile_header_t *h)
{
    *source = RS_LINK_SOURCE_NONE;
    *blob = NULL;
    memset(h, 0, sizeof *h);
    rs_status_t n = srv->ops.running(srv->ops.context, blob, source);
    if (n <= 0 || *blob == NULL || rs_profile_check(*blob, (size_t)n, h) < 0) {
        *source = RS_LINK_SOURCE_NONE;
        return 0;
    }
    return h->total_bytes;
}

static rs_status_t on_info(rs_link_server_t *srv, const uint8_t *req, uint8_t *rsp)
{
    const uint8_t *blob;
    uint32_t source;
    rs_profile_header_t h;
    (void)running_blob(srv, &blob, &source, &h);
    rs_status_t n = reply_header(req, rsp);
    rsp[n++] = RS_LINK_PROTOCOL_VERSION;
    rsp[n++] = RS_PROFILE_VERSION_MAJOR;
    rsp[n++] = RS_PROFILE_VERSION_MINOR;
    rsp[n++] = (uint8_t)source;
    rs_put_le32(rsp + n, srv->sensor_id);
    rs_put_le32(rsp + n + 4, h.seq);
    rs_put_le32(rsp + n + 8, h.crc32);
    rs_put_le16(rsp + n + 12, RS_PROFILE_MAX_BYTES);
    rs_put_le16(rsp + n + 14, RS_LINK_MAX_CHUNK);
    rs_put_le32(rsp + n + 16, srv->caps);
    return n + 20;
}

static rs_status_t on_put(rs_link_server_t *srv, const uint8_t *req, size_t len, uint64_t now_us, uint8_t *rsp)
{
    if (len < 7u || len - 6u > RS_LINK_MAX_CHUNK) {
        return nack(srv, req, RS_LINK_NACK_BAD_REQUEST, 0, rsp);
    }
    uint32_t offset = rs_le16(req + 2);
    uint32_t total = rs_le16(req + 4);
    uint32_t n = (uint32_t)len - 6u;
    if (total > RS_LINK_MAX_TRANSFER) {
        return nack(srv, req, RS_LINK_NACK_TOO_LARGE, RS_LINK_MAX_TRANSFER, rsp);
    }
    if (offset + n > total) {
        return nack(srv, req, RS_LINK_NACK_BAD_REQUEST, 0, rsp);
    }
    if (offset == 0u) {
        srv->staged = 0;
        srv->total = total;
    } else if (total != srv->total || offset > srv->staged) {
        return nack(srv, req, RS_LINK_NACK_OFFSET, (uint16_t)(total == srv->total ? srv->staged : 0u), rsp);
    }
    memcpy(srv->staging + offset, req + 6, n);
    if (offset + n > srv->staged) {
        srv->staged = offset + n;
    }
    srv->last_put_us = now_us;
    rs_status_t k = reply_header(req, rsp);
    rs_put_le16(rsp + k, (uint16_t)srv->staged);
    rs_put_le16(rsp + k + 2, (uint16_t)srv->total);
    return k + 4;
}

static rs_status_t commit_reply(const uint8_t *req, uint32_t seq, uint8_t stored, uint8_t *rsp)
{
    rs_status_t k = reply_header(req, rsp);
    rs_put_le32(rsp + k, seq);
    rsp[k + 4] = stored;
    return k + 5;
}

static rs_status_t on_commit(rs_link_server_t *srv, const uint8_t *req, size_t len, uint8_t *rsp)
{
    if (len != 8u) {
        return nack(srv, req, RS_LINK_NACK_BAD_REQUEST, 0, rsp);
    }
    uint32_t total = rs_le16(req + 2);
    uint32_t crc = rs_le32(req + 4);
    if (srv->total == 0u || total != srv->total || srv->staged < total) {
        return nack(srv, req, RS_LINK_NACK_INCOMPLETE, (uint16_t)srv->staged, rsp);
    }
    if (rs_crc32(0, srv->staging, total) != crc) {
        return nack(srv, req, RS_LINK_NACK_TRANSFER_CRC, 0, rsp);
    }
    /* The profile's own length; what follows it may only be one signature block. */
    rs_profile_header_t ph;
    rs_status_t st = rs_profile_check(srv->staging, total, &ph);
    if (st < 0) {
        return nack(srv, req, rs_link_nack_code(st), st == RS_ERR_VERSION ? ph.version_major : 0u, rsp);
    }
    uint32_t plen = ph.total_bytes;
    if (plen > RS_PROFILE_MAX_BYTES) { /* the transfer's room beyond it is for a signature block */
        return nack(srv, req, RS_LINK_NACK_TOO_LARGE, RS_PROFILE_MAX_BYTES, rsp);
    }
    rs_sig_block_t sig;
    int32_t signed_profile = 0;
    if (plen != total) { /* trailing bytes would be stored but not covered by the CRC */
        if (rs_sig_block_parse(srv->staging + plen, total - plen, &sig) != RS_OK) {
            return nack(srv, req, RS_LINK_NACK_PARSE, 0, rsp);
        }
        signed_profile = 1;
    }
    /* With a key, nothing from the transfer is parsed further before its signature holds. Without
     * one, a signature block is accepted unchecked (the profile is the same profile). */
    if (srv->has_key) {
        uint8_t code = 0;
        if (!signed_profile) {
            code = RS_LINK_NACK_UNSIGNED;
        } else if (memcmp(sig.key_id, srv->key, RS_SIG_KEY_ID_BYTES) != 0) {
            code = RS_LINK_NACK_WRONG_KEY;
        } else if (rs_sig_ed25519_verify(sig.signature, srv->key, srv->staging, plen) != RS_OK) {
            code = RS_LINK_NACK_BAD_SIGNATURE;
        }
        if (code != 0u) {
            srv->stats.signature_refusals++;
            return nack(srv, req, code, 0, rsp);
        }
    }
    rs_config_t cfg;
    if (srv->ops.base != NULL) {
        cfg = *srv->ops.base;
    } else {
        rs_config_default(&cfg);
    }
    rs_profile_info_t info;
    st = rs_profile_apply(srv->staging, plen, srv->sensor_id, &cfg, &info);
    if (st < 0) {
        uint16_t detail = st == RS_ERR_VERSION ? info.header.version_major : info.bad_key_id;
        return nack(srv, req, rs_link_nack_code(st), detail, rsp);
    }
    const uint8_t *blob;
    uint32_t source;
    rs_profile_header_t run;
    uint32_t run_len = running_blob(srv, &blob, &source, &run);
    if (run_len != 0u && source == RS_LINK_SOURCE_STORED) {
        if (run_len == plen && memcmp(blob, srv->staging, plen) == 0) {
            srv->stats.commit_repeats++;
            return commit_reply(req, info.header.seq, 0, rsp);
        }
        if (!rs_profile_seq_newer(info.header.seq, run.seq)) {
            return nack(srv, req, RS_LINK_NACK_STALE, (uint16_t)run.seq, rsp);
        }
    }
    uint16_t detail = 0;
    st = srv->ops.commit(srv->ops.context, srv->staging, plen, &cfg, &detail);
    if (st < 0) {
        return nack(srv, req, rs_link_nack_code(st), detail, rsp);
    }
    srv->stats.commits++;
    return commit_reply(req, info.header.seq, 1, rsp);
}

static rs_status_t on_get(rs_link_server_t *srv, const uint8_t *req, size_t len, uint8_t *rsp)
{
    if (len != 6u) {
        return nack(srv, req, RS_LINK_NACK_BAD_REQUEST, 0, rsp);
    }
    const uint8_t *blob;
    uint32_t source;
    rs_profile_header_t h;
    uint32_t total = running_blob(srv, &blob, &source, &h);
    if (total == 0u) {
        return nack(srv, req, RS_LINK_NACK_UNSUPPORTED, 0, rsp);
    }
    uint32_t offset = rs_le16(req + 2);
    uint32_t want = rs_le16(req + 4);
    if (offset > total) {
        return nack(srv, req, RS_LINK_NACK_BAD_REQUEST, (uint16_t)total, rsp);
    }
    uint32_t n = total - offset;
    n = n < want ? n : want;
    n = n < RS_LINK_MAX_CHUNK ? n : RS_LINK_MAX_CHUNK;
    rs_status_t k = reply_header(req, rsp);
    rs_put_le16(rsp + k, (uint16_t)offset);
    rs_put_le16(rsp + k + 2, (uint16_t)total);
    memcpy(rsp + k + 4, blob + offset, n);
    return k + 4 + (rs_status_t)n;
}

static rs_status_t on_status(rs_link_server_t *srv, const uint8_t *req, uint8_t *rsp, size_t cap)
{
    if (srv->ops.status == NULL) {
        return nack(srv, req, RS_LINK_NACK_UNSUPPORTED, 0, rsp);
    }
    rs_status_t k = reply_header(req, rsp);
    rs_status_t n = srv->ops.status(srv->ops.context, rsp + k, cap - (size_t)k);
    if (n < 0) {
        return nack(srv, req, rs_link_nack_code(n), 0, rsp);
    }
    return k + n;
}

/* KEY: an empty body asks; {u8 algorithm, u8[32] key} provisions once. KEY_R: {u8 algorithm (0
 * none), u8 stored (1 written by this request), u8[32] key (zeros when none)}. */
static rs_status_t on_key(rs_link_server_t *srv, const uint8_t *req, size_t len, uint8_t *rsp)
{
    if (srv->ops.provision == NULL) {
        return nack(srv, req, RS_LINK_NACK_UNSUPPORTED, 0, rsp);
    }
    uint8_t stored = 0;
    if (len == 3u + RS_SIG_KEY_BYTES) {
        if (req[2] != RS_SIG_ALG_ED25519) {
            return nack(srv, req, RS_LINK_NACK_UNSUPPORTED, req[2], rsp);
        }
        const uint8_t *key = req + 3;
        if (srv->has_key) {
            if (memcmp(srv->key, key, RS_SIG_KEY_BYTES) != 0) {
                return nack(srv, req, RS_LINK_NACK_KEY_SET, 0, rsp);
            }
        } else {
            rs_status_t st = srv->ops.provision(srv->ops.context, key);
            if (st < 0) {
                return nack(srv, req, st == RS_ERR_STATE ? RS_LINK_NACK_KEY_SET : rs_link_nack_code(st), 0, rsp);
            }
            stored = st == 1 ? 1u : 0u;
            (void)rs_link_server_set_key(srv, key);
        }
    } else if (len != 2u) {
        return nack(srv, req, RS_LINK_NACK_BAD_REQUEST, 0, rsp);
    }
    rs_status_t k = reply_header(req, rsp);
    rsp[k] = srv->has_key ? RS_SIG_ALG_ED25519 : 0u;
    rsp[k + 1] = stored;
    if (srv->has_key) {
        memcpy(rsp + k + 2, srv->key, RS_SIG_KEY_BYTES);
    } else {
        memset(rsp + k + 2, 0, RS_SIG_KEY_BYTES);
    }
    return k + 2 + (rs_status_t)RS_SIG_KEY_BYTES;
}

rs_status_t rs_link_server_handle(rs_link_server_t *srv, const uint8_t *req, size_t len, uint64_t now_us,
                                  uint8_t *rsp, size_t cap)
{
    RS_VERIFY(srv != NULL && req != NULL && rsp != NULL && cap >= RS_LINK_MAX_MESSAGE, RS_ERR_INVALID_ARG);
    if (len < 2u) {
        return 0;
    }
    srv->stats.requests++;
    if (srv->total != 0u && now_us - srv->last_put_us > RS_LINK_STAGING_TIMEOUT_US) {
        srv->total = 0;
        srv->staged = 0;
        srv->stats.transfers_timed_out++;
    }
    switch (req[0]) {
    case RS_LINK_INFO: return len == 2u ? on_info(srv, req, rsp) : nack(srv, req, RS_LINK_NACK_BAD_REQUEST, 0, rsp);
    case RS_LINK_PUT: return on_put(srv, req, len, now_us, rsp);
    case RS_LINK_COMMIT: return on_commit(srv, req, len, rsp);
    case RS_LINK_GET: return on_get(srv, req, len, rsp);
    case RS_LINK_STATUS: return on_status(srv, req, rsp, cap);
    case RS_LINK_KEY: return on_key(srv, req, len, rsp);
    default: return nack(srv, req, RS_LINK_NACK_BAD_REQUEST, 0, rsp);
    }
}

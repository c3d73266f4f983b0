/*
 * The profile link, device side: requests in, responses out, one message at a time.
 *
 * A message is `u8 type, u8 token, body` (little-endian); the transport carries it in a frame
 * (rs_link_frame.h, UART and USB bulk) or one ISO-TP PDU (rs_isotp.h, CAN). Every response
 * echoes the request's token. Requests are idempotent, so the host recovers lost or corrupted
 * messages by resending the same request after a timeout:
 *   INFO    -> INFO_R   sensor id, running profile sequence and CRC, limits, capabilities
 *   PUT     -> PUT_R    one chunk {u16 offset, u16 total, data} staged in RAM; resending a chunk
 *                       rewrites the same bytes; offset 0 starts a new transfer
 *   COMMIT  -> COMMIT_R {u16 total, u32 crc32 of the staged bytes}: checks the transfer, the
 *                       profile (rs_profile_apply onto the device's base config, with its sensor id),
 *                       that its sequence is newer than the running one, then the device's
 *                       commit hook (capacity check, A/B store write, apply at the next scan).
 *                       Committing the profile that is already running answers COMMIT_R again
 *                       without writing (a retried COMMIT whose COMMIT_R was lost).
 *   GET     -> GET_R    a chunk of the running profile blob
 *   STATUS  -> STATUS_R device-defined body (pose, map figures), via the status hook
 *   KEY     -> KEY_R    the profile-signing public key: query (empty body) or provision once
 *                       ({u8 algorithm, u8[32] key}); once a key is set, COMMIT accepts only
 *                       profiles followed by a valid signature block under it (rs_signature.h)
 *   any     -> NACK     {u8 request type, u8 code (RS_LINK_NACK_*), u16 detail}
 * Full specification: docs/protocols/profile-link.md. Pure C, no OS headers, no heap; time is
 * passed in by the caller (now_us) for the staging timeout.
 */
#ifndef RSDRV_RS_PROFILE_LINK_H
#define RSDRV_RS_PROFILE_LINK_H

#include "rangeslam/rs_profile.h"
#include "rangeslam/rs_types.h"
#include "rsdrv/rs_link_frame.h"
#include "rsdrv/rs_signature.h"

#ifdef __cplusplus
extern "C" {
#endif

#define RS_LINK_PROTOCOL_VERSION 1u
#define RS_LINK_MAX_CHUNK 128u                /* PUT / GET data bytes per message */
#define RS_LINK_STAGING_TIMEOUT_US 10000000u  /* a transfer idle this long is dropped */
/* A transfer: the largest profile, plus a signature block when it is signed. */
#define RS_LINK_MAX_TRANSFER (RS_PROFILE_MAX_BYTES + RS_SIG_BLOCK_BYTES)

enum rs_link_type {
    RS_LINK_INFO = 0x01,
    RS_LINK_PUT = 0x02,
    RS_LINK_COMMIT = 0x03,
    RS_LINK_GET = 0x04,
    RS_LINK_STATUS = 0x05,
    RS_LINK_KEY = 0x06,
    RS_LINK_RESPONSE = 0x80, /* response type = request type | RS_LINK_RESPONSE */
    RS_LINK_NACK = 0xEE
};

/* NACK codes: stable on the wire (host tools print a message per code). */
enum rs_link_nack {
    RS_LINK_NACK_BAD_REQUEST = 1,  /* unknown type or a body of the wrong length */
    RS_LINK_NACK_OFFSET = 2,       /* PUT past the staged bytes; detail = bytes staged */
    RS_LINK_NACK_TOO_LARGE = 3,    /* total above RS_PROFILE_MAX_BYTES; detail = limit */
    RS_LINK_NACK_INCOMPLETE = 4,   /* COMMIT before every byte arrived; detail = bytes staged */
    RS_LINK_NACK_TRANSFER_CRC = 5, /* COMMIT's CRC differs from the staged bytes */
    RS_LINK_NACK_PROFILE_CRC = 6,  /* the profile's own CRC-32 is wrong */
    RS_LINK_NACK_TRUNCATED = 7,    /* shorter than its declared lengths */
    RS_LINK_NACK_VERSION = 8,      /* unknown major format version; detail = that major */
    RS_LINK_NACK_PARSE = 9,        /* malformed profile; detail = offending tag or 0 */
    RS_LINK_NACK_WRONG_SENSOR = 10,/* made for another sensor */
    RS_LINK_NACK_BAD_VALUE = 11,   /* a value out of bounds or a cross-field rule; detail = key id */
    RS_LINK_NACK_STALE = 12,       /* sequence not newer than the running one */
    RS_LINK_NACK_NO_MEMORY = 13,   /* capacities need more arena than the device has */
    RS_LINK_NACK_STORAGE = 14,     /* flash write failed; the running profile stays */
    RS_LINK_NACK_UNSUPPORTED = 15, /* request not available on this device */
    RS_LINK_NACK_UNSIGNED = 16,    /* the device has a key and the profile carries no signature */
    RS_LINK_NACK_WRONG_KEY = 17,   /* signed by another key (its key id is not the device's) */
    RS_LINK_NACK_BAD_SIGNATURE = 18, /* names the device's key but does not verify (tampered) */
    RS_LINK_NACK_KEY_SET = 19      /* KEY: another key is already provisioned (set once) */
};

/* INFO_R capability bits. */
#define RS_LINK_CAP_AB_STORE 0x0001u /* profiles survive power loss (A/B slots) */
#define RS_LINK_CAP_GET 0x0002u
#define RS_LINK_CAP_STATUS 0x0004u
#define RS_LINK_CAP_LIVE_APPLY 0x0008u /* applied at a scan boundary without a restart */
#define RS_LINK_CAP_SIGNED 0x0010u     /* KEY is available: signatures are checked once a key is set */
#define RS_LINK_CAP_KEY_SET 0x0020u    /* a key is provisioned: only signed profiles are accepted */

/* INFO_R profile source. */
enum rs_link_source { RS_LINK_SOURCE_NONE = 0, RS_LINK_SOURCE_DEFAULT = 1, RS_LINK_SOURCE_STORED = 2 };

/* What the device provides. Hooks run inside rs_link_server_handle, on its caller's thread. */
typedef struct rs_link_device_ops {
    void *context;
    /* The config profiles apply onto: the board's default (capacities are the board's business,
     * tuned parameters the profile's). LENT for the server's lifetime; NULL = rs_config_default(). */
    const rs_config_t *base;
    /* Called with a profile that passed every check of the server (CRC, sensor, bounds, newer
     * sequence); *cfg is what it describes (applied onto base). The hook checks what only the
     * device knows (arena size), stores blob and schedules the switch (a later commit replaces
     * a switch still pending). Returns RS_OK or an error mapped by rs_link_nack_code:
     * RS_ERR_NO_MEMORY, RS_ERR_IO (storage), RS_ERR_STATE (stale), RS_ERR_BAD_CONFIG (detail
     * from *detail). BORROWS blob and cfg for the call. */
    rs_status_t (*commit)(void *context, const uint8_t *blob, size_t len, const rs_config_t *cfg,
                          uint16_t *detail);
    /* LENDS the running profile blob until the next hook call; returns its length (0: no blob)
     * and FILLS *source (rs_link_source). */
    rs_status_t (*running)(void *context, const uint8_t **blob, uint32_t *source);
    /* Optional (NULL: STATUS is NACKed UNSUPPORTED). FILLS out (cap bytes); returns length. */
    rs_status_t (*status)(void *context, uint8_t *out, size_t cap);
    /* Optional (NULL: KEY is NACKed UNSUPPORTED and signatures are never required). Stores the
     * public key once, power-loss safe (rs_key_store_provision): returns 1 written, 0 already
     * this key, RS_ERR_STATE another key is stored, RS_ERR_IO. BORROWS key for the call. */
    rs_status_t (*provision)(void *context, const uint8_t key[RS_SIG_KEY_BYTES]);
} rs_link_device_ops_t;

typedef struct rs_link_server_stats {
    uint64_t requests;
    uint64_t nacks;
    uint64_t commits;        /* profiles handed to the commit hook and accepted */
    uint64_t commit_repeats; /* COMMITs of the already running profile (answered, nothing written) */
    uint64_t transfers_timed_out;
    uint64_t signature_refusals; /* COMMITs refused UNSIGNED, WRONG_KEY or BAD_SIGNATURE */
} rs_link_server_stats_t;

typedef struct rs_link_server {
    rs_link_device_ops_t ops;
    uint32_t sensor_id;
    uint32_t caps;
    uint8_t key[RS_SIG_KEY_BYTES]; /* the provisioned public key, when has_key */
    int32_t has_key;
    uint8_t staging[RS_LINK_MAX_TRANSFER];
    uint32_t staged; /* contiguous bytes received from offset 0 */
    uint32_t total;  /* declared by the transfer's PUTs; 0 when no transfer */
    uint64_t last_put_us;
    rs_link_server_stats_t stats;
} rs_link_server_t;

/* BORROWS ops (copied). ops->commit and ops->running are required. Returns RS_ERR_INVALID_ARG
 * otherwise. O(1). */
rs_status_t rs_link_server_init(rs_link_server_t *srv, const rs_link_device_ops_t *ops, uint32_t sensor_id,
                                uint32_t caps);

/* Makes the server require profiles signed under key (Ed25519 public key), as loaded from the
 * device's key store at boot. BORROWS key (copied). RS_ERR_INVALID_ARG for NULL, RS_ERR_UNSUPPORTED
 * when ops->provision is NULL (a device that cannot store a key cannot hold one). O(1). */
rs_status_t rs_link_server_set_key(rs_link_server_t *srv, const uint8_t key[RS_SIG_KEY_BYTES]);

/* Handles one request message and FILLS rsp (cap >= RS_LINK_MAX_MESSAGE) with the response.
 * Returns the response length (> 0), or 0 for a message too short to carry a token (dropped,
 * no response). A COMMIT costs one rs_profile_apply and the commit hook; all else O(chunk). */
rs_status_t rs_link_server_handle(rs_link_server_t *srv, const uint8_t *req, size_t len, uint64_t now_us,
                                  uint8_t *rsp, size_t cap);

/* The NACK code for an rs_status_t from rs_profile_apply or a commit hook. */
uint8_t rs_link_nack_code(rs_status_t status);

#ifdef __cplusplus
}
#endif

#endif /* RSDRV_RS_PROFILE_LINK_H */

/*
 * Signed profiles: the signature block that follows a profile on the link, and its Ed25519 check.
 *
 * A signed transfer is the profile blob (rs_profile.h) followed by one signature block, little-endian:
 *   off size field
 *     0    4 magic 0x47535352 ("RSSG")
 *     4    1 algorithm (1 = Ed25519, RFC 8032, the pure variant: no prehash, no context)
 *     5    3 reserved, 0
 *     8    8 key id: the first 8 bytes of the signer's 32-byte public key
 *    16   64 signature over the profile blob's bytes [0, total_bytes) (header, TLVs and CRC)
 * The key id only names the key, so a device can tell "another key" from "a bad signature";
 * what it trusts is the signature under its own provisioned key. Specification:
 * docs/protocols/profile-link.md. Pure C, no heap; the curve arithmetic is Monocypher's (fetched at
 * build time, mk/monocypher.mk).
 */
#ifndef RSDRV_RS_SIGNATURE_H
#define RSDRV_RS_SIGNATURE_H

#include "rangeslam/rs_types.h"

#ifdef __cplusplus
extern "C" {
#endif

#define RS_SIG_MAGIC 0x47535352u
#define RS_SIG_ALG_ED25519 1u
#define RS_SIG_BLOCK_BYTES 80u
#define RS_SIG_KEY_BYTES 32u
#define RS_SIG_KEY_ID_BYTES 8u
#define RS_SIG_BYTES 64u

/* What rs_sig_block_parse found; the pointers are LENT from the parsed buffer. */
typedef struct rs_sig_block {
    uint8_t algorithm;
    const uint8_t *key_id;    /* RS_SIG_KEY_ID_BYTES */
    const uint8_t *signature; /* RS_SIG_BYTES */
} rs_sig_block_t;

/* Parses a signature block. BORROWS buf (the FILLED pointers point into it). Returns RS_OK, or
 * RS_ERR_PARSE for a length other than RS_SIG_BLOCK_BYTES, a bad magic or nonzero reserved bytes,
 * RS_ERR_UNSUPPORTED for an unknown algorithm. O(1). */
rs_status_t rs_sig_block_parse(const uint8_t *buf, size_t len, rs_sig_block_t *out);

/* Ed25519 verification (RFC 8032 section 5.1.7, cofactorless, S < L required) of sig over
 * msg[0, len) under public_key. BORROWS every buffer for the call. Returns RS_OK when the
 * signature is valid, RS_ERR_CRC otherwise (including a public key that is not a curve point).
 * Not constant time (the inputs are public). Cost: one SHA-512 over 64 + len bytes and one double
 * scalar multiplication; stack under 2 KiB. */
rs_status_t rs_sig_ed25519_verify(const uint8_t sig[RS_SIG_BYTES], const uint8_t public_key[RS_SIG_KEY_BYTES],
                                  const uint8_t *msg, size_t len);

#ifdef __cplusplus
}
#endif

#endif /* RSDRV_RS_SIGNATURE_H */

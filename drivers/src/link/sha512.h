/* SHA-512 (FIPS 180-4), the hash inside Ed25519 (RFC 8032). Internal to the signature check:
 * Monocypher's core carries the curve arithmetic but only BLAKE2b, and its optional SHA-512 file
 * is not in the sdist the build fetches. Tested against the FIPS 180-4 example vectors and, through
 * rs_sig_ed25519_verify, against RFC 8032's Ed25519 vectors (tests/c/test_profile_signature.c). */
#ifndef RSDRV_SHA512_H
#define RSDRV_SHA512_H

#include <stddef.h>
#include <stdint.h>

typedef struct rs_sha512 {
    uint64_t h[8];
    uint64_t bytes; /* message bytes so far (messages here are far below 2^61 bytes) */
    uint8_t block[128];
    uint32_t fill;
} rs_sha512_t;

void rs_sha512_init(rs_sha512_t *s);
/* BORROWS data for the call. O(n). */
void rs_sha512_update(rs_sha512_t *s, const uint8_t *data, size_t n);
/* FILLS out[64]; s must be re-initialised before reuse. */
void rs_sha512_final(rs_sha512_t *s, uint8_t out[64]);

#endif /* RSDRV_SHA512_H */

/* Ed25519 verification of signed profiles: SHA-512 here, the curve arithmetic from Monocypher. */
#include <string.h>

#include "monocypher.h"
#include "rsdrv/rs_drv.h"
#include "rsdrv/rs_signature.h"
#include "sha512.h"

rs_status_t rs_sig_block_parse(const uint8_t *buf, size_t len, rs_sig_block_t *out)
{
    RS_VERIFY(buf != NULL && out != NULL, RS_ERR_INVALID_ARG);
    RS_VERIFY(len == RS_SIG_BLOCK_BYTES && rs_le32(buf) == RS_SIG_MAGIC, RS_ERR_PARSE);
    RS_VERIFY(buf[5] == 0u && buf[6] == 0u && buf[7] == 0u, RS_ERR_PARSE);
    RS_VERIFY(buf[4] == RS_SIG_ALG_ED25519, RS_ERR_UNSUPPORTED);
    out->algorithm = buf[4];
    out->key_id = buf + 8;
    out->signature = buf + 16;
    return RS_OK;
}

rs_status_t rs_sig_ed25519_verify(const uint8_t sig[RS_SIG_BYTES], const uint8_t public_key[RS_SIG_KEY_BYTES],
                                  const uint8_t *msg, size_t len)
{
    RS_VERIFY(sig != NULL && public_key != NULL && (msg != NULL || len == 0u), RS_ERR_INVALID_ARG);
    /* k = SHA-512(R || A || M) mod L, then [S]B = R + [k]A: what Monocypher's optional
     * crypto_ed25519_check does, with crypto_eddsa_check_equation checking S < L and the points. */
    rs_sha512_t h;
    uint8_t digest[64];
    uint8_t k[32];
    rs_sha512_init(&h);
    rs_sha512_update(&h, sig, 32);
    rs_sha512_update(&h, public_key, RS_SIG_KEY_BYTES);
    if (len > 0u) {
        rs_sha512_update(&h, msg, len);
    }
    rs_sha512_final(&h, digest);
    crypto_eddsa_reduce(k, digest);
    return crypto_eddsa_check_equation(sig, public_key, k) == 0 ? RS_OK : RS_ERR_CRC;
}

/* Signed profiles: SHA-512 and Ed25519 against their published vectors, the set-once key store
 * under power loss at every byte, and the link's refusals (unsigned, wrong key, tampered byte,
 * replayed older sequence) and acceptance of a correctly signed profile. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "monocypher.h"
#include "rangeslam/rs_crc32.h"
#include "rangeslam/rs_key_store.h"
#include "rangeslam/rs_profile.h"
#include "rsdrv/rs_device.h"
#include "rsdrv/rs_drv.h"
#include "rsdrv/rs_profile_link.h"
#include "rsdrv/rs_signature.h"
#include "rsrt/blockdev.h"
#include "sha512.h"

static void unhex(const char *hex, uint8_t *out, size_t n)
{
    for (size_t i = 0; i < n; ++i) {
        unsigned v = 0;
        assert_int_equal(sscanf(hex + 2 * i, "%2x", &v), 1);
        out[i] = (uint8_t)v;
    }
}

static void sha512_of(const uint8_t *m, size_t n, size_t piece, uint8_t out[64])
{
    rs_sha512_t s;
    rs_sha512_init(&s);
    for (size_t off = 0; off < n; off += piece) {
        rs_sha512_update(&s, m + off, n - off < piece ? n - off : piece);
    }
    rs_sha512_final(&s, out);
}

static void test_sha512_matches_the_fips_vectors_in_any_pieces(void **state)
{
    (void)state;
    static const char *two_block = "abcdefghbcdefghicdefghijdefghijkefghijklfghijklmghijklmnhijklmno"
                                   "ijklmnopjklmnopqklmnopqrlmnopqrsmnopqrstnopqrstu";
    uint8_t want[64];
    uint8_t got[64];
    unhex("ddaf35a193617abacc417349ae20413112e6fa4e89a97ea20a9eeee64b55d39a"
          "2192992a274fc1a836ba3c23a3feebbd454d4423643ce80e2a9ac94fa54ca49f", want, 64);
    sha512_of((const uint8_t *)"abc", 3, 3, got);
    assert_memory_equal(got, want, 64);
    unhex("cf83e1357eefb8bdf1542850d66d8007d620e4050b5715dc83f4a921d36ce9ce"
          "47d0d13c5d85f2b0ff8318d2877eec2f63b931bd47417a81a538327af927da3e", want, 64);
    sha512_of(NULL, 0, 1, got);
    assert_memory_equal(got, want, 64);
    unhex("8e959b75dae313da8cf4f72814fc143f8f7779c6eb9f7fa17299aeadb6889018"
          "501d289e4900f7e4331b99dec4b5433ac7d329eeb6dd26545e96e55b874be909", want, 64);
    for (size_t piece = 1; piece <= 112; piece += 37) { /* the padding spills into a second block */
        sha512_of((const uint8_t *)two_block, 112, piece, got);
        assert_memory_equal(got, want, 64);
    }
    uint8_t big[768];
    for (size_t i = 0; i < sizeof big; ++i) {
        big[i] = (uint8_t)i;
    }
    unhex("f1721f49518ee462a3d81def26d81037cd474b4254b85ad7c8f1509594d0177b"
          "bb996ee9625813852bacac108c2a72c83a8587050fec1dcda64730d6470953e6", want, 64);
    sha512_of(big, sizeof big, 100, got);
    assert_memory_equal(got, want, 64);
}

/* A test-only Ed25519 signer (RFC 8032 5.1.6) from Monocypher's primitives and the SHA-512 above:
 * the device only verifies, and the host signs with the cryptography package. */
typedef struct signer {
    uint8_t scalar[32];
    uint8_t prefix[32];
    uint8_t pub[32];
} signer_t;

static void signer_from_seed(signer_t *k, const uint8_t seed[32])
{
    uint8_t h[64];
    sha512_of(seed, 32, 32, h);
    crypto_eddsa_trim_scalar(k->scalar, h);
    memcpy(k->prefix, h + 32, 32);
    crypto_eddsa_scalarbase(k->pub, k->scalar);
}

static void sign(const signer_t *k, const uint8_t *m, size_t n, uint8_t sig[64])
{
    rs_sha512_t s;
    uint8_t h[64];
    uint8_t r[32];
    uint8_t kk[32];
    rs_sha512_init(&s);
    rs_sha512_update(&s, k->prefix, 32);
    rs_sha512_update(&s, m, n);
    rs_sha512_final(&s, h);
    crypto_eddsa_reduce(r, h);
    crypto_eddsa_scalarbase(sig, r);
    rs_sha512_init(&s);
    rs_sha512_update(&s, sig, 32);
    rs_sha512_update(&s, k->pub, 32);
    rs_sha512_update(&s, m, n);
    rs_sha512_final(&s, h);
    crypto_eddsa_reduce(kk, h);
    crypto_eddsa_mul_add(sig + 32, kk, k->scalar, r);
}

static const struct {
    const char *seed, *pub, *msg, *sig;
} k_rfc8032[] = {
    {"9d61b19deffd5a60ba844af492ec2cc44449c5697b326919703bac031cae7f60",
     "d75a980182b10ab7d54bfed3c964073a0ee172f3daa62325af021a68f707511a", "",
     "e5564300c360ac729086e2cc806e828a84877f1eb8e5d974d873e06522490155"
     "5fb8821590a33bacc61e39701cf9b46bd25bf5f0595bbe24655141438e7a100b"},
    {"4ccd089b28ff96da9db6c346ec114e0f5b8a319f35aba624da8cf6ed4fb8a6fb",
     "3d4017c3e843895a92b70aa74d1b7ebc9c982ccf2ec4968cc0cd55f12af4660c", "72",
     "92a009a9f0d4cab8720e820b5f642540a2b27b5416503f8fb3762223ebdb69da"
     "085ac1e43e15996e458f3613d0f11d8c387b2eaeb4302aeeb00d291612bb0c00"},
    {"c5aa8df43f9f837bedb7442f31dcb7b166d38535076f094b85ce3a2e0b4458f7",
     "fc51cd8e6218a1a38da47ed00230f0580816ed13ba3303ac5deb911548908025", "af82",
     "6291d657deec24024827e69c3abe01a30ce548a284743a445e3680d7db5ac3ac"
     "18ff9b538d16f290ae67f760984dc6594a7c15e9716ed28dc027beceea1ec40a"},
};

static void test_ed25519_verifies_rfc8032_vectors_and_refuses_any_flipped_bit(void **state)
{
    (void)state;
    for (size_t v = 0; v < sizeof k_rfc8032 / sizeof k_rfc8032[0]; ++v) {
        uint8_t seed[32], pub[32], sig[64], msg[2];
        size_t n = strlen(k_rfc8032[v].msg) / 2u;
        unhex(k_rfc8032[v].seed, seed, 32);
        unhex(k_rfc8032[v].pub, pub, 32);
        unhex(k_rfc8032[v].sig, sig, 64);
        unhex(k_rfc8032[v].msg, msg, n);
        assert_int_equal(rs_sig_ed25519_verify(sig, pub, msg, n), RS_OK);
        signer_t k;
        signer_from_seed(&k, seed);
        assert_memory_equal(k.pub, pub, 32);
        uint8_t mine[64];
        sign(&k, msg, n, mine);
        assert_memory_equal(mine, sig, 64);
        for (size_t bit = 0; bit < 512; bit += 7) {
            sig[bit / 8] ^= (uint8_t)(1u << (bit % 8));
            assert_int_equal(rs_sig_ed25519_verify(sig, pub, msg, n), RS_ERR_CRC);
            sig[bit / 8] ^= (uint8_t)(1u << (bit % 8));
        }
        if (n > 0) {
            msg[0] ^= 0x01;
            assert_int_equal(rs_sig_ed25519_verify(sig, pub, msg, n), RS_ERR_CRC);
        }
    }
    /* S = L (the group order) is refused even though S mod L would verify: no malleability. */
    uint8_t pub[32], sig[64];
    unhex(k_rfc8032[0].pub, pub, 32);
    unhex(k_rfc8032[0].sig, sig, 64);
    unhex("edd3f55c1a631258d69cf7a2def9de1400000000000000000000000000000010", sig + 32, 32);
    assert_int_equal(rs_sig_ed25519_verify(sig, pub, NULL, 0), RS_ERR_CRC);
}

/* ---- the key store ---- */

#define KBLOCK 256u
static uint8_t g_kmem[KBLOCK];

static void test_key_store_is_set_once(void **state)
{
    (void)state;
    rs_nor_emu_t emu;
    rs_nor_emu_init(&emu, g_kmem, KBLOCK, 1, 0xFF);
    rs_key_store_t ks;
    assert_int_equal(rs_key_store_init(&ks, &emu.dev, 0), RS_OK);
    uint8_t a[32], b[32], out[32];
    memset(a, 0xA5, sizeof a);
    memset(b, 0x5A, sizeof b);
    assert_int_equal(rs_key_store_load(&ks, out), RS_ERR_NOT_FOUND);
    assert_int_equal(rs_key_store_provision(&ks, a), 1);
    assert_int_equal(rs_key_store_load(&ks, out), RS_OK);
    assert_memory_equal(out, a, 32);
    assert_int_equal(rs_key_store_provision(&ks, a), 0); /* a retry writes nothing */
    assert_int_equal(rs_key_store_provision(&ks, b), RS_ERR_STATE);
    assert_int_equal(rs_key_store_load(&ks, out), RS_OK);
    assert_memory_equal(out, a, 32);
    assert_int_equal(rs_key_store_init(&ks, &emu.dev, 1), RS_ERR_INVALID_ARG);
    emu.dev.block_bytes = 32; /* too small for the record */
    assert_int_equal(rs_key_store_init(&ks, &emu.dev, 0), RS_ERR_INVALID_ARG);
}

/* Power fails at every byte of the provisioning's erase and program, with and without a glitched
 * last byte, from an erased block and from a block of garbage: after each cut the device holds
 * no key or exactly the new one, never another, and a provisioning after the cut succeeds. */
static void test_key_store_survives_power_loss_at_every_byte(void **state)
{
    (void)state;
    uint8_t key[32], out[32];
    for (size_t i = 0; i < sizeof key; ++i) {
        key[i] = (uint8_t)(0x31u * i + 7u);
    }
    uint64_t states = 0;
    uint64_t total_ops = KBLOCK + RS_KEY_RECORD_BYTES; /* one erase, then the record */
    for (int garbage = 0; garbage <= 1; ++garbage) {
        for (uint64_t cut = 0; cut <= total_ops; ++cut) {
            for (int32_t glitch = 0; glitch <= 1; ++glitch) {
                rs_nor_emu_t emu;
                rs_nor_emu_init(&emu, g_kmem, KBLOCK, 1, 0xFF);
                uint32_t x = 777u;
                for (uint32_t i = 0; garbage && i < KBLOCK; ++i) {
                    x = x * 1103515245u + 12345u;
                    g_kmem[i] = (uint8_t)(x >> 16);
                }
                rs_key_store_t ks;
                assert_int_equal(rs_key_store_init(&ks, &emu.dev, 0), RS_OK);
                rs_nor_emu_schedule_cut(&emu, (int64_t)cut, glitch, (uint32_t)(cut * 2654435761u + 1u));
                rs_status_t w = rs_key_store_provision(&ks, key);
                assert_true(cut < total_ops ? w == RS_ERR_IO : w == 1);
                rs_nor_emu_schedule_cut(&emu, -1, 0, 0); /* reboot */
                rs_status_t l = rs_key_store_load(&ks, out);
                if (l == RS_OK) {
                    assert_memory_equal(out, key, 32);
                    /* committed only once the last byte that differs from erased is in */
                    assert_true(cut + 8u >= total_ops);
                } else {
                    assert_int_equal(l, RS_ERR_NOT_FOUND);
                    assert_true(cut < total_ops);
                }
                assert_true(rs_key_store_provision(&ks, key) >= 0);
                assert_int_equal(rs_key_store_load(&ks, out), RS_OK);
                assert_memory_equal(out, key, 32);
                states++;
            }
        }
    }
    printf("key store: %llu power-cut states tried, each left no key or the whole key\n",
           (unsigned long long)states);
    assert_int_equal(states, 2u * 2u * (total_ops + 1u));
}

/* ---- the link, through the device runtime ---- */

#define ARENA (2u << 20)
#define FBLOCK 4096u
static uint8_t g_flash[3 * FBLOCK];
static rs_nor_emu_t g_nor;
static rs_device_t g_dev;
static signer_t g_key, g_other;

static void small_board(rs_config_t *c)
{
    rs_config_default(c);
    c->max_beams = 800;
    c->max_nodes = 200;
    c->max_constraints = 512;
    c->max_stored_points = 16384;
    c->submaps.max_cells_side = 128;
}

/* A reboot: the device is built again from what the flash holds. */
static void boot(uint32_t blocks)
{
    static uint8_t *arena;
    if (arena == NULL) {
        arena = malloc(ARENA);
    }
    rs_nor_emu_schedule_cut(&g_nor, -1, 0, 0);
    g_nor.dev.block_count = blocks;
    rs_device_config_t cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.sensor_id = RS_SENSOR_LD06;
    cfg.arena = arena;
    cfg.arena_bytes = ARENA;
    cfg.flash = &g_nor.dev;
    small_board(&cfg.board_default);
    assert_int_equal(rs_device_init(&g_dev, &cfg), RS_OK);
}

static void fresh_flash(uint32_t blocks)
{
    rs_nor_emu_init(&g_nor, g_flash, FBLOCK, 3, 0xFF);
    boot(blocks);
}

static uint8_t g_rsp[RS_LINK_MAX_MESSAGE];

static rs_status_t req(const uint8_t *m, size_t n)
{
    return rs_device_handle(&g_dev, m, n, 0, g_rsp, sizeof g_rsp);
}

/* PUT + COMMIT; returns 0 on COMMIT_R (stored flag in *stored), else the NACK code. */
static uint8_t push(const uint8_t *blob, size_t len, uint8_t *stored)
{
    uint8_t m[RS_LINK_MAX_MESSAGE];
    for (size_t off = 0; off < len; off += 128) {
        size_t n = len - off < 128 ? len - off : 128;
        m[0] = RS_LINK_PUT;
        m[1] = 1;
        rs_put_le16(m + 2, (uint16_t)off);
        rs_put_le16(m + 4, (uint16_t)len);
        memcpy(m + 6, blob + off, n);
        assert_int_equal(req(m, 6 + n), 6);
    }
    m[0] = RS_LINK_COMMIT;
    m[1] = 2;
    rs_put_le16(m + 2, (uint16_t)len);
    rs_put_le32(m + 4, rs_crc32(0, blob, len));
    req(m, 8);
    if (g_rsp[0] == RS_LINK_NACK) {
        return g_rsp[3];
    }
    assert_int_equal(g_rsp[0], RS_LINK_COMMIT | RS_LINK_RESPONSE);
    if (stored != NULL) {
        *stored = g_rsp[6];
    }
    return 0;
}

static uint8_t provision(const uint8_t pub[32])
{
    uint8_t m[35] = {RS_LINK_KEY, 9, RS_SIG_ALG_ED25519};
    memcpy(m + 3, pub, 32);
    rs_status_t n = req(m, sizeof m);
    assert_int_equal(n, g_rsp[0] == RS_LINK_NACK ? 6 : 36);
    return g_rsp[0] == RS_LINK_NACK ? g_rsp[3] : 0;
}

static uint32_t info_caps(void)
{
    const uint8_t m[2] = {RS_LINK_INFO, 3};
    assert_int_equal(req(m, 2), 26);
    return rs_le32(g_rsp + 22);
}

static uint32_t info_seq(void)
{
    const uint8_t m[2] = {RS_LINK_INFO, 3};
    req(m, 2);
    return rs_le32(g_rsp + 10);
}

static size_t profile(uint8_t *buf, uint32_t seq, float max_range_m)
{
    rs_config_t cfg;
    small_board(&cfg);
    cfg.filter.max_range_m = max_range_m;
    rs_status_t n = rs_profile_encode(&cfg, RS_SENSOR_LD06, seq, 0, buf, RS_PROFILE_MAX_BYTES);
    assert_true(n > 0);
    return (size_t)n;
}

/* Appends the signature block; returns the transfer's length. */
static size_t sign_profile(uint8_t *buf, size_t n, const signer_t *k, const uint8_t *key_id)
{
    uint8_t *b = buf + n;
    memset(b, 0, RS_SIG_BLOCK_BYTES);
    rs_put_le32(b, RS_SIG_MAGIC);
    b[4] = RS_SIG_ALG_ED25519;
    memcpy(b + 8, key_id != NULL ? key_id : k->pub, RS_SIG_KEY_ID_BYTES);
    sign(k, buf, n, b + 16);
    return n + RS_SIG_BLOCK_BYTES;
}

static void make_keys(void)
{
    uint8_t seed[32];
    memset(seed, 0x11, sizeof seed);
    signer_from_seed(&g_key, seed);
    memset(seed, 0x22, sizeof seed);
    signer_from_seed(&g_other, seed);
}

static void test_device_without_key_accepts_unsigned_and_signed_profiles(void **state)
{
    (void)state;
    make_keys();
    uint8_t blob[RS_LINK_MAX_TRANSFER];
    uint8_t stored = 0;
    fresh_flash(3);
    assert_int_equal(info_caps() & (RS_LINK_CAP_SIGNED | RS_LINK_CAP_KEY_SET), RS_LINK_CAP_SIGNED);
    size_t n = profile(blob, 1, 7.0f);
    assert_int_equal(push(blob, n, &stored), 0);
    assert_int_equal(stored, 1);
    n = sign_profile(blob, profile(blob, 2, 8.0f), &g_other, NULL); /* not checked: no key */
    assert_int_equal(push(blob, n, &stored), 0);
    assert_int_equal(info_seq(), 2);
    /* bytes after the profile that are no signature block stay refused, as always */
    n = profile(blob, 3, 9.0f);
    memset(blob + n, 0x42, 10);
    assert_int_equal(push(blob, n + 10, NULL), RS_LINK_NACK_PARSE);

    /* a two-block flash has no room for a key: KEY is unsupported, profiles run unsigned */
    fresh_flash(2);
    assert_int_equal(info_caps() & (RS_LINK_CAP_SIGNED | RS_LINK_CAP_KEY_SET), 0);
    assert_int_equal(provision(g_key.pub), RS_LINK_NACK_UNSUPPORTED);
    n = profile(blob, 1, 7.0f);
    assert_int_equal(push(blob, n, NULL), 0);
}

static void test_provisioned_device_refuses_unsigned_wrong_key_tampered_and_replayed(void **state)
{
    (void)state;
    make_keys();
    uint8_t blob[RS_LINK_MAX_TRANSFER];
    uint8_t stored = 0;
    fresh_flash(3);
    size_t n = profile(blob, 4, 6.0f); /* an unsigned profile runs before the key is set */
    assert_int_equal(push(blob, n, NULL), 0);
    assert_int_equal(provision(g_key.pub), 0);
    assert_int_equal(g_rsp[2], RS_SIG_ALG_ED25519);
    assert_int_equal(g_rsp[3], 1); /* written */
    assert_memory_equal(g_rsp + 4, g_key.pub, 32);
    assert_int_equal(provision(g_key.pub), 0); /* a retried KEY: same key, nothing written */
    assert_int_equal(g_rsp[3], 0);
    assert_int_equal(provision(g_other.pub), RS_LINK_NACK_KEY_SET);
    boot(3); /* the key survives a reboot */
    assert_true(info_caps() & RS_LINK_CAP_KEY_SET);
    const uint8_t ask[2] = {RS_LINK_KEY, 5};
    assert_int_equal(req(ask, 2), 36);
    assert_memory_equal(g_rsp + 4, g_key.pub, 32);

    n = profile(blob, 5, 7.0f);
    assert_int_equal(push(blob, n, NULL), RS_LINK_NACK_UNSIGNED);
    assert_int_equal(push(blob, sign_profile(blob, n, &g_other, NULL), NULL), RS_LINK_NACK_WRONG_KEY);
    /* another key that claims the device's key id */
    assert_int_equal(push(blob, sign_profile(blob, n, &g_other, g_key.pub), NULL), RS_LINK_NACK_BAD_SIGNATURE);

    /* a tampered byte, with the profile's own CRC fixed so only the signature can tell */
    size_t t = sign_profile(blob, n, &g_key, NULL);
    uint8_t copy[RS_LINK_MAX_TRANSFER];
    memcpy(copy, blob, t);
    copy[RS_PROFILE_HEADER_BYTES + 4] ^= 0x01;
    rs_put_le32(copy + n - 4, rs_crc32(0, copy, n - 4));
    assert_int_equal(push(copy, t, NULL), RS_LINK_NACK_BAD_SIGNATURE);
    memcpy(copy, blob, t);
    copy[t - 1] ^= 0x80; /* the signature itself */
    assert_int_equal(push(copy, t, NULL), RS_LINK_NACK_BAD_SIGNATURE);
    assert_int_equal(g_dev.link.stats.signature_refusals, 5);
    assert_int_equal(info_seq(), 4); /* nothing of that ran */

    /* the correctly signed profile is stored, runs, and survives a reboot */
    assert_int_equal(push(blob, t, &stored), 0);
    assert_int_equal(stored, 1);
    assert_int_equal(info_seq(), 5);
    assert_int_equal(push(blob, t, &stored), 0); /* a retried COMMIT writes nothing */
    assert_int_equal(stored, 0);
    size_t n6 = profile(blob, 6, 8.0f);
    assert_int_equal(push(blob, sign_profile(blob, n6, &g_key, NULL), &stored), 0);
    boot(3);
    assert_int_equal(info_seq(), 6);

    /* a replay of the older signed profile (sequence 5) */
    n = profile(blob, 5, 7.0f);
    assert_int_equal(push(blob, sign_profile(blob, n, &g_key, NULL), NULL), RS_LINK_NACK_STALE);
    assert_int_equal(info_seq(), 6);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sha512_matches_the_fips_vectors_in_any_pieces),
        cmocka_unit_test(test_ed25519_verifies_rfc8032_vectors_and_refuses_any_flipped_bit),
        cmocka_unit_test(test_key_store_is_set_once),
        cmocka_unit_test(test_key_store_survives_power_loss_at_every_byte),
        cmocka_unit_test(test_device_without_key_accepts_unsigned_and_signed_profiles),
        cmocka_unit_test(test_provisioned_device_refuses_unsigned_wrong_key_tampered_and_replayed),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

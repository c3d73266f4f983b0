/*
 * rangeslam — the device's profile-signing public key, stored once, power-loss safe, in one erase
 * block beside the A/B profile slots (rs_profile_store.h).
 *
 * Record, little-endian, at offset 0 of the block (the rest stays erased):
 *   off size field
 *     0    4 magic 0x4B505352 ("RSPK")
 *     4    1 record version (1)
 *     5    1 algorithm (1 = Ed25519)
 *     6    2 reserved, 0
 *     8   32 public key
 *    40    4 CRC-32 (rs_crc32) of bytes 0..39
 * The key is set once: provisioning writes only into a block that holds no valid record (erase,
 * program, sync, read back), so a power cut at any byte leaves either no key (the device behaves
 * as unprovisioned and can be provisioned again) or the complete key, never another one. A block
 * with a valid record is never erased or programmed by this module; replacing a key means wiping
 * the block outside the profile link (a flash erase with physical access).
 * The store checks no signatures and holds no RAM copy; callers pass their buffers.
 */
#ifndef RANGESLAM_RS_KEY_STORE_H
#define RANGESLAM_RS_KEY_STORE_H

#include "rs_profile_store.h"
#include "rs_types.h"

#ifdef __cplusplus
extern "C" {
#endif

#define RS_KEY_STORE_MAGIC 0x4B505352u
#define RS_KEY_STORE_VERSION 1u
#define RS_KEY_ALG_ED25519 1u
#define RS_KEY_BYTES 32u
#define RS_KEY_RECORD_BYTES 44u

typedef struct rs_key_store {
    const rs_blockdev_t *dev; /* LENT by the caller until the store is no longer used */
    uint32_t block;
} rs_key_store_t;

/* Binds the store to one block of dev. BORROWS dev (kept: LENT until the store is dropped).
 * RS_ERR_INVALID_ARG for a NULL or incomplete ops table, a block past the device, or a block or
 * program unit that cannot hold the record. O(1), no I/O. */
rs_status_t rs_key_store_init(rs_key_store_t *store, const rs_blockdev_t *dev, uint32_t block);

/* FILLS key[RS_KEY_BYTES] with the stored public key. Returns RS_OK, RS_ERR_NOT_FOUND when the
 * block holds no valid record (never provisioned, or a provisioning cut short), RS_ERR_IO when
 * the read fails. One read of RS_KEY_RECORD_BYTES. */
rs_status_t rs_key_store_load(const rs_key_store_t *store, uint8_t key[RS_KEY_BYTES]);

/* Stores key (Ed25519 public key) once. BORROWS key. Returns 1 when it was written, 0 when this
 * same key is already stored (a retried provisioning: nothing written), RS_ERR_STATE when another
 * key is stored (nothing written), RS_ERR_IO when an op fails or the read-back differs (no valid
 * key, or the old state, remains). Cost: one erase, ceil(44 / prog_bytes) programs, two reads.
 * Not callable from interrupts. */
rs_status_t rs_key_store_provision(const rs_key_store_t *store, const uint8_t key[RS_KEY_BYTES]);

#ifdef __cplusplus
}
#endif

#endif /* RANGESLAM_RS_KEY_STORE_H */

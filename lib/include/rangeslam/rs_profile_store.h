/*
 * rangeslam — power-loss-safe A/B storage of one parameter profile.
 *
 * Two erase blocks (slots A and B) of a block device each hold at most one record, and the
 * record is the profile blob itself (rs_profile.h: magic, sequence number, length, CRC-32), so
 * the bytes received over the link are the bytes stored. The newest valid record wins: "newest"
 * is serial-number arithmetic on the 32-bit sequence (rs_profile_seq_newer), so 0 is newer than
 * 0xFFFFFFFF. A write erases and programs only the slot that does NOT hold the newest valid
 * record, then syncs and reads it back: a power cut at any byte of the erase or the program
 * leaves the old record intact and winning, and a completed write wins from then on.
 *
 * The block device is an ops table plus context (as in littlefs). The store keeps no RAM copy
 * of the records; callers pass their own buffers.
 */
#ifndef RANGESLAM_RS_PROFILE_STORE_H
#define RANGESLAM_RS_PROFILE_STORE_H

#include "rs_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A block device. Each op returns RS_OK or a negative error (RS_ERR_IO for a failed or
 * interrupted operation); an erased byte reads 0xFF. prog may only be called on erased bytes
 * (NOR flash: programming can only clear bits). All ops are synchronous. */
typedef struct rs_blockdev {
    void *context; /* passed to every op; LENT by the caller for the device's lifetime */
    rs_status_t (*read)(void *context, uint32_t block, uint32_t offset, void *buf, uint32_t bytes);
    rs_status_t (*prog)(void *context, uint32_t block, uint32_t offset, const void *buf, uint32_t bytes);
    rs_status_t (*erase)(void *context, uint32_t block);
    rs_status_t (*sync)(void *context); /* NULL: writes are durable when prog returns */
    uint32_t block_bytes;               /* erase unit */
    uint32_t block_count;
    uint32_t prog_bytes;                /* program unit: offsets and sizes are multiples; 0 = 1 */
} rs_blockdev_t;

typedef struct rs_profile_store {
    const rs_blockdev_t *dev; /* LENT by the caller until the store is no longer used */
    uint32_t first_block;     /* slot A; slot B is first_block + 1 */
} rs_profile_store_t;

/* What rs_profile_store_load found. */
typedef struct rs_profile_slot_state {
    int32_t valid[2];  /* 1 when the slot holds a record that passes rs_profile_check */
    uint32_t seq[2];   /* its sequence number (when valid) */
    int32_t newest;    /* 0 or 1, or -1 when neither slot is valid */
} rs_profile_slot_state_t;

/* Binds a store to blocks first_block and first_block + 1 of dev. BORROWS dev (kept: LENT
 * until the store is dropped). Returns RS_ERR_INVALID_ARG for a NULL or incomplete ops table,
 * a block size that cannot hold RS_PROFILE_MAX_BYTES, or too few blocks. O(1), no I/O. */
rs_status_t rs_profile_store_init(rs_profile_store_t *store, const rs_blockdev_t *dev, uint32_t first_block);

/* Scans both slots and FILLS *state. Reads at most 2 x RS_PROFILE_MAX_BYTES through dev->read
 * using scratch (caller's, RS_PROFILE_MAX_BYTES bytes). Returns RS_OK, or RS_ERR_IO when a read
 * fails. */
rs_status_t rs_profile_store_scan(const rs_profile_store_t *store, uint8_t *scratch, rs_profile_slot_state_t *state);

/* Copies the newest valid record into buf (cap bytes, at least RS_PROFILE_MAX_BYTES).
 * Returns its length, RS_ERR_NOT_FOUND when neither slot holds a valid record (a fresh or
 * wiped device: use the board's default profile), RS_ERR_IO, or RS_ERR_INVALID_ARG.
 * O(2 x RS_PROFILE_MAX_BYTES) reads. */
rs_status_t rs_profile_store_load(const rs_profile_store_t *store, uint8_t *buf, size_t cap);

/* Stores blob (a complete profile, rs_profile_check must pass) into the slot that does not hold
 * the newest valid record: erase, program, sync, read back and compare. BORROWS blob; uses
 * scratch (caller's, RS_PROFILE_MAX_BYTES bytes).
 * Idempotent: storing the record that is already newest (same bytes) returns 0 without any
 * erase or program. Returns the record length on a write, or
 *   RS_ERR_PARSE/TRUNCATED/VERSION/CRC  blob is not a valid profile (nothing written)
 *   RS_ERR_STATE   blob's sequence is not newer than the stored newest (nothing written)
 *   RS_ERR_IO      an op failed or the read-back differs; the previous newest still wins
 * Cost: one erase, ceil(len / prog_bytes) programs, 3 slot reads. Not callable from interrupts. */
rs_status_t rs_profile_store_write(const rs_profile_store_t *store, const uint8_t *blob, size_t len,
                                   uint8_t *scratch);

#ifdef __cplusplus
}
#endif

#endif /* RANGESLAM_RS_PROFILE_STORE_H */

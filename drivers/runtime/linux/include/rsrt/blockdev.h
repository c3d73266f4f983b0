/*
 * Block devices for the profile store (rs_profile_store.h) on the host:
 *  - rs_nor_emu: NOR flash in caller memory, erase sets 0xFF, program can only clear bits, and a
 *    power cut can be scheduled at any byte of any erase or program (tests).
 *  - rs_blockdev_file: a file on Linux, one byte per flash byte (rangeslamd on host boards).
 */
#ifndef RSRT_BLOCKDEV_H
#define RSRT_BLOCKDEV_H

#include <stdio.h>

#include "rangeslam/rs_profile_store.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct rs_nor_emu {
    rs_blockdev_t dev;    /* pass &emu->dev to rs_profile_store_init */
    uint8_t *mem;         /* LENT by the caller: block_bytes * block_count bytes */
    int64_t budget;       /* byte operations (erased or programmed) left before power fails; -1 = never */
    int32_t powered;      /* 0 once the power was cut: every later op fails with RS_ERR_IO */
    int32_t glitch;       /* 1: the byte being written when power fails gets random bits */
    uint32_t rng;         /* state of the glitch pattern (xorshift32, seeded by the caller) */
    uint64_t bytes_erased;
    uint64_t bytes_programmed;
    uint64_t overprogram; /* programs that would need a 0 -> 1 transition (bug in the caller) */
} rs_nor_emu_t;

/* Binds emu to mem and sets every byte to `fill` (0xFF = factory-erased). Never fails. */
void rs_nor_emu_init(rs_nor_emu_t *emu, uint8_t *mem, uint32_t block_bytes, uint32_t block_count, uint8_t fill);

/* Power fails after `bytes` more byte operations (-1: never); power comes back (powered = 1). */
void rs_nor_emu_schedule_cut(rs_nor_emu_t *emu, int64_t bytes, int32_t glitch, uint32_t seed);

typedef struct rs_blockdev_file {
    rs_blockdev_t dev;
    FILE *fp; /* owned: closed by rs_blockdev_file_close */
} rs_blockdev_file_t;

/* Opens (creating, erased, when missing) the file at path as block_count blocks of block_bytes.
 * Returns RS_OK, RS_ERR_IO (cannot open or create) or RS_ERR_BAD_INPUT (an existing file of
 * another size). */
rs_status_t rs_blockdev_file_open(rs_blockdev_file_t *bd, const char *path, uint32_t block_bytes,
                                  uint32_t block_count);
void rs_blockdev_file_close(rs_blockdev_file_t *bd);

#ifdef __cplusplus
}
#endif

#endif /* RSRT_BLOCKDEV_H */

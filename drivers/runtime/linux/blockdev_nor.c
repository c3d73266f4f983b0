/* NOR flash emulation with power cuts at byte granularity, for the profile store's tests. */
#include <string.h>

#include "rsrt/blockdev.h"

static uint32_t xorshift(uint32_t *s)
{
    uint32_t x = *s != 0u ? *s : 0x9E3779B9u;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    *s = x;
    return x;
}

/* One byte operation; 0 when power fails before it completes. */
static int32_t spend(rs_nor_emu_t *emu)
{
    if (!emu->powered) {
        return 0;
    }
    if (emu->budget == 0) {
        emu->powered = 0;
        return 0;
    }
    if (emu->budget > 0) {
        emu->budget--;
    }
    return 1;
}

static int32_t in_range(const rs_nor_emu_t *emu, uint32_t block, uint32_t off, uint32_t n)
{
    return block < emu->dev.block_count && off <= emu->dev.block_bytes && n <= emu->dev.block_bytes - off;
}

static rs_status_t nor_read(void *ctx, uint32_t block, uint32_t off, void *buf, uint32_t n)
{
    rs_nor_emu_t *emu = (rs_nor_emu_t *)ctx;
    RS_VERIFY(emu->powered, RS_ERR_IO);
    RS_VERIFY(in_range(emu, block, off, n), RS_ERR_INVALID_ARG);
    memcpy(buf, emu->mem + (size_t)block * emu->dev.block_bytes + off, n);
    return RS_OK;
}

static rs_status_t nor_prog(void *ctx, uint32_t block, uint32_t off, const void *buf, uint32_t n)
{
    rs_nor_emu_t *emu = (rs_nor_emu_t *)ctx;
    RS_VERIFY(in_range(emu, block, off, n), RS_ERR_INVALID_ARG);
    uint8_t *dst = emu->mem + (size_t)block * emu->dev.block_bytes + off;
    const uint8_t *src = (const uint8_t *)buf;
    for (uint32_t i = 0; i < n; ++i) {
        if (!spend(emu)) {
            if (emu->glitch && i < n) {
                /* An interrupted program clears some of the bits it was clearing. */
                dst[i] &= (uint8_t)(src[i] | (uint8_t)xorshift(&emu->rng));
            }
            return RS_ERR_IO;
        }
        if ((uint8_t)(dst[i] & src[i]) != src[i]) {
            emu->overprogram++;
        }
        dst[i] &= src[i];
        emu->bytes_programmed++;
    }
    return RS_OK;
}

static rs_status_t nor_erase(void *ctx, uint32_t block)
{
    rs_nor_emu_t *emu = (rs_nor_emu_t *)ctx;
    RS_VERIFY(block < emu->dev.block_count, RS_ERR_INVALID_ARG);
    uint8_t *dst = emu->mem + (size_t)block * emu->dev.block_bytes;
    for (uint32_t i = 0; i < emu->dev.block_bytes; ++i) {
        if (!spend(emu)) {
            if (emu->glitch) {
                dst[i] = (uint8_t)xorshift(&emu->rng);
            }
            return RS_ERR_IO;
        }
        dst[i] = 0xFF;
        emu->bytes_erased++;
    }
    return RS_OK;
}

static rs_status_t nor_sync(void *ctx)
{
    rs_nor_emu_t *emu = (rs_nor_emu_t *)ctx;
    return emu->powered ? RS_OK : RS_ERR_IO;
}

void rs_nor_emu_init(rs_nor_emu_t *emu, uint8_t *mem, uint32_t block_bytes, uint32_t block_count, uint8_t fill)
{
    memset(emu, 0, sizeof *emu);
    emu->mem = mem;
    emu->budget = -1;
    emu->powered = 1;
    emu->dev.context = emu;
    emu->dev.read = nor_read;
    emu->dev.prog = nor_prog;
    emu->dev.erase = nor_erase;
    emu->dev.sync = nor_sync;
    emu->dev.block_bytes = block_bytes;
    emu->dev.block_count = block_count;
    emu->dev.prog_bytes = 1;
    memset(mem, fill, (size_t)block_bytes * block_count);
}

void rs_nor_emu_schedule_cut(rs_nor_emu_t *emu, int64_t bytes, int32_t glitch, uint32_t seed)
{
    emu->budget = bytes;
    emu->powered = 1;
    emu->glitch = glitch;
    emu->rng = seed;
}

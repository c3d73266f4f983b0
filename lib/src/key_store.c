/* rangeslam — the set-once public key record; see rs_key_store.h for the guarantees. */
#include "rangeslam/rs_key_store.h"

#include <string.h>

#include "rangeslam/rs_crc32.h"

/* Room for the record padded to the largest program unit accepted. */
#define RECORD_ROOM 64u

static uint32_t prog_unit(const rs_blockdev_t *dev) { return dev->prog_bytes != 0u ? dev->prog_bytes : 1u; }

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static void put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

rs_status_t rs_key_store_init(rs_key_store_t *store, const rs_blockdev_t *dev, uint32_t block)
{
    RS_VERIFY(store != NULL && dev != NULL, RS_ERR_INVALID_ARG);
    RS_VERIFY(dev->read != NULL && dev->prog != NULL && dev->erase != NULL, RS_ERR_INVALID_ARG);
    RS_VERIFY(block < dev->block_count && dev->block_bytes >= RECORD_ROOM, RS_ERR_INVALID_ARG);
    RS_VERIFY(RECORD_ROOM % prog_unit(dev) == 0u, RS_ERR_INVALID_ARG);
    store->dev = dev;
    store->block = block;
    return RS_OK;
}

static void encode(uint8_t rec[RS_KEY_RECORD_BYTES], const uint8_t key[RS_KEY_BYTES])
{
    put_u32(rec, RS_KEY_STORE_MAGIC);
    rec[4] = RS_KEY_STORE_VERSION;
    rec[5] = RS_KEY_ALG_ED25519;
    rec[6] = 0;
    rec[7] = 0;
    memcpy(rec + 8, key, RS_KEY_BYTES);
    put_u32(rec + 40, rs_crc32(0, rec, 40));
}

rs_status_t rs_key_store_load(const rs_key_store_t *store, uint8_t key[RS_KEY_BYTES])
{
    RS_VERIFY(store != NULL && store->dev != NULL && key != NULL, RS_ERR_INVALID_ARG);
    uint8_t rec[RS_KEY_RECORD_BYTES];
    const rs_blockdev_t *dev = store->dev;
    RS_VERIFY(dev->read(dev->context, store->block, 0, rec, sizeof rec) == RS_OK, RS_ERR_IO);
    RS_VERIFY(get_u32(rec) == RS_KEY_STORE_MAGIC && rec[4] == RS_KEY_STORE_VERSION && rec[5] == RS_KEY_ALG_ED25519,
              RS_ERR_NOT_FOUND);
    RS_VERIFY(get_u32(rec + 40) == rs_crc32(0, rec, 40), RS_ERR_NOT_FOUND);
    memcpy(key, rec + 8, RS_KEY_BYTES);
    return RS_OK;
}

rs_status_t rs_key_store_provision(const rs_key_store_t *store, const uint8_t key[RS_KEY_BYTES])
{
    RS_VERIFY(store != NULL && store->dev != NULL && key != NULL, RS_ERR_INVALID_ARG);
    uint8_t have[RS_KEY_BYTES];
    rs_status_t st = rs_key_store_load(store, have);
    if (st == RS_OK) {
        return memcmp(have, key, RS_KEY_BYTES) == 0 ? 0 : RS_ERR_STATE;
    }
    if (st != RS_ERR_NOT_FOUND) {
        return st;
    }
    const rs_blockdev_t *dev = store->dev;
    uint8_t rec[RECORD_ROOM];
    memset(rec, 0xFF, sizeof rec);
    encode(rec, key);
    uint32_t unit = prog_unit(dev);
    uint32_t padded = (RS_KEY_RECORD_BYTES + unit - 1u) / unit * unit;
    RS_VERIFY(dev->erase(dev->context, store->block) == RS_OK, RS_ERR_IO);
    RS_VERIFY(dev->prog(dev->context, store->block, 0, rec, padded) == RS_OK, RS_ERR_IO);
    if (dev->sync != NULL) {
        RS_VERIFY(dev->sync(dev->context) == RS_OK, RS_ERR_IO);
    }
    RS_VERIFY(rs_key_store_load(store, have) == RS_OK && memcmp(have, key, RS_KEY_BYTES) == 0, RS_ERR_IO);
    return 1;
}

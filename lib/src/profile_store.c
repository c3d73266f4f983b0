/* rangeslam — A/B profile slots over a block device; see rs_profile_store.h for the guarantees. */
#include "rangeslam/rs_profile_store.h"

#include <string.h>

#include "rangeslam/rs_profile.h"

static uint32_t prog_unit(const rs_blockdev_t *dev) { return dev->prog_bytes != 0u ? dev->prog_bytes : 1u; }

rs_status_t rs_profile_store_init(rs_profile_store_t *store, const rs_blockdev_t *dev, uint32_t first_block)
{
    RS_VERIFY(store != NULL && dev != NULL, RS_ERR_INVALID_ARG);
    RS_VERIFY(dev->read != NULL && dev->prog != NULL && dev->erase != NULL, RS_ERR_INVALID_ARG);
    RS_VERIFY(dev->block_bytes >= RS_PROFILE_MAX_BYTES, RS_ERR_INVALID_ARG);
    RS_VERIFY(first_block < dev->block_count && dev->block_count - first_block >= 2u, RS_ERR_INVALID_ARG);
    RS_VERIFY(RS_PROFILE_MAX_BYTES % prog_unit(dev) == 0u, RS_ERR_INVALID_ARG);
    store->dev = dev;
    store->first_block = first_block;
    return RS_OK;
}

/* Reads one slot into scratch and checks it; 1 valid, 0 not, negative on I/O error. */
static rs_status_t read_slot(const rs_profile_store_t *store, uint32_t slot, uint8_t *scratch, uint32_t *seq,
                             uint32_t *len)
{
    const rs_blockdev_t *dev = store->dev;
    if (dev->read(dev->context, store->first_block + slot, 0, scratch, RS_PROFILE_MAX_BYTES) != RS_OK) {
        return RS_ERR_IO;
    }
    rs_profile_header_t h;
    rs_status_t st = rs_profile_check(scratch, RS_PROFILE_MAX_BYTES, &h);
    if (st < 0) {
        return 0;
    }
    *seq = h.seq;
    *len = h.total_bytes;
    return 1;
}

static int32_t pick_newest(const rs_profile_slot_state_t *s)
{
    if (s->valid[0] && s->valid[1]) {
        return rs_profile_seq_newer(s->seq[1], s->seq[0]) ? 1 : 0;
    }
    return s->valid[0] ? 0 : (s->valid[1] ? 1 : -1);
}

rs_status_t rs_profile_store_scan(const rs_profile_store_t *store, uint8_t *scratch, rs_profile_slot_state_t *state)
{
    RS_VERIFY(store != NULL && store->dev != NULL && scratch != NULL && state != NULL, RS_ERR_INVALID_ARG);
    memset(state, 0, sizeof *state);
    for (uint32_t slot = 0; slot < 2u; ++slot) {
        uint32_t len = 0;
        rs_status_t st = read_slot(store, slot, scratch, &state->seq[slot], &len);
        if (st < 0) {
            return st;
        }
        state->valid[slot] = st;
    }
    state->newest = pick_newest(state);
    return RS_OK;
}

rs_status_t rs_profile_store_load(const rs_profile_store_t *store, uint8_t *buf, size_t cap)
{
    RS_VERIFY(buf != NULL && cap >= RS_PROFILE_MAX_BYTES, RS_ERR_INVALID_ARG);
    rs_profile_slot_state_t s;
    rs_status_t st = rs_profile_store_scan(store, buf, &s);
    if (st < 0) {
        return st;
    }
    RS_VERIFY(s.newest >= 0, RS_ERR_NOT_FOUND);
    uint32_t seq = 0;
    uint32_t len = 0;
    st = read_slot(store, (uint32_t)s.newest, buf, &seq, &len);
    if (st < 0) {
        return st;
    }
    /* The slot changed between the two reads only if the medium is failing. */
    RS_VERIFY(st == 1 && seq == s.seq[s.newest], RS_ERR_IO);
    return (rs_status_t)len;
}

/* Compares a slot's first len bytes with blob, in small pieces (scratch may hold the blob). */
static rs_status_t slot_equals(const rs_profile_store_t *store, uint32_t slot, const uint8_t *blob, size_t len)
{
    const rs_blockdev_t *dev = store->dev;
    uint8_t piece[32];
    for (size_t off = 0; off < len; off += sizeof piece) {
        uint32_t n = (uint32_t)(len - off < sizeof piece ? len - off : sizeof piece);
        if (dev->read(dev->context, store->first_block + slot, (uint32_t)off, piece, n) != RS_OK) {
            return RS_ERR_IO;
        }
        if (memcmp(piece, blob + off, n) != 0) {
            return 0;
        }
    }
    return 1;
}

rs_status_t rs_profile_store_write(const rs_profile_store_t *store, const uint8_t *blob, size_t len,
                                   uint8_t *scratch)
{
    RS_VERIFY(store != NULL && store->dev != NULL && blob != NULL && scratch != NULL, RS_ERR_INVALID_ARG);
    rs_profile_header_t h;
    rs_status_t st = rs_profile_check(blob, len, &h);
    if (st < 0) {
        return st;
    }
    size_t rec = h.total_bytes;
    RS_VERIFY(rec <= RS_PROFILE_MAX_BYTES, RS_ERR_CAPACITY);

    rs_profile_slot_state_t s;
    st = rs_profile_store_scan(store, scratch, &s);
    if (st < 0) {
        return st;
    }
    uint32_t target = 0;
    if (s.newest >= 0) {
        if (s.seq[s.newest] == h.seq) {
            /* A retried commit of the same record is a no-op; another record with the same
             * sequence is a conflict, since two records must never share a sequence. */
            st = slot_equals(store, (uint32_t)s.newest, blob, rec);
            if (st < 0) {
                return st;
            }
            return st == 1 ? 0 : RS_ERR_STATE;
        }
        RS_VERIFY(rs_profile_seq_newer(h.seq, s.seq[s.newest]), RS_ERR_STATE);
        target = 1u - (uint32_t)s.newest;
    }

    const rs_blockdev_t *dev = store->dev;
    uint32_t unit = prog_unit(dev);
    size_t padded = (rec + unit - 1u) / unit * unit;
    memcpy(scratch, blob, rec);
    memset(scratch + rec, 0xFF, padded - rec);
    uint32_t block = store->first_block + target;
    RS_VERIFY(dev->erase(dev->context, block) == RS_OK, RS_ERR_IO);
    RS_VERIFY(dev->prog(dev->context, block, 0, scratch, (uint32_t)padded) == RS_OK, RS_ERR_IO);
    if (dev->sync != NULL) {
        RS_VERIFY(dev->sync(dev->context) == RS_OK, RS_ERR_IO);
    }
    st = slot_equals(store, target, blob, rec);
    if (st < 0) {
        return st;
    }
    RS_VERIFY(st == 1, RS_ERR_IO);
    return (rs_status_t)rec;
}

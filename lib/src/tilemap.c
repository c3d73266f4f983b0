#include "internal/tilemap.h"

#include <string.h>

rs_status_t rs_tile_pool_init(rs_tile_pool_t *pool, uint32_t capacity, rs_arena_t *arena)
{
    RS_VERIFY(capacity >= 2u, RS_ERR_BAD_CONFIG);
    pool->cells = RS_ARENA_NEW(arena, int8_t, (size_t)capacity * RS_TILE_CELLS);
    pool->refs = RS_ARENA_NEW(arena, uint32_t, capacity);
    pool->free_tiles = RS_ARENA_NEW(arena, uint32_t, capacity);
    RS_VERIFY(pool->cells != NULL && pool->refs != NULL && pool->free_tiles != NULL, RS_ERR_NO_MEMORY);
    pool->capacity = capacity;
    pool->free_count = 0;
    if (arena->base != NULL) {
        /* Popped in increasing order: tile 1 first. */
        for (uint32_t t = capacity - 1u; t >= 1u; --t) pool->free_tiles[pool->free_count++] = t;
    }
    return RS_OK;
}

rs_status_t rs_tilemap_init(rs_tilemap_t *m, uint32_t width, uint32_t height, float resolution_m,
                            rs_arena_t *arena)
{
    RS_VERIFY(width > 0u && height > 0u, RS_ERR_BAD_CONFIG);
    m->tiles_x = (width + RS_TILE_SIDE - 1u) >> RS_TILE_SHIFT;
    m->tiles_y = (height + RS_TILE_SIDE - 1u) >> RS_TILE_SHIFT;
    m->tiles = RS_ARENA_NEW(arena, uint32_t, (size_t)m->tiles_x * m->tiles_y);
    RS_VERIFY(m->tiles != NULL, RS_ERR_NO_MEMORY);
    rs_lomap_frame_init(&m->frame, width, height, resolution_m);
    return RS_OK;
}

static void drop_tile(rs_tile_pool_t *pool, uint32_t t)
{
    if (t != 0u && --pool->refs[t] == 0u) {
        pool->free_tiles[pool->free_count++] = t;
    }
}

typedef struct insert_ctx {
    rs_tilemap_t *m;
    rs_tile_pool_t *pool;
    uint32_t complete;
} insert_ctx_t;

static void tile_touch(void *ctx, int32_t ix, int32_t iy, int32_t delta, const rs_lomap_update_t *u)
{
    insert_ctx_t *c = (insert_ctx_t *)ctx;
    rs_tilemap_t *m = c->m;
    rs_tile_pool_t *pool = c->pool;
    const uint32_t slot = ((uint32_t)iy >> RS_TILE_SHIFT) * m->tiles_x + ((uint32_t)ix >> RS_TILE_SHIFT);
    const size_t at = ((size_t)(iy & (RS_TILE_SIDE - 1)) << RS_TILE_SHIFT) | (size_t)(ix & (RS_TILE_SIDE - 1));
    uint32_t t = m->tiles[slot];
    int32_t v = pool->cells[(size_t)t * RS_TILE_CELLS + at];
    if (delta > 0 && v >= u->hit_ceiling) {
        return;
    }
    const int32_t nv = rs_clamp_i32(v + delta, u->lo, u->hi);
    if (nv != v) {
        if (t == 0u || pool->refs[t] > 1u) {
            /* First change to a tile others hold (or to the unknown tile): this map gets its own. */
            if (pool->free_count == 0u) {
                c->complete = 0u;
                return;
            }
            const uint32_t own = pool->free_tiles[--pool->free_count];
            memcpy(pool->cells + (size_t)own * RS_TILE_CELLS, pool->cells + (size_t)t * RS_TILE_CELLS,
                   RS_TILE_CELLS);
            pool->refs[own] = 1u;
            drop_tile(pool, t);
            m->tiles[slot] = t = own;
        }
        pool->cells[(size_t)t * RS_TILE_CELLS + at] = (int8_t)nv;
    }
    rs_lomap_note_touched(&m->frame, ix, iy); /* as rs_lomap: changed or not, the cell counts as touched */
}

uint32_t rs_tilemap_insert(rs_tilemap_t *m, rs_tile_pool_t *pool, const rs_lomap_update_t *u,
                           double sx_m, double sy_m, const rs_point2f_t *world_points, uint32_t n,
                           uint8_t *marks, uint32_t *complete)
{
    insert_ctx_t c = {m, pool, 1u};
    uint32_t outside = rs_grid_insert_scan(&m->frame, u, sx_m, sy_m, world_points, n, marks, tile_touch, &c);
    *complete = c.complete;
    return outside;
}

void rs_tilemap_share(rs_tilemap_t *dst, const rs_tilemap_t *src, rs_tile_pool_t *pool)
{
    RS_ASSERT(dst->tiles_x == src->tiles_x && dst->tiles_y == src->tiles_y);
    if (dst == src) {
        return;
    }
    const size_t count = (size_t)src->tiles_x * src->tiles_y;
    for (size_t k = 0; k < count; ++k) {
        const uint32_t t = src->tiles[k];
        if (t != 0u) pool->refs[t]++; /* before the drop: dst may already hold t */
        drop_tile(pool, dst->tiles[k]);
        dst->tiles[k] = t;
    }
    dst->frame = src->frame;
}

void rs_tilemap_release(rs_tilemap_t *m, rs_tile_pool_t *pool)
{
    const size_t count = (size_t)m->tiles_x * m->tiles_y;
    for (size_t k = 0; k < count; ++k) {
        drop_tile(pool, m->tiles[k]);
        m->tiles[k] = 0u;
    }
    m->frame.min_ix = m->frame.min_iy = INT32_MAX;
    m->frame.max_ix = m->frame.max_iy = INT32_MIN;
}

static int32_t tilemap_view_get(const rs_grid_view_t *v, int32_t ix, int32_t iy)
{
    return rs_tilemap_get((const rs_tilemap_t *)v->grid, (const rs_tile_pool_t *)v->store, ix, iy);
}

rs_grid_view_t rs_tilemap_view(const rs_tilemap_t *m, const rs_tile_pool_t *pool)
{
    rs_grid_view_t v = rs_lomap_view(&m->frame); /* the frame's geometry, the tiles' cells */
    v.grid = m;
    v.store = pool;
    v.get = tilemap_view_get;
    return v;
}

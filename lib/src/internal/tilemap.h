/*
 * Log-odds occupancy maps (int8 cells, as rs_lomap) stored as 32 x 32-cell tiles from one shared,
 * fixed pool, copy-on-write: copying a map copies its tile table and shares every tile, and a
 * tile is duplicated only when a map holding it with others changes one of its cells. The RBPF's
 * particles descend from a few recent ancestors, so their maps differ only where the last
 * updates wrote; a full grid per particle would store the same building again and again.
 * Tile 0 of the pool is all zero (unknown) and is never written: an empty map holds only it.
 * Cell geometry, insert semantics and bounds are rs_lomap's, cell for cell: the frame is an
 * rs_lomap_t without cells, and rs_lomap_centre / _cell_x / _cell_y apply to it.
 */
#ifndef RS_INTERNAL_TILEMAP_H
#define RS_INTERNAL_TILEMAP_H

#include "internal/arena.h"
#include "internal/lomap.h"

#define RS_TILE_SHIFT 5
#define RS_TILE_SIDE (1 << RS_TILE_SHIFT)
#define RS_TILE_CELLS (RS_TILE_SIDE * RS_TILE_SIDE)

typedef struct rs_tile_pool {
    int8_t *cells;        /* capacity x RS_TILE_CELLS */
    uint32_t *refs;       /* maps holding each tile; tile 0 is not counted */
    uint32_t *free_tiles; /* stack of unused tile indices */
    uint32_t free_count;
    uint32_t capacity;    /* tiles, tile 0 included */
} rs_tile_pool_t;

typedef struct rs_tilemap {
    rs_lomap_t frame;     /* geometry and bounds of touched cells, as a dense map's; no cells */
    uint32_t *tiles;      /* tiles_x x tiles_y pool indices, row-major, row 0 = lowest y */
    uint32_t tiles_x, tiles_y;
} rs_tilemap_t;

/* Reserves a pool of `capacity` tiles (>= 2) and FILLS *pool, which must not live in a measuring
 * arena. RS_ERR_NO_MEMORY when short. */
rs_status_t rs_tile_pool_init(rs_tile_pool_t *pool, uint32_t capacity, rs_arena_t *arena);

/* Tiles a width x height map needs at most. */
static inline uint32_t rs_tilemap_max_tiles(uint32_t width, uint32_t height)
{
    return ((width + RS_TILE_SIDE - 1u) >> RS_TILE_SHIFT) * ((height + RS_TILE_SIDE - 1u) >> RS_TILE_SHIFT);
}

/* Reserves the tile table of an empty width x height map centred on the origin and FILLS *m
 * (not in a measuring arena). RS_ERR_NO_MEMORY when short. */
rs_status_t rs_tilemap_init(rs_tilemap_t *m, uint32_t width, uint32_t height, float resolution_m,
                            rs_arena_t *arena);

/* One row of cells, for scans along x without the per-cell tile arithmetic of rs_tilemap_get. */
typedef struct rs_tilemap_row {
    const uint32_t *tiles; /* the row's tile indices */
    const int8_t *cells;   /* the pool's cells, offset to the row inside a tile */
} rs_tilemap_row_t;

/* Row iy, inside the map. */
static inline rs_tilemap_row_t rs_tilemap_row(const rs_tilemap_t *m, const rs_tile_pool_t *pool, int32_t iy)
{
    rs_tilemap_row_t r = {m->tiles + (size_t)((uint32_t)iy >> RS_TILE_SHIFT) * m->tiles_x,
                          pool->cells + ((size_t)(iy & (RS_TILE_SIDE - 1)) << RS_TILE_SHIFT)};
    return r;
}

/* Cell ix of a row, inside the map. */
static inline int32_t rs_tilemap_row_get(rs_tilemap_row_t r, int32_t ix)
{
    return r.cells[(size_t)r.tiles[(uint32_t)ix >> RS_TILE_SHIFT] * RS_TILE_CELLS +
                   (size_t)(ix & (RS_TILE_SIDE - 1))];
}

/* Cell value, 0 (unknown) outside the map. */
static inline int32_t rs_tilemap_get(const rs_tilemap_t *m, const rs_tile_pool_t *pool, int32_t ix,
                                     int32_t iy)
{
    if (ix < 0 || iy < 0 || ix >= (int32_t)m->frame.width || iy >= (int32_t)m->frame.height) {
        return 0;
    }
    return rs_tilemap_row_get(rs_tilemap_row(m, pool, iy), ix);
}

/* rs_lomap_insert on a tiled map: the same cells end with the same values. A shared or unknown
 * tile is duplicated before its first change. `marks` (rs_lomap_marks_bytes) must be all zero on
 * entry and is all zero again on return. RETURNS the number of endpoints outside the map, and
 * sets *complete to 0 when the pool ran dry: the map then holds part of the scan and the caller
 * must replace it (rs_tilemap_share) or empty it (rs_tilemap_release). */
uint32_t rs_tilemap_insert(rs_tilemap_t *m, rs_tile_pool_t *pool, const rs_lomap_update_t *u,
                           double sx_m, double sy_m, const rs_point2f_t *world_points, uint32_t n,
                           uint8_t *marks, uint32_t *complete);

/* Makes dst a copy of src (same geometry) sharing all of src's tiles; dst's own are released.
 * O(tiles of the map). */
void rs_tilemap_share(rs_tilemap_t *dst, const rs_tilemap_t *src, rs_tile_pool_t *pool);

/* Empties m, returning its tiles to the pool. O(tiles of the map). */
void rs_tilemap_release(rs_tilemap_t *m, rs_tile_pool_t *pool);

/* Pool tiles in use (tile 0 excluded). */
static inline uint32_t rs_tile_pool_used(const rs_tile_pool_t *pool)
{
    return pool->capacity - 1u - pool->free_count;
}

/* A read-only view of the map for rs_grid_render / rs_grid_extend_bounds. The view keeps
 * pointers to both m and pool. */
rs_grid_view_t rs_tilemap_view(const rs_tilemap_t *m, const rs_tile_pool_t *pool);

#endif

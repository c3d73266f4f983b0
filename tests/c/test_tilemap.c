/* Tiled copy-on-write log-odds maps (lib/src/tilemap.c): the same cells as a dense rs_lomap
 * scan for scan, shared tiles duplicated only on change, every tile back in the pool after
 * release, a dry pool reported without corrupting the others, rendering through the view. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "internal/tilemap.h"

/* Not multiples of the tile side: the last tile row and column are partly outside the map. */
#define W 200u
#define H 150u
#define RES 0.05f
#define BEAMS 90u

static const rs_lomap_update_t k_update = {4, -1, 127, -127, 127}; /* the RBPF's */

typedef struct fixture {
    uint8_t *buf;
    rs_arena_t arena;
    rs_tile_pool_t pool;
    uint8_t *marks;
} fixture_t;

static void fixture_open(fixture_t *fx, uint32_t pool_tiles)
{
    const size_t bytes = 64u << 20;
    fx->buf = aligned_alloc(RS_ARENA_ALIGN, bytes);
    assert_non_null(fx->buf);
    rs_arena_init(&fx->arena, fx->buf, bytes);
    assert_int_equal(rs_tile_pool_init(&fx->pool, pool_tiles, &fx->arena), RS_OK);
    fx->marks = RS_ARENA_NEW(&fx->arena, uint8_t, rs_lomap_marks_bytes(W, H));
    assert_non_null(fx->marks);
}

static void fixture_close(fixture_t *fx) { free(fx->buf); }

static uint32_t g_lcg = 12345u;
static double uniform(void)
{
    g_lcg = g_lcg * 1664525u + 1013904223u;
    return (double)(g_lcg >> 8) / 16777216.0;
}

/* A fan of beams from (sx, sy), ranges 0.2-6 m: some end outside the 10 x 7.5 m map. */
static void random_scan(double *sx, double *sy, rs_point2f_t *pts)
{
    *sx = -4.0 + 8.0 * uniform();
    *sy = -3.0 + 6.0 * uniform();
    const double yaw = 6.283 * uniform();
    for (uint32_t k = 0; k < BEAMS; ++k) {
        double a = yaw + (double)k * (4.7 / BEAMS), r = 0.2 + 5.8 * uniform();
        pts[k].x_m = (float)(*sx + r * cos(a));
        pts[k].y_m = (float)(*sy + r * sin(a));
    }
}

static void assert_same_cells(const rs_tilemap_t *t, const rs_tile_pool_t *pool, const rs_lomap_t *d)
{
    for (int32_t y = -1; y <= (int32_t)H; ++y) {
        for (int32_t x = -1; x <= (int32_t)W; ++x) {
            if (rs_tilemap_get(t, pool, x, y) != rs_lomap_get(d, x, y)) {
                fail_msg("cell (%d, %d): tiled %d, dense %d", x, y, rs_tilemap_get(t, pool, x, y),
                         rs_lomap_get(d, x, y));
            }
        }
    }
    assert_int_equal(t->frame.min_ix, d->min_ix);
    assert_int_equal(t->frame.min_iy, d->min_iy);
    assert_int_equal(t->frame.max_ix, d->max_ix);
    assert_int_equal(t->frame.max_iy, d->max_iy);
}

static void assert_marks_clear(const fixture_t *fx)
{
    for (size_t i = 0; i < rs_lomap_marks_bytes(W, H); ++i) assert_int_equal(fx->marks[i], 0);
}

/* A tiled map and a dense one of the same geometry, both empty, in fx's arena; `scans` random
 * scans go into both, and after each the tiled insert must be complete, leave the marks clear
 * and match the dense map cell for cell. */
static void open_filled_pair(fixture_t *fx, rs_tilemap_t *t, rs_lomap_t *d, uint32_t scans)
{
    assert_int_equal(rs_tilemap_init(t, W, H, RES, &fx->arena), RS_OK);
    assert_int_equal(rs_lomap_init(d, 1u, W, H, RES, &fx->arena), RS_OK);
    rs_lomap_centre(&t->frame, 0.3, -0.2);
    rs_lomap_centre(d, 0.3, -0.2);
    for (uint32_t s = 0; s < scans; ++s) {
        double sx, sy;
        rs_point2f_t pts[BEAMS];
        random_scan(&sx, &sy, pts);
        uint32_t complete = 0;
        uint32_t out_t = rs_tilemap_insert(t, &fx->pool, &k_update, sx, sy, pts, BEAMS, fx->marks, &complete);
        assert_marks_clear(fx);
        uint32_t out_d = rs_lomap_insert(d, &k_update, sx, sy, pts, BEAMS, fx->marks);
        assert_int_equal(complete, 1);
        assert_int_equal(out_t, out_d);
        assert_same_cells(t, &fx->pool, d);
    }
}

static void test_tilemap_insert_matches_dense_map(void **state)
{
    (void)state;
    fixture_t fx;
    fixture_open(&fx, 1u + rs_tilemap_max_tiles(W, H));
    rs_tilemap_t t;
    rs_lomap_t d;
    open_filled_pair(&fx, &t, &d, 60u);
    /* A lone map owns every tile it wrote: each held once. */
    assert_true(rs_tile_pool_used(&fx.pool) > 0u);
    assert_true(rs_tile_pool_used(&fx.pool) <= rs_tilemap_max_tiles(W, H));
    fixture_close(&fx);
}

static void test_tilemap_share_copies_on_write(void **state)
{
    (void)state;
    fixture_t fx;
    fixture_open(&fx, 1u + 3u * rs_tilemap_max_tiles(W, H));
    rs_tilemap_t a, b;
    rs_lomap_t dense;
    open_filled_pair(&fx, &a, &dense, 20u);
    assert_int_equal(rs_tilemap_init(&b, W, H, RES, &fx.arena), RS_OK);
    uint32_t complete;
    const uint32_t used_a = rs_tile_pool_used(&fx.pool);
    rs_tilemap_share(&b, &a, &fx.pool);
    assert_int_equal(rs_tile_pool_used(&fx.pool), used_a); /* sharing costs no tile */

    /* One short scan into b: only the tiles it changes are duplicated; a is untouched. */
    rs_point2f_t pts[BEAMS];
    for (uint32_t k = 0; k < BEAMS; ++k) {
        pts[k].x_m = (float)(0.5 + 0.3 * cos(k * 0.07));
        pts[k].y_m = (float)(0.4 + 0.3 * sin(k * 0.07));
    }
    rs_tilemap_insert(&b, &fx.pool, &k_update, 0.5, 0.4, pts, BEAMS, fx.marks, &complete);
    assert_int_equal(complete, 1);
    assert_same_cells(&a, &fx.pool, &dense);
    /* The same scan on the dense copy of a gives what b must hold. */
    rs_lomap_insert(&dense, &k_update, 0.5, 0.4, pts, BEAMS, fx.marks);
    assert_same_cells(&b, &fx.pool, &dense);
    const uint32_t added = rs_tile_pool_used(&fx.pool) - used_a;
    assert_true(added >= 1u && added <= 4u); /* a 0.6 m disc spans at most 2 x 2 tiles */

    /* Sharing back makes b a's copy again (the same tiles) and frees b's own tiles. */
    rs_tilemap_share(&b, &a, &fx.pool);
    assert_int_equal(rs_tile_pool_used(&fx.pool), used_a);
    assert_memory_equal(b.tiles, a.tiles, sizeof(uint32_t) * a.tiles_x * a.tiles_y);
    assert_memory_equal(&b.frame, &a.frame, sizeof a.frame);
    rs_tilemap_share(&b, &b, &fx.pool); /* self-share: no change */
    assert_int_equal(rs_tile_pool_used(&fx.pool), used_a);
    fixture_close(&fx);
}

static void test_tilemap_release_returns_every_tile(void **state)
{
    (void)state;
    fixture_t fx;
    fixture_open(&fx, 1u + 4u * rs_tilemap_max_tiles(W, H));
    enum { MAPS = 4 };
    rs_tilemap_t m[MAPS];
    for (uint32_t i = 0; i < MAPS; ++i) assert_int_equal(rs_tilemap_init(&m[i], W, H, RES, &fx.arena), RS_OK);
    uint32_t complete;
    for (uint32_t s = 0; s < 40u; ++s) {
        double sx, sy;
        rs_point2f_t pts[BEAMS];
        random_scan(&sx, &sy, pts);
        uint32_t i = s % MAPS;
        rs_tilemap_insert(&m[i], &fx.pool, &k_update, sx, sy, pts, BEAMS, fx.marks, &complete);
        assert_int_equal(complete, 1);
        if (s % 7u == 6u) rs_tilemap_share(&m[(i + 1u) % MAPS], &m[i], &fx.pool);
    }
    assert_true(rs_tile_pool_used(&fx.pool) > 0u);
    for (uint32_t i = 0; i < MAPS; ++i) rs_tilemap_release(&m[i], &fx.pool);
    assert_int_equal(rs_tile_pool_used(&fx.pool), 0);
    for (uint32_t t = 1; t < fx.pool.capacity; ++t) assert_int_equal(fx.pool.refs[t], 0);
    for (uint32_t i = 0; i < MAPS; ++i) assert_true(m[i].frame.min_ix > m[i].frame.max_ix);
    fixture_close(&fx);
}

static void test_tilemap_reports_a_dry_pool_and_spares_the_others(void **state)
{
    (void)state;
    fixture_t fx;
    fixture_open(&fx, 4u); /* three usable tiles */
    rs_tilemap_t a, b;
    assert_int_equal(rs_tilemap_init(&a, W, H, RES, &fx.arena), RS_OK);
    assert_int_equal(rs_tilemap_init(&b, W, H, RES, &fx.arena), RS_OK);
    rs_point2f_t near[1] = {{0.2f, 0.1f}};
    uint32_t complete = 0;
    rs_tilemap_insert(&a, &fx.pool, &k_update, 0.1, 0.1, near, 1, fx.marks, &complete);
    assert_int_equal(complete, 1);
    const int32_t hit = rs_tilemap_get(&a, &fx.pool, rs_lomap_cell_x(&a.frame, near[0].x_m), rs_lomap_cell_y(&a.frame, near[0].y_m));
    assert_int_equal(hit, 4);
    rs_tilemap_share(&b, &a, &fx.pool);

    /* A scan across the whole map needs far more than the two tiles left. */
    rs_point2f_t wide[BEAMS];
    for (uint32_t k = 0; k < BEAMS; ++k) {
        wide[k].x_m = (float)(4.9 * cos(k * 0.07));
        wide[k].y_m = (float)(3.6 * sin(k * 0.07));
    }
    rs_tilemap_insert(&b, &fx.pool, &k_update, 0.0, 0.0, wide, BEAMS, fx.marks, &complete);
    assert_int_equal(complete, 0);
    assert_marks_clear(&fx);
    assert_int_equal(fx.pool.free_count, 0);
    /* a still holds exactly its one scan. */
    assert_int_equal(rs_tilemap_get(&a, &fx.pool, rs_lomap_cell_x(&a.frame, near[0].x_m), rs_lomap_cell_y(&a.frame, near[0].y_m)), 4);
    assert_int_equal(rs_tilemap_get(&a, &fx.pool, rs_lomap_cell_x(&a.frame, 4.0), rs_lomap_cell_y(&a.frame, 0.0)), 0);
    /* Replacing the partial map by a's copy returns its tiles. */
    rs_tilemap_share(&b, &a, &fx.pool);
    assert_int_equal(rs_tile_pool_used(&fx.pool), 1);
    assert_int_equal(rs_tile_pool_init(&fx.pool, 1u, &fx.arena), RS_ERR_BAD_CONFIG);
    fixture_close(&fx);
}

static void test_tilemap_renders_as_the_dense_map(void **state)
{
    (void)state;
    fixture_t fx;
    fixture_open(&fx, 1u + rs_tilemap_max_tiles(W, H));
    rs_tilemap_t t;
    rs_lomap_t d;
    open_filled_pair(&fx, &t, &d, 15u);
    const float resolutions[2] = {0.05f, 0.12f}; /* the map's own, and coarser */
    for (int r = 0; r < 2; ++r) {
        double box_t[4] = {INFINITY, INFINITY, -INFINITY, -INFINITY}, box_d[4] = {INFINITY, INFINITY, -INFINITY, -INFINITY};
        rs_grid_view_t v = rs_tilemap_view(&t, &fx.pool);
        rs_grid_extend_bounds(&v, box_t);
        rs_lomap_extend_bounds(&d, box_d);
        assert_memory_equal(box_t, box_d, sizeof box_t);
        rs_map_raster_t rt, rd;
        memset(&rt, 0, sizeof rt);
        assert_int_equal(rs_lomap_box_to_raster(box_t, resolutions[r], 2, &rt), RS_OK);
        rd = rt;
        const size_t cells = (size_t)rt.width * rt.height;
        rt.cells = malloc(cells);
        rd.cells = malloc(cells);
        rt.scratch = malloc(cells * sizeof(int16_t));
        rd.scratch = malloc(cells * sizeof(int16_t));
        assert_int_equal(rs_grid_render(&v, &rt), RS_OK);
        assert_int_equal(rs_lomap_render(&d, &rd), RS_OK);
        assert_memory_equal(rt.cells, rd.cells, cells);
        size_t occupied = 0;
        for (size_t i = 0; i < cells; ++i) occupied += rt.cells[i] == 0u;
        assert_true(occupied > 100u);
        free(rt.cells);
        free(rd.cells);
        free(rt.scratch);
        free(rd.scratch);
    }
    fixture_close(&fx);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_tilemap_insert_matches_dense_map),
        cmocka_unit_test(test_tilemap_share_copies_on_write),
        cmocka_unit_test(test_tilemap_release_returns_every_tile),
        cmocka_unit_test(test_tilemap_reports_a_dry_pool_and_spares_the_others),
        cmocka_unit_test(test_tilemap_renders_as_the_dense_map),
    };
    return cmocka_run_group_tests_name("tilemap", tests, NULL, NULL);
}

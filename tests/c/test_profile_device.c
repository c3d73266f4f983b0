/* Device runtime: stored profile survives a reboot, a commit switches at the next scan, capacities
 * beyond the arena are refused before anything is stored. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "rangeslam/rs_crc32.h"
#include "rangeslam/rs_profile.h"
#include "rsdrv/rs_device.h"
#include "rsrt/blockdev.h"
#include "rshost/sim_world.h"

#define ARENA (2u << 20)

static uint8_t g_flash[2 * 4096];
static rs_nor_emu_t g_nor;
static rs_device_t g_dev;
static rs_device_config_t g_cfg;

static void small_board(rs_config_t *c)
{
    rs_config_default(c);
    c->max_beams = 800;
    c->max_nodes = 200;
    c->max_constraints = 512;
    c->max_stored_points = 16384;
    c->submaps.max_cells_side = 128;
    c->filter.max_range_m = 12.0f;
}

static void boot(void)
{
    static uint8_t *arena;
    if (arena == NULL) {
        arena = malloc(ARENA);
    }
    memset(&g_cfg, 0, sizeof g_cfg);
    g_cfg.sensor_id = RS_SENSOR_SIM_LIDAR;
    g_cfg.arena = arena;
    g_cfg.arena_bytes = ARENA;
    g_cfg.flash = &g_nor.dev;
    small_board(&g_cfg.board_default);
    assert_int_equal(rs_device_init(&g_dev, &g_cfg), RS_OK);
}

static rs_status_t req(const uint8_t *m, size_t n, uint8_t *rsp)
{
    return rs_device_handle(&g_dev, m, n, 0, rsp, RS_LINK_MAX_MESSAGE);
}

/* PUT + COMMIT of blob; returns the COMMIT response's first byte. */
static uint8_t push(const uint8_t *blob, size_t len)
{
    uint8_t m[RS_LINK_MAX_MESSAGE];
    uint8_t rsp[RS_LINK_MAX_MESSAGE];
    for (size_t off = 0; off < len; off += 128) {
        size_t n = len - off < 128 ? len - off : 128;
        m[0] = RS_LINK_PUT;
        m[1] = 1;
        m[2] = (uint8_t)off;
        m[3] = (uint8_t)(off >> 8);
        m[4] = (uint8_t)len;
        m[5] = (uint8_t)(len >> 8);
        memcpy(m + 6, blob + off, n);
        assert_int_equal(req(m, 6 + n, rsp), 6);
    }
    uint32_t crc = rs_crc32(0, blob, len);
    uint8_t c[8] = {RS_LINK_COMMIT, 2, (uint8_t)len, (uint8_t)(len >> 8), (uint8_t)crc, (uint8_t)(crc >> 8),
                    (uint8_t)(crc >> 16), (uint8_t)(crc >> 24)};
    req(c, sizeof c, rsp);
    return rsp[0] == RS_LINK_NACK ? rsp[3] : 0;
}

static void feed(rs_sim_t *sim, uint32_t n)
{
    rs_scan_t scan;
    rs_pose2_t truth;
    for (uint32_t i = 0; i < n && rs_sim_next(sim, &scan, &truth); ++i) {
        rs_status_t st = rs_device_add_scan(&g_dev, &scan, &truth, NULL);
        assert_true(st >= 0 || st == RS_ERR_BAD_INPUT);
    }
}

static void test_committed_profile_switches_at_scan_boundary_and_survives_reboot(void **state)
{
    (void)state;
    rs_nor_emu_init(&g_nor, g_flash, 4096, 2, 0xFF);
    boot();
    rs_device_status_t st;
    rs_device_get_status(&g_dev, &st);
    assert_int_equal(st.source, RS_LINK_SOURCE_DEFAULT);
    assert_int_equal(st.generation, 1);

    rs_sim_t sim;
    rs_sim_init(&sim, 10.0, 1, 7);
    feed(&sim, 40);
    rs_device_get_status(&g_dev, &st);
    assert_int_equal(st.slam.beams_out_of_range, 0);

    rs_config_t p = g_cfg.board_default;
    p.filter.max_range_m = 2.0f;
    uint8_t blob[RS_PROFILE_MAX_BYTES];
    rs_status_t n = rs_profile_encode(&p, RS_SENSOR_SIM_LIDAR, 1, 0, blob, sizeof blob);
    assert_true(n > 0);
    assert_int_equal(push(blob, (size_t)n), 0);
    rs_device_get_status(&g_dev, &st);
    assert_int_equal(st.running_seq, 1); /* INFO reports it at once */
    assert_int_equal(st.active_seq, 0);  /* the core switches at the next scan */
    assert_int_equal(st.pending, 1);
    feed(&sim, 40);
    rs_device_get_status(&g_dev, &st);
    assert_int_equal(st.generation, 2);
    assert_int_equal(st.active_seq, 1);
    assert_int_equal(st.pending, 0);
    assert_float_equal(g_dev.active.filter.max_range_m, 2.0f, 0.0f);
    assert_true(st.slam.beams_out_of_range > st.slam.beams_in / 4); /* the new range limit bites */

    boot(); /* reboot: the stored profile runs */
    rs_device_get_status(&g_dev, &st);
    assert_int_equal(st.source, RS_LINK_SOURCE_STORED);
    assert_int_equal(st.active_seq, 1);
    assert_float_equal(g_dev.active.filter.max_range_m, 2.0f, 0.0f);
}

static void test_profile_beyond_the_arena_is_refused_before_storing(void **state)
{
    (void)state;
    rs_nor_emu_init(&g_nor, g_flash, 4096, 2, 0xFF);
    boot();
    uint64_t programmed = g_nor.bytes_programmed;
    rs_config_t p = g_cfg.board_default;
    p.max_nodes = 400000; /* far beyond 2 MiB */
    uint8_t blob[RS_PROFILE_MAX_BYTES];
    rs_status_t n = rs_profile_encode(&p, RS_SENSOR_SIM_LIDAR, 1, 0, blob, sizeof blob);
    assert_int_equal(push(blob, (size_t)n), RS_LINK_NACK_NO_MEMORY);
    assert_int_equal(g_nor.bytes_programmed, programmed);
    rs_device_get_status(&g_dev, &(rs_device_status_t){0});
    assert_int_equal(g_dev.pending, 0);
    assert_int_equal(g_dev.running_source, RS_LINK_SOURCE_DEFAULT);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_committed_profile_switches_at_scan_boundary_and_survives_reboot),
        cmocka_unit_test(test_profile_beyond_the_arena_is_refused_before_storing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

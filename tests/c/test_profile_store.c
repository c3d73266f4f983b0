/* A/B profile store: slot choice, wrap-around, idempotence, and power loss at every byte of every
 * erase and program never leaves the device without a valid profile. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "rangeslam/rs_config.h"
#include "rangeslam/rs_profile.h"
#include "rangeslam/rs_profile_store.h"
#include "rsrt/blockdev.h"

#define BLOCK 1024u
#define BLOCKS 2u

static uint8_t g_mem[BLOCK * BLOCKS];
static uint8_t g_scratch[RS_PROFILE_MAX_BYTES];

/* A distinct, valid profile per (seq, variant); `all` makes it ~570 bytes instead of ~50. */
static size_t make_profile(uint8_t *buf, uint32_t seq, uint32_t variant, int all)
{
    rs_config_t cfg;
    rs_config_default(&cfg);
    cfg.filter.max_range_m = 5.0f + (float)(variant % 20u);
    cfg.submaps.num_range_data = 40u + variant;
    rs_status_t n = rs_profile_encode(&cfg, RS_SENSOR_LD06, seq, all ? RS_PROFILE_FLAG_ALL_KEYS : 0, buf,
                                      RS_PROFILE_MAX_BYTES);
    assert_true(n > 0);
    return (size_t)n;
}

static uint32_t loaded_seq(const rs_profile_store_t *st, uint8_t *out, size_t *len)
{
    rs_status_t n = rs_profile_store_load(st, out, RS_PROFILE_MAX_BYTES);
    assert_true(n > 0);
    rs_profile_header_t h;
    assert_int_equal(rs_profile_check(out, (size_t)n, &h), n);
    *len = (size_t)n;
    return h.seq;
}

static void test_fresh_flash_has_no_profile_then_writes_alternate_slots(void **state)
{
    (void)state;
    rs_nor_emu_t emu;
    rs_nor_emu_init(&emu, g_mem, BLOCK, BLOCKS, 0xFF);
    rs_profile_store_t st;
    assert_int_equal(rs_profile_store_init(&st, &emu.dev, 0), RS_OK);
    uint8_t out[RS_PROFILE_MAX_BYTES];
    assert_int_equal(rs_profile_store_load(&st, out, sizeof out), RS_ERR_NOT_FOUND);

    uint8_t blob[RS_PROFILE_MAX_BYTES];
    rs_profile_slot_state_t s;
    for (uint32_t seq = 1; seq <= 4; ++seq) {
        size_t n = make_profile(blob, seq, seq, 0);
        assert_int_equal(rs_profile_store_write(&st, blob, n, g_scratch), (rs_status_t)n);
        assert_int_equal(rs_profile_store_scan(&st, g_scratch, &s), RS_OK);
        assert_int_equal(s.newest, (int32_t)((seq - 1u) % 2u)); /* A, B, A, B */
        size_t len = 0;
        assert_int_equal(loaded_seq(&st, out, &len), seq);
        assert_memory_equal(out, blob, n);
    }
    assert_int_equal(s.valid[0], 1);
    assert_int_equal(s.seq[0], 3);
    assert_int_equal(emu.overprogram, 0);
}

static void test_stale_sequence_is_refused_without_touching_flash(void **state)
{
    (void)state;
    rs_nor_emu_t emu;
    rs_nor_emu_init(&emu, g_mem, BLOCK, BLOCKS, 0xFF);
    rs_profile_store_t st;
    assert_int_equal(rs_profile_store_init(&st, &emu.dev, 0), RS_OK);
    uint8_t blob[RS_PROFILE_MAX_BYTES];
    size_t n = make_profile(blob, 10, 1, 0);
    assert_int_equal(rs_profile_store_write(&st, blob, n, g_scratch), (rs_status_t)n);
    uint64_t erased = emu.bytes_erased;
    uint64_t programmed = emu.bytes_programmed;

    n = make_profile(blob, 9, 2, 0);
    assert_int_equal(rs_profile_store_write(&st, blob, n, g_scratch), RS_ERR_STATE);
    n = make_profile(blob, 10, 2, 0); /* same seq, other content */
    assert_int_equal(rs_profile_store_write(&st, blob, n, g_scratch), RS_ERR_STATE);
    n = make_profile(blob, 10, 1, 0); /* the very same record: idempotent */
    assert_int_equal(rs_profile_store_write(&st, blob, n, g_scratch), 0);
    blob[30] ^= 0x10;
    assert_int_equal(rs_profile_store_write(&st, blob, n, g_scratch), RS_ERR_CRC);
    assert_int_equal(emu.bytes_erased, erased);
    assert_int_equal(emu.bytes_programmed, programmed);
}

static void test_sequence_wrap_around_newest_wins(void **state)
{
    (void)state;
    rs_nor_emu_t emu;
    rs_nor_emu_init(&emu, g_mem, BLOCK, BLOCKS, 0xFF);
    rs_profile_store_t st;
    assert_int_equal(rs_profile_store_init(&st, &emu.dev, 0), RS_OK);
    uint8_t blob[RS_PROFILE_MAX_BYTES];
    uint8_t out[RS_PROFILE_MAX_BYTES];
    size_t n = make_profile(blob, 0xFFFFFFFEu, 1, 0);
    assert_true(rs_profile_store_write(&st, blob, n, g_scratch) > 0);
    n = make_profile(blob, 0xFFFFFFFFu, 2, 0);
    assert_true(rs_profile_store_write(&st, blob, n, g_scratch) > 0);
    n = make_profile(blob, 0u, 3, 0);
    assert_true(rs_profile_store_write(&st, blob, n, g_scratch) > 0);
    size_t len = 0;
    assert_int_equal(loaded_seq(&st, out, &len), 0u);
    n = make_profile(blob, 0xFFFFFFFFu, 4, 0); /* now older than 0 */
    assert_int_equal(rs_profile_store_write(&st, blob, n, g_scratch), RS_ERR_STATE);
}

static void test_program_unit_pads_record_and_init_checks_geometry(void **state)
{
    (void)state;
    rs_nor_emu_t emu;
    rs_nor_emu_init(&emu, g_mem, BLOCK, BLOCKS, 0xFF);
    emu.dev.prog_bytes = 16;
    rs_profile_store_t st;
    assert_int_equal(rs_profile_store_init(&st, &emu.dev, 0), RS_OK);
    uint8_t blob[RS_PROFILE_MAX_BYTES];
    size_t n = make_profile(blob, 1, 1, 0);
    assert_int_equal(n % 16u, 8u); /* so padding is exercised */
    assert_int_equal(rs_profile_store_write(&st, blob, n, g_scratch), (rs_status_t)n);
    assert_int_equal(emu.bytes_programmed, (n + 15u) / 16u * 16u);

    assert_int_equal(rs_profile_store_init(&st, &emu.dev, 1), RS_ERR_INVALID_ARG); /* one block left */
    emu.dev.prog_bytes = 24; /* does not divide RS_PROFILE_MAX_BYTES */
    assert_int_equal(rs_profile_store_init(&st, &emu.dev, 0), RS_ERR_INVALID_ARG);
    emu.dev.prog_bytes = 1;
    emu.dev.block_bytes = 512;
    assert_int_equal(rs_profile_store_init(&st, &emu.dev, 0), RS_ERR_INVALID_ARG);
    emu.dev.block_bytes = BLOCK;
    emu.dev.erase = NULL;
    assert_int_equal(rs_profile_store_init(&st, &emu.dev, 0), RS_ERR_INVALID_ARG);
}

/* Initial contents of the slot that is not live when the interrupted write starts. */
enum other_slot { OTHER_ERASED, OTHER_OLDER, OTHER_GARBAGE, OTHER_MODES };

static uint64_t g_states;

/* Power fails at every byte of the erase and program of one write; after each cut the device
 * "reboots" and must load the new record when it is completely in flash and the old one
 * otherwise, and a later write must succeed and win. */
static void power_cut_sweep(uint32_t old_seq, enum other_slot other, int all_keys)
{
    uint8_t image[BLOCK * BLOCKS];
    uint8_t old_blob[RS_PROFILE_MAX_BYTES];
    uint8_t new_blob[RS_PROFILE_MAX_BYTES];
    uint8_t next_blob[RS_PROFILE_MAX_BYTES];
    uint8_t out[RS_PROFILE_MAX_BYTES];
    rs_nor_emu_t emu;
    rs_profile_store_t st;

    /* Build the starting image: old record live in one slot, `other` in the other one. */
    rs_nor_emu_init(&emu, g_mem, BLOCK, BLOCKS, 0xFF);
    assert_int_equal(rs_profile_store_init(&st, &emu.dev, 0), RS_OK);
    if (other == OTHER_OLDER) {
        size_t n0 = make_profile(old_blob, old_seq - 1u, 7, all_keys);
        assert_true(rs_profile_store_write(&st, old_blob, n0, g_scratch) > 0);
    }
    size_t old_n = make_profile(old_blob, old_seq, 1, all_keys);
    assert_true(rs_profile_store_write(&st, old_blob, old_n, g_scratch) > 0);
    rs_profile_slot_state_t s;
    assert_int_equal(rs_profile_store_scan(&st, g_scratch, &s), RS_OK);
    if (other == OTHER_GARBAGE) {
        uint8_t *slot = g_mem + (size_t)(1 - s.newest) * BLOCK;
        uint32_t x = 12345u;
        for (uint32_t i = 0; i < BLOCK; ++i) {
            x = x * 1103515245u + 12345u;
            slot[i] = (uint8_t)(x >> 16);
        }
    }
    memcpy(image, g_mem, sizeof image);

    size_t new_n = make_profile(new_blob, old_seq + 1u, 2, all_keys);
    size_t next_n = make_profile(next_blob, old_seq + 2u, 3, all_keys);
    uint64_t total_ops = BLOCK + new_n; /* one erase of a block, then the record */
    for (uint64_t cut = 0; cut <= total_ops; ++cut) {
        for (int32_t glitch = 0; glitch <= 1; ++glitch) {
            memcpy(g_mem, image, sizeof image);
            rs_nor_emu_init(&emu, g_mem, BLOCK, BLOCKS, 0xFF);
            memcpy(g_mem, image, sizeof image);
            rs_nor_emu_schedule_cut(&emu, (int64_t)cut, glitch, (uint32_t)(cut * 2654435761u + 1u));
            assert_int_equal(rs_profile_store_init(&st, &emu.dev, 0), RS_OK);
            rs_status_t w = rs_profile_store_write(&st, new_blob, new_n, g_scratch);
            assert_true(cut < total_ops ? w == RS_ERR_IO : w == (rs_status_t)new_n);

            /* The record is committed once its last byte is in flash, which can be before the
             * last program step: bytes equal to 0xFF (erased) need no programming. */
            int complete = memcmp(g_mem, new_blob, new_n) == 0 || memcmp(g_mem + BLOCK, new_blob, new_n) == 0;
            assert_true(cut >= total_ops ? complete : cut + 8u >= total_ops || !complete);
            rs_nor_emu_schedule_cut(&emu, -1, 0, 0); /* reboot */
            size_t len = 0;
            uint32_t seq = loaded_seq(&st, out, &len);
            if (complete) {
                assert_int_equal(seq, old_seq + 1u);
                assert_memory_equal(out, new_blob, new_n);
            } else {
                assert_int_equal(seq, old_seq);
                assert_memory_equal(out, old_blob, old_n);
            }
            /* and the device can still commit after the cut */
            assert_int_equal(rs_profile_store_write(&st, next_blob, next_n, g_scratch), (rs_status_t)next_n);
            assert_int_equal(loaded_seq(&st, out, &len), old_seq + 2u);
            g_states++;
        }
    }
}

static void test_power_loss_at_every_byte_keeps_a_valid_profile(void **state)
{
    (void)state;
    g_states = 0;
    const uint32_t seqs[] = {5u, 0xFFFFFFFFu}; /* the second write wraps the sequence to 0 */
    for (uint32_t i = 0; i < 2; ++i) {
        for (int other = 0; other < OTHER_MODES; ++other) {
            for (int all = 0; all <= 1; ++all) {
                power_cut_sweep(seqs[i], (enum other_slot)other, all);
            }
        }
    }
    printf("profile store: %llu power-cut states tried, every one kept a valid profile\n",
           (unsigned long long)g_states);
    assert_true(g_states > 20000u);
}

static void test_file_backend_keeps_the_profile_across_reopen(void **state)
{
    (void)state;
    char path[] = "/tmp/rs_profile_store_XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    close(fd);
    unlink(path); /* the backend creates it erased */
    rs_blockdev_file_t bd;
    assert_int_equal(rs_blockdev_file_open(&bd, path, 4096, 2), RS_OK);
    rs_profile_store_t st;
    assert_int_equal(rs_profile_store_init(&st, &bd.dev, 0), RS_OK);
    uint8_t blob[RS_PROFILE_MAX_BYTES];
    uint8_t out[RS_PROFILE_MAX_BYTES];
    assert_int_equal(rs_profile_store_load(&st, out, sizeof out), RS_ERR_NOT_FOUND);
    size_t n = make_profile(blob, 3, 1, 1);
    assert_int_equal(rs_profile_store_write(&st, blob, n, g_scratch), (rs_status_t)n);
    rs_blockdev_file_close(&bd);
    assert_int_equal(rs_blockdev_file_open(&bd, path, 4096, 2), RS_OK);
    size_t len = 0;
    assert_int_equal(loaded_seq(&st, out, &len), 3);
    assert_memory_equal(out, blob, n);
    rs_blockdev_file_close(&bd);
    /* A two-block file from an older build grows by one erased block (the key's), slots intact. */
    assert_int_equal(rs_blockdev_file_open(&bd, path, 4096, 3), RS_OK);
    assert_int_equal(loaded_seq(&st, out, &len), 3);
    uint8_t third[16];
    assert_int_equal(bd.dev.read(bd.dev.context, 2, 0, third, sizeof third), RS_OK);
    for (size_t i = 0; i < sizeof third; ++i) {
        assert_int_equal(third[i], 0xFF);
    }
    rs_blockdev_file_close(&bd);
    assert_int_equal(rs_blockdev_file_open(&bd, path, 4096, 2), RS_ERR_BAD_INPUT); /* larger: other geometry */
    assert_int_equal(rs_blockdev_file_open(&bd, path, 1000, 3), RS_ERR_BAD_INPUT); /* not whole blocks */
    unlink(path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fresh_flash_has_no_profile_then_writes_alternate_slots),
        cmocka_unit_test(test_stale_sequence_is_refused_without_touching_flash),
        cmocka_unit_test(test_sequence_wrap_around_newest_wins),
        cmocka_unit_test(test_program_unit_pads_record_and_init_checks_geometry),
        cmocka_unit_test(test_power_loss_at_every_byte_keeps_a_valid_profile),
        cmocka_unit_test(test_file_backend_keeps_the_profile_across_reopen),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/*
 * MCU firmware: the LD06 stream on one UART feeds the core through rs_device; the profile link
 * (COBS frames) runs on the other UART; profiles persist in the board's A/B slots. No heap: every
 * object is static and the SLAM arena is the board's dedicated RAM (section .arena).
 */
#include <string.h>

#include "bsp.h"
#include "rangeslam/rs_config.h"
#include "rs_board.h"
#include "rsdrv/rs_device.h"
#include "rsdrv/rs_ld06.h"
#include "rsdrv/rs_link_frame.h"

typedef struct board_param {
    const char *name;
    double value;
} board_param_t;

static uint8_t g_arena[RS_BOARD_ARENA_BYTES] __attribute__((section(".arena"), aligned(16)));
static rs_device_t g_dev;
static rs_ld06_t g_lidar;
static rs_link_deframer_t g_deframer;
static rs_device_config_t g_cfg;

static void fatal(void)
{
    for (;;) {
    }
}

static void serve_control(void)
{
    uint8_t in[64];
    size_t n = rs_bsp_uart_read(RS_BSP_UART_CONTROL, in, sizeof in);
    const uint8_t *p = in;
    while (n > 0) {
        uint8_t msg[RS_LINK_MAX_MESSAGE];
        rs_status_t len = rs_link_deframer_feed(&g_deframer, &p, &n, msg, sizeof msg);
        if (len <= 0) {
            continue;
        }
        uint8_t rsp[RS_LINK_MAX_MESSAGE];
        rs_status_t r = rs_device_handle(&g_dev, msg, (size_t)len, rs_bsp_now_us(), rsp, sizeof rsp);
        if (r > 0) {
            uint8_t frame[RS_LINK_MAX_FRAME];
            rs_status_t f = rs_link_frame_encode(rsp, (size_t)r, frame, sizeof frame);
            if (f > 0) {
                rs_bsp_uart_write(RS_BSP_UART_CONTROL, frame, (size_t)f);
            }
        }
    }
}

static void serve_sensor(void)
{
    uint8_t in[128];
    size_t n = rs_bsp_uart_read(RS_BSP_UART_SENSOR, in, sizeof in);
    const uint8_t *p = in;
    uint64_t now = rs_bsp_now_us();
    while (n > 0) {
        size_t used = 0;
        rs_status_t st = rs_ld06_feed(&g_lidar, p, n, now, &used);
        if (st == 1) {
            rs_scan_t scan;
            rs_ld06_get_scan(&g_lidar, &scan);
            (void)rs_device_add_scan(&g_dev, &scan, NULL, NULL);
        }
        if (used == 0 && st != 1) {
            break;
        }
        p += used;
        n -= used;
    }
}

int main(void)
{
    static const board_param_t params[] = RS_BOARD_DEFAULT_PROFILE;
    rs_bsp_init();
    rs_config_default(&g_cfg.board_default);
    for (const board_param_t *q = params; q->name != NULL; ++q) {
        if (rs_config_set(&g_cfg.board_default, q->name, q->value) != RS_OK) {
            fatal();
        }
    }
    g_cfg.sensor_id = RS_BOARD_SENSOR_ID;
    g_cfg.arena = g_arena;
    g_cfg.arena_bytes = sizeof g_arena;
    g_cfg.flash = rs_bsp_profile_flash();
    if (rs_device_init(&g_dev, &g_cfg) != RS_OK) {
        fatal();
    }
    rs_ld06_init(&g_lidar, NULL);
    rs_link_deframer_init(&g_deframer);
    for (;;) {
        serve_sensor();
        serve_control();
    }
}

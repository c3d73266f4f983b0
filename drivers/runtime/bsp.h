/*
 * What the MCU firmware (firmware_main.c) needs from a board: two UARTs, a microsecond clock and
 * the block device of the A/B profile slots. Each MCU board implements it in boards/<b>/bsp/.
 */
#ifndef RS_BSP_H
#define RS_BSP_H

#include "rangeslam/rs_profile_store.h"

#define RS_BSP_UART_SENSOR 0u
#define RS_BSP_UART_CONTROL 1u

/* Clocks, UARTs, the tick. Called once before anything else. */
void rs_bsp_init(void);
/* Non-blocking: copies up to cap received bytes, returns how many. */
size_t rs_bsp_uart_read(uint32_t port, uint8_t *buf, size_t cap);
/* Blocking until every byte is in the transmitter. */
void rs_bsp_uart_write(uint32_t port, const uint8_t *buf, size_t len);
/* Microseconds since rs_bsp_init (wraps after 584 000 years). */
uint64_t rs_bsp_now_us(void);
/* The A/B slots (two erase blocks of at least RS_PROFILE_MAX_BYTES). LENT for ever. */
const rs_blockdev_t *rs_bsp_profile_flash(void);

#endif /* RS_BSP_H */

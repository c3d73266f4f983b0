/*
 * STM32H7B3 board support for the firmware: polled USART1 (LD06) / USART3 (control), SysTick at
 * 1 kHz on the reset clock (HSI 64 MHz), and the A/B profile slots.
 *
 * Register addresses from RM0455. Not yet run on hardware: pin multiplexing and the PLL are left
 * to the bootloader. The profile slots use a NOR-flash emulation in AHB SRAM (.noinit: survives a
 * reset, not a power cut) until the flash-controller driver (FLASH_CR2/SR2, 128-bit programming)
 * is written; the store itself is the same power-loss-tested code either way.
 */
#include <string.h>

#include "bsp.h"

#define REG(addr) (*(volatile uint32_t *)(addr))
#define RCC_BASE 0x58024400u
#define RCC_APB2ENR (RCC_BASE + 0xF0u)
#define RCC_APB1LENR (RCC_BASE + 0xE8u)
#define USART1_BASE 0x40011000u
#define USART3_BASE 0x40004800u
#define USART_CR1 0x00u
#define USART_BRR 0x0Cu
#define USART_ISR 0x1Cu
#define USART_RDR 0x24u
#define USART_TDR 0x28u
#define ISR_RXNE (1u << 5)
#define ISR_TXE (1u << 7)
#define SYST_CSR 0xE000E010u
#define SYST_RVR 0xE000E014u
#define HSI_HZ 64000000u

static volatile uint64_t g_ms;

void SysTick_Handler(void);
void SysTick_Handler(void) { g_ms++; }

static uint32_t uart_base(uint32_t port) { return port == RS_BSP_UART_SENSOR ? USART1_BASE : USART3_BASE; }

static void uart_init(uint32_t base, uint32_t baud)
{
    REG(base + USART_CR1) = 0;
    REG(base + USART_BRR) = (HSI_HZ + baud / 2u) / baud;
    REG(base + USART_CR1) = (1u << 0) | (1u << 2) | (1u << 3); /* UE, RE, TE */
}

void rs_bsp_init(void)
{
    REG(RCC_APB2ENR) |= 1u << 4;   /* USART1EN */
    REG(RCC_APB1LENR) |= 1u << 18; /* USART3EN */
    uart_init(USART1_BASE, 230400u);
    uart_init(USART3_BASE, 115200u);
    REG(SYST_RVR) = HSI_HZ / 1000u - 1u;
    REG(SYST_CSR) = 7u; /* processor clock, interrupt, enable */
}

size_t rs_bsp_uart_read(uint32_t port, uint8_t *buf, size_t cap)
{
    uint32_t base = uart_base(port);
    size_t n = 0;
    while (n < cap && (REG(base + USART_ISR) & ISR_RXNE) != 0u) {
        buf[n++] = (uint8_t)REG(base + USART_RDR);
    }
    return n;
}

void rs_bsp_uart_write(uint32_t port, const uint8_t *buf, size_t len)
{
    uint32_t base = uart_base(port);
    for (size_t i = 0; i < len; ++i) {
        while ((REG(base + USART_ISR) & ISR_TXE) == 0u) {
        }
        REG(base + USART_TDR) = buf[i];
    }
}

uint64_t rs_bsp_now_us(void)
{
    return g_ms * 1000u;
}

/* ---- A/B slots: NOR semantics (erase to 0xFF, program clears bits) in AHB SRAM ---- */
#define SLOT_BYTES 8192u
#define SLOTS 3u /* A, B, and the profile-signing key (rs_device.h) */
static uint8_t g_slots[SLOTS][SLOT_BYTES] __attribute__((section(".noinit")));

static rs_status_t slot_read(void *ctx, uint32_t block, uint32_t off, void *buf, uint32_t n)
{
    (void)ctx;
    RS_VERIFY(block < SLOTS && off <= SLOT_BYTES && n <= SLOT_BYTES - off, RS_ERR_INVALID_ARG);
    memcpy(buf, &g_slots[block][off], n);
    return RS_OK;
}

static rs_status_t slot_prog(void *ctx, uint32_t block, uint32_t off, const void *buf, uint32_t n)
{
    (void)ctx;
    RS_VERIFY(block < SLOTS && off <= SLOT_BYTES && n <= SLOT_BYTES - off, RS_ERR_INVALID_ARG);
    const uint8_t *src = (const uint8_t *)buf;
    for (uint32_t i = 0; i < n; ++i) {
        g_slots[block][off + i] &= src[i];
    }
    return RS_OK;
}

static rs_status_t slot_erase(void *ctx, uint32_t block)
{
    (void)ctx;
    RS_VERIFY(block < SLOTS, RS_ERR_INVALID_ARG);
    memset(g_slots[block], 0xFF, SLOT_BYTES);
    return RS_OK;
}

static const rs_blockdev_t k_flash = {NULL, slot_read, slot_prog, slot_erase, NULL, SLOT_BYTES, SLOTS, 1u};

const rs_blockdev_t *rs_bsp_profile_flash(void) { return &k_flash; }

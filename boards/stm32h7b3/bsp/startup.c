/* STM32H7B3 start-up: vector table, .data copy, .bss clear, FPU on, then main. */
#include <stdint.h>

extern uint32_t _estack, _sidata, _sdata, _edata, _sbss, _ebss;
int main(void);
void Reset_Handler(void);
void SysTick_Handler(void);

static void default_handler(void)
{
    for (;;) {
    }
}

void Reset_Handler(void)
{
    uint32_t *src = &_sidata;
    for (uint32_t *dst = &_sdata; dst < &_edata;) {
        *dst++ = *src++;
    }
    for (uint32_t *dst = &_sbss; dst < &_ebss;) {
        *dst++ = 0;
    }
    /* CP10/CP11 full access: the core and the math library use the FPU. */
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20;
    (void)main();
    default_handler();
}

typedef void (*vector_t)(void);

/* Core exceptions only; peripheral interrupts are not used (the UARTs are polled). */
__attribute__((section(".isr_vector"), used)) static const vector_t k_vectors[16] = {
    (vector_t)(uintptr_t)&_estack, Reset_Handler, default_handler, default_handler, default_handler,
    default_handler, default_handler, 0, 0, 0, 0, default_handler, default_handler, 0, default_handler,
    SysTick_Handler,
};

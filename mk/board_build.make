# Cross builds of one board (run by `make BOARD=<name> size|firmware` in mk/profiles.mk; not
# included by the top Makefile). The board's toolchain and budget come from the generated
# $(BUILD)/gen/$(BOARD)/board.mk (mk/board_header.py reads boards/$(BOARD)/board.toml).
SHELL := /bin/bash
BUILD ?= build
GEN := $(BUILD)/gen/$(BOARD)
include $(GEN)/board.mk

BB := $(BUILD)/boards/$(BOARD)
CSTD := -std=c11 -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -ffp-contract=off
INCS := -Ilib/include -Ilib/src -Idrivers/include -Idrivers/runtime -Idrivers/runtime/linux/include \
	-Ihost_tools/native/include -I$(GEN) -I$(BUILD)/deps/monocypher
CFLAGS := $(CSTD) $(BOARD_CFLAGS) $(INCS)

CORE_SRCS := $(sort $(shell find lib/src -name '*.c'))
# Monocypher's sources are fetched by the top Makefile (mk/monocypher.mk) before this runs.
LINK_SRCS := $(sort $(wildcard drivers/src/link/*.c)) drivers/src/runtime/device.c $(BUILD)/deps/monocypher/monocypher.c
PARSER_SRCS := drivers/src/proto/ld06.c drivers/src/proto/common.c

ifeq ($(BOARD_KIND),mcu)
# The core, the A/B store, the LD06 parser and the link against the board's minimal BSP.
SRCS := $(CORE_SRCS) $(LINK_SRCS) $(PARSER_SRCS) drivers/runtime/firmware_main.c \
	$(sort $(wildcard boards/$(BOARD)/bsp/*.c))
IMAGE := $(BB)/firmware.elf
LDFLAGS := $(BOARD_LDFLAGS) -T$(BOARD_LDSCRIPT) -Wl,-Map=$(BB)/firmware.map
LDLIBS := -lm
RAM_EXTRA := 0
else
# rangeslamd and everything it links, without libusb (no cross libusb: usb:// answers
# "not supported" on this build).
SRCS := $(CORE_SRCS) $(LINK_SRCS) $(filter-out drivers/src/link/% drivers/src/runtime/% drivers/src/transport/usb.c,\
	$(sort $(shell find drivers/src -name '*.c'))) drivers/runtime/transport_no_usb.c \
	$(sort $(wildcard drivers/runtime/linux/*.c host_tools/native/src/sim_*.c))
IMAGE := $(BB)/rangeslamd
CFLAGS += -D_DEFAULT_SOURCE
LDFLAGS := $(BOARD_LDFLAGS)
LDLIBS := -lm
# rangeslamd allocates the arena at start-up: it counts against the RAM budget too.
RAM_EXTRA := $(BOARD_ARENA_BYTES)
endif

OBJS := $(patsubst %.c,$(BB)/obj/%.o,$(sort $(SRCS)))

.PHONY: image size
image: $(IMAGE)

$(BB)/obj/%.o: %.c $(GEN)/rs_board.h $(wildcard lib/include/rangeslam/*.h lib/src/internal/*.h drivers/include/rsdrv/*.h drivers/runtime/*.h drivers/runtime/linux/include/rsrt/*.h)
	@mkdir -p $(dir $@)
	@$(BOARD_CC) $(CFLAGS) -c $< -o $@

$(IMAGE): $(OBJS) $(BOARD_LDSCRIPT)
	@mkdir -p $(dir $@)
	$(BOARD_CC) $(OBJS) -o $@ $(LDFLAGS) $(LDLIBS)
	@if nm -u $(filter $(BB)/obj/lib/%,$(OBJS)) | grep -Ew 'malloc|calloc|realloc|free'; then \
		echo "lib/ references the heap"; exit 1; fi

# text+data live in flash; data+bss in RAM (on MCUs the arena is part of bss, on Linux it is added).
# A budget of 0 = none.
size: $(IMAGE)
	@read -r text data bss <<< "$$($(BOARD_SIZE) -B $(IMAGE) | awk 'NR==2 {print $$1, $$2, $$3}')"; \
	flash=$$((text + data)); ram=$$((data + bss + $(RAM_EXTRA))); \
	printf 'size %s: %s flash %d B (budget %d), RAM %d B (budget %d, arena %d)\n' \
		$(BOARD) $(IMAGE) $$flash $(BOARD_FLASH_BYTES) $$ram $(BOARD_RAM_BYTES) $(BOARD_ARENA_BYTES); \
	if [ $(BOARD_FLASH_BYTES) -gt 0 ] && [ $$flash -gt $(BOARD_FLASH_BYTES) ]; then \
		echo "size $(BOARD): FAIL flash over budget by $$((flash - $(BOARD_FLASH_BYTES))) B"; exit 1; fi; \
	if [ $(BOARD_RAM_BYTES) -gt 0 ] && [ $$ram -gt $(BOARD_RAM_BYTES) ]; then \
		echo "size $(BOARD): FAIL RAM over budget by $$((ram - $(BOARD_RAM_BYTES))) B"; exit 1; fi; \
	echo "size $(BOARD): OK"

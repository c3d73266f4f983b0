# profiles: binary parameter profiles, the A/B store, the profile link, rangeslamd, boards and
# their size budgets. Sources: lib/src/{profile,profile_store,crc32}.c, drivers/src/{link,runtime},
# drivers/runtime/linux/{rangeslamd.c,ctl_port.c,blockdev_*.c,include/rsrt/}, host_tools/native/apps/rs_profile_tool.c,
# boards/<name>/board.toml (+ bsp/ for MCU boards), host_tools/src/rangeslam/profiles/.

BOARD_TOML := boards/$(BOARD)/board.toml
# rangeslamd on the workstation is always built for host_sim; other boards via `make BOARD=x size`.
HOST_BOARD_HEADER := $(BUILD)/gen/host_sim/rs_board.h
APT_EXTRA += gcc-aarch64-linux-gnu gcc-arm-none-eabi libnewlib-arm-none-eabi
TEST_TARGETS += test-boards

$(BUILD)/gen/%/rs_board.h: boards/%/board.toml mk/board_header.py
	@mkdir -p $(dir $@)
	@python3 mk/board_header.py $< --header $@ --mk $(dir $@)board.mk

$(BUILD)/bin/rangeslamd: $(HOST_BOARD_HEADER)
$(BUILD)/bin/rangeslamd: CFLAGS_HOST += -I$(BUILD)/gen/host_sim

.PHONY: size firmware boards test-boards test-profiles profiles-schema

size: ## build BOARD's image and check its flash and RAM use against the board's budget
	@test -f $(BOARD_TOML) || { echo "size: no board file $(BOARD_TOML) (boards: $$(ls boards))"; exit 1; }
	@$(MAKE) --no-print-directory BOARD=$(BOARD) BUILD=$(BUILD) $(BUILD)/gen/$(BOARD)/rs_board.h $(MONOCYPHER_SRC)
	@$(MAKE) --no-print-directory -f mk/board_build.make BOARD=$(BOARD) BUILD=$(BUILD) size

firmware: ## build BOARD's image (rangeslamd for Linux boards, firmware.elf for MCU boards)
	@$(MAKE) --no-print-directory BOARD=$(BOARD) BUILD=$(BUILD) $(BUILD)/gen/$(BOARD)/rs_board.h $(MONOCYPHER_SRC)
	@$(MAKE) --no-print-directory -f mk/board_build.make BOARD=$(BOARD) BUILD=$(BUILD) image

boards: ## build and size-check every board that has its toolchain installed
	@for b in $$(ls boards); do test -f boards/$$b/board.toml || continue; \
		$(MAKE) --no-print-directory BOARD=$$b BUILD=$(BUILD) size || exit 1; done

test-boards: ## cross-build the aarch64 and Cortex-M7 boards and check their budgets (skips without toolchains)
	@for b in rpi4 stm32h7b3; do \
		cc=$$(sed -n 's/^cc *= *"\(.*\)"/\1/p' boards/$$b/board.toml); \
		if ! command -v $$cc >/dev/null; then echo "test-boards: SKIP $$b ($$cc not installed: make deps)"; continue; fi; \
		$(MAKE) --no-print-directory BOARD=$$b BUILD=$(BUILD) size || exit 1; done

test-profiles: $(BUILD)/tests/test_profile_format $(BUILD)/tests/test_profile_store $(BUILD)/tests/test_profile_link $(BUILD)/tests/test_profile_device $(BUILD)/tests/test_profile_signature $(HOST_PROGRAMS) ## profile format, store, link and device tests (C and pytest)
	@for t in $(filter $(BUILD)/tests/%,$^); do $$t || exit 1; done
	@RANGESLAM_BIN_DIR=$(abspath $(BUILD)/bin) $(PY) -m pytest -q tests/python/test_profiles_*.py $(PYTEST_ARGS)

profiles-schema: $(BUILD)/bin/rs_profile_tool ## regenerate the Python mirror of the parameter schema from the C key table
	@$(BUILD)/bin/rs_profile_tool schema --python > host_tools/src/rangeslam/profiles/schema.py
	@echo "wrote host_tools/src/rangeslam/profiles/schema.py"

# Drivers: HIL replay tests, fuzzing and parser benchmarks (the library itself: drivers/drivers.mk).
APT_EXTRA += umockdev libumockdev-dev socat can-utils iproute2 clang-14 libclang-rt-14-dev \
	qemu-system-x86 busybox-static cpio linux-image-amd64

# The USB HIL test links libumockdev when it is installed, else it builds as a stated skip.
UMOCKDEV_FLAGS := $(shell pkg-config --cflags --libs umockdev-1.0 2>/dev/null)
ifneq ($(UMOCKDEV_FLAGS),)
TEST_LDFLAGS_test_drv_usb_umockdev := $(UMOCKDEV_FLAGS) -DRS_HAVE_UMOCKDEV=1 -Wno-strict-prototypes
endif
TEST_LDFLAGS_test_drv_golden := -lm
TEST_LDFLAGS_test_drv_hil_pty := -lm

# ---- HIL: SocketCAN in a QEMU (TCG) VM ----
HIL_DIR := $(BUILD)/hil
HIL_CAN_TEST := $(HIL_DIR)/can_vm_test
CLEAN_EXTRA += $(HIL_DIR)

$(HIL_CAN_TEST): tests/hil/can_vm_test.c $(DRIVERS_LIB) $(LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) $< -o $@ $(DRIVERS_LIB) $(LIB) $(DRIVERS_LDLIBS)

.PHONY: hil-kernel hil-can
hil-kernel: $(HIL_CAN_TEST) ## build the QEMU VM image for the SocketCAN HIL test (kernel, vcan, can-isotp)
	@tests/hil/can_vm.sh build $(HIL_DIR) $(abspath $(HIL_CAN_TEST)); rc=$$?; \
		if [ $$rc = 77 ]; then exit 0; fi; exit $$rc

hil-can: hil-kernel $(BUILD)/bin/rs_decode ## SocketCAN HIL: real kernel vcan + ISO-TP in a TCG VM (skips, saying why, where it cannot run)
	@tests/hil/can_vm.sh run $(HIL_DIR) $(abspath $(BUILD)/bin/rs_decode); rc=$$?; \
		if [ $$rc = 77 ]; then exit 0; fi; exit $$rc

TEST_TARGETS += hil-can

# The profile push over CAN: rangeslamd in the VM serves its link on can0 (kernel slcan on the
# VM's second serial port, a host pty), push-profile on the host talks python-can slcan to it.
HIL_SLCAN_ATTACH := $(HIL_DIR)/slcan_attach

$(HIL_SLCAN_ATTACH): tests/hil/slcan_attach.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) $< -o $@

.PHONY: hil-can-profile
hil-can-profile: $(BUILD)/bin/rangeslamd $(HIL_SLCAN_ATTACH) ## profile push over CAN: push-profile (python-can slcan) -> rangeslamd on kernel SocketCAN + ISO-TP in a TCG VM (skips, saying why, where it cannot run)
	@tests/hil/can_vm.sh build-profile $(HIL_DIR) $(abspath $(BUILD)/bin/rangeslamd) $(abspath $(HIL_SLCAN_ATTACH)); \
		rc=$$?; if [ $$rc = 77 ]; then exit 0; fi; [ $$rc = 0 ] || exit $$rc; \
		$(PY) tests/hil/can_profile_push.py $(HIL_DIR); rc=$$?; if [ $$rc = 77 ]; then exit 0; fi; exit $$rc

TEST_TARGETS += hil-can-profile

# ---- fuzzing (libFuzzer, clang-14) ----
FUZZ_CC ?= clang-14
FUZZ_SECONDS ?= 60
FUZZ_DIR := $(BUILD)/fuzz
FUZZ_FLAGS := -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -std=c11 \
	-Ilib/include -Idrivers/include
FUZZ_PROTO := $(sort $(wildcard drivers/src/proto/*.c))
FUZZ_SENSORS := ld06 rplidar rplidar_express ydlidar_x4 itof tf03_can canscan
FUZZERS := $(FUZZ_SENSORS:%=$(FUZZ_DIR)/fuzz_%) $(FUZZ_DIR)/fuzz_capture $(FUZZ_DIR)/fuzz_candump

$(FUZZ_DIR)/fuzz_capture $(FUZZ_DIR)/fuzz_candump: $(FUZZ_DIR)/fuzz_%: drivers/fuzz/fuzz_%.c $(FUZZ_PROTO) $(DRIVERS_HDRS)
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_FLAGS) $< $(FUZZ_PROTO) -o $@ -lm

$(FUZZ_SENSORS:%=$(FUZZ_DIR)/fuzz_%): $(FUZZ_DIR)/fuzz_%: drivers/fuzz/fuzz_sensor.c $(FUZZ_PROTO) $(DRIVERS_HDRS)
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_FLAGS) -DFUZZ_SENSOR='"$*"' $< $(FUZZ_PROTO) -o $@ -lm

$(FUZZ_DIR)/mkseeds: drivers/fuzz/mkseeds.c drivers/golden/rs_golden.h $(DRIVERS_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) $< -o $@ $(DRIVERS_LIB) -lm

.PHONY: fuzz
FUZZ_JOBS ?= 1
fuzz: $(FUZZERS) $(FUZZ_DIR)/mkseeds ## run every parser fuzzer for FUZZ_SECONDS each (default 60; FUZZ_JOBS in parallel), seeded by the golden captures
	@$(FUZZ_DIR)/mkseeds $(FUZZ_DIR)/seeds
	@printf '%s\n' $(FUZZ_SENSORS) capture candump | xargs -P $(FUZZ_JOBS) -I{} sh -c '\
		f={}; mkdir -p $(FUZZ_DIR)/corpus/$$f; \
		if $(FUZZ_DIR)/fuzz_$$f -max_total_time=$(FUZZ_SECONDS) -print_final_stats=1 -max_len=8192 \
			-artifact_prefix=$(FUZZ_DIR)/$$f- $(FUZZ_DIR)/corpus/$$f $(FUZZ_DIR)/seeds/$$f > $(FUZZ_DIR)/$$f.log 2>&1; then \
			echo "fuzz_$$f: $$(grep -o "stat::number_of_executed_units: *[0-9]*" $(FUZZ_DIR)/$$f.log | grep -o "[0-9]*$$") execs in $(FUZZ_SECONDS) s, corpus $$(ls $(FUZZ_DIR)/corpus/$$f | wc -l) files"; \
		else tail -40 $(FUZZ_DIR)/$$f.log; echo "fuzz_$$f FAILED (log: $(FUZZ_DIR)/$$f.log)"; exit 255; fi'

# ---- parser throughput ----
$(BUILD)/bench/bench_parsers: drivers/bench/bench_parsers.c $(DRIVERS_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) $< -o $@ $(DRIVERS_LIB) -lm

.PHONY: bench-parsers
bench-parsers: $(BUILD)/bench/bench_parsers ## parser throughput vs each sensor's data rate (target >= 100x)
	@$(BUILD)/bench/bench_parsers

BENCH_TARGETS += bench-parsers

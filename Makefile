# rangeslam — one self-documenting Makefile. `make help` lists the targets.
# Component rules live in */*.mk fragments included below; each appends to the shared lists.

.DEFAULT_GOAL := help
SHELL := /bin/bash
ROOT := $(abspath .)
BUILD ?= build
BOARD ?= host_sim
SHARED_DATA ?= $(abspath ../shared/data)
PY := $(ROOT)/.venv/bin/python
export RANGESLAM_ROOT := $(ROOT)
export RANGESLAM_SHARED_DATA := $(SHARED_DATA)
# The health ledger (rangeslam/benchmarks/ledger.py): every benchmark run with an ATE and a verdict.
HEALTH_LEDGER ?= $(abspath $(BUILD)/bench/health-ledger.jsonl)
export RANGESLAM_HEALTH_LEDGER := $(HEALTH_LEDGER)

CC := gcc
CXX := g++
AR := ar
# -ffp-contract=off: no fused multiply-add, so every build flavour gives the same bits.
CSTD := -std=c11 -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -ffp-contract=off
OPT ?= -O2 -g
SAN ?=
CFLAGS_CORE := $(CSTD) $(OPT) $(SAN) -Ilib/include -Ilib/src
CFLAGS_HOST := $(CSTD) $(OPT) $(SAN) -D_DEFAULT_SOURCE -Ilib/include -Idrivers/include -Ihost_tools/native/include \
	-Idrivers/runtime/linux/include
LDLIBS_HOST := -lz -lm

# Lists the fragments extend.
LIBS :=
HOST_PROGRAMS :=
C_TESTS :=
TEST_TARGETS :=
BENCH_TARGETS :=
CLEAN_EXTRA :=

include lib/lib.mk
-include drivers/drivers.mk
include host_tools/native/native.mk
include tests/tests.mk
-include $(sort $(wildcard mk/*.mk))

# Last of the benchmarks: the health verdict against ATE over every run the others recorded.
BENCH_TARGETS += bench-health

APT_PACKAGES := build-essential pkg-config zlib1g-dev libcmocka-dev libeigen3-dev libceres-dev \
	libusb-1.0-0-dev valgrind python3-venv $(APT_EXTRA)

.PHONY: help deps build test demo bench sanitize valgrind clean

help: ## list the targets
	@echo "rangeslam — make targets (BOARD=$(BOARD)):"
	@grep -hE '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | sort -u | \
		awk -F':.*## ' '{printf "  %-18s %s\n", $$1, $$2}'

deps: $(BUILD)/.apt-stamp .venv/.stamp ## install what is missing (Debian packages, .venv)

$(BUILD)/.apt-stamp: Makefile $(wildcard mk/*.mk)
	@mkdir -p $(BUILD)
	@missing=$$(for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
		echo "deps: installing $$missing"; \
		SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
		$$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing >/dev/null; \
	fi
	@touch $@

.venv/.stamp: host_tools/pyproject.toml $(BUILD)/.apt-stamp
	@test -x .venv/bin/python || python3 -m venv .venv
	@# A newer pip is welcome, not required: a failed upgrade (index hiccup) keeps the venv's own.
	@.venv/bin/python -m pip install -q --upgrade pip >/dev/null 2>&1 || echo "deps: pip upgrade failed; continuing with the venv's pip"
	@.venv/bin/python -m pip install -q -e 'host_tools[dev,dask,usb,bench]'
	@touch $@

build: $(BUILD)/.apt-stamp $(LIBS) $(HOST_PROGRAMS) ## build the core, drivers and host programs

# deps runs in its own make first: the rest is parsed again afterwards, so fragments that probe
# installed packages (pkg-config, toolchains) see what deps just installed.
test: deps ## run all tests (CMocka, pytest, HIL replay)
	@$(MAKE) --no-print-directory build $(C_TESTS)
	@$(MAKE) --no-print-directory test-c
	@$(MAKE) --no-print-directory $(TEST_TARGETS) test-py

demo: deps ## run SLAM on generated data, write a map picture and print its figures
	@$(MAKE) --no-print-directory build
	@$(PY) -m rangeslam.demo --out $(BUILD)/demo

bench: deps ## benchmarks: speed, memory, accuracy, with baselines; ends with the health confusion table
	@mkdir -p $(dir $(HEALTH_LEDGER)) && : > $(HEALTH_LEDGER)
	@$(MAKE) --no-print-directory build $(BENCH_TARGETS)

.PHONY: bench-health
bench-health: .venv/.stamp ## health verdict x ATE class over the runs the benchmarks recorded (ledger), rule violations
	@$(PY) -m rangeslam.benchmarks.ledger --ledger $(HEALTH_LEDGER) --json $(BUILD)/bench-health.json

sanitize: ## build and run the C tests under ASan + UBSan
	@$(MAKE) --no-print-directory BUILD=build/sanitize OPT="-O1 -g" \
		SAN="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer" test-c

valgrind: build $(C_TESTS) ## run the C tests under valgrind memcheck
	@for t in $(C_TESTS); do \
		valgrind -q --error-exitcode=9 --leak-check=full $$t >/dev/null 2>$$t.vg || { cat $$t.vg; exit 1; }; \
		echo "valgrind clean: $$t"; done

clean: ## remove build outputs (keeps .venv)
	rm -rf build $(CLEAN_EXTRA)

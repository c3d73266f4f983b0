# The Hector and RBPF front-ends: their tests count heap calls by wrapping the allocator.
FE_HEAP_WRAP := -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free
TEST_LDFLAGS_test_hector := $(FE_HEAP_WRAP)
TEST_LDFLAGS_test_rbpf := $(FE_HEAP_WRAP)

# Graph vs Hector vs RBPF on the Radish logs and simulated worlds (see rangeslam/benchmarks/algorithms.py).
BENCH_TARGETS += bench-algorithms
.PHONY: bench-algorithms
bench-algorithms: .venv/.stamp $(BUILD)/bin/rs_run $(BUILD)/bin/ceres_align ## table algorithm x dataset (time, memory, ATE, Chamfer, sharpness) + sweeps
	@RANGESLAM_BIN_DIR=$(abspath $(BUILD)/bin) $(PY) -m rangeslam.benchmarks.algorithms --out $(BUILD)/bench/algorithms $(BENCH_ALGORITHMS_ARGS)

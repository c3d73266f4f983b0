# Benchmarks of the graph core on the shared Radish logs (skipped with a message when absent).
BENCH_TARGETS += bench-core

.PHONY: bench-core
bench-core: .venv/.stamp build ## graph core on the Radish logs: scans/s, arena, ATE vs baselines
	@RANGESLAM_BIN_DIR=$(abspath $(BUILD)/bin) $(PY) -m rangeslam.benchmarks.core --json $(BUILD)/bench-core.json

BENCH_TARGETS += bench-baselines
.PHONY: bench-baselines
bench-baselines: .venv/.stamp build ## default profile on simulated logs of the shared worlds (LiDAR, iToF)
	@RANGESLAM_BIN_DIR=$(abspath $(BUILD)/bin) $(PY) -m rangeslam.benchmarks.baselines --json $(BUILD)/bench-baselines.json

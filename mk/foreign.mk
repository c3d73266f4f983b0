# Logs the project did not make (shared sim-other), and the SICK-log profile chosen by
# leave-one-log-out on the Radish logs; both skip with a message when the shared data is absent.
BENCH_TARGETS += bench-foreign
.PHONY: bench-foreign bench-radish-loo
bench-foreign: .venv/.stamp build ## defaults on another simulator's logs: ATE, trajectory-placed Chamfer, no-return counts
	@RANGESLAM_BIN_DIR=$(abspath $(BUILD)/bin) $(PY) -m rangeslam.benchmarks.foreign --json $(BUILD)/bench-foreign.json

bench-radish-loo: .venv/.stamp build ## leave-one-log-out choice of the Radish profile over a candidate grid (cached)
	@RANGESLAM_BIN_DIR=$(abspath $(BUILD)/bin) $(PY) -m rangeslam.benchmarks.radish_loo --cache $(BUILD)/bench/radish-loo.json --json $(BUILD)/bench-radish-loo.json

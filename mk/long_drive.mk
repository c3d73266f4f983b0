# A long drive in one building with the defaults: no scan refused, what is kept flattens (cached log).
BENCH_TARGETS += bench-long-drive
.PHONY: bench-long-drive
bench-long-drive: .venv/.stamp build ## 2 h of 10 Hz 360-beam scans in one office, defaults: refusals, nodes kept, arena, ATE, growth plot
	@RANGESLAM_BIN_DIR=$(abspath $(BUILD)/bin) $(PY) -m rangeslam.benchmarks.long_drive --cache $(BUILD)/bench/long-drive --json $(BUILD)/bench-long-drive.json

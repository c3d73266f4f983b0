# Log inputs (CARMEN, Hokuyo), differential-drive odometry, trajectory metrics.
# The reader is part of librshost and rs_log_info a host program by the generic rules; the CMocka
# tests test_log_reader and test_diffdrive and the pytest files test_trajectory_* run in `make test`.

.PHONY: logs-check
logs-check: $(BUILD)/bin/rs_log_info ## read every shared log and score its odometry against its pose fields
	@if [ ! -d "$(SHARED_DATA)/radish" ]; then echo "logs-check: skipped, $(SHARED_DATA) not present"; exit 0; fi; \
	for f in $(SHARED_DATA)/radish/*.log.gz $(SHARED_DATA)/hokuyo/*.dat; do \
		echo "== $$f"; $(BUILD)/bin/rs_log_info $$f || exit 1; done; \
	for f in $(SHARED_DATA)/radish/*.log.gz; do \
		$(BUILD)/bin/rs_log_info --scans $$f 2>/dev/null | awk '!/^#/{print $$3, $$4, $$5, $$6}' > $(BUILD)/odom.txt; \
		printf "%s odometry-only " "$$(basename $$f)"; \
		$(PY) -m rangeslam.cli eval-traj --traj $(BUILD)/odom.txt --ref $$f | awk '$$1 == "slam" && $$2 ~ /^[0-9.]+$$/ {print "ATE rmse", $$2, "m"}'; \
	done

# The log reader under libFuzzer (any bytes as a log file; format, time policy and declared range
# chosen by the first byte), seeded by small logs the simulator writes.
LOG_FUZZ_SRCS := $(sort $(wildcard host_tools/native/src/log_*.c)) lib/src/diffdrive.c lib/src/config.c
.PHONY: fuzz-log-reader
$(BUILD)/fuzz/fuzz_log_reader: host_tools/native/fuzz/fuzz_log_reader.c $(LOG_FUZZ_SRCS)
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_FLAGS) -D_DEFAULT_SOURCE -Ilib/src -Ihost_tools/native/include $< $(LOG_FUZZ_SRCS) -o $@ -lz -lm

fuzz-log-reader: $(BUILD)/fuzz/fuzz_log_reader .venv/.stamp ## fuzz the CARMEN/Hokuyo log reader for FUZZ_SECONDS
	@mkdir -p $(BUILD)/fuzz/seeds/log_reader $(BUILD)/fuzz/corpus/log_reader
	@$(PY) -m rangeslam.cli sim --world procedural:apartment:1 --sensor itof --duration 3 --quiet --no-return max+1 \
		--amplitude-scale 0.001 --out $(BUILD)/fuzz/seedlog >/dev/null && \
		head -c 6000 $(BUILD)/fuzz/seedlog/log.carmen | sed '1s/^/A/' > $(BUILD)/fuzz/seeds/log_reader/itof
	@if $(BUILD)/fuzz/fuzz_log_reader -max_total_time=$(FUZZ_SECONDS) -print_final_stats=1 -max_len=16384 \
		-artifact_prefix=$(BUILD)/fuzz/log_reader- $(BUILD)/fuzz/corpus/log_reader $(BUILD)/fuzz/seeds/log_reader \
		> $(BUILD)/fuzz/log_reader.log 2>&1; then \
		echo "fuzz_log_reader: $$(grep -o "stat::number_of_executed_units: *[0-9]*" $(BUILD)/fuzz/log_reader.log | grep -o "[0-9]*$$") execs in $(FUZZ_SECONDS) s"; \
	else tail -40 $(BUILD)/fuzz/log_reader.log; echo "fuzz_log_reader FAILED"; exit 255; fi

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

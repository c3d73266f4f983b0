# Simulator (host_tools/src/rangeslam/sim): benchmark and a demo run. Its pytest suites
# (tests/python/test_sim_*.py) run with `make test-py`.
.PHONY: bench-sim sim-demo
BENCH_TARGETS += bench-sim

bench-sim: .venv/.stamp ## simulator speed: 5-minute LiDAR log end to end, ray caster vs marching baseline
	@$(PY) -m rangeslam.sim.bench

sim-demo: .venv/.stamp ## simulate an apartment with a LiDAR and an office with an iToF into $(BUILD)/sim
	@$(PY) -m rangeslam.cli sim --world procedural:apartment:1 --sensor lidar --furniture --out $(BUILD)/sim/apartment --plot
	@$(PY) -m rangeslam.cli sim --world procedural:office:1 --sensor itof --furniture --duration 300 --out $(BUILD)/sim/office --plot

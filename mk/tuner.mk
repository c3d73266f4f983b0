# tune-profile: Bayesian optimisation of the core's parameters (host_tools/src/rangeslam/tuning).
TUNER_SCHEMA_PY := host_tools/src/rangeslam/tuning/_schema_keys.py

.PHONY: tuner-schema test-tuner bench-tuner bench-tuner-quick
tuner-schema: ## regenerate the tuner's Python mirror of the key table in lib/src/config.c
	@$(PY) -m rangeslam.tuning.schema --write

test-tuner: .venv/.stamp ## run the tuner's pytest suites only
	@$(PY) -m pytest -q tests/python/test_tuning_*.py $(PYTEST_ARGS)

bench-tuner: .venv/.stamp ## GP log-EI vs random, Sobol, TPE on Branin/Hartmann6 (10 seeds, ~5 min)
	@OPENBLAS_NUM_THREADS=1 $(PY) -m rangeslam.tuning.bench --out $(BUILD)/bench/tuner.json

bench-tuner-quick: .venv/.stamp ## the same with 3 seeds
	@OPENBLAS_NUM_THREADS=1 $(PY) -m rangeslam.tuning.bench --quick --out $(BUILD)/bench/tuner.json

BENCH_TARGETS += bench-tuner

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

# The iToF study of docs/tuning.md: one closed tour per world (the whole building is in gt_walls, so a
# shorter drive would score unmapped rooms), then one 60-trial paper5 study per world (about a
# minute per small_house trial on a loaded 2-core machine). Needs the shared worlds.
TUNER_ITOF := $(BUILD)/itof
TUNER_WORLDS ?= $(SHARED_DATA)/worlds

.PHONY: tuner-study-itof
tuner-study-itof: .venv/.stamp ## paper5 studies on simulated iToF tours of small_house and hospital_section
	@for w in small_house hospital_section; do \
	  $(PY) -m rangeslam.cli sim --world $(TUNER_WORLDS)/$$w.yaml --sensor itof --itof-fov 80 --seed 1 \
	    --out $(TUNER_ITOF)/$$w --quiet || exit 1; \
	  printf 'sensor: itof-80\nmetric: chamfer_mean_m\naggregate: mean\npenalty_m: 5.0\ntimeout_s: 300\ndatasets:\n  - {name: %s, log: %s/log.carmen, gt: %s/gt_walls.yaml}\n' \
	    $$w $$w $$w > $(TUNER_ITOF)/$$w.yaml; \
	  OPENBLAS_NUM_THREADS=1 nice -n 10 $(PY) -m rangeslam.tuning.cli --space paper5 --data $(TUNER_ITOF)/$$w.yaml \
	    --budget 60 --workers 1 --workdir $(TUNER_ITOF)/$$w-study --report $(TUNER_ITOF)/$$w-report \
	    --out $(TUNER_ITOF)/$$w-profile.yaml || exit 1; \
	done

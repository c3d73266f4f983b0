# tune-profile: Bayesian optimisation of the core's parameters (host_tools/src/rangeslam/tuning).

.PHONY: test-tuner bench-tuner bench-tuner-quick

test-tuner: .venv/.stamp ## run the tuner's pytest suites only
	@$(PY) -m pytest -q tests/python/test_tuning_*.py $(PYTEST_ARGS)

bench-tuner: .venv/.stamp ## GP log-EI vs random, Sobol, TPE on Branin/Hartmann6 (10 seeds, ~5 min)
	@OPENBLAS_NUM_THREADS=1 $(PY) -m rangeslam.tuning.bench --out $(BUILD)/bench/tuner.json

bench-tuner-quick: .venv/.stamp ## the same with 3 seeds
	@OPENBLAS_NUM_THREADS=1 $(PY) -m rangeslam.tuning.bench --quick --out $(BUILD)/bench/tuner.json

BENCH_TARGETS += bench-tuner

# The iToF study of docs/tuning.md: closed tours of each world (the whole building is in gt_walls, so a
# shorter drive would score unmapped rooms), one log per noise seed in TUNER_TRAIN_SEEDS (same tour,
# other sensor and odometry noise; the objective is their mean), then one 60-trial paper5 study per
# world (15-45 s a log and trial on the 2-core machine). tuner-validate-itof scores the default and
# the tuned profile on logs of other noise seeds. Needs the shared worlds.
TUNER_ITOF := $(BUILD)/itof
TUNER_WORLDS ?= $(SHARED_DATA)/worlds
TUNER_WORKERS ?= 1
TUNER_TRAIN_SEEDS ?= 1
TUNER_VALIDATE_SEEDS ?= 2 3 4 5
TUNER_ITOF_SIM = $(PY) -m rangeslam.cli sim --world $(TUNER_WORLDS)/$$w.yaml --sensor itof --itof-fov 80 --quiet

.PHONY: tuner-study-itof tuner-validate-itof
tuner-study-itof: .venv/.stamp ## paper5 studies on simulated iToF tours of small_house and hospital_section
	@for w in small_house hospital_section; do \
	  mkdir -p $(TUNER_ITOF); \
	  printf 'sensor: itof-80\nmetric: chamfer_mean_m\naggregate: mean\npenalty_m: 5.0\ntimeout_s: 300\ndatasets:\n' \
	    > $(TUNER_ITOF)/$$w.yaml.tmp; \
	  for s in $(TUNER_TRAIN_SEEDS); do \
	    $(TUNER_ITOF_SIM) --seed $$s --out $(TUNER_ITOF)/$$w-n$$s || exit 1; \
	    printf '  - {name: %s_n%s, log: %s-n%s/log.carmen, gt: %s-n%s/gt_walls.yaml}\n' $$w $$s $$w $$s $$w $$s \
	      >> $(TUNER_ITOF)/$$w.yaml.tmp; \
	  done; \
	  mv $(TUNER_ITOF)/$$w.yaml.tmp $(TUNER_ITOF)/$$w.yaml; \
	  OPENBLAS_NUM_THREADS=1 nice -n 10 $(PY) -m rangeslam.tuning.cli --space paper5 --data $(TUNER_ITOF)/$$w.yaml \
	    --budget 60 --workers $(TUNER_WORKERS) --workdir $(TUNER_ITOF)/$$w-study --report $(TUNER_ITOF)/$$w-report \
	    --out $(TUNER_ITOF)/$$w-profile.yaml || exit 1; \
	done

tuner-validate-itof: .venv/.stamp ## default vs tuned profile of tuner-study-itof on held-out noise seeds
	@for w in small_house hospital_section; do \
	  test -f $(TUNER_ITOF)/$$w-profile.yaml || { echo "tuner-validate-itof: run make tuner-study-itof first"; exit 1; }; \
	  for s in $(TUNER_VALIDATE_SEEDS); do \
	    d=$(TUNER_ITOF)/validate/$$w-n$$s; \
	    $(TUNER_ITOF_SIM) --seed $$s --out $$d || exit 1; \
	    for p in default tuned; do \
	      prof=; [ $$p = tuned ] && prof="--profile $(TUNER_ITOF)/$$w-profile.yaml"; \
	      $(PY) -m rangeslam.cli run --log $$d/log.carmen $$prof --map-out $$d/$$p.pgm >/dev/null || exit 1; \
	      $(PY) -m rangeslam.cli eval --map $$d/$$p.yaml --gt $$d/gt_walls.yaml --json $$d/$$p.json >/dev/null || exit 1; \
	    done; \
	  done; \
	done; \
	$(PY) -c 'import json, statistics as st, sys; \
	  d, seeds = sys.argv[1], sys.argv[2].split(); \
	  get = lambda w, p: [json.load(open(f"{d}/{w}-n{s}/{p}.json"))["chamfer_mean_m"] for s in seeds]; \
	  rows = [(w, get(w, "default"), get(w, "tuned")) for w in ("small_house", "hospital_section")]; \
	  [print(f"{w:<17} seeds {sys.argv[2]}: default {st.mean(a):.3f} m, tuned {st.mean(b):.3f} m " \
	         f"({100 * (st.mean(b) / st.mean(a) - 1):+.1f} %); per seed " \
	         + ", ".join(f"{x:.3f} -> {y:.3f}" for x, y in zip(a, b))) for w, a, b in rows]' \
	  $(TUNER_ITOF)/validate "$(TUNER_VALIDATE_SEEDS)"

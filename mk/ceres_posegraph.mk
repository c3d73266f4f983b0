# ceres_posegraph: the Ceres cross-check of the core's pose-graph solver (lib/src/pgsolve.c), its
# tests and its benchmark. Host only: C++ never enters lib/.
# Debian 12's Ceres 2.1: the shared libceres carries SuiteSparse/BLAS; glog and gflags are in its
# public interface (/usr/lib/x86_64-linux-gnu/cmake/Ceres/CeresTargets.cmake), Eigen is headers.
CERES_PG_DIR := host_tools/ceres/pose_graph
CERES_PG_SRCS := $(filter-out %_main.cc,$(sort $(wildcard $(CERES_PG_DIR)/*.cc)))
CERES_PG_OBJS := $(CERES_PG_SRCS:%.cc=$(BUILD)/obj/ceres_pg/%.o)
CERES_PG_CXXFLAGS := -std=c++17 $(OPT) $(SAN) -Wall -Wextra -Werror -ffp-contract=off -MMD -MP \
	-I$(ROOT) -Ilib/include -Ihost_tools/native/include -isystem /usr/include/eigen3
CERES_PG_LDLIBS := -lceres -lglog -lgflags -lpthread
CERES_PG_BIN := $(BUILD)/bin/ceres_pgsolve
PGSOLVE_BIN := $(BUILD)/bin/rs_pgo

HOST_PROGRAMS += $(CERES_PG_BIN)
TEST_TARGETS += test-pgsolve-ceres
BENCH_TARGETS += bench-solver
APT_EXTRA += libceres-dev libeigen3-dev libgoogle-glog-dev libgflags-dev

# The solver test counts heap calls around rs_pgsolve_solve (there must be none).
TEST_LDFLAGS_test_pgsolve := -Wl,--wrap=malloc -Wl,--wrap=calloc -Wl,--wrap=realloc -Wl,--wrap=free

$(BUILD)/obj/ceres_pg/%.o: %.cc
	@mkdir -p $(dir $@)
	$(CXX) $(CERES_PG_CXXFLAGS) -c $< -o $@

$(CERES_PG_BIN): $(BUILD)/obj/ceres_pg/$(CERES_PG_DIR)/ceres_pgsolve_main.o $(CERES_PG_OBJS) $(HOSTIO) $(LIB)
	@mkdir -p $(dir $@)
	$(CXX) $(filter %.o,$^) -o $@ $(SAN) $(HOSTIO) $(LIB) -lm $(CERES_PG_LDLIBS)

-include $(wildcard $(BUILD)/obj/ceres_pg/$(CERES_PG_DIR)/*.d)

PGSOLVE_ENV := RANGESLAM_BIN_DIR=$(abspath $(BUILD)/bin)

.PHONY: ceres-pgsolve test-pgsolve test-pgsolve-ceres bench-solver
ceres-pgsolve: $(CERES_PG_BIN) $(PGSOLVE_BIN) ## build rs_pgo and its Ceres cross-check ceres_pgsolve

test-pgsolve: $(BUILD)/tests/test_pgsolve ## run the solver's CMocka tests only
	@$(BUILD)/tests/test_pgsolve

test-pgsolve-ceres: $(CERES_PG_BIN) $(PGSOLVE_BIN) .venv/.stamp ## core vs Ceres final costs on the shared pose graphs (skips without data)
	@$(PGSOLVE_ENV) $(PY) -m pytest -q -rs tests/python/test_solver_crosscheck.py $(PYTEST_ARGS)

bench-solver: $(CERES_PG_BIN) $(PGSOLVE_BIN) .venv/.stamp ## per graph: Ceres and core time (median of 3), ratio, costs, arena bytes
	@$(PGSOLVE_ENV) $(PY) -m rangeslam.benchmarks.solver bench --repeat 3 --work-dir $(BUILD)/solver_bench

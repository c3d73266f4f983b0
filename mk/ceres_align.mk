# ceres_align: Ceres refinement of map alignments for `rangeslam eval` (host only; C++ never enters lib/).
# The Debian 12 Ceres 2.1 package ships a shared libceres that brings SuiteSparse/BLAS itself; glog and
# gflags are in its public interface (see /usr/lib/x86_64-linux-gnu/cmake/Ceres/CeresTargets.cmake).
CERES_ALIGN_DIR := host_tools/ceres/map_alignment
CERES_ALIGN_SRCS := $(filter-out %_main.cc %_test.cc,$(sort $(wildcard $(CERES_ALIGN_DIR)/*.cc)))
CERES_ALIGN_OBJS := $(CERES_ALIGN_SRCS:%.cc=$(BUILD)/obj/ceres_align/%.o)
CERES_ALIGN_CXXFLAGS := -std=c++17 $(OPT) $(SAN) -Wall -Wextra -Werror -ffp-contract=off -MMD -MP \
	-I$(ROOT) -isystem /usr/include/eigen3
CERES_ALIGN_LDLIBS := -lceres -lglog -lgflags -lpthread
CERES_ALIGN_BIN := $(BUILD)/bin/ceres_align
CERES_ALIGN_TEST := $(BUILD)/tests/map_aligner_2d_test

HOST_PROGRAMS += $(CERES_ALIGN_BIN)
TEST_TARGETS += test-ceres-align
BENCH_TARGETS += bench-eval
APT_EXTRA += libceres-dev libeigen3-dev libgoogle-glog-dev libgflags-dev libgtest-dev

$(BUILD)/obj/ceres_align/%.o: %.cc
	@mkdir -p $(dir $@)
	$(CXX) $(CERES_ALIGN_CXXFLAGS) -c $< -o $@

$(CERES_ALIGN_BIN): $(BUILD)/obj/ceres_align/$(CERES_ALIGN_DIR)/ceres_align_main.o $(CERES_ALIGN_OBJS)
	@mkdir -p $(dir $@)
	$(CXX) $^ -o $@ $(SAN) $(CERES_ALIGN_LDLIBS)

$(CERES_ALIGN_TEST): $(BUILD)/obj/ceres_align/$(CERES_ALIGN_DIR)/map_aligner_2d_test.o $(CERES_ALIGN_OBJS)
	@mkdir -p $(dir $@)
	$(CXX) $^ -o $@ $(SAN) $(CERES_ALIGN_LDLIBS) -lgtest -lgtest_main

-include $(wildcard $(BUILD)/obj/ceres_align/$(CERES_ALIGN_DIR)/*.d)

# The Python evaluation finds ceres_align through RANGESLAM_BIN_DIR; point it at this build.
EVAL_ENV := RANGESLAM_BIN_DIR=$(abspath $(BUILD)/bin)
EVAL_PY_TESTS := $(addprefix tests/python/test_eval_,alignment.py maps.py preprocess.py cli.py)
test-py: export RANGESLAM_BIN_DIR ?= $(abspath $(BUILD)/bin)

.PHONY: ceres-align test-ceres-align test-eval bench-eval
ceres-align: $(CERES_ALIGN_BIN) ## build the Ceres map-alignment refiner (build/bin/ceres_align)

test-ceres-align: $(CERES_ALIGN_TEST) ## run the C++ (gtest) tests of the map aligner
	@$(CERES_ALIGN_TEST) --gtest_brief=1

test-eval: $(CERES_ALIGN_BIN) .venv/.stamp ## run the map-evaluation tests (gtest + pytest test_eval_*)
	@$(MAKE) --no-print-directory test-ceres-align
	@$(EVAL_ENV) $(PY) -m pytest -q $(EVAL_PY_TESTS) $(PYTEST_ARGS)

bench-eval: $(CERES_ALIGN_BIN) .venv/.stamp ## 200 alignment trials on the shared worlds; success rates, eval time
	@$(EVAL_ENV) $(PY) -m rangeslam.evaluation.bench --trials $(or $(EVAL_TRIALS),200)

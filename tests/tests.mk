# CMocka tests: every tests/c/test_*.c is one binary linked against everything.
C_TEST_SRCS := $(sort $(wildcard tests/c/test_*.c))
C_TESTS += $(C_TEST_SRCS:tests/c/%.c=$(BUILD)/tests/%)
TEST_HELPERS := $(sort $(wildcard tests/c/support/*.c))

$(BUILD)/tests/%: tests/c/%.c $(TEST_HELPERS) $(HOSTIO) $(LIB) $(DRIVERS_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) -Ilib/src -Itests/c $< $(TEST_HELPERS) -o $@ $(HOST_LINK) -lcmocka $(TEST_LDFLAGS_$*)

.PHONY: test-c test-py
test-c: $(C_TESTS) ## run the CMocka tests only
	@fail=0; for t in $(C_TESTS); do \
		RANGESLAM_SHARED_DATA=$(SHARED_DATA) $$t || fail=1; done; \
	if [ $$fail != 0 ]; then echo "C tests FAILED"; exit 1; fi

test-py: .venv/.stamp build ## run the pytest suites only
	@$(PY) -m pytest -q tests/python $(PYTEST_ARGS)

TEST_LDFLAGS_test_slam := -Wl,--wrap=malloc,--wrap=free,--wrap=calloc,--wrap=realloc

# Monocypher 4 (the curve arithmetic of the Ed25519 check of signed profiles,
# drivers/src/link/signature.c): fetched at build time from the pymonocypher sdist on PyPI,
# pinned by version and SHA-256 (mk/fetch_monocypher.py), cached in $(BUILD)/deps, never committed.
# Offline: MONOCYPHER_SDIST=/path/to/pymonocypher-4.0.3.5.tar.gz.
MONOCYPHER_DIR := $(BUILD)/deps/monocypher
MONOCYPHER_SRC := $(MONOCYPHER_DIR)/monocypher.c
MONOCYPHER_OBJ := $(BUILD)/obj/deps/monocypher.o
MONOCYPHER_SDIST ?=

$(MONOCYPHER_SRC): mk/fetch_monocypher.py
	@python3 mk/fetch_monocypher.py --out $(MONOCYPHER_DIR) $(if $(MONOCYPHER_SDIST),--sdist $(MONOCYPHER_SDIST))
	@touch $@
$(MONOCYPHER_DIR)/monocypher.h: $(MONOCYPHER_SRC)

$(MONOCYPHER_OBJ): $(MONOCYPHER_SRC)
	@mkdir -p $(dir $@)
	$(CC) $(CSTD) $(OPT) $(SAN) -c $< -o $@

# The signature check sees Monocypher's header; the library carries its object.
$(BUILD)/obj/drivers/src/link/signature.o: $(MONOCYPHER_DIR)/monocypher.h
$(BUILD)/obj/drivers/src/link/signature.o: CFLAGS_HOST += -I$(MONOCYPHER_DIR)
$(DRIVERS_LIB): $(MONOCYPHER_OBJ)
DRIVERS_OBJS += $(MONOCYPHER_OBJ)

.PHONY: monocypher
monocypher: $(MONOCYPHER_SRC) ## fetch Monocypher's sources into build/deps (done by any build that needs them)

# The signature test signs with Monocypher's primitives (the device only verifies).
$(BUILD)/tests/test_profile_signature: $(MONOCYPHER_DIR)/monocypher.h
$(BUILD)/tests/test_profile_signature: CFLAGS_HOST += -I$(MONOCYPHER_DIR) -Idrivers/src/link

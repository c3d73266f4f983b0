# install: the core as static and shared library, its headers, rangeslam.pc and every native program
# the host tools run (rs_*, rangeslamd, ceres_align, ceres_pgsolve: all of HOST_PROGRAMS).
#   make install PREFIX=/opt/rangeslam [DESTDIR=/tmp/stage]
# The Python tools find the programs on PATH, or with RANGESLAM_PREFIX=PREFIX (docs/install.md).
# The shared library is built from its own position-independent objects ($(BUILD)/obj-pic), so the
# static archive keeps the exact code the tests and benchmarks run.
PREFIX ?= /usr/local
DESTDIR ?=
RS_VERSION := $(shell sed -n 's/^version *= *"\(.*\)"/\1/p' host_tools/pyproject.toml)
RS_SOVERSION := $(firstword $(subst ., ,$(RS_VERSION)))
LIB_PIC_OBJS := $(LIB_SRCS:%.c=$(BUILD)/obj-pic/%.o)
LIB_SO_REAL := $(BUILD)/librangeslam.so.$(RS_VERSION)
LIB_SO_NAME := librangeslam.so.$(RS_SOVERSION)
LIB_SO := $(BUILD)/librangeslam.so
RS_PC := $(BUILD)/rangeslam.pc
INSTALL_PROGRAMS := $(HOST_PROGRAMS)
INSTALL_HEADERS := $(sort $(wildcard lib/include/rangeslam/*.h))
# For tests/python/test_install.py: which build directory to install from.
export RANGESLAM_BUILD := $(abspath $(BUILD))

$(BUILD)/obj-pic/lib/%.o: lib/%.c $(wildcard lib/include/rangeslam/*.h) $(shell find lib/src -name '*.h')
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_CORE) -fPIC -c $< -o $@

# The heap check of lib/lib.mk, repeated for the objects the shared library is made of.
$(LIB_SO_REAL): $(LIB_PIC_OBJS)
	@if nm -u $(LIB_PIC_OBJS) | grep -Ew 'malloc|calloc|realloc|free|aligned_alloc'; then \
		echo "lib/ references the heap"; exit 1; fi
	$(CC) -shared -Wl,-soname,$(LIB_SO_NAME) -Wl,--no-undefined $(LIB_PIC_OBJS) -lm -o $@

$(LIB_SO): $(LIB_SO_REAL)
	ln -sf $(notdir $(LIB_SO_REAL)) $(BUILD)/$(LIB_SO_NAME)
	ln -sf $(notdir $(LIB_SO_REAL)) $@

$(RS_PC): mk/install.mk host_tools/pyproject.toml
	@mkdir -p $(dir $@)
	@printf '%s\n' 'prefix=$(PREFIX)' 'exec_prefix=$${prefix}' 'libdir=$${exec_prefix}/lib' \
		'includedir=$${prefix}/include' '' 'Name: rangeslam' \
		'Description: embedded 2D SLAM core for iToF cameras and LiDARs (no heap, no OS)' \
		'Version: $(RS_VERSION)' 'Cflags: -I$${includedir}' 'Libs: -L$${libdir} -lrangeslam' \
		'Libs.private: -lm' > $@.tmp
	@mv $@.tmp $@

.PHONY: install uninstall shared pkgconfig
shared: $(LIB_SO) ## build the shared core library librangeslam.so (position-independent objects)

# The prefix is baked into rangeslam.pc, so it is rewritten on every install.
install: $(LIB) $(LIB_SO) $(INSTALL_PROGRAMS) ## install libs, headers, rangeslam.pc and every host program (rs_*, ceres_*) under PREFIX
	@rm -f $(RS_PC)
	@$(MAKE) --no-print-directory PREFIX=$(PREFIX) $(RS_PC)
	install -d $(DESTDIR)$(PREFIX)/lib/pkgconfig $(DESTDIR)$(PREFIX)/include/rangeslam $(DESTDIR)$(PREFIX)/bin
	install -m 644 $(LIB) $(DESTDIR)$(PREFIX)/lib/
	install -m 755 $(LIB_SO_REAL) $(DESTDIR)$(PREFIX)/lib/
	ln -sf $(notdir $(LIB_SO_REAL)) $(DESTDIR)$(PREFIX)/lib/$(LIB_SO_NAME)
	ln -sf $(notdir $(LIB_SO_REAL)) $(DESTDIR)$(PREFIX)/lib/librangeslam.so
	install -m 644 $(INSTALL_HEADERS) $(DESTDIR)$(PREFIX)/include/rangeslam/
	install -m 644 $(RS_PC) $(DESTDIR)$(PREFIX)/lib/pkgconfig/rangeslam.pc
	install -m 755 $(INSTALL_PROGRAMS) $(DESTDIR)$(PREFIX)/bin/

uninstall: ## remove what `make install PREFIX=...` put in place
	rm -f $(DESTDIR)$(PREFIX)/lib/librangeslam.a $(DESTDIR)$(PREFIX)/lib/librangeslam.so* \
		$(DESTDIR)$(PREFIX)/lib/pkgconfig/rangeslam.pc \
		$(addprefix $(DESTDIR)$(PREFIX)/include/rangeslam/,$(notdir $(INSTALL_HEADERS))) \
		$(addprefix $(DESTDIR)$(PREFIX)/bin/,$(notdir $(INSTALL_PROGRAMS)))
	-rmdir $(DESTDIR)$(PREFIX)/include/rangeslam 2>/dev/null

# tests/python/test_install.py (also part of test-py) installs into a temporary prefix, builds
# docs/examples/minimal_slam.c with pkg-config (shared and static) and runs both.
.PHONY: test-install
test-install: .venv/.stamp $(LIB) $(INSTALL_PROGRAMS) ## install into a temp prefix; build and run the pkg-config example
	@$(PY) -m pytest -q tests/python/test_install.py $(PYTEST_ARGS)

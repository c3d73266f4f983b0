# wheel: the host tools as a wheel that bundles every native program (HOST_PROGRAMS) for this
# platform, so `pip install rangeslam-*.whl` into any venv gives a working `rangeslam` and
# `tune-profile` (the programs land in rangeslam/_bin, rule 2 of the search order in docs/install.md).
# The programs link the system's shared libraries (zlib, libusb, Ceres and glog for ceres_*): the
# wheel is for machines with the Debian packages of `make deps`, hence a plain linux_* tag, not manylinux.
WHEEL_DIR := $(BUILD)/wheel
WHEEL_STAGE := $(WHEEL_DIR)/stage
WHEEL_PLAT := $(shell python3 -c 'import sysconfig; print(sysconfig.get_platform().replace("-", "_").replace(".", "_"))')
WHEEL_FILE := $(WHEEL_DIR)/rangeslam-$(RS_VERSION)-py3-none-$(WHEEL_PLAT).whl
# For tests/python/test_install_anywhere.py.
export RANGESLAM_WHEEL := $(abspath $(WHEEL_FILE))

# The build backend's wheel support, in the project venv (the build runs without isolation: offline).
.venv/.wheel-stamp: .venv/.stamp
	@.venv/bin/python -m pip install -q 'wheel>=0.38'
	@touch $@

.PHONY: wheel
wheel: $(WHEEL_FILE) ## build the host tools' wheel with the native programs bundled (build/wheel/)

$(WHEEL_FILE): .venv/.wheel-stamp $(HOST_PROGRAMS) host_tools/pyproject.toml $(shell find host_tools/src -name '*.py' -o -name '*.yaml')
	@rm -rf $(WHEEL_STAGE) && mkdir -p $(WHEEL_STAGE)/src/rangeslam/_bin
	@cp host_tools/pyproject.toml $(WHEEL_STAGE)/
	@tar -C host_tools -cf - --exclude=__pycache__ --exclude='*.egg-info' src | tar -C $(WHEEL_STAGE) -xf -
	@install -m 755 -s $(HOST_PROGRAMS) $(WHEEL_STAGE)/src/rangeslam/_bin/  # stripped: a third of the size
	@printf '[bdist_wheel]\npython_tag = py3\nplat_name = $(WHEEL_PLAT)\n' > $(WHEEL_STAGE)/setup.cfg
	@rm -f $(WHEEL_DIR)/rangeslam-*.whl
	@.venv/bin/python -m pip wheel -q --no-deps --no-build-isolation -w $(WHEEL_DIR) $(WHEEL_STAGE)
	@test -f $@ || { echo "wheel: expected $@, got: $$(ls $(WHEEL_DIR))"; exit 1; }
	@echo "wheel: $@ ($(words $(HOST_PROGRAMS)) programs bundled)"

# Host-side C programs (log readers, the run tool). They link the core, the drivers and zlib.
# The Linux device runtime (drivers/runtime/linux: rangeslamd, its control port and profile-slot
# block devices) goes into the same host library, which rs_profile_tool and the tests use too.
RUNTIME_LINUX_DIR := drivers/runtime/linux
HOSTIO_SRCS := $(sort $(wildcard host_tools/native/src/*.c) $(filter-out %/rangeslamd.c,$(wildcard $(RUNTIME_LINUX_DIR)/*.c)))
HOSTIO_OBJS := $(HOSTIO_SRCS:%.c=$(BUILD)/obj/%.o)
HOSTIO := $(BUILD)/librshost.a
LIBS += $(HOSTIO)
HOST_APPS := $(sort $(wildcard host_tools/native/apps/*.c))
HOST_PROGRAMS += $(HOST_APPS:host_tools/native/apps/%.c=$(BUILD)/bin/%) $(BUILD)/bin/rangeslamd
# Link order: host io, drivers, core.
HOST_LINK = $(HOSTIO) $(DRIVERS_LIB) $(LIB) $(LDLIBS_HOST) $(DRIVERS_LDLIBS)

RUNTIME_LINUX_HDRS := $(wildcard $(RUNTIME_LINUX_DIR)/include/rsrt/*.h)

$(BUILD)/obj/host_tools/%.o: host_tools/%.c $(wildcard host_tools/native/include/rshost/*.h) $(wildcard host_tools/native/src/*.h) $(RUNTIME_LINUX_HDRS) $(wildcard lib/include/rangeslam/*.h)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) -c $< -o $@

$(HOSTIO): $(HOSTIO_OBJS)
	@rm -f $@
	$(AR) rcs $@ $(HOSTIO_OBJS)

$(BUILD)/bin/%: host_tools/native/apps/%.c $(HOSTIO) $(LIB) $(DRIVERS_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) $< -o $@ $(HOST_LINK)

# rangeslamd is built for host_sim here (its board header: mk/profiles.mk); other boards through
# mk/board_build.make.
$(BUILD)/bin/rangeslamd: $(RUNTIME_LINUX_DIR)/rangeslamd.c $(RUNTIME_LINUX_HDRS) $(HOSTIO) $(LIB) $(DRIVERS_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) $< -o $@ $(HOST_LINK)

# The runtime's objects are built by the drivers rule; they also depend on their own headers.
$(filter $(BUILD)/obj/$(RUNTIME_LINUX_DIR)/%,$(HOSTIO_OBJS)): $(RUNTIME_LINUX_HDRS)

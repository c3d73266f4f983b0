# Host-side C programs (log readers, the run tool). They link the core, the drivers and zlib.
HOSTIO_SRCS := $(sort $(wildcard host_tools/native/src/*.c))
HOSTIO_OBJS := $(HOSTIO_SRCS:%.c=$(BUILD)/obj/%.o)
HOSTIO := $(BUILD)/librshost.a
LIBS += $(HOSTIO)
HOST_APPS := $(sort $(wildcard host_tools/native/apps/*.c))
HOST_PROGRAMS += $(HOST_APPS:host_tools/native/apps/%.c=$(BUILD)/bin/%)
# Link order: host io, drivers, core.
HOST_LINK = $(HOSTIO) $(DRIVERS_LIB) $(LIB) $(LDLIBS_HOST) $(DRIVERS_LDLIBS)

$(BUILD)/obj/host_tools/%.o: host_tools/%.c $(wildcard host_tools/native/include/rshost/*.h) $(wildcard host_tools/native/src/*.h) $(wildcard lib/include/rangeslam/*.h)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) -c $< -o $@

$(HOSTIO): $(HOSTIO_OBJS)
	@rm -f $@
	$(AR) rcs $@ $(HOSTIO_OBJS)

$(BUILD)/bin/%: host_tools/native/apps/%.c $(HOSTIO) $(LIB) $(DRIVERS_LIB)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) $< -o $@ $(HOST_LINK)

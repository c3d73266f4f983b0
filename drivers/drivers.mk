# Drivers: transports (serial, USB, SocketCAN, replay, loop) and pure sensor protocol parsers.
# Every .c below drivers/src (including the profile link's drivers/src/link/) goes into
# $(BUILD)/librsdrivers.a. drivers/src/proto holds only OS-free code (checked below).
DRIVERS_SRCS := $(shell find drivers/src -name '*.c' | sort)
DRIVERS_OBJS := $(DRIVERS_SRCS:%.c=$(BUILD)/obj/%.o)
DRIVERS_LIB := $(BUILD)/librsdrivers.a
DRIVERS_LDLIBS := -lusb-1.0 -lm
LIBS += $(DRIVERS_LIB)
DRIVERS_HDRS := $(wildcard drivers/include/rsdrv/*.h) $(shell find drivers/src -name '*.h')
# Headers that must stay inside one backend each, and out of the pure parsers.
DRIVERS_OS_HEADERS := termios.h asm/termbits.h libusb.h linux/can.h

$(BUILD)/obj/drivers/%.o: drivers/%.c $(DRIVERS_HDRS) $(wildcard lib/include/rangeslam/*.h)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_HOST) -c $< -o $@

$(DRIVERS_LIB): $(DRIVERS_OBJS)
	@if grep -nE '^\s*#\s*include\s*<(termios|unistd|fcntl|poll|libusb|linux/|asm/|sys/|net/|stdio|stdlib|time)' \
		drivers/src/proto/*.c drivers/include/rsdrv/*.h | grep -v rs_transport.h; then \
		echo "drivers/src/proto and rsdrv/ headers must stay OS-free"; exit 1; fi
	@for h in $(DRIVERS_OS_HEADERS); do \
		n=$$(grep -rlE "#\s*include\s*<([a-z0-9-]+/)?$$h>" drivers/src | wc -l); \
		if [ $$n -gt 1 ]; then echo "$$h is included by $$n files in drivers/src (one allowed)"; exit 1; fi; done
	@rm -f $@
	$(AR) rcs $@ $(DRIVERS_OBJS)

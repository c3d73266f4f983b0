# The SLAM core: C11, no heap, no OS. Every .c below lib/src is part of it.
LIB_SRCS := $(shell find lib/src -name '*.c' | sort)
LIB_OBJS := $(LIB_SRCS:%.c=$(BUILD)/obj/%.o)
LIB := $(BUILD)/librangeslam.a
LIBS += $(LIB)

$(BUILD)/obj/lib/%.o: lib/%.c $(wildcard lib/include/rangeslam/*.h) $(shell find lib/src -name '*.h')
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_CORE) -c $< -o $@

$(LIB): $(LIB_OBJS)
	@# No malloc in the core: the archive must not reference the heap.
	@if nm -u $(LIB_OBJS) | grep -Ew 'malloc|calloc|realloc|free|aligned_alloc'; then \
		echo "lib/ references the heap"; exit 1; fi
	@rm -f $@
	$(AR) rcs $@ $(LIB_OBJS)

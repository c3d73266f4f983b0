#include "internal/arena.h"

#include <string.h>

void *rs_arena_alloc(rs_arena_t *a, size_t bytes)
{
    uintptr_t start = (uintptr_t)a->base + a->used;
    size_t pad = (size_t)((RS_ARENA_ALIGN - (start % RS_ARENA_ALIGN)) % RS_ARENA_ALIGN);
    if (bytes > a->size || a->used + pad > a->size - bytes) {
        return NULL;
    }
    a->used += pad;
    void *p;
    if (a->base == NULL) {
        /* Measuring: an address that is recognisably not a real allocation. */
        p = (void *)(uintptr_t)RS_ARENA_ALIGN;
    } else {
        p = a->base + a->used;
        memset(p, 0, bytes);
    }
    a->used += bytes;
    return p;
}

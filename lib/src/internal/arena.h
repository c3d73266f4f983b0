/* Bump allocation inside the caller's arena: reservation happens at init only. */
#ifndef RS_INTERNAL_ARENA_H
#define RS_INTERNAL_ARENA_H

#include "rangeslam/rs_types.h"

typedef struct rs_arena {
    uint8_t *base; /* NULL while only measuring (see rs_arena_measure) */
    size_t size;
    size_t used;
} rs_arena_t;

#define RS_ARENA_ALIGN 16u

/* A measuring arena counts bytes without a buffer, so mem_required and init share one code path. */
static inline void rs_arena_measure(rs_arena_t *a) { a->base = NULL; a->size = (size_t)-1; a->used = 0; }

static inline void rs_arena_init(rs_arena_t *a, void *buf, size_t size)
{
    a->base = (uint8_t *)buf;
    a->size = size;
    a->used = 0;
}

/* Returns zeroed, 16-byte-aligned memory, or NULL (and leaves the arena as it was) when short.
 * In measuring mode returns a non-NULL dummy that must never be dereferenced. */
void *rs_arena_alloc(rs_arena_t *a, size_t bytes);

#define RS_ARENA_NEW(a, type, count) ((type *)rs_arena_alloc((a), sizeof(type) * (size_t)(count)))

#endif

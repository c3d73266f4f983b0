/* Seeded PRNG kept inside each instance (no global state): xoshiro128** with splitmix seeding. */
#ifndef RS_INTERNAL_RNG_H
#define RS_INTERNAL_RNG_H

#include "rangeslam/rs_types.h"

typedef struct rs_rng {
    uint32_t s[4];
} rs_rng_t;

void rs_rng_seed(rs_rng_t *rng, uint32_t seed);
uint32_t rs_rng_next(rs_rng_t *rng);
/* Uniform in [0, 1). */
double rs_rng_uniform(rs_rng_t *rng);
/* Standard normal (Box-Muller, no cached second value so the stream depends on call count only). */
double rs_rng_gaussian(rs_rng_t *rng);

#endif

#include "internal/rng.h"

#include <math.h>

static uint32_t rotl(uint32_t x, int k) { return (x << k) | (x >> (32 - k)); }

void rs_rng_seed(rs_rng_t *rng, uint32_t seed)
{
    uint64_t z = (uint64_t)seed + 0x9E3779B97F4A7C15ull;
    for (int i = 0; i < 4; ++i) {
        z += 0x9E3779B97F4A7C15ull;
        uint64_t x = z;
        x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
        x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
        x ^= x >> 31;
        rng->s[i] = (uint32_t)x | 1u;
    }
}

uint32_t rs_rng_next(rs_rng_t *rng)
{
    uint32_t *s = rng->s;
    const uint32_t result = rotl(s[1] * 5u, 7) * 9u;
    const uint32_t t = s[1] << 9;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 11);
    return result;
}

double rs_rng_uniform(rs_rng_t *rng) { return (double)rs_rng_next(rng) * (1.0 / 4294967296.0); }

double rs_rng_gaussian(rs_rng_t *rng)
{
    double u1 = 1.0 - rs_rng_uniform(rng); /* (0, 1]: log is finite */
    double u2 = rs_rng_uniform(rng);
    return sqrt(-2.0 * log(u1)) * cos(2.0 * RS_PI * u2);
}

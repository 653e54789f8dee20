/* rng.h — deterministic pseudo-random numbers (xoshiro256**, seeded by splitmix64).
 *
 * The same seed gives the same stream on every platform: the generator is pure
 * 64-bit integer arithmetic, uniforms are exact 53-bit fractions, and normals use
 * the Marsaglia polar method (only sqrt, which IEEE 754 rounds exactly, and log).
 * No global state: every user owns an rng value. */
#ifndef MC_RNG_H
#define MC_RNG_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    uint64_t s[4];
    double spare;   /* second normal of the last polar pair */
    int has_spare;
} rng;

/* Any 64-bit seed (0 included) gives a valid, distinct stream. */
void rng_seed(rng *r, uint64_t seed);
/* Seeds from a base seed and a stream index, for independent per-task streams
 * (e.g. one per mixture size K) that do not depend on execution order. */
void rng_seed_stream(rng *r, uint64_t seed, uint64_t stream);

uint64_t rng_next_u64(rng *r);
/* Uniform in [0, 1), multiples of 2^-53. */
double rng_uniform(rng *r);
/* Uniform integer in [0, n) without modulo bias; n >= 1. */
uint64_t rng_below(rng *r, uint64_t n);
/* Standard normal N(0, 1). */
double rng_normal(rng *r);
/* Fills out[0..n) with standard normals. */
void rng_normal_fill(rng *r, double *out, size_t n);

#endif

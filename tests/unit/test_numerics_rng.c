/* Deterministic PRNG: the xoshiro256** recurrence, seeding, and the distributions. */
#include "tests/support/testutil.h"

#include <math.h>
#include <string.h>

#include "runtime/core/rng.h"

/* Known answers: the first three worked by hand from the xoshiro256** definition, the rest
 * from an independent transcription of the published splitmix64 / xoshiro256** code. */
static void test_known_answers(void **state)
{
    (void)state;
    rng r;
    rng_seed(&r, 0);
    /* splitmix64 from 0: 0xe220a8397b1dcdaf is its widely quoted first output. */
    assert_true(r.s[0] == 0xe220a8397b1dcdafull && r.s[1] == 0x6e789e6aa1b965f4ull);
    assert_true(r.s[2] == 0x06c45d188009454full && r.s[3] == 0xf88bb8a8724c81ecull);
    assert_true(rng_next_u64(&r) == 11091344671253066420ull);
    assert_true(rng_next_u64(&r) == 13793997310169335082ull);
    assert_true(rng_next_u64(&r) == 1900383378846508768ull);
    r.s[0] = 1, r.s[1] = 2, r.s[2] = 3, r.s[3] = 4;
    assert_true(rng_next_u64(&r) == 11520u);      /* rotl(2 * 5, 7) * 9 */
    assert_true(rng_next_u64(&r) == 0u);          /* s[1] became 2 ^ 2 */
    assert_true(rng_next_u64(&r) == 1509978240u); /* rotl(262149 * 5, 7) * 9 */
    assert_true(rng_next_u64(&r) == 1215971899390074240ull);
    assert_true(rng_next_u64(&r) == 1216172134540287360ull);
    assert_true(rng_next_u64(&r) == 607988272756665600ull);
}

static void test_seeding(void **state)
{
    (void)state;
    rng a, b, c;
    rng_seed(&a, 42);
    rng_seed(&b, 42);
    rng_seed(&c, 43);
    int differ = 0;
    for (int i = 0; i < 1000; i++) {
        uint64_t x = rng_next_u64(&a), y = rng_next_u64(&b), z = rng_next_u64(&c);
        assert_true(x == y);
        differ += x != z;
    }
    assert_true(differ > 990);
    /* Seed 0 is a valid stream; streams of one seed are distinct. */
    rng s0, s1, s2;
    rng_seed(&s0, 0);
    assert_true(s0.s[0] | s0.s[1] | s0.s[2] | s0.s[3]);
    rng_seed_stream(&s1, 7, 1);
    rng_seed_stream(&s2, 7, 2);
    assert_true(rng_next_u64(&s1) != rng_next_u64(&s2));
    /* Filling equals drawing one at a time (the polar spare carries over). */
    double fill[7], one[7];
    rng_seed(&a, 5);
    rng_seed(&b, 5);
    rng_normal_fill(&a, fill, 7);
    for (int i = 0; i < 7; i++) one[i] = rng_normal(&b);
    assert_memory_equal(fill, one, sizeof fill);
}

static void test_uniform_and_below(void **state)
{
    (void)state;
    enum { N = 200000 };
    rng r;
    rng_seed(&r, 1);
    double sum = 0, sq = 0;
    for (int i = 0; i < N; i++) {
        double u = rng_uniform(&r);
        assert_true(u >= 0 && u < 1);
        sum += u;
        sq += u * u;
    }
    assert_true(fabs(sum / N - 0.5) < 4 * sqrt(1.0 / 12 / N));
    assert_true(fabs(sq / N - sum * sum / N / N - 1.0 / 12) < 2e-3);
    /* Chi-square over 7 bins (6 degrees of freedom: 22.5 is the 0.1 % tail). */
    int bins[7] = {0};
    for (int i = 0; i < N; i++) bins[rng_below(&r, 7)]++;
    double chi = 0;
    for (int b = 0; b < 7; b++) chi += pow(bins[b] - N / 7.0, 2) / (N / 7.0);
    assert_true(chi < 22.5);
    assert_true(rng_below(&r, 1) == 0);
}

static void test_normal_moments(void **state)
{
    (void)state;
    enum { N = 200000 };
    rng r;
    rng_seed(&r, 2);
    double m1 = 0, m2 = 0, m4 = 0;
    int tail = 0;
    for (int i = 0; i < N; i++) {
        double z = rng_normal(&r);
        m1 += z;
        m2 += z * z;
        m4 += z * z * z * z;
        tail += fabs(z) > 1.959964;
    }
    m1 /= N, m2 /= N, m4 /= N;
    assert_true(fabs(m1) < 4 / sqrt(N));
    assert_true(fabs(m2 - 1) < 4 * sqrt(2.0 / N));
    assert_true(fabs(m4 - 3) < 4 * sqrt(96.0 / N));
    assert_true(fabs(tail / (double)N - 0.05) < 4 * sqrt(0.05 * 0.95 / N));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_known_answers),
        cmocka_unit_test(test_seeding),
        cmocka_unit_test(test_uniform_and_below),
        cmocka_unit_test(test_normal_moments),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* benchutil.h — clocks and a median shared by the benchmark programs (header
 * only: each benchmark is linked from its one .c file and the libraries). */
#ifndef MC_BENCHUTIL_H
#define MC_BENCHUTIL_H

#include <stdlib.h>
#include <time.h>

/* Seconds on the given clock. */
static inline double bench_clock_s(clockid_t id)
{
    struct timespec ts;
    clock_gettime(id, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Wall time (monotonic). */
static inline double bench_wall_s(void) { return bench_clock_s(CLOCK_MONOTONIC); }

/* CPU time of this thread: the one-core figure, less disturbed by other load on a shared machine. */
static inline double bench_thread_cpu_s(void) { return bench_clock_s(CLOCK_THREAD_CPUTIME_ID); }

/* qsort order for doubles, ascending. */
static inline int bench_by_value(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

#endif

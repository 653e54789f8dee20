/* bench_grammar — front-end throughput: lexing + parsing a generated plan of
 * 100,000 instructions (every form in turn), and the same plan with 90
 * instructions broken (error recovery and diagnostics with source lines,
 * below the front end's stop at 100 errors).
 * Prints the median MB/s and instructions/s over 5 passes, in thread CPU
 * time (less disturbed by other load on a shared machine).  Figures only. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "grammar/grammar.h"
#include "tests/bench/benchutil.h"

#define PASSES 5
#define INSTRUCTIONS 100000

static const char *const forms[] = {
    "walk to the shelf via the door, the corridor and bin 3 facing 90 deg.",
    "pick up the red box from the shelf with the left hand.",
    "carry it to the table via the door with both hands.",
    "put the box on the table.  # done",
    "screw bolt M6 into the hole using the screwdriver with 3 turns.",
    "insert the pin into socket 2 with the right hand.",
    "transfer it to the left hand.",
    "turn left 45\xc2\xb0.",
    "sidestep right 30 cm.",
    "look at fixture A.",
    "wait 1.5 s.",
};

/* The plan text; with broken, every 1111th instruction loses its place. */
static char *make_plan(int broken, size_t *len)
{
    size_t cap = (size_t)INSTRUCTIONS * 80, n = 0;
    char *text = malloc(cap);
    if (!text) return NULL;
    for (int i = 0; i < INSTRUCTIONS; i++) {
        const char *s = broken && i % 1111 == 0 ? "walk to ." : forms[i % (sizeof forms / sizeof forms[0])];
        n += (size_t)snprintf(text + n, cap - n, "%s\n", s);
    }
    *len = n;
    return text;
}

static int run(const char *label, int broken)
{
    size_t len;
    char *text = make_plan(broken, &len);
    if (!text) return -1;
    double secs[PASSES];
    size_t count = 0, errors = 0;
    for (int p = 0; p < PASSES; p++) {
        diag_sink d;
        diag_sink_init(&d);
        ast_plan *plan;
        double t0 = bench_thread_cpu_s();
        grammar_parse("bench.wi", text, len, &d, &plan);
        secs[p] = bench_thread_cpu_s() - t0;
        count = plan ? plan->count : 0;
        errors = d.errors;
        ast_plan_free(plan);
        diag_sink_free(&d);
    }
    qsort(secs, PASSES, sizeof secs[0], bench_by_value);
    double med = secs[PASSES / 2];
    printf("%-8s %7.2f MB  %7zu instructions  %6zu errors  %7.1f MB/s  %9.0f instructions/s\n", label,
           (double)len / 1e6, count, errors, (double)len / 1e6 / med, INSTRUCTIONS / med);
    free(text);
    return 0;
}

int main(void)
{
    if (run("clean", 0) || run("broken", 1)) {
        fprintf(stderr, "bench_grammar: out of memory\n");
        return 1;
    }
    return 0;
}

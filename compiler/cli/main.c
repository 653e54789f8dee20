/* motionc — thin entry point: dispatches to the subcommands in cmd_*.c. */
#include <stdio.h>
#include <string.h>

#include "compiler/cli/cli.h"

static const cli_command commands[] = {
    {"info", "describe a BVH or ASF/AMC motion", cmd_info},
    {"convert", "convert, resample or retarget a motion to BVH", cmd_convert},
    {"kb", "build a scene knowledge base from scene SQL", cmd_kb},
    {"check", "parse a plan and resolve it against a scene", cmd_check},
    {"compile", "compile plans to motion (BVH + sidecar); batches with -j; --emit=tokens|ast|ir", cmd_compile},
    {"train", "build the statistical motion model from a training manifest", cmd_train},
    {"model-info", "per-primitive statistics of a model (samples, latent dim, AIC, K, loglik)", cmd_model_info},
    {"sample", "draw and decode motions of one primitive to BVH", cmd_sample},
    {"synth", "synthesise the motion of a constraint IR plan (BVH + JSON sidecar)", cmd_synth},
    {"diff", "compare two motions by joint positions (golden-motion checks)", cmd_diff},
    {"eval", "quality figures of a motion: foot slide, ground contact, accelerations", cmd_eval},
    {"render", "contact sheet and trajectory plots of a motion as PNG", cmd_render},
};

static void usage(FILE *out)
{
    fprintf(out, "usage: motionc COMMAND [ARGS]   (motionc COMMAND --help for details)\n\ncommands:\n");
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        fprintf(out, "  %-12s %s\n", commands[i].name, commands[i].summary);
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return CLI_USAGE;
    }
    if (strcmp(argv[1], "-h") == 0 || strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "help") == 0) {
        usage(stdout);
        return CLI_OK;
    }
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        if (strcmp(argv[1], commands[i].name) == 0) return commands[i].run(argc - 1, argv + 1);
    fprintf(stderr, "motionc: unknown command '%s'\n", argv[1]);
    usage(stderr);
    return CLI_USAGE;
}

/* motionc model-info — the seed's Table 1 for a model: per primitive the
 * training samples, latent dimension, AIC, Gaussians and average log-likelihood. */
#include <stdio.h>
#include <string.h>

#include "compiler/cli/cli.h"
#include "runtime/synth/model_store.h"

static const char usage[] =
    "usage: motionc model-info MODEL [--graph]\n"
    "Prints per primitive (the seed's Table 1): type, samples, latent dimension (spatial+temporal), AIC,\n"
    "number of Gaussians, average log-likelihood of the training data; then BIC, canonical frames,\n"
    "median step length and heading change, labels (canonical frame) and the hand contact envelope.\n"
    "  --graph   also list the graph edges\n";

int cmd_model_info(int argc, char **argv)
{
    const char *path;
    int graph = 0, npaths, status;
    const cli_option options[] = {{"--graph", CLI_FLAG, &graph, 0, 0}};
    if (cli_parse_args(argc, argv, usage, options, 1, &path, 1, &npaths, &status)) return status;
    if (!npaths) return cli_usage_error(usage, "a MODEL is required");
    diag_sink d;
    diag_sink_init(&d);
    motion_model m;
    if (model_load(path, &m, &d) == 0) {
        printf("model %s: %d joints, %g fps, %d primitives, %d graph edges\n", path, m.skel.njoints, m.fps, m.nprims,
               m.nedges);
        printf("%-28s %-8s %7s %5s %5s %12s %3s %9s %12s %6s %8s %8s  %s\n", "primitive", "type", "samples", "dim",
               "(s+t)", "AIC", "K", "loglik", "BIC", "frames", "step_cm", "turn_deg", "labels");
        for (int i = 0; i < m.nprims; i++) {
            const model_primitive *p = &m.prims[i];
            char st[16];
            snprintf(st, sizeof st, "%d+%d", p->nspatial, p->ntemporal);
            printf("%-28s %-8s %7d %5d %5s %12.4f %3d %9.4f %12.4f %6d %8.1f %8.1f ", p->name,
                   model_prim_type_name(p->type), p->stats.nsamples, model_latent_dim(p), st, p->stats.aic,
                   p->stats.gmm_k, p->stats.mean_loglik, p->stats.bic, p->nframes, p->stats.median_step_cm,
                   p->stats.median_heading_deg);
            for (int l = 0; l < p->nlabels; l++) printf(" %s@%.1f", p->labels[l].name, p->labels[l].time);
            printf("\n");
            if (p->stats.ncontacts > 0)
                printf("%-28s contact envelope (cm, x left, y up, z forward): x %.0f..%.0f y %.0f..%.0f z %.0f..%.0f\n",
                       "", p->stats.contact_min_cm.x, p->stats.contact_max_cm.x, p->stats.contact_min_cm.y,
                       p->stats.contact_max_cm.y, p->stats.contact_min_cm.z, p->stats.contact_max_cm.z);
        }
        if (graph)
            for (int e = 0; e < m.nedges; e++)
                printf("edge %s -> %s\n", m.prims[m.edges[e].from].name, m.prims[m.edges[e].to].name);
        model_free(&m);
    }
    int rc = cli_report(&d);
    diag_sink_free(&d);
    return rc;
}

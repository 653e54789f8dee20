/* train_internal.h — the parsed training manifest, shared by train_manifest.c
 * and train.c (not a public interface: use train.h). */
#ifndef MC_TRAIN_INTERNAL_H
#define MC_TRAIN_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "runtime/offline/segment.h"
#include "runtime/offline/train.h"

#define TRAIN_ACTION_MAX 32

typedef enum { TRAIN_RULE_WALK, TRAIN_RULE_REACH } train_rule;
typedef enum { TRAIN_FORMAT_BVH, TRAIN_FORMAT_AMC } train_format;

typedef struct {
    char name[TRAIN_ACTION_MAX];
    train_rule rule;
    seg_params params;
} train_action;

typedef struct {
    char name[64];
    int line;
    train_format format;
    int nglobs;
    char **globs;       /* relative to the data root */
    char *asf_pattern;  /* relative to the data root, {N} fields */
    char *map_path;     /* resolved */
    double unit_cm;     /* 0: the file's own */
    double fps;         /* amc capture rate (0: 120) */
    int drop_first;
    int action;         /* index into actions */
} train_source;

struct train_manifest {
    char *path;
    char *data_root;
    int data_root_fixed; /* set by --mocap */
    char *target;        /* relative to the data root */
    double fps;
    int max_samples, min_samples;
    double spatial_tolerance_cm, temporal_tolerance, variance, recon_tolerance_cm, recon_tolerance_time;
    int gmm_kmax;
    uint64_t seed;
    int nactions;
    train_action *actions;
    int nsources;
    train_source *sources;
};

/* data_root joined with a relative path (malloc'd; NULL when out of memory). */
char *train_data_path(const train_manifest *mf, const char *rel);

#endif

#include "runtime/core/body.h"

#include <ctype.h>
#include <string.h>

typedef enum { PART_NONE, PART_HIPS, PART_FOOT, PART_TOES, PART_HAND } body_part;

static const struct {
    const char *word;
    body_part part;
} part_words[] = {
    {"hips", PART_HIPS}, {"hip", PART_HIPS},   {"pelvis", PART_HIPS},   {"foot", PART_FOOT},
    {"ankle", PART_FOOT}, {"toes", PART_TOES}, {"toe", PART_TOES},      {"toebase", PART_TOES},
    {"hand", PART_HAND}, {"wrist", PART_HAND},
};

static body_part part_of(const char *word)
{
    for (size_t i = 0; i < sizeof part_words / sizeof part_words[0]; i++)
        if (strcmp(word, part_words[i].word) == 0) return part_words[i].part;
    return PART_NONE;
}

/* Acclaim segment names that take a one-letter side prefix (lfemur, rhumerus). */
static const char *acclaim_segments[] = {"hipjoint", "femur", "tibia",  "foot",    "toes",   "clavicle",
                                         "humerus",  "radius", "wrist", "hand",    "fingers", "thumb"};

static int is_acclaim_segment(const char *word)
{
    for (size_t i = 0; i < sizeof acclaim_segments / sizeof acclaim_segments[0]; i++)
        if (strcmp(word, acclaim_segments[i]) == 0) return 1;
    return 0;
}

/* Lower-case alphanumeric word of a joint name without namespace prefix and
 * side marker; *side is BODY_LEFT/BODY_RIGHT or -1. */
static void split_side(const char *name, char word[SKEL_NAME_MAX], int *side)
{
    const char *colon = strrchr(name, ':'); /* namespace prefixes, e.g. "mixamorig:" */
    if (colon) name = colon + 1;
    size_t n = strlen(name);
    *side = -1;
    /* suffix side marker: Foot_L, foot.R, Hand-L */
    if (n >= 3 && strchr("_.-", name[n - 2]) && strchr("LlRr", name[n - 1])) {
        *side = tolower((unsigned char)name[n - 1]) == 'l' ? BODY_LEFT : BODY_RIGHT;
        n -= 2;
    }
    size_t w = 0;
    for (size_t i = 0; i < n && w + 1 < SKEL_NAME_MAX; i++)
        if (isalnum((unsigned char)name[i])) word[w++] = (char)tolower((unsigned char)name[i]);
    word[w] = '\0';
    if (*side >= 0) return;
    size_t skip = 0;
    if (strncmp(word, "left", 4) == 0 && word[4]) *side = BODY_LEFT, skip = 4;
    else if (strncmp(word, "right", 5) == 0 && word[5]) *side = BODY_RIGHT, skip = 5;
    else if ((word[0] == 'l' || word[0] == 'r') && (is_acclaim_segment(word + 1) || part_of(word + 1) != PART_NONE))
        *side = word[0] == 'l' ? BODY_LEFT : BODY_RIGHT, skip = 1; /* Acclaim: lfoot, rhand */
    memmove(word, word + skip, strlen(word + skip) + 1);
}

static body_part classify(const char *name, int *side)
{
    char word[SKEL_NAME_MAX];
    split_side(name, word, side);
    return part_of(word);
}

int body_side_of(const char *name)
{
    char word[SKEL_NAME_MAX];
    int side;
    split_side(name, word, &side);
    return side;
}

void body_find_roles(const skeleton *s, body_roles *roles)
{
    roles->hips = -1;
    for (int k = 0; k < BODY_SIDES; k++) roles->foot[k] = roles->toes[k] = roles->hand[k] = -1;
    for (int j = 0; j < s->njoints; j++) {
        int side;
        body_part part = classify(s->joints[j].name, &side);
        if (part == PART_HIPS && side < 0) {
            if (roles->hips < 0) roles->hips = j;
            continue;
        }
        if (side < 0) continue;
        int *slot = part == PART_FOOT ? &roles->foot[side]
                  : part == PART_TOES ? &roles->toes[side]
                  : part == PART_HAND ? &roles->hand[side]
                                      : NULL;
        if (slot && *slot < 0) *slot = j;
    }
    /* Acclaim skeletons call the pelvis "root"; others without a hips joint use their root too. */
    if (roles->hips < 0 && s->njoints > 0) roles->hips = 0;
}

const char *body_side_name(body_side side) { return side == BODY_LEFT ? "L" : "R"; }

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

/* Splits a joint name into side and part word; side -1 when it has none. */
static body_part classify(const char *name, int *side)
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
    char word[SKEL_NAME_MAX];
    size_t w = 0;
    for (size_t i = 0; i < n && w + 1 < sizeof word; i++)
        if (isalnum((unsigned char)name[i])) word[w++] = (char)tolower((unsigned char)name[i]);
    word[w] = '\0';
    const char *rest = word;
    if (*side < 0) {
        if (strncmp(word, "left", 4) == 0 && part_of(word + 4) != PART_NONE) *side = BODY_LEFT, rest = word + 4;
        else if (strncmp(word, "right", 5) == 0 && part_of(word + 5) != PART_NONE) *side = BODY_RIGHT, rest = word + 5;
        else if ((word[0] == 'l' || word[0] == 'r') && part_of(word + 1) != PART_NONE) {
            *side = word[0] == 'l' ? BODY_LEFT : BODY_RIGHT; /* Acclaim: lfoot, rhand */
            rest = word + 1;
        }
    }
    return part_of(rest);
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

/* body.h — body roles (hips, feet, toes, hands) found by joint-name patterns.
 *
 * Review tools need to know which joints are the feet and hands without a
 * joint map.  Names are matched case-insensitively after dropping a namespace
 * prefix ("mixamorig:") and separators; the side is a "Left"/"Right" prefix,
 * a "_L"/".L"/"-L" suffix or an Acclaim-style single-letter prefix ("lfoot"):
 *     Foot_L, LeftFoot, lfoot, l_foot, LeftAnkle     -> foot, left
 *     Toes_L, LeftToeBase, ltoes, LeftToe            -> toes, left
 *     Hand_L, LeftHand, lhand, LeftWrist             -> hand, left
 *     Hips, Pelvis, hip, root (Acclaim)              -> hips
 * A skeleton may lack any of them (-1). */
#ifndef MC_BODY_H
#define MC_BODY_H

#include "runtime/core/skeleton.h"

typedef enum { BODY_LEFT, BODY_RIGHT, BODY_SIDES } body_side;

typedef struct {
    int hips;                /* the pelvis joint; the root when no joint is named so */
    int foot[BODY_SIDES];    /* ankle joints */
    int toes[BODY_SIDES];
    int hand[BODY_SIDES];    /* wrist joints */
} body_roles;

/* Fills roles from joint names (first match in joint order wins). */
void body_find_roles(const skeleton *s, body_roles *roles);

/* The side a joint name marks (BODY_LEFT, BODY_RIGHT), or -1 (spine, head, or
 * a name without marker; "LeftHandIndex1" is left). */
int body_side_of(const char *name);

/* "L" / "R". */
const char *body_side_name(body_side side);

#endif

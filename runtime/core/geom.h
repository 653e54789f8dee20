/* geom.h — small value types for 3-D motion: vec3, quat, mat3.
 *
 * Double precision everywhere; every function is static inline and takes and
 * returns values, so call sites read like the maths.  Rotations follow the
 * column-vector convention: v' = R v, and q1*q2 applies q2 first.
 * Euler angles are radians; an euler_order names the axes in the order the
 * rotation matrices are multiplied (BVH channel order): ZXY means Rz*Rx*Ry. */
#ifndef MC_GEOM_H
#define MC_GEOM_H

#include <math.h>

#define GEOM_PI 3.14159265358979323846
#define GEOM_DEG (GEOM_PI / 180.0)

typedef struct { double x, y, z; } vec3;
typedef struct { double w, x, y, z; } quat;
typedef struct { double m[3][3]; } mat3; /* row-major: m[row][col] */

/* ------------------------------------------------------------------ vec3 */
static inline vec3 vec3_make(double x, double y, double z) { vec3 v = {x, y, z}; return v; }
static inline vec3 vec3_zero(void) { return vec3_make(0, 0, 0); }
static inline vec3 vec3_add(vec3 a, vec3 b) { return vec3_make(a.x + b.x, a.y + b.y, a.z + b.z); }
static inline vec3 vec3_sub(vec3 a, vec3 b) { return vec3_make(a.x - b.x, a.y - b.y, a.z - b.z); }
static inline vec3 vec3_scale(vec3 a, double s) { return vec3_make(a.x * s, a.y * s, a.z * s); }
static inline vec3 vec3_mul(vec3 a, vec3 b) { return vec3_make(a.x * b.x, a.y * b.y, a.z * b.z); }
static inline double vec3_dot(vec3 a, vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static inline vec3 vec3_cross(vec3 a, vec3 b)
{
    return vec3_make(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
static inline double vec3_len(vec3 a) { return sqrt(vec3_dot(a, a)); }
static inline double vec3_dist(vec3 a, vec3 b) { return vec3_len(vec3_sub(a, b)); }
static inline vec3 vec3_norm(vec3 a)
{
    double l = vec3_len(a);
    return l > 0 ? vec3_scale(a, 1.0 / l) : a;
}
static inline vec3 vec3_lerp(vec3 a, vec3 b, double t) { return vec3_add(a, vec3_scale(vec3_sub(b, a), t)); }
static inline double vec3_get(vec3 v, int axis) { return axis == 0 ? v.x : axis == 1 ? v.y : v.z; }
static inline vec3 vec3_set(vec3 v, int axis, double s)
{
    if (axis == 0) v.x = s; else if (axis == 1) v.y = s; else v.z = s;
    return v;
}
static inline vec3 vec3_axis(int axis) { return vec3_set(vec3_zero(), axis, 1.0); }
static inline int vec3_isfinite(vec3 v) { return isfinite(v.x) && isfinite(v.y) && isfinite(v.z); }

/* ------------------------------------------------------------------ quat */
static inline quat quat_make(double w, double x, double y, double z) { quat q = {w, x, y, z}; return q; }
static inline quat quat_identity(void) { return quat_make(1, 0, 0, 0); }
static inline double quat_dot(quat a, quat b) { return a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z; }
static inline quat quat_neg(quat q) { return quat_make(-q.w, -q.x, -q.y, -q.z); }
static inline quat quat_conj(quat q) { return quat_make(q.w, -q.x, -q.y, -q.z); }
static inline quat quat_scale(quat q, double s) { return quat_make(q.w * s, q.x * s, q.y * s, q.z * s); }
static inline quat quat_add(quat a, quat b) { return quat_make(a.w + b.w, a.x + b.x, a.y + b.y, a.z + b.z); }
static inline quat quat_normalize(quat q)
{
    double l = sqrt(quat_dot(q, q));
    return l > 0 ? quat_scale(q, 1.0 / l) : quat_identity();
}
static inline quat quat_mul(quat a, quat b)
{
    return quat_make(a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
                     a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                     a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
                     a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w);
}
static inline vec3 quat_rotate(quat q, vec3 v)
{
    vec3 u = vec3_make(q.x, q.y, q.z);
    vec3 t = vec3_scale(vec3_cross(u, v), 2.0);
    return vec3_add(vec3_add(v, vec3_scale(t, q.w)), vec3_cross(u, t));
}
static inline quat quat_from_axis_angle(vec3 axis, double angle)
{
    vec3 a = vec3_norm(axis);
    double s = sin(0.5 * angle);
    return quat_make(cos(0.5 * angle), a.x * s, a.y * s, a.z * s);
}
/* The same rotation on the hemisphere of ref (q and -q are one rotation). */
static inline quat quat_hemisphere(quat q, quat ref) { return quat_dot(q, ref) < 0 ? quat_neg(q) : q; }

/* Logarithm of a unit quaternion: the rotation vector halved (axis * angle/2). */
static inline vec3 quat_log(quat q)
{
    if (q.w < 0) q = quat_neg(q);
    double s = sqrt(q.x * q.x + q.y * q.y + q.z * q.z);
    if (s < 1e-12) return vec3_make(q.x, q.y, q.z);
    double half = atan2(s, q.w);
    return vec3_scale(vec3_make(q.x, q.y, q.z), half / s);
}
static inline quat quat_exp(vec3 v)
{
    double half = vec3_len(v);
    if (half < 1e-12) return quat_normalize(quat_make(1, v.x, v.y, v.z));
    double s = sin(half) / half;
    return quat_make(cos(half), v.x * s, v.y * s, v.z * s);
}
static inline quat quat_slerp(quat a, quat b, double t)
{
    b = quat_hemisphere(b, a);
    double d = quat_dot(a, b);
    if (d > 0.9995) return quat_normalize(quat_add(a, quat_scale(quat_add(b, quat_neg(a)), t)));
    double th = acos(d > 1 ? 1 : d);
    double sa = sin((1 - t) * th), sb = sin(t * th), s = sin(th);
    return quat_add(quat_scale(a, sa / s), quat_scale(b, sb / s));
}
/* Rotation angle in radians between two orientations, in [0, pi]; atan2 keeps
 * it accurate for tiny angles, where acos of the dot product is not. */
static inline double quat_angle_between(quat a, quat b)
{
    quat d = quat_mul(quat_conj(quat_normalize(a)), quat_normalize(b));
    double s = sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    return 2.0 * atan2(s, fabs(d.w));
}
/* Shortest rotation taking direction a onto direction b. */
static inline quat quat_between(vec3 a, vec3 b)
{
    a = vec3_norm(a);
    b = vec3_norm(b);
    double d = vec3_dot(a, b);
    if (d < -0.999999) {
        vec3 ortho = fabs(a.x) < 0.9 ? vec3_make(1, 0, 0) : vec3_make(0, 1, 0);
        return quat_from_axis_angle(vec3_cross(a, ortho), GEOM_PI);
    }
    vec3 c = vec3_cross(a, b);
    return quat_normalize(quat_make(1 + d, c.x, c.y, c.z));
}

/* The twist of q about a unit axis (swing-twist decomposition q = swing * twist
 * with the twist about the axis): the rotation about the axis nearest q.  The
 * identity when q turns the axis half round (no twist is defined). */
static inline quat quat_twist(quat q, vec3 axis)
{
    double p = q.x * axis.x + q.y * axis.y + q.z * axis.z;
    quat t = quat_make(q.w, axis.x * p, axis.y * p, axis.z * p);
    double l = sqrt(quat_dot(t, t));
    return l > 1e-9 ? quat_scale(t, 1.0 / l) : quat_identity();
}
/* The signed angle of q's twist about a unit axis, in (-pi, pi]. */
static inline double quat_twist_angle(quat q, vec3 axis)
{
    quat t = quat_twist(q, axis);
    if (t.w < 0) t = quat_neg(t);
    return 2 * atan2(t.x * axis.x + t.y * axis.y + t.z * axis.z, t.w);
}

/* ------------------------------------------------------------------ mat3 */
static inline mat3 quat_to_mat3(quat q)
{
    double w = q.w, x = q.x, y = q.y, z = q.z;
    mat3 r = {{{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
               {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
               {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}}};
    return r;
}
static inline quat mat3_to_quat(mat3 a)
{
    const double (*m)[3] = a.m;
    double tr = m[0][0] + m[1][1] + m[2][2];
    quat q;
    if (tr > 0) {
        double s = 2.0 * sqrt(tr + 1.0);
        q = quat_make(0.25 * s, (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s);
    } else if (m[0][0] > m[1][1] && m[0][0] > m[2][2]) {
        double s = 2.0 * sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]);
        q = quat_make((m[2][1] - m[1][2]) / s, 0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s);
    } else if (m[1][1] > m[2][2]) {
        double s = 2.0 * sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]);
        q = quat_make((m[0][2] - m[2][0]) / s, (m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s);
    } else {
        double s = 2.0 * sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]);
        q = quat_make((m[1][0] - m[0][1]) / s, (m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s);
    }
    return quat_normalize(q);
}
static inline vec3 mat3_apply(mat3 a, vec3 v)
{
    return vec3_make(a.m[0][0] * v.x + a.m[0][1] * v.y + a.m[0][2] * v.z,
                     a.m[1][0] * v.x + a.m[1][1] * v.y + a.m[1][2] * v.z,
                     a.m[2][0] * v.x + a.m[2][1] * v.y + a.m[2][2] * v.z);
}

/* ----------------------------------------------------------------- Euler */
typedef enum { EULER_XYZ, EULER_XZY, EULER_YXZ, EULER_YZX, EULER_ZXY, EULER_ZYX } euler_order;

/* Axes (0=x,1=y,2=z) of an order, first to last. */
static inline void euler_axes(euler_order o, int ax[3])
{
    static const int table[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
    ax[0] = table[o][0];
    ax[1] = table[o][1];
    ax[2] = table[o][2];
}
/* The order whose first two axes are a0, a1 (0=x, 1=y, 2=z; a0 != a1). */
static inline euler_order euler_order_of(int a0, int a1)
{
    int larger_rest = a0 == 2 ? 1 : 2; /* of the two axes a0 leaves, the larger */
    return (euler_order)(a0 * 2 + (a1 == larger_rest));
}
/* angles holds the angle about x, y and z (radians), whatever the order. */
static inline quat quat_from_euler(vec3 angles, euler_order o)
{
    int ax[3];
    euler_axes(o, ax);
    quat q = quat_identity();
    for (int i = 0; i < 3; i++)
        q = quat_mul(q, quat_from_axis_angle(vec3_axis(ax[i]), vec3_get(angles, ax[i])));
    return q;
}
/* Inverse of quat_from_euler; the middle angle lies in [-pi/2, pi/2]. */
static inline vec3 quat_to_euler(quat q, euler_order o)
{
    int ax[3];
    euler_axes(o, ax);
    int i = ax[0], j = ax[1], k = ax[2];
    double s = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0; /* even permutation: +1 */
    mat3 r = quat_to_mat3(quat_normalize(q));
    const double (*m)[3] = r.m;
    double sb = s * m[i][k];
    if (sb > 1) sb = 1;
    if (sb < -1) sb = -1;
    double a, b = asin(sb), c;
    if (fabs(sb) < 1.0 - 1e-12) {
        a = atan2(-s * m[j][k], m[k][k]);
        c = atan2(-s * m[i][j], m[i][i]);
    } else { /* gimbal lock: put all of the first-and-last rotation in a */
        a = atan2(s * m[k][j], m[j][j]);
        c = 0;
    }
    vec3 out = vec3_zero();
    out = vec3_set(out, i, a);
    out = vec3_set(out, j, b);
    out = vec3_set(out, k, c);
    return out;
}

#endif

"""Quaternion kernels (numba), layout w x y z, float64.

Two levels:
- scalar helpers (`q_mul`, `q_rotate`, ...) take and return plain floats/tuples so other kernels
  (FK, IK, blending) inline them without allocating;
- batch kernels (`mul_into`, `slerp_into`, ...) run over contiguous (N, 4) arrays and write into
  a preallocated `out` (argument order: outputs, inputs, parameters).

`locomotion.quat` wraps the batch kernels for arrays of any leading shape.
"""
import math

import numpy as np
from numba import njit

EPS = 1e-12

HALF_PI2 = (0.5 * math.pi) ** 2


# 1/k! of the Taylor series of sin a / a and cos a in x = a * a, highest power first
SINC_TERMS = tuple(1.0 / math.factorial(k) for k in range(21, 2, -2))   # 1/21! .. 1/3!
COS_TERMS = tuple(1.0 / math.factorial(k) for k in range(22, 1, -2))    # 1/22! .. 1/2!


@njit(cache=True, inline="always")
def sinc_cos2(x):
    """(sin a / a, cos a) from x = a * a, for a * a <= (pi/2)^2: Taylor series (sin to a^21,
    cos to a^22; the first dropped terms are below 1e-18 there). Branch-free multiply-adds
    instead of two libm calls and a square root."""
    s = SINC_TERMS[0]
    for k in range(1, len(SINC_TERMS)):
        s = SINC_TERMS[k] - x * s        # Horner with alternating signs
    c = COS_TERMS[0]
    for k in range(1, len(COS_TERMS)):
        c = COS_TERMS[k] - x * c
    return 1.0 - x * s, 1.0 - x * c


# ---------------------------------------------------------------- scalar helpers (inlined)
@njit(cache=True, inline="always")
def q_mul(aw, ax, ay, az, bw, bx, by, bz):
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


@njit(cache=True, inline="always")
def q_rotate(qw, qx, qy, qz, vx, vy, vz):
    # v' = v + 2w(q x v) + 2 q x (q x v): 15 mul, cheaper than building a matrix
    tx = 2.0 * (qy * vz - qz * vy)
    ty = 2.0 * (qz * vx - qx * vz)
    tz = 2.0 * (qx * vy - qy * vx)
    return (vx + qw * tx + (qy * tz - qz * ty),
            vy + qw * ty + (qz * tx - qx * tz),
            vz + qw * tz + (qx * ty - qy * tx))


@njit(cache=True, inline="always")
def q_normalize(w, x, y, z):
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n < EPS:
        return 1.0, 0.0, 0.0, 0.0
    return w / n, x / n, y / n, z / n


@njit(cache=True, inline="always")
def q_axis_angle(ax, ay, az, angle):
    h = 0.5 * angle
    s = math.sin(h)
    return math.cos(h), ax * s, ay * s, az * s


@njit(cache=True, inline="always")
def q_arc(aw, ax, ay, az, bw, bx, by, bz):
    """What a slerp from a to b works out before t: (sign, d, theta, sin theta) with b's
    sign flipped for the shorter arc (q and -q are the same rotation) and d = cos theta
    >= 0; theta = sin theta = 0 where a and b are so nearly parallel that the slerp is an
    nlerp (exact to rounding, and no 0/0). A clip's frames give these once per frame pair
    (kernels/sample.py frame_arcs_into)."""
    d = aw * bw + ax * bx + ay * by + az * bz
    sign = 1.0
    if d < 0.0:
        sign, d = -1.0, -d
    if d > 0.9995:
        return sign, d, 0.0, 0.0
    return sign, d, math.acos(d), math.sqrt((1.0 - d) * (1.0 + d))


@njit(cache=True, inline="always")
def q_slerp_arc(aw, ax, ay, az, bw, bx, by, bz, sign, d, th, sin_th, t):
    """q_slerp(a, b, t) given q_arc(a, b): q_slerp's own operations in its order, so the
    same bits (q_slerp keeps its single pass: splitting it costs ~10 % where a and b are
    new every call)."""
    bw, bx, by, bz = sign * bw, sign * bx, sign * by, sign * bz
    if th == 0.0:
        return q_normalize(aw + t * (bw - aw), ax + t * (bx - ax),
                           ay + t * (by - ay), az + t * (bz - az))
    # sin((1-t) th) = sin th cos(t th) - cos th sin(t th); t th <= th <= pi/2 (d >= 0)
    a = t * th
    sn, cs = sinc_cos2(a * a)
    kb = sn * a / sin_th
    ka = cs - d * kb
    return ka * aw + kb * bw, ka * ax + kb * bx, ka * ay + kb * by, ka * az + kb * bz


@njit(cache=True, inline="always")
def q_slerp(aw, ax, ay, az, bw, bx, by, bz, t):
    d = aw * bw + ax * bx + ay * by + az * bz
    if d < 0.0:  # shorter arc: q and -q are the same rotation
        bw, bx, by, bz, d = -bw, -bx, -by, -bz, -d
    if d > 0.9995:  # nearly parallel: nlerp is exact to rounding and avoids 0/0
        return q_normalize(aw + t * (bw - aw), ax + t * (bx - ax),
                           ay + t * (by - ay), az + t * (bz - az))
    # sin((1-t) th) = sin th cos(t th) - cos th sin(t th); t th <= th <= pi/2 (d >= 0)
    th = math.acos(d)
    a = t * th
    sn, cs = sinc_cos2(a * a)
    kb = sn * a / math.sqrt((1.0 - d) * (1.0 + d))
    ka = cs - d * kb
    return ka * aw + kb * bw, ka * ax + kb * bx, ka * ay + kb * by, ka * az + kb * bz


@njit(cache=True, inline="always")
def q_log(w, x, y, z):
    """Rotation vector / 2 (so exp(log(q)) == q); w is taken >= 0 (shorter arc)."""
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-9:
        return x, y, z  # sin(a)/a -> 1
    a = math.atan2(s, w)
    k = a / s
    return x * k, y * k, z * k


@njit(cache=True, inline="always")
def q_exp(x, y, z):
    a2 = x * x + y * y + z * z
    if a2 <= HALF_PI2:  # offsets and steps are small angles: series, no libm
        k, c = sinc_cos2(a2)
        return c, x * k, y * k, z * k
    a = math.sqrt(a2)
    k = math.sin(a) / a
    return math.cos(a), x * k, y * k, z * k


@njit(cache=True, inline="always")
def q_yaw(w, x, y, z, fx, fy, fz):
    """Heading about +Y of the rotated local forward axis f: atan2(f'.x, f'.z)."""
    rx, ry, rz = q_rotate(w, x, y, z, fx, fy, fz)
    return math.atan2(rx, rz)


# ---------------------------------------------------------------- batch kernels, (N, 4) arrays
@njit(cache=True)
def mul_into(out, a, b):
    for i in range(out.shape[0]):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = q_mul(
            a[i, 0], a[i, 1], a[i, 2], a[i, 3], b[i, 0], b[i, 1], b[i, 2], b[i, 3])


@njit(cache=True)
def inv_into(out, q):
    """True inverse (conjugate / |q|^2), so non-unit input is handled too."""
    for i in range(out.shape[0]):
        n = q[i, 0] ** 2 + q[i, 1] ** 2 + q[i, 2] ** 2 + q[i, 3] ** 2
        n = 1.0 / n if n > EPS else 0.0
        out[i, 0] = q[i, 0] * n
        out[i, 1] = -q[i, 1] * n
        out[i, 2] = -q[i, 2] * n
        out[i, 3] = -q[i, 3] * n


@njit(cache=True)
def rotate_into(out, q, v):
    for i in range(out.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = q_rotate(
            q[i, 0], q[i, 1], q[i, 2], q[i, 3], v[i, 0], v[i, 1], v[i, 2])


@njit(cache=True)
def normalize_into(out, q):
    for i in range(out.shape[0]):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = q_normalize(q[i, 0], q[i, 1], q[i, 2], q[i, 3])


@njit(cache=True)
def from_euler_into(out, angles, axes):
    """out[i] = R_axes[0](angles[i,0]) * R_axes[1](angles[i,1]) * ..., axes 0/1/2 = X/Y/Z.

    This is BVH's convention: rotation channels compose in the order they are listed."""
    for i in range(out.shape[0]):
        w, x, y, z = 1.0, 0.0, 0.0, 0.0
        for k in range(axes.shape[0]):
            h = 0.5 * angles[i, k]
            c, s = math.cos(h), math.sin(h)
            a = axes[k]
            if a == 0:
                w, x, y, z = q_mul(w, x, y, z, c, s, 0.0, 0.0)
            elif a == 1:
                w, x, y, z = q_mul(w, x, y, z, c, 0.0, s, 0.0)
            else:
                w, x, y, z = q_mul(w, x, y, z, c, 0.0, 0.0, s)
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = w, x, y, z


@njit(cache=True, inline="always")
def _matrix(m, w, x, y, z):
    """Write the rotation matrix of unit (w, x, y, z) into the (3, 3) array m."""
    m[0, 0] = 1 - 2 * (y * y + z * z)
    m[0, 1] = 2 * (x * y - w * z)
    m[0, 2] = 2 * (x * z + w * y)
    m[1, 0] = 2 * (x * y + w * z)
    m[1, 1] = 1 - 2 * (x * x + z * z)
    m[1, 2] = 2 * (y * z - w * x)
    m[2, 0] = 2 * (x * z - w * y)
    m[2, 1] = 2 * (y * z + w * x)
    m[2, 2] = 1 - 2 * (x * x + y * y)


@njit(cache=True)
def to_matrix_into(out, q):
    for i in range(out.shape[0]):
        w, x, y, z = q_normalize(q[i, 0], q[i, 1], q[i, 2], q[i, 3])
        _matrix(out[i], w, x, y, z)


@njit(cache=True)
def from_matrix_into(out, m):
    """Shepperd's method: pick the largest diagonal term so the square root is well conditioned."""
    for i in range(out.shape[0]):
        m00, m01, m02 = m[i, 0, 0], m[i, 0, 1], m[i, 0, 2]
        m10, m11, m12 = m[i, 1, 0], m[i, 1, 1], m[i, 1, 2]
        m20, m21, m22 = m[i, 2, 0], m[i, 2, 1], m[i, 2, 2]
        tr = m00 + m11 + m22
        if tr > 0.0:
            s = 2.0 * math.sqrt(tr + 1.0)
            w, x, y, z = 0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s
        elif m00 > m11 and m00 > m22:
            s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
            w, x, y, z = (m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s
        elif m11 > m22:
            s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
            w, x, y, z = (m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s
        else:
            s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
            w, x, y, z = (m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s
        if w < 0.0:
            w, x, y, z = -w, -x, -y, -z
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = q_normalize(w, x, y, z)


@njit(cache=True)
def to_euler_into(out, q, axes):
    """Inverse of `from_euler_into` for three distinct axes (Tait-Bryan), any order.

    With R = R_i(a) R_j(b) R_k(c) and s = +1 for cyclic (i, j, k), -1 otherwise:
    b = asin(s R[i,k]), a = atan2(-s R[j,k], R[k,k]), c = atan2(-s R[i,j], R[i,i]).
    At gimbal lock (cos b ~ 0) c is set to 0 and a absorbs the remaining rotation."""
    i, j, k = axes[0], axes[1], axes[2]
    s = 1.0 if (j - i) % 3 == 1 else -1.0
    r = np.empty((3, 3))
    for n in range(out.shape[0]):
        w, x, y, z = q_normalize(q[n, 0], q[n, 1], q[n, 2], q[n, 3])
        _matrix(r, w, x, y, z)
        sb = min(1.0, max(-1.0, s * r[i, k]))
        b = math.asin(sb)
        if math.sqrt(r[i, i] ** 2 + r[i, j] ** 2) > 1e-9:
            a = math.atan2(-s * r[j, k], r[k, k])
            c = math.atan2(-s * r[i, j], r[i, i])
        else:
            a = math.atan2(s * r[k, j], r[j, j])
            c = 0.0
        out[n, 0], out[n, 1], out[n, 2] = a, b, c


@njit(cache=True)
def slerp_into(out, a, b, t):
    for i in range(out.shape[0]):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = q_slerp(
            a[i, 0], a[i, 1], a[i, 2], a[i, 3], b[i, 0], b[i, 1], b[i, 2], b[i, 3], t[i])


@njit(cache=True)
def nlerp_into(out, a, b, t):
    for i in range(out.shape[0]):
        sgn = 1.0 if a[i, 0] * b[i, 0] + a[i, 1] * b[i, 1] + a[i, 2] * b[i, 2] + a[i, 3] * b[i, 3] >= 0 else -1.0
        u = t[i]
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = q_normalize(
            (1 - u) * a[i, 0] + u * sgn * b[i, 0], (1 - u) * a[i, 1] + u * sgn * b[i, 1],
            (1 - u) * a[i, 2] + u * sgn * b[i, 2], (1 - u) * a[i, 3] + u * sgn * b[i, 3])


@njit(cache=True)
def log_into(out, q):
    for i in range(out.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = q_log(q[i, 0], q[i, 1], q[i, 2], q[i, 3])


@njit(cache=True)
def exp_into(out, v):
    for i in range(out.shape[0]):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = q_exp(v[i, 0], v[i, 1], v[i, 2])


@njit(cache=True)
def swing_twist_into(out_swing, out_twist, q, axis):
    """q = swing * twist, twist a rotation about `axis` (unit), swing about an axis normal to it."""
    ax, ay, az = axis[0], axis[1], axis[2]
    for i in range(q.shape[0]):
        w, x, y, z = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
        p = x * ax + y * ay + z * az
        tw, tx, ty, tz = w, p * ax, p * ay, p * az
        if tw * tw + tx * tx + ty * ty + tz * tz < 1e-18:  # 180 deg swing: twist undefined, take identity
            tw, tx, ty, tz = 1.0, 0.0, 0.0, 0.0
        else:
            tw, tx, ty, tz = q_normalize(tw, tx, ty, tz)
        sw, sx, sy, sz = q_mul(w, x, y, z, tw, -tx, -ty, -tz)
        out_twist[i, 0], out_twist[i, 1], out_twist[i, 2], out_twist[i, 3] = tw, tx, ty, tz
        out_swing[i, 0], out_swing[i, 1], out_swing[i, 2], out_swing[i, 3] = sw, sx, sy, sz


@njit(cache=True)
def yaw_into(out, q, forward):
    """Heading about +Y: the angle of the rotated `forward` axis in the ground plane,
    atan2(x, z), so yaw 0 faces +Z and positive yaw turns counter-clockwise seen from above."""
    for i in range(out.shape[0]):
        out[i] = q_yaw(q[i, 0], q[i, 1], q[i, 2], q[i, 3], forward[0], forward[1], forward[2])


@njit(cache=True)
def from_yaw_into(out, yaw):
    for i in range(out.shape[0]):
        h = 0.5 * yaw[i]
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = math.cos(h), 0.0, math.sin(h), 0.0

"""Keyframe playback kernels: K keyed postures at increasing times, sampled at N times.

Linear mode slerps rotations and lerps translations between neighbouring keys (C0). Smooth
mode is a C1 cubic Hermite spline with Catmull-Rom (finite-difference) tangents on the
quaternion components, sign-aligned to their neighbours and normalised afterwards, and on the
translations. Looping takes the last key as the first one again (key_times[-1] is
key_times[0] + period): the caller appends the wrap-around key when keys don't repeat.
"""
import math

import numpy as np
from numba import njit

from .quat import q_normalize, q_slerp


@njit(cache=True, inline="always")
def key_segment(t, key_times, loop):
    """Segment k (keys k, k+1) and fraction u in [0, 1] at time t: wrapped into
    [t0, t_last) when looping, else clamped to the first / last key."""
    K = key_times.shape[0]
    if K < 2:
        return 0, 0.0
    t0, t1 = key_times[0], key_times[K - 1]
    cycles = math.floor((t - t0) / (t1 - t0)) if loop else 0.0
    t = t - cycles * (t1 - t0)
    if t <= t0:
        return 0, 0.0
    if t >= t1:
        return K - 2, 1.0
    k = min(np.searchsorted(key_times, t, side="right") - 1, K - 2)
    u = (t - key_times[k]) / (key_times[k + 1] - key_times[k])
    # snap to the key within rounding (of the wrap, or of the caller's t + n * period), so
    # playback at a key's time gives that key's exact values
    if u < 1e-12:
        u = 0.0
    elif u > 1.0 - 1e-12:
        u = 1.0
    return k, u


@njit(cache=True, inline="always")
def _neighbours(k, key_times, loop):
    """Keys before k and after k + 1 with their times, for the tangents. At the ends of a
    looping sequence they wrap (shifted by the period); otherwise the end key stands in for
    its missing neighbour, which makes the tangent one-sided."""
    K = key_times.shape[0]
    period = key_times[K - 1] - key_times[0]
    if k > 0:
        a, ta = k - 1, key_times[k - 1]
    elif loop:
        a, ta = K - 2, key_times[K - 2] - period
    else:
        a, ta = k, key_times[k]
    if k + 2 < K:
        d, td = k + 2, key_times[k + 2]
    elif loop:
        d, td = 1, key_times[1] + period
    else:
        d, td = k + 1, key_times[k + 1]
    return a, ta, d, td


@njit(cache=True, inline="always")
def _dot(q, a, b, j):
    return q[a, j, 0] * q[b, j, 0] + q[a, j, 1] * q[b, j, 1] + q[a, j, 2] * q[b, j, 2] + q[a, j, 3] * q[b, j, 3]


@njit(cache=True, inline="always")
def _hermite(pa, pb, pc, pd, ta, tb, tc, td, u):
    """Cubic Hermite between pb (u=0) and pc (u=1) with tangents (pc-pa)/(tc-ta), (pd-pb)/(td-tb)."""
    h = tc - tb
    u2 = u * u
    u3 = u2 * u
    mb = (pc - pa) / (tc - ta)
    mc = (pd - pb) / (td - tb)
    return ((2 * u3 - 3 * u2 + 1) * pb + (u3 - 2 * u2 + u) * h * mb
            + (3 * u2 - 2 * u3) * pc + (u3 - u2) * h * mc)


@njit(cache=True)
def keyframes_into(out_rot, out_pos, key_rot, key_pos, key_times, times, smooth, loop):
    """out (N, J, 4/3) at times (N,); keys (K, J, 4/3) at key_times (K,), strictly increasing."""
    K, J = key_rot.shape[0], key_rot.shape[1]
    for n in range(out_rot.shape[0]):
        k, u = key_segment(times[n], key_times, loop)
        if K < 2 or u == 0.0 or u == 1.0:  # on a key: its exact values
            c = k if K < 2 or u == 0.0 else k + 1
            out_rot[n] = key_rot[c]
            out_pos[n] = key_pos[c]
            continue
        if not smooth:
            for j in range(J):
                out_rot[n, j, 0], out_rot[n, j, 1], out_rot[n, j, 2], out_rot[n, j, 3] = q_slerp(
                    key_rot[k, j, 0], key_rot[k, j, 1], key_rot[k, j, 2], key_rot[k, j, 3],
                    key_rot[k + 1, j, 0], key_rot[k + 1, j, 1], key_rot[k + 1, j, 2], key_rot[k + 1, j, 3], u)
                for i in range(3):
                    out_pos[n, j, i] = (1.0 - u) * key_pos[k, j, i] + u * key_pos[k + 1, j, i]
            continue
        a, ta, d, td = _neighbours(k, key_times, loop)
        tb, tc = key_times[k], key_times[k + 1]
        for j in range(J):
            for i in range(3):
                out_pos[n, j, i] = _hermite(key_pos[a, j, i], key_pos[k, j, i], key_pos[k + 1, j, i],
                                            key_pos[d, j, i], ta, tb, tc, td, u)
            # q and -q are one rotation: align c to b, a to b and d to c so the spline takes
            # the short way; flips are local, so a neighbouring segment that keeps c unflipped
            # traces the negated curve, i.e. the same rotations, and C1 holds across the key.
            sc = 1.0 if _dot(key_rot, k + 1, k, j) >= 0.0 else -1.0
            sa = 1.0 if _dot(key_rot, a, k, j) >= 0.0 else -1.0
            sd = sc if _dot(key_rot, d, k + 1, j) >= 0.0 else -sc
            w = _hermite(sa * key_rot[a, j, 0], key_rot[k, j, 0], sc * key_rot[k + 1, j, 0],
                         sd * key_rot[d, j, 0], ta, tb, tc, td, u)
            x = _hermite(sa * key_rot[a, j, 1], key_rot[k, j, 1], sc * key_rot[k + 1, j, 1],
                         sd * key_rot[d, j, 1], ta, tb, tc, td, u)
            y = _hermite(sa * key_rot[a, j, 2], key_rot[k, j, 2], sc * key_rot[k + 1, j, 2],
                         sd * key_rot[d, j, 2], ta, tb, tc, td, u)
            z = _hermite(sa * key_rot[a, j, 3], key_rot[k, j, 3], sc * key_rot[k + 1, j, 3],
                         sd * key_rot[d, j, 3], ta, tb, tc, td, u)
            out_rot[n, j, 0], out_rot[n, j, 1], out_rot[n, j, 2], out_rot[n, j, 3] = q_normalize(w, x, y, z)

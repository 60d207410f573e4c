"""A crowd step's bookkeeping over its rows as kernels (control/crowd.py): the rows that
switch, the footsteps planted, the feet held, the input's bound check, a copy. Each replaces
numpy calls over (N, ...) between the stage kernels: at 10,000 characters those cost more
than their arithmetic (their first touch of what the stage kernels evicted from the caches),
and that was Python's time outside the kernels. The results are numpy's, element for
element."""
import numpy as np
from numba import njit


@njit(cache=True)
def switch_rows(rec, enter_src, slot_clip):
    """The rows that switch this step (rec (N,) != 0), ascending (np.flatnonzero's); how
    many of them enter a blend source (enter_src (N,) >= 0); how many play one in a slot
    (slot_clip (N, 2) < -1)."""
    count = 0
    for n in range(rec.shape[0]):
        if rec[n] != 0:
            count += 1
    rows = np.empty(count, np.int64)
    r = entering = sourced = 0
    for n in range(rec.shape[0]):
        if rec[n] != 0:
            rows[r] = n
            r += 1
            if enter_src[n] >= 0:
                entering += 1
            if slot_clip[n, 0] < -1 or slot_clip[n, 1] < -1:
                sourced += 1
    return rows, entering, sourced


@njit(cache=True)
def footsteps(planted, world_pos, feet):
    """The feet planted (N, 2) bool in np.nonzero's order: character (F,), foot (F,) (0
    left, 1 right) and the world position (F, 3) of its joint feet[foot]."""
    count = 0
    for n in range(planted.shape[0]):
        for f in range(2):
            if planted[n, f]:
                count += 1
    who, foot = np.empty(count, np.int64), np.empty(count, np.int64)
    pos = np.empty((count, 3))
    k = 0
    for n in range(planted.shape[0]):
        for f in range(2):
            if planted[n, f]:
                who[k], foot[k] = n, f
                for c in range(3):
                    pos[k, c] = world_pos[n, feet[f], c]
                k += 1
    return who, foot, pos


@njit(cache=True)
def equal_into(out, a, value):
    """out (N, M) bool = a (N, M) == value."""
    for n in range(a.shape[0]):
        for m in range(a.shape[1]):
            out[n, m] = a[n, m] == value


@njit(cache=True)
def within(a, bound):
    """Whether every value of a (flat) is within +-bound (NaN is not): (np.abs(a) <=
    bound).all()."""
    for i in range(a.shape[0]):
        if not abs(a[i]) <= bound:
            return False
    return True


@njit(cache=True)
def copy_into(dst, src):
    """dst (N, M) = src (N, M)."""
    for n in range(src.shape[0]):
        for m in range(src.shape[1]):
            dst[n, m] = src[n, m]

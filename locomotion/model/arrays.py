"""Frozen arrays: the form every piece of shared data (Skeleton, Clip, clip stores) takes."""
import numpy as np


def frozen(a, dtype=np.float64):
    """A read-only C-contiguous copy of `a` as `dtype`. Always a copy, so freezing shared data
    never turns a caller's own array read-only."""
    a = np.array(a, dtype=dtype, order="C")
    a.flags.writeable = False
    return a


def read_only(a):
    """A read-only view of the array `a` (no copy), for a kernel argument it only reads:
    numba compiles a kernel anew for each writeable flag, and broadcast inputs are read-only
    views while copies are not, so one flag for every caller means one compile."""
    v = a.view()
    v.flags.writeable = False
    return v

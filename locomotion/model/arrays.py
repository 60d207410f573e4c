"""Frozen arrays: the form every piece of shared data (Skeleton, Clip, clip stores) takes."""
import numpy as np


def frozen(a, dtype=np.float64):
    """A read-only C-contiguous copy of `a` as `dtype`. Always a copy, so freezing shared data
    never turns a caller's own array read-only."""
    a = np.array(a, dtype=dtype, order="C")
    a.flags.writeable = False
    return a

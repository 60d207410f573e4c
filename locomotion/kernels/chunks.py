"""How the `_par` kernels spread characters over threads: each prange iteration runs a chunk
of CHUNK consecutive characters through the kernel's rows function, the same function the
serial kernel runs once over all of them. Per call, numba counts references to every array
argument (two atomic operations each); per chunk instead of per character, that stays a few
percent. Rows are independent, so the chunking never changes a result."""
import numpy as np
from numba import njit

CHUNK = 64


@njit(cache=True, inline="always")
def num_chunks(n):
    return (n + CHUNK - 1) // CHUNK


@njit(cache=True, inline="always")
def chunk_rows(n, c):
    """Characters [start, stop) of chunk c of n."""
    return c * CHUNK, min(n, (c + 1) * CHUNK)


@njit(cache=True, inline="always")
def all_rows(n):
    """(start, stop) of all n characters, for a serial kernel's call of its rows function:
    start an int64 like chunk_rows' (a literal 0 would compile the rows function a second
    time, for that constant)."""
    return np.int64(0), n

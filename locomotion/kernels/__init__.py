"""numba kernels: pure functions over contiguous float64 arrays, outputs first, no validation.

Layout shared by every kernel: local rotations (..., J, 4) w x y z; local translations
(..., J, 3) (the joint's offset from its parent, or the animated value where a file animates
it; joint 0's is the root position); parents int32, parent before child, -1 for the root.

The heavy batch kernels (pipeline's stages, fk_into, foot_lock_into, pivot_body_into) each
have a `<name>_par` twin with the same signature that spreads the characters over numba's
threads (chunks.py): the same bits for any thread count; worth it from about a hundred
characters (fk at N = 100: 16 vs 14 us, N = 1: 0.8 vs 3.3 us on this 2-core machine).
"""
from . import cache  # noqa: F401  (first: numba's cache folder, before any kernel compiles)

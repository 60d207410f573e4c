"""numba kernels: pure functions over contiguous float64 arrays, outputs first, no validation.

Layout shared by every kernel: local rotations (..., J, 4) w x y z; local translations
(..., J, 3) (the joint's offset from its parent, or the animated value where a file animates
it; joint 0's is the root position); parents int32, parent before child, -1 for the root.
"""

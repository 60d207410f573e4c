"""Where an inline helper's array parameters end their lives.

numba counts a reference for every array an `inline="always"` helper is given (NRT_incref on
entry, NRT_decref after the parameter's last use: two calls to an atomic operation). LLVM's
refcount pruning removes the pair when the decref is in one place; when the parameter's last
uses lie in different branches of the helper (an if/elif chain, an early return, a `continue`)
it cannot, and the atomics stay in the caller's loop: a branchy helper over (N, 2) arrays ran
~60x slower than the same code written out (tests/bench: the foot lock's loop paid ~40 of them
per foot). A helper with branches ends with `last_use(...)` of its array parameters, so they
all die in its exit block, after the branches have merged.
"""
from numba import njit


@njit(cache=True)
def last_use(*arrays):
    """Nothing: a use of `arrays` at this point (LLVM inlines the empty call away)."""

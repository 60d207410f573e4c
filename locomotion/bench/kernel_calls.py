"""Time spent inside numba kernels, to tell the Python around them apart.

    with KernelCalls(crowd.k) as calls:
        crowd.step(move, run)
    calls.seconds, calls.count, calls.by_name     # inside jitted calls (dispatch included)

While active, every numba dispatcher that the runtime's Python modules call is wrapped by a
timer: dispatchers bound to module-level names (`from ..kernels.fk import fk_into`) and those
reached through a kernel module (`P.sample_slots_into` where `P` is `kernels.pipeline`; the
module name is pointed at a proxy whose dispatchers are wrapped), and those held in the
namespaces passed in (a Crowd picks its serial or parallel kernels once, into `crowd.k`).
The runtime modules are
every loaded `locomotion.*` module outside `locomotion.kernels` and `locomotion.bench`.
Jitted code calling jitted code is untouched (it was compiled against the real dispatchers),
so only Python -> numba calls are timed. On exit every name is restored. Each wrapper adds
a little time of its own outside its timed window; `wrapper_overhead()` measures it on a
jitted no-op so a caller can take `calls x overhead` off the outside time.
"""
import math
import sys
import time
import types

import numpy as np
from numba import njit
from numba.core.dispatcher import Dispatcher

from .. import kernels  # noqa: F401  (first: numba's cache folder for the njit below)

SKIP = ("locomotion.kernels", "locomotion.bench")


class _KernelModule:
    """A kernel module whose dispatchers are timed; everything else is the module's own."""

    def __init__(self, module, wrap):
        self._module = module
        for name, value in vars(module).items():
            if isinstance(value, Dispatcher):
                setattr(self, name, wrap(name, value))

    def __getattr__(self, name):
        return getattr(self._module, name)


class KernelCalls:
    """Context manager timing every Python -> numba call of the runtime (see module doc)."""

    def __init__(self, *namespaces):
        self._acc = {}           # name: [seconds, calls]
        self._patched = []
        self._namespaces = namespaces

    @property
    def seconds(self):
        """Seconds inside the timed calls so far."""
        return sum(a[0] for a in self._acc.values())

    @property
    def count(self):
        return sum(a[1] for a in self._acc.values())

    @property
    def by_name(self):
        """{kernel name: seconds inside it} of the kernels called so far."""
        return {k: a[0] for k, a in self._acc.items() if a[1]}

    def reset(self):
        for a in self._acc.values():
            a[0], a[1] = 0.0, 0

    def _wrap(self, name, fn):
        clock = time.perf_counter
        acc = self._acc.setdefault(name, [0.0, 0])

        def timed(*args):
            t0 = clock()
            r = fn(*args)
            acc[0] += clock() - t0
            acc[1] += 1
            return r
        timed.__wrapped__ = fn
        timed.__name__ = name
        return timed

    def __enter__(self):
        proxies = {}
        for modname, module in list(sys.modules.items()):
            if not modname.startswith("locomotion.") or modname.startswith(SKIP) or module is None:
                continue
            for name, value in list(vars(module).items()):
                if isinstance(value, Dispatcher):
                    new = self._wrap(value.py_func.__name__, value)
                elif (isinstance(value, types.ModuleType)
                      and value.__name__.startswith("locomotion.kernels")):
                    if value.__name__ not in proxies:
                        proxies[value.__name__] = _KernelModule(value, self._wrap)
                    new = proxies[value.__name__]
                else:
                    continue
                self._patched.append((module, name, value))
                setattr(module, name, new)
        for space in self._namespaces:
            for name, value in list(vars(space).items()):
                if isinstance(value, Dispatcher):
                    self._patched.append((space, name, value))
                    setattr(space, name, self._wrap(value.py_func.__name__, value))
        return self

    def __exit__(self, *exc):
        for module, name, value in reversed(self._patched):
            setattr(module, name, value)
        self._patched.clear()
        return False

    @property
    def wrapped(self):
        """How many names are patched now (0 outside the `with`)."""
        return len(self._patched)


@njit(cache=True)
def _noop(a):
    return a


def wrapper_overhead(calls=20000):
    """Seconds a timed call adds outside its own timed window (the wrapper's call, the
    accounting), from a jitted no-op: wall time of the wrapped calls - the time they report
    inside - 0. Subtract `calls x this` from a run's outside time to leave the runtime's own."""
    kc = KernelCalls()
    timed = kc._wrap("noop", _noop)
    x = np.zeros(1)
    clock = time.perf_counter
    best = math.inf
    for _ in range(5):
        kc.reset()
        t0 = clock()
        for _ in range(calls // 5):
            timed(x)
        wall = clock() - t0
        best = min(best, (wall - kc.seconds) / (calls // 5))
    return max(best, 0.0)

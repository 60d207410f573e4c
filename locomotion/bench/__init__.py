"""Benchmarks that print figures (never run as tests): `python -m locomotion.bench <name>
[--json] [--quick]`. They live outside the runtime packages and read the runtime only through
its public API (`Crowd`, `Controller`, the kernels' and jobs' own entry points).

Adding a benchmark is one module `locomotion/bench/<name>.py` with

    def run(quick):
        ...                       # import heavy modules here, not at the top
        return {"solves_per_s": x}, [f"two-bone IK: {x / 1e6:.1f} M solves/s"]

and one line in BENCHMARKS. `run` returns the object `--json` prints (one JSON object on
stdout) and the lines printed otherwise. `quick` only shortens the timing (fewer repeats,
noisier figures) for smoke tests; the keys stay the same. Kernels are warmed up (compiled or
loaded from cache) before timing.

Shared here: the mocap path (MOCAP, MOCAP_WALK, `mocap_take`), timing helpers, the crowd's
stage names (STAGES, KEYS) and `RandomInput`, the seeded crowd input. Other modules serve the
benchmarks and `python -m locomotion profile`: `numpy_pipeline`
(the pose pipeline in plain numpy, the baseline the numba kernels are compared with),
`kernel_calls` (time spent inside numba calls), `profile` (the frame-time profiler).
"""
import math
import pathlib
import time

import numpy as np

BENCHMARKS = {
    "fk": "forward kinematics: single-pose latency, batch throughput, numpy baseline",
    "ik": "IK: two legs per character per frame, batch N=1000, CCD sweeps (mocap walk)",
    "controller": "Controller.update for one character at 60 Hz, per stage; a crowd of 1000",
    "interp": "interpolation: blend step per character (1 and 10,000), N-way kernel, blend space",
    "render": "renderer: ms per frame at 1280x720 for 1 and 100 characters (offscreen)",
    "soak": "a crowd of 1000 for 10 simulated minutes: step cost first vs last minute, memory",
    "snapshot": "save + restore: 1,000 pairs of a Controller, bytes per character, a crowd",
    "io": "BVH loading: a 10,000-frame file against np.loadtxt, a 100-clip folder cold and cached",
}

REPO = pathlib.Path(__file__).resolve().parents[2]
MOCAP = REPO.parent / "shared" / "mocap" / "bandai-namco-2"   # the one place the path is written
MOCAP_WALK = MOCAP / "dataset-2_walk_normal_001.bvh"
# `Crowd.stage_seconds` keys (the profiler's stages_us), total last; what each holds is listed
# in control/crowd.py's docstring (fk: forward kinematics alone; foot_lock: all leg IK, the
# slowed strides' warp included)
STAGES = ("input_machine", "sample", "blend", "inertialize", "connect", "layers", "fk",
          "foot_lock")
KEYS = STAGES + ("total",)
CHANGE_S = (0.3, 2.0)            # a RandomInput character holds its input this long (uniform)


def mocap_take(name):
    """Path of a take of the shared mocap (`MOCAP/name.bvh`), None when it is absent."""
    path = MOCAP / f"{name}.bvh"
    return path if path.is_file() else None


def throughput(fn, work, quick, min_sample_s=0.05):
    """Units of `work` per second: median over samples, each repeating fn for >= min_sample_s."""
    fn()
    t0 = time.perf_counter()
    fn()
    reps = max(1, int(min_sample_s / max(time.perf_counter() - t0, 1e-9)))
    samples = []
    for _ in range(1 if quick else 5):
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        samples.append((time.perf_counter() - t0) / reps)
    return work / float(np.median(samples))


def latency_us(fn, calls, reset=None):
    """Median and p99 wall time (us) of fn() over `calls` calls, reset() run untimed before each."""
    clock = time.perf_counter_ns
    ns = np.empty(calls)
    for i in range(calls):
        if reset is not None:
            reset()
        t0 = clock()
        fn()
        ns[i] = clock() - t0
    return float(np.median(ns)) / 1e3, float(np.percentile(ns, 99)) / 1e3


class RandomInput:
    """Seeded, per-character piecewise-constant input: each character holds a choice for
    0.3-2 s, then picks again: stop (20 %), walk (45 %) or run (35 %) in a random direction
    at 60-100 % stick, so the crowd starts, stops, turns and runs all the time."""

    def __init__(self, n, dt, seed=0):
        self.rng = np.random.default_rng(seed)
        self.dt = dt
        self.move, self.run = np.zeros((n, 2)), np.zeros(n, bool)
        self.left = np.zeros(n)
        self._draw(np.arange(n))

    def _draw(self, rows):
        rng, k = self.rng, len(rows)
        kind = rng.choice(3, k, p=(0.2, 0.45, 0.35))
        angle = rng.uniform(-math.pi, math.pi, k)
        mag = np.where(kind == 0, 0.0, rng.uniform(0.6, 1.0, k))
        self.move[rows, 0], self.move[rows, 1] = mag * np.sin(angle), mag * np.cos(angle)
        self.run[rows] = kind == 2
        self.left[rows] = rng.uniform(*CHANGE_S, k)

    def __call__(self):
        """The input of the next step: move (N, 2), run (N,)."""
        self.left -= self.dt
        due = np.flatnonzero(self.left <= 0.0)
        if due.size:
            self._draw(due)
        return self.move, self.run

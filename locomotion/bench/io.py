"""BVH loading benchmark (`python -m locomotion.bench io [--json] [--quick]`): a 10,000-frame
file against np.loadtxt of its motion block (the fastest plain-Python readers), and a 100-clip
folder loaded cold and then from the analysis cache."""
import time

import numpy as np


def _loadtxt_reader(path):
    """The reference: the fastest plain-Python BVH readers find the motion block and hand it
    to np.loadtxt in one call (no hierarchy checks, no rotations)."""
    import io
    with open(path, encoding="utf-8") as f:
        text = f.read()
    head, _, motion = text.partition("MOTION")
    lines = motion.lstrip().split("\n", 2)
    return np.loadtxt(io.StringIO(lines[2]), dtype=np.float64, ndmin=2)


def _timed(fn, repeats):
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return float(np.median(samples))


def run(quick):
    import os
    import tempfile
    from ..io import bvh
    from ..library import ClipLibrary
    from ..synth import NAMES, generate, repeated
    tmp = tempfile.mkdtemp(prefix="locomotion-bench-io-")
    big = os.path.join(tmp, "walk_10000.bvh")
    walk = generate("walk")
    bvh.save(repeated(walk, 10000 // (walk.num_frames - 1) + 1).frames(0, 10000), big)
    bvh.load(big)
    _loadtxt_reader(big)
    reps = 3 if quick else 9
    ours, ref = _timed(lambda: bvh.load(big), reps), _timed(lambda: _loadtxt_reader(big), reps)
    folder = os.path.join(tmp, "clips")
    os.makedirs(folder)
    base = [generate(n) for n in NAMES]
    count = 20 if quick else 100
    for k in range(count):
        bvh.save(repeated(base[k % len(base)], 1 + k // len(base)),
                 os.path.join(folder, f"{NAMES[k % len(NAMES)]}_{k:03d}.bvh"))
    old = os.environ.get("XDG_CACHE_HOME")
    os.environ["XDG_CACHE_HOME"] = os.path.join(tmp, "cache")
    try:
        t0 = time.perf_counter()
        ClipLibrary.load(folder, progress=False)
        cold = time.perf_counter() - t0
        warm = _timed(lambda: ClipLibrary.load(folder, progress=False), 1 if quick else 3)
    finally:
        if old is None:
            del os.environ["XDG_CACHE_HOME"]
        else:
            os.environ["XDG_CACHE_HOME"] = old
    obj = {"file_frames": 10000, "file_mb": os.path.getsize(big) / 1e6,
           "load_ms": ours * 1e3, "loadtxt_ms": ref * 1e3, "loadtxt_over_load": ref / ours,
           "folder_clips": count, "folder_first_s": cold, "folder_second_s": warm,
           "folder_speedup": cold / warm}
    lines = [f"BVH load, {obj['file_frames']} frames ({obj['file_mb']:.1f} MB): "
             f"{obj['load_ms']:.1f} ms to a Clip; np.loadtxt of the motion block alone "
             f"{obj['loadtxt_ms']:.1f} ms: the loader is {obj['loadtxt_over_load']:.2f}x as fast",
             f"library of {count} clips: first load {cold:.2f} s, second (cached) {warm:.3f} s: "
             f"{obj['folder_speedup']:.1f}x faster"]
    return obj, lines

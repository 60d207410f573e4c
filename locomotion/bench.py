"""Benchmarks that print figures (never run as tests): `python -m locomotion.bench <name> [--json]`.

Adding a benchmark is one decorated function in this module:

    @benchmark("ik", "two-bone IK solves per second")
    def ik(quick):
        ...                       # import heavy modules here, not at the top
        return {"solves_per_s": x}, [f"two-bone IK: {x / 1e6:.1f} M solves/s"]

It returns the object `--json` prints (one JSON object on stdout) and the lines printed
otherwise. `quick` only shortens the timing (fewer repeats, noisier figures) for smoke tests;
the keys stay the same. Kernels are warmed up (compiled or loaded from cache) before timing.
"""
import argparse
import pathlib
import sys
import time

import numpy as np

BENCHMARKS = {}
REPO = pathlib.Path(__file__).resolve().parent.parent
MOCAP_WALK = REPO.parent / "shared" / "mocap" / "bandai-namco-2" / "dataset-2_walk_normal_001.bvh"


def benchmark(name, help_):
    """Register `fn(quick) -> (json_obj, text_lines)` as `python -m locomotion.bench <name>`."""
    def register(fn):
        BENCHMARKS[name] = (fn, help_)
        return fn
    return register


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


# ---------------------------------------------------------------- fk
def fk_numpy(rot_ls, pos_ls, parents):
    """Vectorised plain-numpy FK, the baseline: one pass over the joints, each a whole-batch
    array expression on joint-major (SoA) copies so every component slice is contiguous."""
    rl = np.ascontiguousarray(rot_ls.transpose(1, 2, 0))  # (J, 4, N)
    tl = np.ascontiguousarray(pos_ls.transpose(1, 2, 0))  # (J, 3, N)
    rw, tw = np.empty_like(rl), np.empty_like(tl)
    for j, p in enumerate(parents):
        if p < 0:
            rw[j], tw[j] = rl[j], tl[j]
            continue
        pw, px, py, pz = rw[p]
        lw, lx, ly, lz = rl[j]
        rw[j] = (pw * lw - px * lx - py * ly - pz * lz, pw * lx + px * lw + py * lz - pz * ly,
                 pw * ly - px * lz + py * lw + pz * lx, pw * lz + px * ly - py * lx + pz * lw)
        vx, vy, vz = tl[j]
        cx, cy, cz = 2.0 * (py * vz - pz * vy), 2.0 * (pz * vx - px * vz), 2.0 * (px * vy - py * vx)
        tw[j] = (tw[p, 0] + vx + pw * cx + (py * cz - pz * cy),
                 tw[p, 1] + vy + pw * cy + (pz * cx - px * cz),
                 tw[p, 2] + vz + pw * cz + (px * cy - py * cx))
    return rw.transpose(2, 0, 1), tw.transpose(2, 0, 1)


def _fk_source():
    """(label, rotations (F, J, 4), translations (F, J, 3), parents): the real mocap skeleton,
    else a BVH from assets/, else a generated 31-joint tree."""
    from .io import bvh
    files = [MOCAP_WALK] if MOCAP_WALK.is_file() else sorted((REPO / "assets").glob("*.bvh"))
    if files:
        clip = bvh.load(files[0])
        return files[0].name, clip.rotations, clip.translations, clip.skeleton.parents
    from . import quat
    rng = np.random.default_rng(0)
    J, F = 31, 64
    parents = np.array([-1] + [int(rng.integers(max(0, j - 3), j)) for j in range(1, J)], np.int32)
    rot = quat.normalize(rng.normal(size=(F, J, 4)))
    return "a generated 31-joint tree", rot, rng.normal(size=(F, J, 3)) * 10, parents


def _single_pose_us(fk_into, rot, pos, parents, calls):
    """Per-call wall time (us) of the per-frame path: fk_into on one preallocated pose."""
    out_r, out_p = np.empty_like(rot), np.empty_like(pos)
    for _ in range(1000):
        fk_into(out_r, out_p, rot, pos, parents)
    clock = time.perf_counter_ns
    ns = np.empty(calls)
    for i in range(calls):
        t0 = clock()
        fk_into(out_r, out_p, rot, pos, parents)
        ns[i] = clock() - t0
    return float(np.median(ns)) / 1e3, float(np.percentile(ns, 99)) / 1e3


@benchmark("fk", "forward kinematics: single-pose latency, batch throughput, numpy baseline")
def fk(quick):
    from .kernels.fk import fk_into
    label, clip_rot, clip_pos, parents = _fk_source()
    J = clip_rot.shape[1]

    def batch(n, dtype=np.float64):
        idx = np.arange(n) % clip_rot.shape[0]
        return (np.ascontiguousarray(clip_rot[idx], dtype=dtype),
                np.ascontiguousarray(clip_pos[idx], dtype=dtype))

    med, p99 = _single_pose_us(fk_into, *batch(1), parents, 1000 if quick else 10000)
    numba_rate, numpy_rate = {}, {}
    for n in (1, 1000, 100000):
        rot, pos = batch(n)
        out_r, out_p = np.empty_like(rot), np.empty_like(pos)
        numba_rate[str(n)] = throughput(lambda: fk_into(out_r, out_p, rot, pos, parents), n * J, quick)
        if n > 1:
            numpy_rate[str(n)] = throughput(lambda: fk_numpy(rot, pos, parents), n * J, quick)
    rot32, pos32 = batch(100000, np.float32)
    o32r, o32p = np.empty_like(rot32), np.empty_like(pos32)
    rate32 = throughput(lambda: fk_into(o32r, o32p, rot32, pos32, parents), 100000 * J, quick)

    obj = {"joints": J, "single_pose_us": {"median": med, "p99": p99},
           "batch_joint_transforms_per_s": numba_rate, "numpy_joint_transforms_per_s": numpy_rate}
    lines = [f"fk: {J}-joint skeleton from {label}; fk_into, float64 (N, J, 4) + (N, J, 3), one thread",
             f"single pose (Python call included, {1000 if quick else 10000} calls): "
             f"median {med:.2f} us, p99 {p99:.2f} us   [target < 5 us]"]
    for n, rate in numba_rate.items():
        line = f"batch N={n:>6}: {rate / 1e6:7.1f} M joint transforms/s"
        if n in numpy_rate:
            line += f"   numpy {numpy_rate[n] / 1e6:6.1f} M/s   numba/numpy {rate / numpy_rate[n]:5.1f}x"
        lines.append(line)
    lines[-1] += "   [targets >= 60 M/s, >= 10x]"
    lines.append(f"batch N=100000, float32 arrays (same kernel): {rate32 / 1e6:.1f} M joint transforms/s")
    return obj, lines


# ---------------------------------------------------------------- render
@benchmark("render", "renderer: ms per frame at 1280x720 for 1 and 100 characters (offscreen)")
def render(quick):
    from .render.bench import run
    return run(quick)


# ---------------------------------------------------------------- ik
@benchmark("ik", "IK: two legs per character per frame, batch N=1000, CCD sweeps (mocap walk)")
def ik(quick):
    from .ik.bench import run
    return run(quick)


# ---------------------------------------------------------------- interp
@benchmark("interp", "interpolation: blend step per character (1 and 10,000), N-way kernel, blend space")
def interp(quick):
    from .blend.bench import run
    return run(quick)


# ---------------------------------------------------------------- controller
@benchmark("controller", "controller.update p99 for one character at 60 Hz, per stage, batch kernels")
def controller(quick):
    from .control.bench import run
    return run(quick)


# ---------------------------------------------------------------- io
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


@benchmark("io", "BVH loading: a 10,000-frame file against np.loadtxt, a 100-clip folder cold and cached")
def io_(quick):
    import os
    import tempfile
    from .io import bvh
    from .library import ClipLibrary
    from .synth import NAMES, generate, repeated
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


# ---------------------------------------------------------------- entry point
def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m locomotion.bench", description=__doc__.splitlines()[0])
    parser.add_argument("name", choices=sorted(BENCHMARKS), help="; ".join(
        f"{k}: {h}" for k, (_, h) in sorted(BENCHMARKS.items())))
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quick", action="store_true", help="fewer repeats (smoke test, noisy figures)")
    args = parser.parse_args(argv)
    obj, lines = BENCHMARKS[args.name][0](args.quick)
    if args.json:
        from .commands import print_json
        print_json(obj)
    else:
        print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())

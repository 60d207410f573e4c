"""FK benchmark (`python -m locomotion.bench fk [--json] [--quick]`): single-pose latency of
`fk_into` (Python call included), batch throughput for N = 1, 1000, 100000 poses, float32
arrays, and the plain-numpy baseline (`numpy_pipeline.fk_numpy`) measured in the same run."""
import time

import numpy as np

from . import MOCAP_WALK, REPO, throughput
from .numpy_pipeline import fk_numpy


def _fk_source():
    """(label, rotations (F, J, 4), translations (F, J, 3), parents): the real mocap skeleton,
    else a BVH from assets/, else a generated 31-joint tree."""
    from ..io import bvh
    files = [MOCAP_WALK] if MOCAP_WALK.is_file() else sorted((REPO / "assets").glob("*.bvh"))
    if files:
        clip = bvh.load(files[0])
        return files[0].name, clip.rotations, clip.translations, clip.skeleton.parents
    from .. import quat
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


def run(quick):
    from ..kernels.fk import fk_into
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

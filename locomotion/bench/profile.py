"""The frame-time profiler behind `python -m locomotion profile`: a `Crowd` of N characters on
seeded random input, per-stage times from `Crowd.stage_seconds` after every step.

Per N, three runs on one crowd, one after the other (never interleaved, so one run's cache
traffic does not land in another's figures):
  1. the profile: WARMUP_S of input first, then `frames` steps, `stage_seconds` recorded
     after each (p50/p95/p99/max per frame and per character-frame);
  2. Python outside kernels: OUTSIDE_FRAMES steps with every Python -> numba call timed
     (bench/kernel_calls.py); outside = the `step` call's wall time - the time inside them;
  3. at the numpy N only (1000, else the largest N <= 1000, else the smallest): NUMPY_FRAMES
     steps, each followed by the plain-numpy pipeline (bench/numpy_pipeline.py) on copies of
     the crowd's arrays; numpy_ratio = the sum over the five stages (sample, blend,
     inertialize, connect, fk) of numpy's p50 per stage / the same sum of the numba stages'
     p50s of run 1. Per-stage medians, summed, because on a shared machine a preemption
     (milliseconds) lands in one stage of a frame: the median of each stage skips it where
     the median of a frame's sum would not.
"""
import time

import numpy as np

from . import KEYS, RandomInput
from . import numpy_pipeline as NP
from ..progress import Progress
from .kernel_calls import KernelCalls, wrapper_overhead

FRAME_BUDGET_S = 1.0 / 60.0      # 16.7 ms
WARMUP_S = 1.0                   # of random input before the profile run records
OUTSIDE_FRAMES = 120
NUMPY_FRAMES = 30
NUMPY_N = 1000
OUTSIDE_METHOD = ("wall time of Crowd.step minus the time inside every Python->numba call "
                  "(each dispatcher the runtime modules call wrapped by a timer, in a "
                  "separate run of {} steps) minus the timers' own overhead "
                  "(calls x {:.2f} us, measured on a jitted no-op)")


def _pct(a):
    return {"p50": float(np.percentile(a, 50)), "p95": float(np.percentile(a, 95)),
            "p99": float(np.percentile(a, 99)), "max": float(np.max(a))}


def numpy_n(characters):
    """The N numpy_ratio is measured at."""
    small = [n for n in characters if n <= NUMPY_N]
    return max(small) if small else min(characters)


def _record(crowd, inp, frames, progress):
    """(frames, len(KEYS)) stage seconds of `frames` steps."""
    rec = np.empty((frames, len(KEYS)))
    for k in range(frames):
        crowd.step(*inp())
        st = crowd.stage_seconds
        rec[k] = [st[s] for s in KEYS]
        progress.tick()
    return rec


def _outside(crowd, inp, frames, progress, overhead):
    """Seconds per step outside numba kernels (the timers' own overhead taken off), and
    kernel calls per step."""
    clock = time.perf_counter
    outside, calls = np.empty(frames), np.empty(frames)
    with KernelCalls(crowd.k) as kc:
        for k in range(frames):
            move, run = inp()
            inside, count = kc.seconds, kc.count
            t0 = clock()
            crowd.step(move, run)
            wall = clock() - t0
            calls[k] = kc.count - count
            outside[k] = wall - (kc.seconds - inside) - calls[k] * overhead
            progress.tick()
    return outside, calls


def _numpy(crowd, inp, frames, progress):
    """(frames, 5) seconds per numpy stage on the crowd's state after each of `frames` steps."""
    parents = crowd.skeleton.parents
    spent = np.empty((frames, len(NP.STAGES)))
    for k in range(frames):
        crowd.step(*inp())
        _, seconds = NP.run(NP.inputs_of(crowd), crowd.store, parents, crowd.dt)
        spent[k] = [seconds[s] for s in NP.STAGES]
        progress.tick()
    return spent


def profile_one(library, n, frames, threads, machine, seed, progress, with_numpy, overhead):
    from ..control.crowd import Crowd
    import numba
    progress.label = f"N={n}"
    crowd = Crowd(library, n, machine=machine, threads=threads)
    missing = set(KEYS) - set(crowd.stage_seconds)
    if missing:
        raise RuntimeError(f"Crowd.stage_seconds lacks {sorted(missing)}")
    inp = RandomInput(n, crowd.dt, seed)
    for _ in range(int(round(WARMUP_S / crowd.dt))):
        crowd.step(*inp())
        progress.tick()
    rec = _record(crowd, inp, frames, progress)
    outside, calls = _outside(crowd, inp, min(frames, OUTSIDE_FRAMES), progress, overhead)
    frame = rec[:, -1]
    per_char = frame / n
    out = {"characters": n, "joints": crowd.skeleton.num_joints, "threads": threads or numba.get_num_threads(), "frames": frames,
           "frame_ms": _pct(frame * 1e3),
           "per_character_frame_us": _pct(per_char * 1e6),
           "stages_us": {s: float(np.median(rec[:, i])) * 1e6 for i, s in enumerate(KEYS)},
           "stages_mean_us": {s: float(rec[:, i].mean()) * 1e6 for i, s in enumerate(KEYS)},
           "stages": {s: {"frame_us": _pct(rec[:, i] * 1e6),
                          "per_character_frame_us": _pct(rec[:, i] / n * 1e6)}
                      for i, s in enumerate(KEYS)},
           "sustainable_at_60hz": int(FRAME_BUDGET_S / float(np.median(per_char))),
           "bytes_per_character": int(crowd.bytes_per_character),
           "outside_kernels_ms": {"p50": float(np.median(outside)) * 1e3,
                                  "mean": float(outside.mean()) * 1e3,
                                  "p99": float(np.percentile(outside, 99)) * 1e3},
           "kernel_calls_per_step": float(np.median(calls))}
    if with_numpy:   # per stage p50, summed: a preemption lands in one stage of a frame
        spent = _numpy(crowd, inp, min(frames, NUMPY_FRAMES), progress)
        numpy_us = {s: float(np.median(spent[:, i])) * 1e6 for i, s in enumerate(NP.STAGES)}
        out["numpy_stages_us"] = numpy_us
        out["numpy_pipeline_ms"] = sum(numpy_us.values()) / 1e3
        out["numba_pipeline_ms"] = sum(out["stages_us"][s] for s in NP.STAGES) / 1e3
    return out


def scaling_exponent(results):
    """Least-squares slope of log p50 frame time against log N over the N >= 1000 (all N
    when fewer than two are that large); None with fewer than two N."""
    pts = [(r["characters"], r["frame_ms"]["p50"]) for r in results]
    big = [p for p in pts if p[0] >= 1000]
    pts = big if len(big) >= 2 else pts
    if len(pts) < 2:
        return None
    x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    return float(np.polyfit(x, y, 1)[0])


def profile(library, characters, frames, threads=None, machine=None, seed=0):
    """The profiler's result object (what `--json` prints)."""
    at = numpy_n(characters)
    overhead = wrapper_overhead()
    progress = Progress(sum(int(round(WARMUP_S * 60)) + frames + min(frames, OUTSIDE_FRAMES)
                            for n in characters) + min(frames, NUMPY_FRAMES), "profile")
    try:
        results = [profile_one(library, n, frames, threads, machine, seed, progress, n == at,
                               overhead) for n in characters]
    finally:
        progress.close()
    ref = next(r for r in results if r["characters"] == at)
    return {"joints": results[0]["joints"], "results": results,
            "scaling_exponent": scaling_exponent(results),
            "numpy_ratio": ref["numpy_pipeline_ms"] / ref["numba_pipeline_ms"],
            "numpy_ratio_characters": at,
            "numpy_ratio_stages": list(NP.STAGES),
            "outside_kernels_method": OUTSIDE_METHOD.format(min(frames, OUTSIDE_FRAMES),
                                                            overhead * 1e6),
            "timer_overhead_us_per_call": overhead * 1e6}

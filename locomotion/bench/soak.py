"""Crowd soak (`python -m locomotion.bench soak [--json] [--quick]`): 1,000 characters on the
built-in clips for 10 simulated minutes of seeded random input (starts, stops, turns, runs).

Figures: the step cost (median ms) over the first and the last simulated minute and their
ratio (a subnormal slowdown, or anything else that builds up, shows as a ratio above 1);
traced Python memory and the process's resident memory after the first and the last minute;
NaN counts; and at the end, how many inertialization (offset, rate) pairs are left nonzero
with both below the snap threshold, and how many values are subnormal (both should be 0). `--quick` runs 100
characters for 2 simulated minutes.
"""
import time
import tracemalloc

import numpy as np

from . import RandomInput


def _rss_mb():
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    import os
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


def run(quick):
    from ..control.crowd import Crowd
    from ..kernels.spring import SNAP
    from ..library import ClipLibrary
    n, minutes, hz = (100, 2, 60) if quick else (1000, 10, 60)
    crowd = Crowd(ClipLibrary.builtin(), n, hz=hz)
    inputs = RandomInput(n, 1.0 / hz, seed=1)
    per_minute = 60 * hz
    cost = np.empty(minutes * per_minute)
    nan_steps, marks = 0, {}
    tracemalloc.start()
    for k in range(minutes * per_minute):
        move, run_ = inputs()
        t0 = time.perf_counter()
        crowd.step(move, run_)
        cost[k] = time.perf_counter() - t0
        if not np.isfinite(crowd.positions).all():
            nan_steps += 1
        if (k + 1) % per_minute == 0 and (k + 1) // per_minute in (1, minutes):
            marks[(k + 1) // per_minute] = (tracemalloc.get_traced_memory()[0], _rss_mb())
    tracemalloc.stop()
    s = crowd.s
    x = np.concatenate([np.abs(s.off_rot).ravel(), np.abs(s.off_pos).ravel()])
    v = np.concatenate([np.abs(s.off_rot_vel).ravel(), np.abs(s.off_pos_vel).ravel()])
    # a decaying (offset, rate) pair both below the snap threshold must be exactly 0
    stuck = int(((x < SNAP) & (v < SNAP) & ((x > 0.0) | (v > 0.0))).sum())
    tiny = np.finfo(np.float64).tiny
    subnormal = int((((x > 0.0) & (x < tiny)) | ((v > 0.0) & (v < tiny))).sum())
    first = float(np.median(cost[:per_minute])) * 1e3
    last = float(np.median(cost[-per_minute:])) * 1e3
    (py0, rss0), (py1, rss1) = marks[1], marks[minutes]
    obj = {"characters": n, "minutes": minutes, "hz": hz, "steps": int(cost.size),
           "first_minute_ms": first, "last_minute_ms": last, "last_over_first": last / first,
           "traced_kb_first": py0 / 1e3, "traced_kb_last": py1 / 1e3,
           "rss_mb_first": rss0, "rss_mb_last": rss1, "nan_steps": nan_steps,
           "offsets_stuck_below_snap": stuck, "offsets_subnormal": subnormal,
           "offsets_zero_share": float(np.mean((x == 0.0) & (v == 0.0)))}
    lines = [f"soak: {n} characters, {minutes} simulated minutes at {hz} Hz ({cost.size} steps)",
             f"  step median: first minute {first:.2f} ms, last minute {last:.2f} ms "
             f"(last / first {last / first:.3f}; target within 10 %)",
             f"  memory: traced Python {py0 / 1e3:.0f} -> {py1 / 1e3:.0f} kB, resident "
             f"{rss0:.0f} -> {rss1:.0f} MB after the first / last minute",
             f"  NaN steps {nan_steps}; offset pairs left below the snap threshold: {stuck}, "
             f"subnormal values: {subnormal} ({100 * obj['offsets_zero_share']:.0f} % exactly 0)"]
    return obj, lines

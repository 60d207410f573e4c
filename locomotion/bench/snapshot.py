"""Save/restore benchmark (`python -m locomotion.bench snapshot [--json] [--quick]`): the time
for 1,000 save + restore pairs of a Controller (a save game or a rollback per frame), the
snapshot's size per character, and a crowd of 1000's whole save and restore."""
import time

import numpy as np

PAIRS = 1000


def _pairs_ms(target, pairs):
    t0 = time.perf_counter()
    for _ in range(pairs):
        target.restore(target.save())
    return (time.perf_counter() - t0) * 1e3


def run(quick):
    from ..control.controller import Controller, Input
    from ..control.crowd import Crowd
    from ..library import ClipLibrary
    from . import RandomInput
    lib = ClipLibrary.builtin()
    ctrl = Controller(lib)
    for k in range(300):
        ctrl.step(Input((0.0, 1.0), k > 150))
    _pairs_ms(ctrl, 50)
    samples = [_pairs_ms(ctrl, PAIRS) for _ in range(1 if quick else 5)]
    pair_ms = float(np.median(samples))
    size = len(ctrl.save())
    n = 100 if quick else 1000
    crowd = Crowd(lib, n)
    inp = RandomInput(n, crowd.dt, seed=0)
    for _ in range(60):
        crowd.step(*inp())
    t0 = time.perf_counter()
    data = crowd.save()
    t1 = time.perf_counter()
    crowd.restore(data)
    t2 = time.perf_counter()
    obj = {"joints": ctrl.skeleton.num_joints, "pairs": PAIRS,
           "save_restore_pairs_ms": pair_ms, "pair_us": pair_ms * 1e3 / PAIRS,
           "bytes_per_character": size, "crowd": {"characters": n, "bytes": len(data),
                                                  "save_ms": (t1 - t0) * 1e3,
                                                  "restore_ms": (t2 - t1) * 1e3}}
    lines = [f"snapshot: {PAIRS} save+restore pairs of a Controller in {pair_ms:.1f} ms "
             f"({obj['pair_us']:.1f} us a pair), {size} bytes at J = {obj['joints']}",
             f"crowd of {n}: {len(data) / 1e6:.2f} MB, save {obj['crowd']['save_ms']:.2f} ms, "
             f"restore {obj['crowd']['restore_ms']:.2f} ms"]
    return obj, lines

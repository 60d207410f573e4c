"""Controller benchmark (`python -m locomotion.bench controller [--json] [--quick]`).

Figures, through the public API only (`Controller.update`, `Crowd.step`,
`Crowd.stage_seconds`), on the built-in clips and on the mocap folder when present:
- `Controller.update` for one character at 60 Hz (one frame of 1/60 s, Python call included)
  under a scripted walk/run/turn/stop input: median, p99 and max microseconds;
- the same run per stage of the step (median microseconds, `ctrl.crowd.stage_seconds`), to
  show where time goes;
- a `Crowd` of 1000 characters on seeded random input (bench/profile.py's): microseconds
  per character per step, whole step and the pose pipeline stages (sample, blend,
  inertialize, connect, fk), the figure a crowd scales with;
- the same crowd on uneven ground (`ground=`: flat floor, a 10 degree slope, 15 x 30 cm
  stairs): whole step and foot lock stage (which samples the ground and follows it), microseconds
  per character per step.
For crowds from 1 to thousands of characters, see `python -m locomotion profile`.
"""
import time

import numpy as np

from . import KEYS, MOCAP, RandomInput

POSE_STAGES = ("sample", "blend", "inertialize", "connect", "fk")


def _schedule(t):
    from ..control.controller import Input
    t = t % 24.0
    if t < 1.0:
        return Input()
    if t < 6.0:
        return Input((0.0, 1.0))
    if t < 10.0:
        return Input((1.0, 0.0), run=True)
    if t < 14.0:
        return Input((-0.7, -0.7))
    if t < 16.0:
        return Input((1.0, 0.0), facing=0.0)
    if t < 20.0:
        return Input((0.0, 1.0), run=True)
    return Input()


def _update_us(library, seconds):
    """Controller.update wall times and the stage seconds of every step it ran."""
    from ..control.controller import Controller
    ctrl = Controller(library, hz=60)
    clock = time.perf_counter_ns
    frames = int(seconds * 60)
    ns = np.empty(frames)
    stages = []
    inputs = [_schedule(k / 60.0) for k in range(frames)]
    for k in range(frames):
        steps = ctrl.steps
        t0 = clock()
        ctrl.update(1.0 / 60.0, inputs[k])
        ns[k] = clock() - t0
        if ctrl.steps > steps:
            stages.append([ctrl.crowd.stage_seconds[s] for s in KEYS])
    us = ns[60:] / 1e3      # the first second holds one-time allocations of the first states
    st = np.array(stages[60:]) * 1e6
    return ctrl, {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99)),
                  "max_us": float(us.max()), "frames": int(len(us)),
                  "stages_median_us": {s: float(np.median(st[:, i])) for i, s in enumerate(KEYS)}}


def _crowd_us(library, n, steps):
    """Median microseconds per character per step of a Crowd of n, per stage."""
    from ..control.crowd import Crowd
    crowd = Crowd(library, n)
    inp = RandomInput(n, crowd.dt)
    for _ in range(60):
        crowd.step(*inp())
    rec = []
    for _ in range(steps):
        crowd.step(*inp())
        rec.append([crowd.stage_seconds[s] for s in KEYS])
    rec = np.array(rec) * 1e6 / n
    pose = rec[:, [KEYS.index(s) for s in POSE_STAGES]].sum(1)
    return {s: float(np.median(rec[:, i])) for i, s in enumerate(KEYS)}, float(np.median(pose))


def _ground_us(library, n, steps):
    """{floor: (step, foot_lock)} median microseconds per character per step of a Crowd of
    n walking on each floor (None: the flat code path)."""
    from ..control.crowd import Crowd
    from ..ground import slope, stairs
    out = {}
    for name, fn in (("flat", None), ("slope_10", slope(10.0)), ("stairs_15x30", stairs(0.15, 0.3))):
        crowd = Crowd(library, n, ground=fn)
        inp = RandomInput(n, crowd.dt)
        for _ in range(30):
            crowd.step(*inp())
        rec = []
        for _ in range(steps):
            crowd.step(*inp())
            rec.append((crowd.stage_seconds["total"], crowd.stage_seconds["foot_lock"]))
        med = np.median(np.array(rec), 0) * 1e6 / n
        out[name] = {"step": float(med[0]), "foot_lock": float(med[1])}
    return out


def run(quick):
    from ..library import ClipLibrary
    seconds = 12.0 if quick else 120.0
    libs = [("builtin", ClipLibrary.builtin())]
    if MOCAP.is_dir():
        libs.append(("mocap", ClipLibrary.load(MOCAP)))
    obj, lines = {}, []
    for name, lib in libs:
        ctrl, fig = _update_us(lib, seconds)
        fig["joints"] = ctrl.skeleton.num_joints
        crowd, pose = _crowd_us(lib, 1000, 20 if quick else 200)
        fig["crowd_1000_us_per_character"] = crowd
        fig["batch_1000_us_per_character"] = pose
        obj[name] = fig
        lines.append(f"controller.update, one character at 60 Hz, {name} clips ({fig['joints']} "
                     f"joints, {fig['frames']} frames): median {fig['median_us']:.0f} us, "
                     f"p99 {fig['p99_us']:.0f} us, max {fig['max_us']:.0f} us (target p99 < 200 us)")
        stages = fig["stages_median_us"]
        lines.append("  per stage (median us): " + ", ".join(f"{s} {v:.1f}" for s, v in stages.items()))
        lines.append("  Crowd of 1000, us per character per step (median): "
                     + ", ".join(f"{s} {v:.2f}" for s, v in crowd.items()))
        lines.append(f"  pose pipeline stages ({', '.join(POSE_STAGES)}) over 1000 characters: "
                     f"{pose:.2f} us per character per step")
        ground = _ground_us(lib, 1000, 20 if quick else 120)
        fig["ground_1000_us_per_character"] = ground
        lines.append("  Crowd of 1000 on uneven ground, us per character per step (median step / "
                     "foot lock): " + ", ".join(f"{k} {v['step']:.2f} / {v['foot_lock']:.2f}"
                                                for k, v in ground.items()))
    return obj, lines

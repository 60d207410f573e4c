"""Controller benchmark (`python -m locomotion.bench controller [--json] [--quick]`).

Figures:
- `Controller.update` for one character at 60 Hz (one frame of 1/60 s, Python call included)
  under a scripted walk/run/turn/stop input: median, p99 and max microseconds, on the built-in
  clips and on the mocap folder when present;
- the same per stage of `Controller.step` (median microseconds), to show where time goes;
- the pose pipeline kernels alone over N = 1000 characters (root motion, sample, blend,
  inertialize, connect, FK): microseconds per character, the figure a crowd scales with.
"""
import pathlib
import time

import numpy as np

REPO = pathlib.Path(__file__).resolve().parent.parent.parent
MOCAP = REPO.parent / "shared" / "mocap" / "bandai-namco-2"
STAGES = ("read_input", "steer", "machine", "trigger", "advance", "integrate_root",
          "sample_blend", "inertialize", "connect", "fk", "foot_lock", "publish")


def _schedule(t):
    from .controller import Input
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
    from .controller import Controller
    ctrl = Controller(library, hz=60)
    clock = time.perf_counter_ns
    frames = int(seconds * 60)
    ns = np.empty(frames)
    inputs = [_schedule(k / 60.0) for k in range(frames)]
    for k in range(frames):
        t0 = clock()
        ctrl.update(1.0 / 60.0, inputs[k])
        ns[k] = clock() - t0
    us = ns[60:] / 1e3      # the first second holds one-time allocations of the first states
    return ctrl, {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99)),
                  "max_us": float(us.max()), "frames": int(len(us))}


def _stage_us(library, seconds):
    from .controller import Controller
    ctrl = Controller(library, hz=60)
    clock = time.perf_counter_ns
    spent = {s: [] for s in STAGES}
    for s in STAGES:
        fn = getattr(ctrl, f"_stage_{s}")

        def timed(*a, _fn=fn, _s=s):
            t0 = clock()
            r = _fn(*a)
            spent[_s].append(clock() - t0)
            return r
        setattr(ctrl, f"_stage_{s}", timed)
    for k in range(int(seconds * 60)):
        ctrl.step(_schedule(k / 60.0))
    return {s: float(np.median(v)) / 1e3 for s, v in spent.items()}


def _batch_us(library, n, repeats):
    """Pipeline kernels over n characters at spread-out clips and times, us per character."""
    from .bank import ClipBank
    from .playback import Buffers, step_batch
    bank = ClipBank(library)
    b = Buffers(n, bank.skeleton.num_joints)
    rng = np.random.default_rng(0)
    C = len(bank.infos)
    b.slot_clip[:] = rng.integers(0, C, (n, 2))
    b.slot_clip[::2, 1] = -1
    b.slot_time[:] = rng.uniform(0, 0.5, (n, 2))
    b.weight[:] = rng.uniform(0, 1, n)
    b.slot_loop[:] = 1
    dt = 1.0 / 60.0

    def pipeline():
        step_batch(bank, b, dt)

    pipeline()
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        pipeline()
        samples.append(time.perf_counter() - t0)
    return float(np.median(samples)) / n * 1e6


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
        fig["stages_median_us"] = _stage_us(lib, min(seconds, 24.0))
        fig["batch_1000_us_per_character"] = _batch_us(lib, 1000, 3 if quick else 20)
        obj[name] = fig
        lines.append(f"controller.update, one character at 60 Hz, {name} clips ({fig['joints']} "
                     f"joints, {fig['frames']} frames): median {fig['median_us']:.0f} us, "
                     f"p99 {fig['p99_us']:.0f} us, max {fig['max_us']:.0f} us (target p99 < 200 us)")
        stages = fig["stages_median_us"]
        lines.append("  per stage (median us): " + ", ".join(f"{s} {v:.1f}" for s, v in stages.items()))
        lines.append(f"  pose pipeline kernels over 1000 characters: "
                     f"{fig['batch_1000_us_per_character']:.2f} us per character per step")
    return obj, lines

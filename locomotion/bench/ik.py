"""IK benchmark (`python -m locomotion.bench ik [--json] [--quick]`).

Figures, on a real walk (the mocap take, else the built-in walk):
- two legs per character per frame: `LegIK.run` (two-bone on both legs, corrections applied,
  FK of both leg ranges refreshed) for one character, Python call included, median and p99;
  the validated call too;
- batch throughput of the same kernel for N = 1000 characters;
- CCD: hand reaching sampled targets, root (Hips) as base and left foot pinned, default
  look-ahead step and the course's plain step: sweeps used, cost per solve and per sweep;
- the acceptance figures measured on the way (errors, foot drift).
"""
import time

import numpy as np

from . import MOCAP, MOCAP_WALK, REPO, latency_us, throughput


def _walk():
    from ..io import bvh
    path = MOCAP_WALK if MOCAP_WALK.is_file() else REPO / "assets" / "walk.bvh"
    return path.name, bvh.load(path).to_metres_y_up()


def _joint(sk, *names):
    for n in names:
        if n in sk.names:
            return sk.index(n)
    raise KeyError(f"none of {names} in the skeleton")


def _legs_case(clip, n, rng):
    """LegIK job for n characters at spread-out frames, targets near the animated ankles."""
    from ..ik.two_bone import LegIK, legs_of
    sk = clip.skeleton
    R, X = clip.global_transforms()
    ankles = [_joint(sk, "Foot_L", "LeftFoot"), _joint(sk, "Foot_R", "RightFoot")]
    legs = legs_of(sk, ankles, R, X)
    frames = np.arange(n) * 7 % clip.num_frames
    job = LegIK(sk, legs, num_characters=n)
    start = (clip.rotations[frames].copy(), np.ascontiguousarray(clip.translations[frames]),
             R[frames].copy(), X[frames].copy())
    hips = start[3][:, [g.hip for g in legs]]
    to = start[3][:, ankles] - hips
    to *= (0.9 * job.reach(start[1]) / np.linalg.norm(to, axis=-1))[..., None]
    job.target[:] = hips + to + rng.normal(0.0, 0.02, to.shape)
    job.pole[:] = np.cross(hips[:, 0] - hips[:, 1], [0.0, 1.0, 0.0])[:, None]
    job.foot_goal[:] = start[2][:, ankles]
    job.foot_weight[:] = 1.0
    return job, start, ankles


def legs_figures(clip, quick):
    from ..kernels.fk import fk_into
    rng = np.random.default_rng(0)
    job, start, ankles = _legs_case(clip, 1, rng)
    bufs = [a.copy() for a in start]

    def reset():
        for b, s in zip(bufs, start):
            np.copyto(b, s)
    calls = 2000 if quick else 20000
    fast = latency_us(lambda: job.run(*bufs, check=False), calls, reset)
    checked = latency_us(lambda: job.run(*bufs), calls, reset)
    big, bstart, _ = _legs_case(clip, 1000, rng)
    bbufs = [a.copy() for a in bstart]
    rate = throughput(lambda: big.run(*bbufs, check=False), 1000, quick)
    # accuracy on the way: FK of the result against the targets and the job's own FK
    for b, s in zip(bbufs, bstart):
        np.copyto(b, s)
    reached = big.run(*bbufs).copy()
    R, X = np.empty_like(bbufs[2]), np.empty_like(bbufs[3])
    fk_into(R, X, bbufs[0], bbufs[1], big.parents)
    err = np.linalg.norm(X[:, ankles] - big.target, axis=-1)
    return {"one_character_us": {"median": fast[0], "p99": fast[1]},
            "one_character_checked_us": {"median": checked[0], "p99": checked[1]},
            "batch_1000_characters_per_s": rate, "batch_1000_us_per_character": 1e6 / rate,
            "reached_fraction": float(reached.mean()),
            "max_error_reached_m": float(err[reached].max()),
            "fk_refresh_max_diff_m": float(np.abs(X - bbufs[3]).max())}


def ccd_figures(clip, quick):
    from .. import quat
    from ..kernels.fk import fk_into
    from ..ik.ccd import CCDChain
    sk = clip.skeleton
    hand = _joint(sk, "Hand_L", "LeftHand")
    foot = _joint(sk, "Foot_L", "LeftFoot")
    hips = _joint(sk, "Hips")
    n = 100 if quick else 400
    rng = np.random.default_rng(1)
    frames = rng.integers(0, clip.num_frames, n)
    rot0, pos0 = clip.rotations[frames].copy(), np.ascontiguousarray(clip.translations[frames])

    def fk(r, p):
        R, X = np.empty(r.shape), np.empty(p.shape)
        fk_into(R, X, r, p, sk.parents)
        return R, X
    out = {}
    for label, base, pinned in (("hips_base", hips, False), ("foot_pinned", foot, True)):
        chain = CCDChain(sk.parents, hand, base, pinned)
        r2 = rot0.copy()  # targets: path joints perturbed, base frame moved back rigidly
        for j in chain.joints:
            r2[:, j] = quat.mul(r2[:, j], quat.exp(rng.normal(0.0, 0.15, (n, 3))))
        R0, X0 = fk(rot0, pos0)
        R2, X2 = fk(r2, pos0)
        m = quat.mul(R0[:, base], quat.inv(R2[:, base]))
        target = X0[:, base] + quat.rotate(m, X2[:, hand] - X2[:, base])
        for step, lookahead in (("lookahead", True), ("plain", False)):
            ch = CCDChain(sk.parents, hand, base, pinned, lookahead=lookahead)
            ch.solve(rot0.copy(), pos0.copy(), target)  # warm-up: compile or load the cache
            one = [rot0[:1].copy(), pos0[:1].copy()]

            def reset():
                np.copyto(one[0], rot0[:1])
                np.copyto(one[1], pos0[:1])
            single = latency_us(lambda: ch.solve(one[0], one[1], target[:1]),
                                500 if quick else 5000, reset)
            rot, pos = rot0.copy(), pos0.copy()
            t0 = time.perf_counter()
            res = ch.solve(rot, pos, target, tol=1e-3, max_iter=20)
            dt = time.perf_counter() - t0
            _, X = fk(rot, pos)
            out[f"{label}_{step}"] = {
                "reached_fraction": float(res.reached.mean()),
                "sweeps_median": float(np.median(res.iterations)),
                "sweeps_max": int(res.iterations.max()),
                "max_error_m": float(np.linalg.norm(X[:, hand] - target, axis=-1).max()),
                "base_drift_m": float(np.linalg.norm(X[:, base] - X0[:, base], axis=-1).max()),
                "us_per_solve": dt / n * 1e6,
                "one_character_solve_us_median": single[0],
                "us_per_sweep": dt * 1e6 / max(1, int(res.iterations.sum())),
                "path_joints": len(ch.path)}
    return out


def _timed_foot_lock(ctrl):
    """Make ctrl.step record the foot-lock stage's seconds of every step (read from the
    controller's crowd: `Crowd.stage_seconds`); returns the list it fills."""
    spent, step = [], ctrl.step

    def timed(inp=None):
        pose = step(inp)
        spent.append(ctrl.crowd.stage_seconds["foot_lock"])
        return pose
    ctrl.step = timed
    return spent


def footlock_figures(quick):
    """Foot locking inside the controller (on by default; built-in clips and the mocap when
    present, transition-stress script): the foot-lock stage per character per step (look-ahead
    + pivot + lock + drop + two-bone legs, as `Crowd.stage_seconds` times it), and the skate
    and in-contact speed against --no-footlock."""
    from ..analysis import skate as SK
    from ..control import simulate as sim
    from ..control.controller import Controller
    from ..control.scripts import transition_stress_script
    from ..library import ClipLibrary
    seconds = 10.0 if quick else 30.0
    duration, events = sim.parse_script(transition_stress_script(seconds, 0))
    libs = [("builtin", ClipLibrary.builtin)]
    if MOCAP.is_dir():
        libs.append(("mocap", lambda: ClipLibrary.load(MOCAP)))
    out = {}
    for name, load in libs:
        lib = load()
        fig = {}
        for on in (False, True):
            ctrl = Controller(lib, footlock=on)
            spent = _timed_foot_lock(ctrl)
            tr = sim.run(ctrl, duration, events)
            report = SK.trace_report(tr, SK.library_ground(lib))
            fig["on" if on else "off"] = {"skate_cm_s": report["skate"]["mean"],
                                          "contact_cm_s": report["in_contact"]["mean"]}
        us = np.array(spent[10:]) * 1e6
        fig["us_per_character_step"] = {"median": float(np.median(us)),
                                        "p99": float(np.percentile(us, 99))}
        out[name] = fig
    return out


def run(quick):
    label, clip = _walk()
    legs = legs_figures(clip, quick)
    ccd = ccd_figures(clip, quick)
    fl = footlock_figures(quick)
    lines = [f"ik: {clip.skeleton.num_joints}-joint skeleton from {label}, float64, one thread",
             "two legs per character per frame (two-bone x2 + corrections + FK of both leg ranges):",
             f"  1 character, LegIK.run(check=False), Python call included: median "
             f"{legs['one_character_us']['median']:.2f} us, p99 {legs['one_character_us']['p99']:.2f} us"
             "   [target < 20 us]",
             f"  1 character, validated LegIK.run: median {legs['one_character_checked_us']['median']:.2f} us",
             f"  batch N=1000: {legs['batch_1000_characters_per_s'] / 1e6:.2f} M characters/s = "
             f"{legs['batch_1000_us_per_character']:.3f} us per character",
             f"  reached {legs['reached_fraction']:.1%} of targets; max error where reached "
             f"{legs['max_error_reached_m']:.1e} m   [target <= 1e-5 m]",
             "CCD, left hand to targets sampled within reach (tol 1 mm, <= 20 sweeps):"]
    for key, f in ccd.items():
        lines.append(f"  {key:<22} reached {f['reached_fraction']:6.1%}  sweeps median "
                     f"{f['sweeps_median']:4.1f} max {f['sweeps_max']:2d}  max error "
                     f"{f['max_error_m'] * 1e3:.3g} mm  base drift {f['base_drift_m'] * 1e3:.0e} mm")
        lines.append(f"  {'':<22} batch {f['us_per_solve']:5.2f} us/solve, {f['us_per_sweep']:4.2f} us/sweep; "
                     f"1 character incl. Python call {f['one_character_solve_us_median']:5.2f} us "
                     f"({f['path_joints']} path joints)")
    lines.append(f"foot locking in the controller (transition-stress script, "
                 f"{'10' if quick else '30'} s, seed 0):")
    for name, f in fl.items():
        lines += [f"  {name}: foot-lock stage per character per step: median "
                  f"{f['us_per_character_step']['median']:.2f} us, p99 "
                  f"{f['us_per_character_step']['p99']:.2f} us   [target < 20 us]",
                  f"  {name}: skate {f['on']['skate_cm_s']:.1f} cm/s (--no-footlock "
                  f"{f['off']['skate_cm_s']:.1f})   [target <= 15 and <= 50%]; in reported "
                  f"contact {f['on']['contact_cm_s']:.2f} cm/s (--no-footlock: labels, "
                  f"{f['off']['contact_cm_s']:.1f})   [target < 1]"]
    return {"skeleton": label, "legs": legs, "ccd": ccd, "footlock": fl}, lines

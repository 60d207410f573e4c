"""Procedural built-in clips: `python -m locomotion.synth --out assets/` writes assets/*.bvh.

`CATALOGUE` holds the parameters each clip is generated from; `specs()` reports them as
ground truth (speed, cadence, stride, contact frame ranges, key times) for tests to check the
analysis against. Generation is deterministic: no randomness, fixed parameters.
"""
import math
import os
from dataclasses import replace

from .body import assemble
from .gait import GaitProgram, GaitSpec
from .idle import IDLE, IdleProgram
from .jump import JUMP, JumpProgram
from .skeleton import build_skeleton
from . import turn, wave

_TURN = math.radians(45.0)

WALK = GaitSpec("walk", speed=1.4, cycle_frames=64, swing_frames=27, plant_shift=-0.06,
                toeoff_pitch=-60.0, lift=0.08)
STRAFE = GaitSpec("strafe_left", speed=1.0, direction=math.pi / 2, cycle_frames=40,
                  swing_frames=16, lead=0.13, strike_pitch=0.0, toeoff_pitch=0.0, lift=0.05,
                  sway=0.0, pelvis_yaw=0.0, pelvis_list=3.0, arm_swing=6.0,
                  arm_abduct=12.0)

CATALOGUE = {
    "idle": IDLE,
    "walk": WALK,
    "run": GaitSpec("run", speed=3.5, cycle_frames=42, swing_frames=28,
                    strike_pitch=8.0, toeoff_pitch=-50.0, heel_rocker=0.2, heel_off=0.45,
                    lift=0.25, swing_late=0.5, plant_shift=-0.12, bounce=0.03, sway=0.012, pelvis_yaw=8.0,
                    pelvis_list=3.0, pelvis_tilt=8.0, lean=10.0, arm_swing=35.0,
                    arm_forward=12.0, arm_abduct=12.0, elbow=85.0, elbow_swing=15.0,
                    step_width=0.07),
    "walk_turn_left": replace(WALK, name="walk_turn_left", turn_rate=_TURN),
    "walk_turn_right": replace(WALK, name="walk_turn_right", turn_rate=-_TURN),
    "walk_back": GaitSpec("walk_back", speed=1.0, direction=math.pi, cycle_frames=60,
                          swing_frames=23, strike_pitch=-8.0, toeoff_pitch=20.0,
                          heel_rocker=0.15, heel_off=0.7, lift=0.05, lean=0.0, pelvis_tilt=2.0,
                          arm_swing=12.0),
    "strafe_left": STRAFE,
    "strafe_right": replace(STRAFE, name="strafe_right", direction=-math.pi / 2),
    # the walk's stride timing (it syncs with the walk), knees bent, hips low, leaning in
    "crouch_walk": replace(WALK, name="crouch_walk", speed=1.0, plant_shift=-0.04,
                           stance_knee=((0.0, 58.0), (0.15, 66.0), (0.45, 58.0), (0.8, 60.0),
                                        (1.0, 78.0)),
                           lift=0.07, pelvis_tilt=12.0, lean=22.0, arm_swing=12.0,
                           arm_forward=12.0, elbow=40.0, head_pitch=-5.0),
    "jump": JUMP,
}
# turns on the spot, by role: their angle (+ = left, counter-clockwise from above)
TURNS = {f"turn_in_place_{side}_{deg}": math.radians(deg) * sign
         for side, sign in (("left", 1), ("right", -1)) for deg in (90, 180)}
CATALOGUE.update({name: turn.spec(name, angle) for name, angle in TURNS.items()})
ONE_SHOTS = ("jump",) + tuple(TURNS)     # played once: no seam frame, not a loop
NAMES = tuple(sorted(CATALOGUE))
LOOPS = tuple(n for n in NAMES if n not in ONE_SHOTS)
UPPER_BODY = {"wave": wave}    # clips for layers: legs at rest (no gait spec)
STARTS_STOPS = ("start_walk", "start_run", "stop_walk", "stop_run")   # synth/startstop.py


def program(name):
    spec = CATALOGUE[name]
    if name == "jump":
        return JumpProgram(spec)
    if name in TURNS:
        return turn.TurnProgram(spec, TURNS[name])
    return IdleProgram(spec) if name == "idle" else GaitProgram(spec)


def generate(name):
    """The clip `name` (a Clip in metres, Y up, 60 fps, one loop: frame F-1 = frame 0 moved)."""
    return assemble(program(name), name)[0]


def _ranges(frames, n_frames):
    """[start, end) runs of consecutive frames (sorted list of ints)."""
    runs = []
    for f in frames:
        if runs and runs[-1][1] == f:
            runs[-1][1] = f + 1
        else:
            runs.append([f, f + 1])
    return [r for r in runs if r[0] < n_frames]


def _contact_frames(n, swing, lift):
    """Frames 0..n (the seam frame too) whose foot is on the ground: from strike
    (lift + swing) through the next lift-off instant, when the ball still touches."""
    return [f for f in range(n + 1) if (f - lift) % n >= swing or (f - lift) % n == 0]


def _events(n, swing, dt):
    """Seconds into the cycle of each foot's lift-off and strike."""
    return {"right_lift": 0.0, "right_down": swing * dt,
            "left_lift": (n // 2) * dt, "left_down": ((n // 2 + swing) % n) * dt}


def _key_times(n, swing, dt):
    """The five key times in seconds, columns R lift, R down, L lift, L down, next R lift:
    each the first such event after the cycle's R lift. A walk's row increases; a run's
    (flight, so each strike follows the other foot's lift) goes R lift, L down, L lift,
    R down, R lift in time, so its middle columns decrease."""
    ev = _events(n, swing, dt)
    return [ev["right_lift"], ev["right_down"], ev["left_lift"], ev["left_down"], n * dt]


def _jump_spec():
    from . import jump
    sp = JUMP
    n, dt = sp.cycle_frames, sp.frame_time
    down = [f for f in range(n + 1) if not jump.TAKE_OFF < f * dt < jump.LANDING]
    return {"frames": n + 1, "frame_time": dt, "cycle_frames": n,
            "speed": float(jump.distance(jump.END)) / jump.END, "direction": 0.0,
            "turn_rate": 0.0, "cadence": 0.0, "stride_length": 0.0, "step_length": 0.0,
            "locomotion": False, "contacts": {"left": _ranges(down, n + 1),
                                              "right": _ranges(down, n + 1)},
            "events": {}, "key_times": [], "flight": True,
            "flight_s": jump.LANDING - jump.TAKE_OFF}


def _turn_spec(name):
    """A turn on the spot: contacts where the program plants each foot; no travel."""
    sp, angle = CATALOGUE[name], TURNS[name]
    n, dt = sp.cycle_frames, sp.frame_time
    feet = program(name).feet
    down = {side: [f for f in range(n + 1) if feet[s].pose(f * dt)[3]]
            for side, s in (("left", 1), ("right", -1))}
    return {"frames": n + 1, "frame_time": dt, "cycle_frames": n, "speed": 0.0,
            "direction": 0.0, "turn_rate": angle / (n * dt), "cadence": 0.0,
            "stride_length": 0.0, "step_length": 0.0, "locomotion": False,
            "contacts": {side: _ranges(f, n + 1) for side, f in down.items()},
            "events": {}, "key_times": [], "flight": False}


def specs():
    """Ground truth per clip: what each was generated with, in the analysis' terms."""
    out = {"jump": _jump_spec(), **{name: _turn_spec(name) for name in TURNS}}
    for name in LOOPS:
        sp = CATALOGUE[name]
        n, s, dt = sp.cycle_frames, sp.swing_frames, sp.frame_time
        moving = name != "idle"
        if moving:
            right = _contact_frames(n, s, 0)
            left = _contact_frames(n, s, n // 2)
        else:
            right = left = list(range(n + 1))
        both_up = [f for f in range(n) if f not in right and f not in left]
        out[name] = {
            "frames": n + 1, "frame_time": dt, "cycle_frames": n,
            "speed": sp.speed, "direction": sp.direction, "turn_rate": sp.turn_rate,
            "cadence": sp.cadence if moving else 0.0,
            "stride_length": sp.speed * sp.period if moving else 0.0,
            "step_length": sp.speed * sp.period / 2 if moving else 0.0,
            "locomotion": moving,
            "contacts": {"left": _ranges(left, n + 1), "right": _ranges(right, n + 1)},
            "events": _events(n, s, dt) if moving else {},
            "key_times": _key_times(n, s, dt) if moving else [],
            "flight": bool(both_up),
        }
    return out


def repeated(clip, repeats):
    """A loop (last frame = first frame moved by the loop's root motion M) played `repeats`
    times end to end, each pass carried on by M from where the last one ends."""
    import numpy as np

    from .. import quat
    from ..model import Clip
    q = quat.mul(clip.rotations[-1, 0], quat.inv(clip.rotations[0, 0]))
    t = clip.translations[-1, 0] - quat.rotate(q, clip.translations[0, 0])
    rots, poss, Q, T = [clip.rotations], [clip.translations], q, t
    for _ in range(repeats - 1):
        rot, pos = clip.rotations[1:].copy(), clip.translations[1:].copy()
        rot[:, 0] = quat.mul(Q, rot[:, 0])
        pos[:, 0] = quat.rotate(Q, pos[:, 0]) + T
        rots.append(rot)
        poss.append(pos)
        Q, T = quat.mul(q, Q), quat.rotate(q, T) + t
    return Clip(clip.skeleton, np.concatenate(rots), np.concatenate(poss), clip.frame_time,
                clip.name, clip.units, clip.up_axis, clip.unit_scale)


def upper_body(name):
    """An upper-body clip of UPPER_BODY (built on the idle's skeleton and first posture)."""
    return UPPER_BODY[name].generate(generate("idle"))


def write_all(folder):
    """Generate every clip into folder/NAME.bvh (an upper-body clip, a start, a stop or a turn
    on the spot with its sidecar NAME.bvh.clip.json naming its role); returns the paths
    written."""
    import json

    from ..analysis.sidecar import sidecar_path
    from ..io import bvh
    os.makedirs(folder, exist_ok=True)
    paths = []
    for name in NAMES:
        path = os.path.join(folder, f"{name}.bvh")
        bvh.save(generate(name), path)
        paths.append(path)
        if name in TURNS:
            with open(sidecar_path(path), "w") as f:
                json.dump(turn.sidecar(name, TURNS[name]), f, indent=2)
                f.write("\n")
            paths.append(sidecar_path(path))
    for name, module in UPPER_BODY.items():
        path = os.path.join(folder, f"{name}.bvh")
        bvh.save(upper_body(name), path)
        with open(sidecar_path(path), "w") as f:
            json.dump(module.SIDECAR, f, indent=2)
            f.write("\n")
        paths += [path, sidecar_path(path)]
    from . import startstop
    for name in STARTS_STOPS:     # one-shots; their sidecars give the role and the strides
        path = os.path.join(folder, f"{name}.bvh")
        bvh.save(startstop.generate(name), path)
        with open(sidecar_path(path), "w") as f:
            json.dump(startstop.sidecar(name), f, indent=2)
            f.write("\n")
        paths += [path, sidecar_path(path)]
    return paths


__all__ = ["CATALOGUE", "LOOPS", "NAMES", "ONE_SHOTS", "STARTS_STOPS", "TURNS", "UPPER_BODY", "upper_body", "build_skeleton", "generate", "repeated", "specs", "write_all"]

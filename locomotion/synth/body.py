"""Whole-body poses from a motion program: pelvis, legs by two-bone IK onto the planned feet,
counter-rotating spine, swinging arms, a head held level on the path's heading.

A program (see `gait.GaitProgram`, `idle.IdleProgram`) supplies, per time t: the body's ground
path, pelvis offsets, both feet's world poses and the arm swing. Locals are derived from
world-space goals (child local = parent world^T @ child world), then the cycle's last frame is
frame 0 moved by one cycle of root motion, so the loop seam is exact.
"""
import numpy as np

from .. import quat
from ..model.clip import Clip
from .gait import bounce_curve
from .rot import frame_from_axes, rx, ry, rz
from .skeleton import J, SHIN, THIGH, build_skeleton

GRAVITY = 9.81
SPINE = (("Spine", 0.30), ("Spine1", 0.35), ("Spine2", 0.35))  # share of trunk bend per joint
SIDES = ((+1, "Left"), (-1, "Right"))


def two_bone(hip, ankle, pole):
    """Thigh and shin world rotations putting the ankle on `ankle` (or as near as the leg
    reaches, never straighter than 0.9999 of its length so the knee cannot snap or
    hyper-extend) with the knee bending towards `pole`."""
    d_vec = ankle - hip
    d = np.linalg.norm(d_vec)
    u = d_vec / d
    d = min(d, 0.9999 * (THIGH + SHIN))
    a = (THIGH ** 2 - SHIN ** 2 + d * d) / (2.0 * d)
    h = np.sqrt(max(THIGH ** 2 - a * a, 0.0))
    n = pole - np.dot(pole, u) * u
    n /= np.linalg.norm(n)
    knee = hip + a * u + h * n
    return frame_from_axes(hip - knee, pole), frame_from_axes(knee - (hip + d * u), pole)


def _root(program, t, height):
    """Root position and world rotation at time t for a given standing height of the Hips."""
    sp = program.spec
    c, yaw = program.path(t)
    bob, sway, p_yaw, p_list = program.pelvis(t)
    body = ry(float(yaw))
    pos = c + body @ np.array([float(sway), height + float(bob), 0.0])
    rot = body @ rx(np.radians(sp.pelvis_tilt)) @ ry(float(p_yaw)) @ rz(float(p_list))
    return pos, rot


def _hips(pos, rot, skel):
    return {side: pos + rot @ skel.offsets[J[f"{name}UpLeg"]] for side, name in SIDES}


def _support_height(hip0, ankle, flex):
    """Height to add to a hip at hip0 so its leg reaches `ankle` with the knee bent `flex` rad."""
    d = (THIGH + SHIN) * np.cos(0.5 * flex)   # equal bones: hip-ankle span at that bend
    rel = ankle - hip0
    flat = np.hypot(rel[0], rel[2])
    return rel[1] + np.sqrt(max(d * d - flat * flat, 0.0))


def solve_heights(program, times, skel):
    """Per-frame standing height of the Hips, from the legs: each stance leg asks for the
    height at which its knee bends as `spec.stance_knee` says at that point of its stance; the
    lowest ask wins, the curve is smoothed to its first harmonics over the loop and pulled
    under the limit where any leg would stretch past `spec.reach`. A run (`spec.bounce`)
    instead bounces, low at mid-stance, as high as that limit allows."""
    sp = program.spec
    knee_u, knee_deg = np.array(sp.stance_knee).T
    asks, hips0, ankles = [], [], []
    for t in times:
        pos, rot = _root(program, t, 0.0)
        hips = _hips(pos, rot, skel)
        ask = np.inf
        for side, foot in program.feet.items():
            ankle = foot.pose(t)[0]
            hips0.append(hips[side])
            ankles.append(ankle)
            u = foot.stance_phase(t)
            if u is not None:
                ask = min(ask, _support_height(hips[side], ankle, np.radians(np.interp(u, knee_u, knee_deg))))
        asks.append(ask)
    asks = _bridge(np.array(asks))
    gaps = np.array(ankles) - np.array(hips0)
    span = np.hypot(gaps[:, 0], gaps[:, 2])
    reach = sp.reach * (THIGH + SHIN)
    limit = gaps[:, 1] + np.sqrt(np.maximum(reach ** 2 - span ** 2, 0.0))
    limit = limit.reshape(-1, 2).min(axis=1)     # no leg, standing or swinging, over-stretched
    if sp.bounce > 0:
        bounce = bounce_curve(sp, times)
        return bounce + (limit - bounce).min()
    height = _smooth_loop(np.minimum(asks, limit), sp.height_harmonics)
    for _ in range(20):  # pull the smooth curve under the limit where it pokes over it
        height = _smooth_loop(np.minimum(height, limit), sp.height_harmonics)
    return height - max((height - limit).max(), 0.0)


def _bridge(values):
    """Fill non-finite entries of a loop by interpolating across them (periodically)."""
    n = len(values)
    ok = np.isfinite(values)
    if ok.all():
        return values
    idx = np.arange(n)
    return np.interp(idx, idx[ok], values[ok], period=n)


def _smooth_loop(values, harmonics):
    """Keep the mean and the first `harmonics` Fourier harmonics of a periodic signal."""
    spectrum = np.fft.rfft(values)
    spectrum[harmonics + 1:] = 0.0
    return np.fft.irfft(spectrum, len(values))


def _trunk(program, t, root_rot, local):
    """Spine counter-rotation and lean, then neck and head levelled on the path's heading."""
    sp = program.spec
    _, p_yaw, p_list = program.pelvis(t)[1:]
    chest_pitch = program.breath(t)
    lean_in = -np.arctan(sp.speed * sp.turn_rate / GRAVITY)  # trunk leans into a turn
    world = root_rot
    for name, share in SPINE:
        bend = rx(share * np.radians(sp.lean - sp.pelvis_tilt) + share * chest_pitch)
        roll = rz(share * (lean_in - 0.8 * float(p_list)))
        local[J[name]] = roll @ ry(-sp.counter * share * float(p_yaw)) @ bend
        world = world @ local[J[name]]
    _, yaw = program.path(t)
    goal = ry(float(yaw)) @ rx(np.radians(sp.head_pitch))
    q_total = quat.from_matrix(world.T @ goal)
    q_neck = quat.slerp(quat.IDENTITY, q_total, 0.5)
    local[J["Neck"]] = quat.to_matrix(q_neck)
    local[J["Head"]] = local[J["Neck"]].T @ quat.to_matrix(q_total)


def _arms(program, t, local):
    sp = program.spec
    left = float(program.arms(t))
    span = max(np.radians(sp.arm_swing), 1e-9)
    shrug = program.shrug(t)
    for side, name in SIDES:
        swing = np.radians(sp.arm_forward) + side * left        # forward flexion, rad
        hang = np.radians(90.0 - sp.arm_abduct)
        protract = 0.12 * swing
        local[J[f"{name}Shoulder"]] = ry(-side * protract) @ rz(side * shrug)
        local[J[f"{name}Arm"]] = rx(-swing) @ rz(-side * hang)
        flex = np.radians(sp.elbow) + np.radians(sp.elbow_swing) * (side * left) / span
        local[J[f"{name}ForeArm"]] = ry(-side * flex)
        local[J[f"{name}Hand"]] = rz(-side * np.radians(8.0))


def _legs(program, t, pos, rot, local, skel):
    hips = _hips(pos, rot, skel)
    contact = {}
    for side, name in SIDES:
        ankle, foot_rot, toe_pitch, contact[side] = program.feet[side].pose(t)
        pole = foot_rot[:, 2].copy()
        pole[1] = 0.0  # knee points where the foot points, in the ground plane
        thigh, shin = two_bone(hips[side], ankle, pole)
        toe = ry(np.arctan2(foot_rot[0, 2], foot_rot[2, 2])) @ rx(-toe_pitch)
        local[J[f"{name}UpLeg"]] = rot.T @ thigh
        local[J[f"{name}Leg"]] = thigh.T @ shin
        local[J[f"{name}Foot"]] = shin.T @ foot_rot
        local[J[f"{name}ToeBase"]] = foot_rot.T @ toe
    return contact


def pose_frame(program, t, height, skel):
    """The root's position and every joint's local rotation matrix (J, 3, 3) of `program` at
    time t, its hips at `height`."""
    pos, rot = _root(program, t, height)
    local = np.repeat(np.eye(3)[None], skel.num_joints, axis=0)
    local[0] = rot
    _legs(program, t, pos, rot, local, skel)
    _trunk(program, t, rot, local)
    _arms(program, t, local)
    return pos, local


def assemble(program, name):
    """The program's clip: one cycle of `cycle_frames` frames plus the seam frame (a program
    with `loop` False, played once: its frame n is its own pose at the end, and it gives its
    hips heights itself)."""
    skel = build_skeleton()
    sp = program.spec
    n = sp.cycle_frames
    once = not getattr(program, "loop", True)
    times = np.arange(n + once) * sp.frame_time
    heights = program.heights(times) if once else solve_heights(program, times, skel)
    rots = np.zeros((n + 1, skel.num_joints, 3, 3))
    trans = np.repeat(skel.offsets[None], n + 1, axis=0)
    for f, t in enumerate(times):
        trans[f, 0], rots[f] = pose_frame(program, t, heights[f], skel)
    if once:
        q = quat.normalize(quat.from_matrix(rots))
        return Clip(skel, q, trans, sp.frame_time, name, "m", "Y"), heights
    # seam: frame n is frame 0 carried along by one cycle of root motion
    c1, yaw1 = program.path(sp.period)
    advance = ry(float(yaw1))
    rots[n] = rots[0]
    rots[n, 0] = advance @ rots[0, 0]
    trans[n, 0] = c1 + advance @ trans[0, 0]
    q = quat.normalize(quat.from_matrix(rots))
    return Clip(skel, q, trans, sp.frame_time, name, "m", "Y"), heights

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


def solve_height(program, times, skel):
    """Standing height of the Hips such that the most extended leg over the cycle reaches
    `spec.reach` of its length: knees nearly straight at full stride, bent elsewhere."""
    gaps = []
    for t in times:
        pos, rot = _root(program, t, 0.0)
        hips = _hips(pos, rot, skel)
        for side, foot in program.feet.items():
            ankle = foot.pose(t)[0]
            gaps.append((hips[side] - ankle))
    gaps = np.array(gaps)
    target = program.spec.reach * (THIGH + SHIN)
    lo, hi = 0.0, 2.0
    for _ in range(60):  # bisection: reach grows monotonically with height above the ankles
        mid = 0.5 * (lo + hi)
        g = gaps.copy()
        g[:, 1] += mid
        if np.linalg.norm(g, axis=1).max() > target:
            hi = mid
        else:
            lo = mid
    return lo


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


def assemble(program, name):
    """The program's clip: one cycle of `cycle_frames` frames plus the seam frame."""
    skel = build_skeleton()
    sp = program.spec
    n = sp.cycle_frames
    times = np.arange(n) * sp.frame_time
    height = solve_height(program, times, skel)
    rots = np.zeros((n + 1, skel.num_joints, 3, 3))
    trans = np.repeat(skel.offsets[None], n + 1, axis=0)
    for f, t in enumerate(times):
        pos, rot = _root(program, t, height)
        local = np.repeat(np.eye(3)[None], skel.num_joints, axis=0)
        local[0] = rot
        _legs(program, t, pos, rot, local, skel)
        _trunk(program, t, rot, local)
        _arms(program, t, local)
        rots[f], trans[f, 0] = local, pos
    # seam: frame n is frame 0 carried along by one cycle of root motion
    c1, yaw1 = program.path(sp.period)
    advance = ry(float(yaw1))
    rots[n] = rots[0]
    rots[n, 0] = advance @ rots[0, 0]
    trans[n, 0] = c1 + advance @ trans[0, 0]
    q = quat.normalize(quat.from_matrix(rots))
    return Clip(skel, q, trans, sp.frame_time, name, "m", "Y"), height

"""Re-expressions of a clip for the real-mocap tests: the same motion in other units, axes,
bone frames, frame rates, cut short or with its root motion taken out; plus generated
diagonal walks. Everything is made in memory from the generator or ../shared/mocap read in
place (nothing is copied into the repository)."""
import math
from dataclasses import replace

import numpy as np

from locomotion import quat
from locomotion.io import bvh
from locomotion.model import Clip, Skeleton
from locomotion.synth import CATALOGUE, repeated
from locomotion.synth.body import assemble
from locomotion.synth.gait import GaitProgram


def gait(name, repeats=3, **changes):
    """A generated gait (a CATALOGUE entry with `changes`), its loop repeated `repeats` times."""
    spec = replace(CATALOGUE[name], name=changes.pop("new_name", name), **changes)
    return tile(assemble(GaitProgram(spec), spec.name)[0], repeats)


def diagonal_walk(degrees, repeats=3):
    return gait("walk", repeats, new_name=f"walk_diag_{degrees:+d}",
                direction=math.radians(degrees))


def tile(clip, repeats):
    """A loop (last frame = first frame moved) played `repeats` times in a row."""
    return repeated(clip, repeats) if repeats > 1 else clip


def _again(clip, rot, pos, frame_time=None, skeleton=None):
    return Clip(skeleton or clip.skeleton, rot, pos, frame_time or clip.frame_time, clip.name,
                clip.units, clip.up_axis, clip.unit_scale)


def scaled(clip, metres_per_unit):
    """The metres, Y-up clip written in another unit (every length divided by it)."""
    s = 1.0 / metres_per_unit
    return Clip(clip.skeleton.scaled(s), clip.rotations, clip.translations * s, clip.frame_time,
                clip.name, "m", clip.up_axis)


def z_up(clip):
    """The Y-up clip turned so its up is +Z (the root's frame rotated +90 deg about X)."""
    c = quat.from_axis_angle((1.0, 0.0, 0.0), np.pi / 2)
    rot, pos = clip.rotations.copy(), clip.translations.copy()
    rot[:, 0] = quat.mul(c, rot[:, 0])
    pos[:, 0] = quat.rotate(c, pos[:, 0])
    return _again(clip, rot, pos)


def rotated_frames(clip, seed=0):
    """The same motion with every joint's local frame turned by its own constant rotation R_j:
    L'_j = R_parent^-1 L_j R_j, offsets and translations t'_j = R_parent^-1 t_j, end sites
    R_j^-1 o. World joint positions do not change, but no bone lies along the axis it did."""
    rng = np.random.default_rng(seed)
    sk = clip.skeleton
    R = quat.normalize(rng.normal(size=(sk.num_joints, 4)))
    ident = np.array([1.0, 0.0, 0.0, 0.0])
    rinv_par = np.array([quat.inv(R[p]) if p >= 0 else ident for p in sk.parents])
    rot = quat.normalize(quat.mul(quat.mul(rinv_par, clip.rotations), R))
    pos = quat.rotate(rinv_par, clip.translations)
    sites = quat.rotate(quat.inv(R[sk.site_parents]), sk.site_offsets).reshape(-1, 3)
    skel = Skeleton(sk.names, sk.parents, quat.rotate(rinv_par, sk.offsets), sk.channels,
                    sk.site_parents, sites)
    return _again(clip, rot, pos, skeleton=skel)


def resampled(clip, fps):
    """The clip at another frame rate: slerp of local rotations, lerp of translations."""
    duration = clip.duration
    n = int(math.floor(duration * fps + 1e-9)) + 1
    t = np.arange(n) / fps / clip.frame_time
    i = np.minimum(np.floor(t).astype(int), clip.num_frames - 2)
    w = (t - i)[:, None, None]
    a, b = clip.rotations[i], clip.rotations[i + 1]
    b = np.where((a * b).sum(-1, keepdims=True) < 0, -b, b)
    rot = quat.normalize(a * (1 - w) + b * w)   # nlerp: frames are close together
    pos = clip.translations[i] * (1 - w) + clip.translations[i + 1] * w
    return _again(clip, rot, pos, frame_time=1.0 / fps)


def cut(clip, seconds, start=0):
    return clip.frames(start, start + int(round(seconds / clip.frame_time)) + 1)


def in_place(clip):
    """The clip with its horizontal root motion taken out (the body root stays over its first
    ground point; its height and all rotations are kept)."""
    from locomotion.model.skeleton import body_root
    pos = clip.translations.copy()
    b = body_root(clip.skeleton)
    for j in range(b + 1):   # the dummy roots above the hips too
        pos[:, j, [0, 2]] = pos[0, j, [0, 2]]
    return _again(clip, clip.rotations, pos)


def save(clip, folder, name):
    path = folder / f"{name}.bvh"
    bvh.save(clip, path)
    return path


def insert_joint(clip, child, name):
    """A zero-offset joint `name` put between joint `child` and its parent (CMU's LHipJoint,
    LeftShoulder): it sits on the parent's point and does not rotate."""
    sk = clip.skeleton
    c = sk.index(child)
    old = list(range(sk.num_joints))
    order = old[:c] + [None] + old[c:]
    new_index = {j: i for i, j in enumerate(order) if j is not None}
    parents, offsets, channels, names = [], [], [], []
    for i, j in enumerate(order):
        if j is None:
            p = int(sk.parents[c])
            parents.append(new_index[p] if p >= 0 else -1)
            offsets.append(np.zeros(3))
            channels.append(("Zrotation", "Xrotation", "Yrotation"))
            names.append(name)
        else:
            p = int(sk.parents[j])
            parents.append(-1 if p < 0 else (new_index[c] - 1 if j == c else new_index[p]))
            offsets.append(sk.offsets[j])
            channels.append(sk.channels[j])
            names.append(sk.names[j])
    skel = Skeleton(tuple(names), np.array(parents), np.array(offsets), tuple(channels),
                    np.array([new_index[int(p)] for p in sk.site_parents]), sk.site_offsets)
    F = clip.num_frames
    ident = np.zeros((F, 1, 4))
    ident[..., 0] = 1.0
    rot = np.concatenate([clip.rotations[:, :c], ident, clip.rotations[:, c:]], axis=1)
    pos = np.concatenate([clip.translations[:, :c], np.zeros((F, 1, 3)),
                          clip.translations[:, c:]], axis=1)
    return _again(clip, rot, pos, skeleton=skel)


def cmu_like(clip):
    """Zero-offset joints above the upper legs and the shoulders, as on CMU's 31-joint
    skeleton: each lateral pair of those is one point."""
    for child, name in (("LeftUpLeg", "LHipJoint"), ("RightUpLeg", "RHipJoint"),
                        ("LeftShoulder", "LeftClavicleJoint"),
                        ("RightShoulder", "RightClavicleJoint")):
        if child in clip.skeleton.names:
            clip = insert_joint(clip, child, name)
    return clip

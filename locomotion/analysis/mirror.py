"""`mirror(clip)`: the clip's mirror image across the character's sagittal plane.

Left and right joints swap (pairs by name, else by symmetry of the hierarchy). The world is
reflected by M across the vertical plane through the hips' first position along the first
facing, so the mirror starts where the original starts, facing the same way, and a left turn
becomes a right turn.

Local frames are not assumed symmetric (BVH rest frames are world-aligned, and a skeleton's
two sides may use different bone axes: the mocap's left bones point along +X, right along -X).
Each joint j gets a constant reflection S_j (orthogonal, det -1) with mirrored global frames
G'_j = M G_partner(j) S_j, hence local rotations L'_j = S_parent^T L_partner(j) S_j and
translations t'_j = S_parent^T t_partner(j). S_j is the orthogonal Procrustes fit that sends
j's child offsets onto its partner's (which keeps bone positions exact) and, for the twist the
offsets leave free, makes the mirrored frames agree with the joint's own frames over the clip
in the facing frame.
"""
import numpy as np

from .. import quat
from ..io.bvh import body_root
from ..model import Clip
from .features import facing_yaw
from .feet import find_feet, lateral_pairs, side_pairs

OFFSET_WEIGHT = 100.0   # bone directions dominate; the data only settles the free twist


def _subtree_signature(skeleton, j, lengths):
    kids = skeleton.children(j)
    return (round(float(lengths[j]), 3),
            tuple(sorted(_subtree_signature(skeleton, k, lengths) for k in kids)))


def symmetric_pairs(skeleton):
    """(J,) partners from the hierarchy alone: two siblings whose subtrees have the same shape
    and bone lengths (relative 1e-3 of the skeleton) are mirror images, joint by joint."""
    partner = np.arange(skeleton.num_joints)
    lengths = np.linalg.norm(skeleton.offsets, axis=1)
    lengths = lengths / max(lengths.max(), 1e-12)

    def match(a, b):
        partner[a], partner[b] = b, a
        ka = sorted(skeleton.children(a), key=lambda k: _subtree_signature(skeleton, k, lengths))
        kb = sorted(skeleton.children(b), key=lambda k: _subtree_signature(skeleton, k, lengths))
        for x, y in zip(ka, kb):
            match(x, y)

    for j in range(skeleton.num_joints):
        kids = [k for k in skeleton.children(j) if partner[k] == k]
        sigs = [_subtree_signature(skeleton, k, lengths) for k in kids]
        for i, k in enumerate(kids):
            same = [kids[m] for m in range(len(kids)) if m != i and sigs[m] == sigs[i]]
            if len(same) == 1 and partner[k] == k and lengths[k] > 0:
                match(k, same[0])
    return partner


def partners(skeleton):
    """Left/right counterpart of every joint: by name, else by symmetry."""
    p = side_pairs(skeleton)
    return p if (p != np.arange(len(p))).any() else symmetric_pairs(skeleton)


def _reflection(B):
    """The orthogonal matrix with det -1 that maximises tr(S^T B)."""
    U, _, Vt = np.linalg.svd(B)
    d = np.ones(3)
    if np.linalg.det(U @ Vt) > 0:
        d[2] = -1.0
    return U @ np.diag(d) @ Vt


def _children(skeleton):
    """Every joint's children, all in one pass (Skeleton.children scans for one joint)."""
    kids = [[] for _ in range(skeleton.num_joints)]
    for j in range(1, skeleton.num_joints):
        kids[skeleton.parents[j]].append(j)
    return kids


def joint_reflections(skeleton, partner, rot_ws, yaw, M):
    """(J, 3, 3) per-joint reflections S_j (see the module docstring)."""
    X = np.diag([-1.0, 1.0, 1.0])                     # the facing frame's mirror
    heading = quat.to_matrix(quat.from_yaw(-yaw))      # (F, 3, 3) world -> facing frame
    G = heading[:, None] @ quat.to_matrix(rot_ws)      # (F, J, 3, 3)
    kids = _children(skeleton)
    S = np.empty((skeleton.num_joints, 3, 3))
    for j in range(skeleton.num_joints):
        p = int(partner[j])
        A = np.einsum("fki,fkj->ij", X @ G[:, p], G[:, j]) / len(G)
        B = A.copy()
        for c in kids[j]:
            oc, op = skeleton.offsets[c], skeleton.offsets[int(partner[c])]
            n = np.linalg.norm(oc) * np.linalg.norm(op)
            if n > 1e-12:
                B += OFFSET_WEIGHT * np.outer(op, oc) / n
        if j == 0:
            B += OFFSET_WEIGHT * M   # the root's frame mirrors with the world: S_0 ~ M
        S[j] = _reflection(B)
    return S


def _mirror_plane(positions, skeleton, frame_time):
    """World reflection M and a point on the plane: through the hips' first ground position,
    containing up and the first facing direction."""
    feet = find_feet(skeleton, positions)
    yaw = facing_yaw(positions, lateral_pairs(skeleton, feet, positions), frame_time)
    left = np.array([np.cos(yaw[0]), 0.0, -np.sin(yaw[0])])
    M = np.eye(3) - 2.0 * np.outer(left, left)
    c = positions[0, body_root(skeleton)].copy()
    c[1] = 0.0
    return M, c, yaw


def mirror(clip):
    """The mirror image of a Y-up clip (a Z-up clip is converted to metres, Y-up first)."""
    if clip.up_axis != "Y":
        clip = clip.to_metres_y_up()
    sk = clip.skeleton
    rot_ws, pos_ws = clip.global_transforms()
    M, c, yaw = _mirror_plane(pos_ws, sk, clip.frame_time)
    partner = partners(sk)
    S = joint_reflections(sk, partner, rot_ws, yaw, M)
    L = quat.to_matrix(clip.rotations)                 # (F, J, 3, 3)
    par = np.where(sk.parents < 0, 0, sk.parents)
    left_of = np.where((sk.parents < 0)[:, None, None], M, np.transpose(S[par], (0, 2, 1)))
    rot = quat.normalize(quat.from_matrix(left_of @ L[:, partner] @ S))
    trans = np.einsum("jab,fjb->fja", left_of[1:], clip.translations[:, partner[1:]])
    root = c + (clip.translations[:, 0] - c) @ M.T
    moving = sk.has_translation[1:]
    trans = np.where(moving[None, :, None], trans, clip.translations[:, 1:])
    pos = np.concatenate([root[:, None], trans], axis=1)
    return Clip(sk, rot, pos, clip.frame_time, clip.name, clip.units, clip.up_axis,
                clip.unit_scale)

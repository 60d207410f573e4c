"""Figure: how a skeleton is drawn (which bones become capsules, radii, shading), and the
per-frame packing of N characters' world joint positions into capsule/sphere instances.
Pure numpy; character.py uploads and draws what this produces.

Instance layout (12 float32 per capsule or sphere), shared with debug_draw:
  a.xyz, radius at a, b.xyz, radius at b, r, g, b, unlit   (a sphere has a == b)
"""
from dataclasses import dataclass

import numpy as np

from ..io.bvh import body_root
from ..model.pose import Pose

INSTANCE_FLOATS = 12

# distinct, saturated but not garish colours for characters 0, 1, 2, ...
PALETTE = np.array([[0.90, 0.45, 0.20], [0.25, 0.55, 0.90], [0.35, 0.75, 0.40],
                    [0.85, 0.30, 0.55], [0.80, 0.70, 0.25], [0.55, 0.40, 0.85],
                    [0.30, 0.75, 0.75], [0.75, 0.75, 0.75]])


def palette(n):
    """(n, 3) character colours, cycling the palette."""
    return PALETTE[np.arange(n) % len(PALETTE)].copy()


def _is_left(name):
    n = name.lower()
    return n.startswith(("left", "l_")) or n.endswith(("_l", ".l", "left")) or "left" in n


def _trunk(parents, hidden):
    """Joints from the body root up to the last branching joint (hips, spine, chest): the
    bones ending there are drawn thick so the figure has a torso."""
    trunk = set()
    for j in range(len(parents)):
        if j not in hidden and np.count_nonzero(parents == j) >= 2:
            while j >= 0 and j not in hidden and j not in trunk:
                trunk.add(j)
                j = int(parents[j])
    return trunk


@dataclass(frozen=True, eq=False)
class Figure:
    """Drawing description of a skeleton of J joints.

    tips         (T, 2) int32 (joint, parent): a virtual point is added beyond each such joint,
                 along parent -> joint, `tip_length` metres further (heads, hands and toes
                 whose end sites are missing or zero-length)
    bones        (B, 2) int32 point pairs drawn as capsules (points = J joints then T tips)
    bone_radius  (B,) metres; bone_shade (B,) colour factor (left limbs lighter)
    spheres      (S,) int32 points drawn as joint spheres, sphere_radius (S,)
    """
    num_joints: int
    tips: np.ndarray
    tip_length: np.ndarray
    bones: np.ndarray
    bone_radius: np.ndarray
    bone_shade: np.ndarray
    spheres: np.ndarray
    sphere_radius: np.ndarray

    @classmethod
    def from_skeleton(cls, skeleton, radius_scale=1.0):
        """Bones between body joints (dummy roots above the hips and zero-length bones are
        skipped), radii from the rest pose's height, tips on leaf joints, a larger head."""
        _, rest = Pose.rest(skeleton).world(skeleton)
        hidden = set(skeleton.chain(body_root(skeleton))[:-1])  # dummy roots above the hips
        return cls.from_parents(skeleton.parents, rest, skeleton.names, hidden, radius_scale)

    @classmethod
    def from_parents(cls, parents, rest_positions, names=None, hidden=(), radius_scale=1.0):
        """A figure from parents (J,) and rest world positions (J, 3) in metres."""
        parents = np.asarray(parents, np.int32)
        rest = np.asarray(rest_positions, np.float64)
        J = len(parents)
        names = list(names) if names is not None else [f"j{j}" for j in range(J)]
        shown = [j for j in range(J) if j not in hidden]
        # the rest pose's longest extent: the height when standing, the arm span (about
        # the same) in a T-pose, the body length when every bone lies along one axis
        height = max(float(np.max(np.ptp(rest[shown], axis=0))), 0.2)
        r_min, r_max = 0.011 * height * radius_scale, 0.018 * height * radius_scale
        trunk = _trunk(parents, hidden)
        heads = [j for j in range(J) if "head" in names[j].lower() and j not in hidden]
        neck = set()  # joints between the trunk and the head: a thinner torso-to-head bone
        for j in heads[:1]:
            p = int(parents[j])
            while p >= 0 and p not in trunk and p not in hidden:
                neck.add(p)
                p = int(parents[p])
        bones, radius, shade = [], [], []
        for c in range(J):
            p = int(parents[c])
            if p < 0 or p in hidden or c in hidden:
                continue
            length = float(np.linalg.norm(rest[c] - rest[p]))
            if length < 1e-3 * height:
                continue
            bones.append((p, c))
            trunk_r = 0.03 * height * radius_scale
            if c in trunk or c in neck:
                radius.append(trunk_r if c in trunk else 0.6 * trunk_r)
            else:
                radius.append(np.clip(0.13 * length, r_min, r_max))
            shade.append(1.18 if _is_left(names[c]) else 1.0)
        tips, tip_length = [], []
        for c in range(J):
            p = int(parents[c])
            if c in hidden or p < 0 or np.any(parents == c):
                continue
            head = "head" in names[c].lower()
            tips.append((c, p))
            tip_length.append((0.045 if head else 0.03) * height)
            bones.append((c, J + len(tips) - 1))
            radius.append((0.04 if head else 0.011) * height * radius_scale)
            shade.append(1.18 if _is_left(names[c]) else 1.0)
        return cls(J, np.array(tips, np.int32).reshape(-1, 2), np.array(tip_length),
                   np.array(bones, np.int32).reshape(-1, 2), np.array(radius),
                   np.array(shade), np.array(shown, np.int32),
                   np.full(len(shown), r_max * 1.1))

    @property
    def num_points(self):
        return self.num_joints + len(self.tips)

    def points(self, positions):
        """(N, J, 3) world joint positions -> (N, P, 3) with the tip points appended."""
        if len(self.tips) == 0:
            return positions
        j, p = self.tips[:, 0], self.tips[:, 1]
        d = positions[:, j] - positions[:, p]
        n = np.linalg.norm(d, axis=-1, keepdims=True)
        tip = positions[:, j] + d / np.maximum(n, 1e-9) * self.tip_length[:, None]
        return np.concatenate([positions, tip], axis=1)


def as_batch(positions, num_joints):
    """Validates world joint positions: (J, 3) or (N, J, 3) -> (N, J, 3) float64."""
    pos = np.asarray(positions, np.float64)
    if pos.ndim == 2:
        pos = pos[None]
    if pos.ndim != 3 or pos.shape[1:] != (num_joints, 3):
        raise ValueError(f"positions {pos.shape}: expected (N, {num_joints}, 3) world joint positions")
    if not np.all(np.isfinite(pos)):
        raise ValueError("positions: non-finite joint positions")
    return pos


def as_colours(colours, n):
    if colours is None:
        return palette(n)
    c = np.asarray(colours, np.float64)
    if c.ndim == 1:
        c = np.broadcast_to(c, (n, c.shape[0]))
    if c.shape != (n, 3):
        raise ValueError(f"colours {c.shape}: expected ({n}, 3) RGB in 0..1")
    return c


def pack_bones(figure, positions, colours):
    """Capsule instances (N*B, 12) float32 and joint-sphere instances (N*S, 12) float32 for
    N characters; positions (N, J, 3), colours (N, 3)."""
    pts = figure.points(positions)
    N = pts.shape[0]
    B, S = len(figure.bones), len(figure.spheres)
    caps = np.empty((N, B, INSTANCE_FLOATS), np.float32)
    caps[..., 0:3] = pts[:, figure.bones[:, 0]]
    caps[..., 3] = figure.bone_radius
    caps[..., 4:7] = pts[:, figure.bones[:, 1]]
    caps[..., 7] = figure.bone_radius
    caps[..., 8:11] = np.clip(colours[:, None, :] * figure.bone_shade[None, :, None], 0.0, 1.0)
    caps[..., 11] = 0.0
    sph = np.empty((N, S, INSTANCE_FLOATS), np.float32)
    sph[..., 0:3] = pts[:, figure.spheres]
    sph[..., 3] = figure.sphere_radius
    sph[..., 4:7] = sph[..., 0:3]
    sph[..., 7] = figure.sphere_radius
    sph[..., 8:11] = (colours * 0.55 + 0.4)[:, None, :]
    sph[..., 11] = 0.0
    return caps.reshape(N * B, INSTANCE_FLOATS), sph.reshape(N * S, INSTANCE_FLOATS)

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
    return "left" in n or n.startswith("l_") or n.endswith(("_l", ".l"))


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


def _body_bones(parents, rest, names, hidden, height, unit):
    """(parent, child) pairs of the drawn body bones and their radii: limbs scale with their
    length within bounds, the trunk is thick, the trunk-to-head bones a little less."""
    trunk = _trunk(parents, hidden)
    neck = set()
    heads = [j for j in range(len(parents)) if "head" in names[j] and j not in hidden]
    for j in heads[:1]:
        p = int(parents[j])
        while p >= 0 and p not in trunk and p not in hidden:
            neck.add(p)
            p = int(parents[p])
    bones, radius = [], []
    for c in range(len(parents)):
        p = int(parents[c])
        if p < 0 or p in hidden or c in hidden:
            continue
        length = float(np.linalg.norm(rest[c] - rest[p]))
        if length < 1e-3 * height:
            continue
        bones.append((p, c))
        # radii of a lean adult: torso ~10 cm, thighs ~6 cm tapering to ~2.5 cm at the hands
        if c in trunk:
            radius.append(0.055 * unit)
        elif c in neck:
            radius.append(0.024 * unit)
        else:
            radius.append(float(np.clip(0.14 * length, 0.014 * unit, 0.032 * unit)))
    return bones, radius


@dataclass(frozen=True, eq=False)
class Figure:
    """Drawing description of a skeleton of J joints.

    tips         (T, 2) int32 (leaf joint, its parent): a virtual point is added beyond each
                 leaf, along parent -> joint, `tip_length` metres further (the End Site's
                 length when it has one): heads, hands and toes get their own capsule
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
        skipped), radii from the rest pose's size, a tip beyond each leaf joint (as long as
        its End Site when it has one), a torso and a head. Skeleton in metres."""
        _, rest = Pose.rest(skeleton).world(skeleton)
        hidden = set(skeleton.chain(body_root(skeleton))[:-1])  # dummy roots above the hips
        site_lengths = np.zeros(skeleton.num_joints)
        for j, off in zip(skeleton.site_parents, skeleton.site_offsets):
            site_lengths[j] = max(site_lengths[j], float(np.linalg.norm(off)))
        return cls.from_parents(skeleton.parents, rest, skeleton.names, hidden, radius_scale,
                                site_lengths)

    @classmethod
    def from_parents(cls, parents, rest_positions, names=None, hidden=(), radius_scale=1.0,
                     site_lengths=None):
        """A figure from parents (J,) and rest world positions (J, 3) in metres; `hidden`
        joints are not drawn; site_lengths (J,) the End Site length of each joint (0: none)."""
        parents = np.asarray(parents, np.int32)
        rest = np.asarray(rest_positions, np.float64)
        J = len(parents)
        names = [n.lower() for n in names] if names is not None else [f"j{j}" for j in range(J)]
        shown = [j for j in range(J) if j not in hidden]
        # the rest pose's longest extent: the height when standing, the arm span (about
        # the same) in a T-pose, the body length when every bone lies along one axis
        height = max(float(np.max(np.ptp(rest[shown], axis=0))), 0.2)
        unit = height * radius_scale
        bones, radius = _body_bones(parents, rest, names, hidden, height, unit)
        sites = np.zeros(J) if site_lengths is None else np.asarray(site_lengths, float)
        tips, tip_length = [], []
        for c in range(J):
            p = int(parents[c])
            if c in hidden or p < 0 or np.any(parents == c):
                continue
            head = "head" in names[c]
            r = (0.05 if head else 0.014) * unit
            if sites[c] > 1e-3 * height:
                # an End Site marks the surface (top of the head): the capsule ends r short
                length = max(sites[c] - r, 0.3 * sites[c])
            else:
                length = (0.055 if head else 0.03) * height
            tips.append((c, p))
            tip_length.append(length)
            bones.append((c, J + len(tips) - 1))
            radius.append(r)
        bones = np.array(bones, np.int32).reshape(-1, 2)
        owner = [c if c < J else tips[c - J][0] for c in bones[:, 1]]  # a tip shades as its joint
        shade = np.array([1.18 if _is_left(names[j]) else 1.0 for j in owner])
        return cls(J, np.array(tips, np.int32).reshape(-1, 2), np.array(tip_length), bones,
                   np.array(radius), shade, np.array(shown, np.int32),
                   np.full(len(shown), 0.026 * unit))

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

"""Body parts of a skeleton, from its topology and feet (no joint names needed): the legs
(hip, knee, ankle chains of `motion_quality.leg_chains`, with everything below them), the
pelvis they hang from, the spine (the pelvis to the highest joint at rest, up to the last
joint that branches: the chest), the head (the chain above the chest), the arms (the other
branches off the spine, sided by the rest pose), and `upper_body` / `lower_body`.

Also the body's forward at rest (left = left hip - right hip, forward = left x up, as
analysis/features.py derives facing) and the look-at chain (upper spine, neck, head).
"""
import numpy as np

from ..errors import LocomotionError
from .motion_quality import leg_chains

PARTS = ("upper_body", "lower_body", "spine", "head", "left_arm", "right_arm", "left_leg",
         "right_leg")
LOOK_SPINE = 2    # spine joints (from the chest down) that turn with the neck and head


def rest_positions(skeleton):
    """(J, 3) joint positions with every local rotation at identity."""
    pos = np.zeros((skeleton.num_joints, 3))
    for j, p in enumerate(skeleton.parents):
        pos[j] = skeleton.offsets[j] + (pos[p] if p >= 0 else 0.0)
    return pos


def subtree(skeleton, j):
    """(J,) bool: j and every joint below it (parents come before children)."""
    inside = np.zeros(skeleton.num_joints, bool)
    inside[j] = True
    for k in range(j + 1, skeleton.num_joints):
        inside[k] = inside[skeleton.parents[k]]
    return inside


def rest_forward(skeleton, feet):
    """(3,) unit ground direction the body faces at rest."""
    (lh, _, _), (rh, _, _) = leg_chains(skeleton, feet)
    pos = rest_positions(skeleton)
    left = pos[lh] - pos[rh]
    f = np.array([-left[2], 0.0, left[0]])     # left x up, up = +Y
    n = np.linalg.norm(f)
    if n < 1e-9:
        raise LocomotionError("feet", "the hips coincide at rest: no forward direction")
    return f / n


class BodyParts:
    """Joint sets (J,) bool of each part in PARTS, the spine path (pelvis .. head top) and
    the look-at chain, of one skeleton with its feet ({side: (ankle, toe)} or two pairs)."""

    def __init__(self, skeleton, feet):
        self.skeleton = skeleton
        P = skeleton.parents
        J = skeleton.num_joints
        (lh, _, _), (rh, _, _) = leg_chains(skeleton, feet)
        self.pelvis = pelvis = int(P[lh])
        legs = {"left_leg": subtree(skeleton, lh), "right_leg": subtree(skeleton, rh)}
        below = subtree(skeleton, pelvis)
        upper = below & ~legs["left_leg"] & ~legs["right_leg"]
        upper[pelvis] = False
        if not upper.any():
            raise LocomotionError("skeleton", "no joints above the pelvis: no upper body")
        pos = rest_positions(skeleton)
        top = int(np.flatnonzero(upper)[np.argmax(pos[upper, 1])])
        path = [top]
        while path[-1] != pelvis:
            path.append(int(P[path[-1]]))
        self.path = np.array(path[::-1], np.int64)         # pelvis .. top
        children = np.bincount(P[P >= 0], minlength=J)
        branching = [k for k in range(1, len(self.path) - 1) if children[self.path[k]] > 1]
        chest_at = branching[-1] if branching else max(len(self.path) - 3, 1)
        self.chest = int(self.path[chest_at])
        spine = np.zeros(J, bool)
        spine[self.path[1:chest_at + 1]] = True
        head = subtree(skeleton, int(self.path[chest_at + 1])) if chest_at + 1 < len(
            self.path) else np.zeros(J, bool)
        forward = rest_forward(skeleton, feet)
        left_dir = np.cross([0.0, 1.0, 0.0], forward)
        arms = {"left_arm": np.zeros(J, bool), "right_arm": np.zeros(J, bool)}
        for c in np.flatnonzero(P == self.chest):
            if c in self.path:
                continue
            part = subtree(skeleton, int(c))
            side = float(np.dot(pos[part].mean(0) - pos[self.chest], left_dir))
            arms["left_arm" if side > 0 else "right_arm"] |= part
        lower = legs["left_leg"] | legs["right_leg"]
        lower[pelvis] = True
        self.parts = {"upper_body": upper, "lower_body": lower, "spine": spine, "head": head,
                      **arms, **legs}
        self.forward = forward
        # look-at: the upper spine (LOOK_SPINE joints up to the chest), then neck .. head
        look_from = max(1, chest_at + 1 - LOOK_SPINE)
        ends = np.flatnonzero(head[self.path])
        last = int(ends[-1]) if ends.size else len(self.path) - 1
        self.look_chain = self.path[look_from:last + 1]

    def mask(self, names, where="mask"):
        """(J,) bool of a mask: body part names and joint names (each joint with its
        subtree); unknown names are a LocomotionError naming the entry."""
        sk = self.skeleton
        if not isinstance(names, (list, tuple)) or not names:
            raise LocomotionError(where, f"must be a non-empty list of body parts ("
                                  f"{', '.join(PARTS)}) or joint names, got {names!r}")
        out = np.zeros(sk.num_joints, bool)
        for i, name in enumerate(names):
            if name in self.parts:
                out |= self.parts[name]
            elif isinstance(name, str) and name in sk.names:
                out |= subtree(sk, sk.names.index(name))
            else:
                raise LocomotionError(f"{where}[{i}]", f"{name!r} is neither a body part ("
                                      f"{', '.join(PARTS)}) nor a joint of the skeleton")
        return out

"""Two-bone leg IK (hip - knee - ankle), ozz-style: the solver returns local corrections.

Geometry of one leg, all world space:
- the knee is a hinge: it turns only about `knee_axis` (a unit vector in the knee joint's own
  frame, positive rotation = flexion, i.e. the shin swings away from the thigh's line); the
  bend is solved exactly in 3D and kept >= 0, so the knee never flips or over-straightens;
- the hip then turns the ankle onto the target and twists the leg about hip->target so that
  the knee points towards `pole` (a world direction, e.g. the character's forward, or
  `LegIK.pole_from_pose` for the animated knee's; a zero pole keeps the leg's plane). Pole or
  knee offsets from the hip-ankle line under 1% of the thigh fade the twist out smoothly;
- past the soft start the leg is asked for a distance that approaches full reach along
  1 - exp (ozz's soften: value and slope continuous), so the knee straightens smoothly and
  never snaps. The soft start is `soften` x full reach, or the leg's current extension if that
  is farther, so a target where the ankle already is (an animated straight leg too) comes
  out unchanged; `reached` is True where the ankle lands on the target (to 1 nm). LegIK's
  `min_rest` keeps the soft zone at least that share of full reach wide (the start no farther
  than 1 - min_rest): near straight, a narrower zone turns the knee ever faster for the same
  target motion, so a nearly straight animated leg then bends a little even untouched;
- optionally the foot (the ankle joint) gets a world rotation goal, e.g. its animated
  rotation or `sole_flat_rotation(...)`, blended in by a weight.

Corrections apply as `local_new = local_old * delta` to the hip, knee and ankle joints.
`two_bone` is the array function; `LegIK` is the prepared per-frame job for L legs of N
characters that applies the corrections and refreshes FK of the legs in one kernel call.
"""
from dataclasses import dataclass, field

import numpy as np

from ..kernels import ik as K
from ..model.arrays import read_only

__all__ = ["Leg", "LegIK", "TwoBoneResult", "knee_axis", "legs_of", "sole_flat_rotation", "two_bone"]


def subtree_stop(parents, root):
    """End of joint `root`'s subtree, which must be the contiguous range [root, stop)."""
    inside = {int(root)}
    stop = root + 1
    while stop < len(parents) and int(parents[stop]) in inside:
        inside.add(stop)
        stop += 1
    if any(int(parents[j]) in inside for j in range(stop, len(parents))):
        raise ValueError(f"joint {root}'s descendants are not contiguous in joint order")
    return stop


def knee_axis(rot_ws, pos_ws, hip, knee, ankle, min_bend=0.1):
    """Knee hinge axis (3,) in the knee joint's frame from world poses (F, J, 4/3) that bend
    the knee: cross(thigh, shin) per frame, mapped to the knee frame, weighted by the bend."""
    from .. import quat
    thigh = pos_ws[:, knee] - pos_ws[:, hip]
    shin = pos_ws[:, ankle] - pos_ws[:, knee]
    c = np.cross(thigh, shin)
    sin_bend = np.linalg.norm(c, axis=-1) / (np.linalg.norm(thigh, axis=-1) * np.linalg.norm(shin, axis=-1))
    use = sin_bend > np.sin(min_bend)
    if not use.any():
        raise ValueError(f"the knee never bends more than {min_bend} rad in the poses given")
    axis = quat.rotate(quat.inv(rot_ws[use, knee]), c[use]).sum(axis=0)
    return axis / np.linalg.norm(axis)


@dataclass(frozen=True)
class Leg:
    """One leg's joints and knee hinge axis (knee frame). stop ends the hip's subtree range."""
    hip: int
    knee: int
    ankle: int
    stop: int
    knee_axis: np.ndarray

    @classmethod
    def from_ankle(cls, skeleton, ankle, axis):
        parents = skeleton.parents
        knee = int(parents[ankle])
        hip = int(parents[knee]) if knee >= 0 else -1
        if hip < 0:
            raise ValueError(f"joint {skeleton.names[ankle]} has no knee and hip above it")
        axis = np.asarray(axis, dtype=np.float64)
        if axis.shape != (3,) or not np.linalg.norm(axis) > 1e-9:
            raise ValueError(f"knee axis must be a non-zero 3-vector, got {axis}")
        return cls(hip, knee, int(ankle), subtree_stop(parents, hip), axis / np.linalg.norm(axis))


def legs_of(skeleton, ankles, rot_ws, pos_ws):
    """Legs for the given ankle joints, knee axes estimated from world poses (F, J, 4/3)."""
    out = []
    for a in ankles:
        k = int(skeleton.parents[a])
        h = int(skeleton.parents[k])
        out.append(Leg.from_ankle(skeleton, a, knee_axis(rot_ws, pos_ws, h, k, a)))
    return tuple(out)


def sole_flat_rotation(foot_rot_ws, sole_up_ls, ground_normal=(0.0, 1.0, 0.0)):
    """World rotation(s) (..., 4) of the foot turned the least so its sole's up axis
    (`sole_up_ls`, foot frame) is along `ground_normal`: heading kept, sole flat."""
    from .. import quat
    q = np.asarray(foot_rot_ws, dtype=np.float64)
    up = quat.rotate(q, np.broadcast_to(np.asarray(sole_up_ls, np.float64), q.shape[:-1] + (3,)))
    n = np.broadcast_to(np.asarray(ground_normal, np.float64), up.shape)
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    up = up / np.linalg.norm(up, axis=-1, keepdims=True)
    axis = np.cross(up, n)
    s = np.linalg.norm(axis, axis=-1, keepdims=True)
    angle = np.arctan2(s[..., 0], np.sum(up * n, axis=-1))
    axis = np.where(s > 1e-12, axis / np.maximum(s, 1e-300), [1.0, 0.0, 0.0])
    return quat.mul(quat.from_axis_angle(axis, angle), q)


class TwoBoneResult(tuple):
    """(hip_delta, knee_delta, foot_delta, reached) with the inputs' leading shape."""
    __slots__ = ()

    def __new__(cls, *items):
        return tuple.__new__(cls, items)

    hip_delta = property(lambda self: self[0])
    knee_delta = property(lambda self: self[1])
    foot_delta = property(lambda self: self[2])
    reached = property(lambda self: self[3])


def _rows(a, width, lead, name):
    a = np.asarray(a, dtype=np.float64)
    if a.shape[-1:] != (width,):
        raise ValueError(f"{name} must end in a {width}-vector axis, got shape {a.shape}")
    try:
        return np.ascontiguousarray(np.broadcast_to(a, lead + (width,)).reshape(-1, width))
    except ValueError:
        raise ValueError(f"{name} of shape {a.shape} does not broadcast to {lead}") from None


def two_bone(hip_pos, knee_pos, ankle_pos, hip_rot, knee_rot, ankle_rot, target, knee_axis,
             pole=None, foot_goal=None, foot_weight=0.0, soften=0.97):
    """Corrections for legs given in world space; arrays of any common leading shape.

    positions (..., 3), rotations (..., 4) are the joints' world transforms, knee_axis (..., 3)
    in the knee's frame, pole (..., 3) world (None: keep the leg plane), foot_goal (..., 4) the
    ankle joint's world rotation to reach with weight foot_weight (0 leaves it local)."""
    if not 0.0 < soften <= 1.0:
        raise ValueError(f"soften must be in (0, 1], got {soften}")
    vec = {"hip_pos": hip_pos, "knee_pos": knee_pos, "ankle_pos": ankle_pos, "target": target,
           "knee_axis": knee_axis}
    rot = {"hip_rot": hip_rot, "knee_rot": knee_rot, "ankle_rot": ankle_rot}
    if pole is not None:
        vec["pole"] = pole
    if foot_goal is not None:
        rot["foot_goal"] = foot_goal
    lead = np.broadcast_shapes(*(np.shape(v)[:-1] for v in (*vec.values(), *rot.values())),
                               np.shape(foot_weight))
    a = {k: _rows(v, 3, lead, k) for k, v in vec.items()}
    a.update({k: _rows(v, 4, lead, k) for k, v in rot.items()})
    n = int(np.prod(lead))
    a["knee_axis"] = a["knee_axis"] / np.linalg.norm(a["knee_axis"], axis=-1, keepdims=True)
    pole = a.get("pole", np.zeros((n, 3)))
    goal = a.get("foot_goal", a["ankle_rot"])
    weight = np.ascontiguousarray(np.broadcast_to(np.asarray(foot_weight, np.float64), lead).reshape(-1))
    hd, kd, fd, reached = np.empty((n, 4)), np.empty((n, 4)), np.empty((n, 4)), np.empty(n, np.bool_)
    K.two_bone_into(hd, kd, fd, reached, *map(read_only, (
                    a["hip_pos"], a["knee_pos"], a["ankle_pos"], a["hip_rot"], a["knee_rot"],
                    a["ankle_rot"], a["target"], pole, goal, weight, a["knee_axis"])),
                    float(soften))
    return TwoBoneResult(hd.reshape(lead + (4,)), kd.reshape(lead + (4,)),
                         fd.reshape(lead + (4,)), reached.reshape(lead))


@dataclass
class LegIK:
    """Per-frame job: two-bone IK on `legs` of N characters, applied in place.

    Fill the per-character inputs, then call `run` after FK:
      target (N, L, 3)      ankle joint goals, world
      pole (N, L, 3)        knee directions, world (zeros: keep each leg's plane)
      foot_goal (N, L, 4)   ankle joint world rotations to reach with ...
      foot_weight (N, L)    ... this weight (0 = the foot keeps its local rotation)
    `run` updates rot_ls (hip, knee, ankle joints) and the legs' rows of rot_ws/pos_ws, and
    returns `reached` (N, L) bool (False in the soft zone and beyond reach). min_rest: the
    soft zone's least width as a share of full reach (see the module doc)."""
    skeleton: object
    legs: tuple
    num_characters: int = 1
    soften: float = 0.97
    min_rest: float = 0.0
    target: np.ndarray = field(init=False)

    def __post_init__(self):
        if not 0.0 < self.soften <= 1.0:
            raise ValueError(f"soften must be in (0, 1], got {self.soften}")
        if not 0.0 <= self.min_rest < 1.0 - self.soften + 1e-12:
            raise ValueError(f"min_rest must be in [0, 1 - soften], got {self.min_rest}")
        self.legs = tuple(self.legs)
        spans = sorted((leg.hip, leg.stop) for leg in self.legs)
        if any(b[0] < a[1] for a, b in zip(spans, spans[1:])):
            raise ValueError("legs overlap: each needs its own hip subtree")
        N, L = int(self.num_characters), len(self.legs)
        self.parents = np.ascontiguousarray(self.skeleton.parents, dtype=np.int32)
        self.leg_joints = np.array([(g.hip, g.knee, g.ankle, g.stop) for g in self.legs], np.int32)
        self.knee_axes = np.array([g.knee_axis for g in self.legs], np.float64).reshape(L, 3)
        self.target = np.zeros((N, L, 3))
        self.pole = np.zeros((N, L, 3))
        self.foot_goal = np.zeros((N, L, 4))
        self.foot_goal[..., 0] = 1.0
        self.foot_weight = np.zeros((N, L))
        self.reached = np.zeros((N, L), np.bool_)

    def check(self, rot_ls, pos_ls, rot_ws, pos_ws):
        J = self.parents.shape[0]
        N = self.target.shape[0]
        for name, a, w in (("rot_ls", rot_ls, 4), ("pos_ls", pos_ls, 3),
                           ("rot_ws", rot_ws, 4), ("pos_ws", pos_ws, 3)):
            if not (isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous
                    and a.shape == (N, J, w) and (name == "pos_ls" or a.flags.writeable)):
                raise ValueError(f"{name} must be a C-contiguous float64 ({N}, {J}, {w}) array"
                                 + ("" if name == "pos_ls" else ", writeable"))

    def run(self, rot_ls, pos_ls, rot_ws, pos_ws, check=True):
        """Solve and apply. check=False skips validation (hot loop, same buffers as before)."""
        if check:
            self.check(rot_ls, pos_ls, rot_ws, pos_ws)
        K.legs_ik_into(rot_ls, rot_ws, pos_ws, self.reached, read_only(pos_ls), self.parents,
                       self.target, self.pole, self.foot_goal, self.foot_weight, self.leg_joints,
                       self.knee_axes, self.soften, self.min_rest)
        return self.reached

    def pole_from_pose(self, pos_ws):
        """Set `pole` to each knee's direction in the (animated) pose, so IK keeps the legs'
        animated planes; call after FK, before `run`."""
        K.knee_pole_into(self.pole, pos_ws, self.leg_joints)
        return self.pole

    def reach(self, pos_ls, full=False):
        """(N, L) distance hip -> ankle at which the soft zone starts (full=True: full reach,
        thigh + shin), from the local translations (the bones' lengths)."""
        lj = self.leg_joints
        length = (np.linalg.norm(pos_ls[:, lj[:, 1]], axis=-1) + np.linalg.norm(pos_ls[:, lj[:, 2]], axis=-1))
        return length if full else self.soften * length

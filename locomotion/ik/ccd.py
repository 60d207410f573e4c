"""CCD IK (the course's cyclic coordinate descent) with the root or any joint as the fixed base.

Two ways to hold the chain:
- `pinned=False` (the course's version): `base` is an ancestor of the effector; the joints from
  `base` down to the effector's parent rotate, everything above `base` stays, and `base` keeps
  its position but may rotate.
- `pinned=True`: `base` (any joint, e.g. a planted foot) keeps its world position *and*
  rotation; the path from it to the effector runs up to their common ancestor (possibly the
  root) and down again. Rotating a joint on the way up swings the rest of the body about it,
  so the root moves too: the solver re-poses the `absorb` joint (default: the tree root, the
  only choice that never stretches a bone) so FK of the result keeps the base where it was.

Each step turns one joint. The course's step (`lookahead=False`) aims the effector at the
target from that joint; it converges linearly and slowly when the chain must fold or unfold
(a two-ball-joint arm needs a median ~30 sweeps for 1 mm). The default step looks ahead: of
the rotations that leave the effector at the target's distance from the *next* pivot of the
sweep, it takes the one nearest the target, so that pivot's step can land exactly; reachable
targets then take one sweep, and an unreachable distance falls back to the closest one.

`CCDChain` is the prepared job: build it once per (skeleton, base, effector), then call
`solve` every frame on (N, J, 4/3) buffers, which it updates in place.
"""
from dataclasses import dataclass

import numpy as np

from ..kernels import ik as K
from ..model.arrays import read_only

__all__ = ["CCDChain", "CCDResult", "JointLimits", "ccd"]


class JointLimits:
    """Per-joint limits on local rotations (relative to the parent; identity = rest).

    hinge: only rotation about `axis` (in the parent's frame), angle within [lo, hi] radians.
    cone:  the swing that tilts `axis` is at most `swing` radians, the twist about it lies in
           `twist`; for a bone, `axis` is its direction (the child's offset)."""

    def __init__(self, num_joints):
        self.kind = np.zeros(num_joints, np.int32)
        self.axis = np.tile(np.array([1.0, 0.0, 0.0]), (num_joints, 1))
        self.range = np.zeros((num_joints, 3))

    def _set(self, joint, kind, axis, lo, hi, swing):
        axis = np.asarray(axis, dtype=np.float64)
        n = np.linalg.norm(axis)
        if axis.shape != (3,) or not n > 1e-9:
            raise ValueError(f"joint limit axis must be a non-zero 3-vector, got {axis}")
        if not lo <= hi or not swing >= 0.0:
            raise ValueError(f"joint limit range must have lo <= hi and swing >= 0 (joint {joint})")
        self.kind[joint], self.axis[joint], self.range[joint] = kind, axis / n, (lo, hi, swing)
        return self

    def hinge(self, joint, axis, lo, hi):
        return self._set(joint, K.HINGE, axis, lo, hi, 0.0)

    def cone(self, joint, axis, swing, twist=(-np.pi, np.pi)):
        return self._set(joint, K.CONE, axis, twist[0], twist[1], swing)

    def free(self, joint):
        self.kind[joint] = K.FREE
        return self


class CCDResult(tuple):
    """(iterations, reached, error): sweeps used, error < tol, final effector distance (m)."""
    __slots__ = ()

    def __new__(cls, iterations, reached, error):
        return tuple.__new__(cls, (iterations, reached, error))

    iterations = property(lambda self: self[0])
    reached = property(lambda self: self[1])
    error = property(lambda self: self[2])


def _ancestors(parents, j):
    out = [j]
    while parents[out[-1]] >= 0:
        out.append(int(parents[out[-1]]))
    return out  # j, parent, ..., root


def _path(parents, base, effector, pinned, absorb):
    """Path arrays for `ccd_into`: nodes, up flags, pivot flags, absorb chain, lca node."""
    up_side, down_side = _ancestors(parents, base), _ancestors(parents, effector)
    lca = next(j for j in up_side if j in down_side)
    ups = up_side[:up_side.index(lca)]                 # base ... child of lca (rise)
    downs = down_side[:down_side.index(lca)][::-1]     # child of lca ... effector
    nodes = ups + [lca] + downs
    if not pinned and ups:
        raise ValueError(f"base joint {base} is not an ancestor of effector {effector}; "
                         "pass pinned=True to hold it and re-pose the body around it")
    up = np.zeros(len(nodes), np.int32)
    up[:len(ups)] = 1
    pivot = np.ones(len(nodes), np.int32)
    pivot[-1] = 0
    if pinned and not ups:
        pivot[0] = 0  # the pinned base keeps its world rotation
    elif ups:
        pivot[len(ups)] = 0  # lca: both path bones hang off one rigid joint
    chain = []
    if ups:
        above = _ancestors(parents, lca)
        absorb = above[-1] if absorb is None else absorb
        if absorb not in above:
            raise ValueError(f"absorb joint {absorb} must be the common ancestor {lca} or above it")
        chain = above[:above.index(absorb) + 1][::-1]
    return (np.array(nodes, np.int32), up, pivot, np.array(chain, np.int32), len(ups))


@dataclass
class CCDChain:
    """Prepared CCD job for one skeleton, base and effector (joint indices).

    parents: the skeleton's parents array (or a Skeleton). limits: optional JointLimits."""
    parents: np.ndarray
    effector: int
    base: int = 0
    pinned: bool = False
    limits: JointLimits = None
    absorb: int = None
    lookahead: bool = True

    def __post_init__(self):
        parents = getattr(self.parents, "parents", self.parents)
        self.parents = np.ascontiguousarray(parents, dtype=np.int32)
        J = self.parents.shape[0]
        for name in ("effector", "base"):
            if not 0 <= getattr(self, name) < J:
                raise ValueError(f"{name} joint {getattr(self, name)} outside 0..{J - 1}")
        if self.effector == self.base:
            raise ValueError("effector and base must be different joints")
        if self.limits is None:
            self.limits = JointLimits(J)
        if self.limits.kind.shape != (J,):
            raise ValueError(f"limits are for {self.limits.kind.shape[0]} joints, skeleton has {J}")
        (self.path, self.up, self.pivot, self.absorb_chain, self.lca_node) = _path(
            self.parents, self.base, self.effector, self.pinned, self.absorb)
        # the pivot each pivot's step looks ahead to: the next one the sweep visits
        self.next_pivot = np.full(len(self.path), -1, np.int32)
        if self.lookahead:
            below = -1
            for i in range(len(self.path)):
                if self.pivot[i]:
                    self.next_pivot[i] = below
                    below = i
        self._work_rot = np.empty((len(self.path), 4))
        self._work_pos = np.empty((len(self.path), 3))

    @property
    def joints(self):
        """Joints whose local rotation the solver may change, base end first (the absorb joint,
        re-posed as a whole when the path climbs, is not listed)."""
        return [int(j) for j, p in zip(self.path, self.pivot) if p]

    def solve(self, rot_ls, pos_ls, target, tol=1e-3, max_iter=20, out_rot_ws=None, out_pos_ws=None):
        """Reach `target` (N, 3) or (3,), updating rot_ls/pos_ls ((N,)J,4/3) in place.

        Returns CCDResult of (N,) arrays, or scalars for a single pose. out_rot_ws/out_pos_ws,
        if given, receive the world transforms of the result."""
        single = np.ndim(rot_ls) == 2
        rot, pos = (rot_ls[None], pos_ls[None]) if single else (rot_ls, pos_ls)
        J = self.parents.shape[0]
        for name, a, w in (("rot_ls", rot, 4), ("pos_ls", pos, 3)):
            if not (isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous
                    and a.flags.writeable and a.ndim == 3 and a.shape[1:] == (J, w)):
                raise ValueError(f"{name} must be a writeable C-contiguous float64 (N, {J}, {w}) array")
        N = rot.shape[0]
        if pos.shape[0] != N:
            raise ValueError(f"rot_ls has {N} poses, pos_ls {pos.shape[0]}")
        target = read_only(np.ascontiguousarray(
            np.broadcast_to(np.asarray(target, np.float64), (N, 3))))
        rot_ws = np.empty((N, J, 4)) if out_rot_ws is None else out_rot_ws.reshape(N, J, 4)
        pos_ws = np.empty((N, J, 3)) if out_pos_ws is None else out_pos_ws.reshape(N, J, 3)
        iters, reached, error = np.empty(N, np.int64), np.empty(N, np.bool_), np.empty(N)
        K.ccd_into(rot, pos, rot_ws, pos_ws, iters, reached, error, self._work_rot, self._work_pos,
                   target, self.parents, self.path, self.up, self.pivot, self.next_pivot, self.absorb_chain,
                   self.lca_node, self.limits.kind, self.limits.axis, self.limits.range,
                   float(tol), int(max_iter))
        if single:
            return CCDResult(int(iters[0]), bool(reached[0]), float(error[0]))
        return CCDResult(iters, reached, error)


def ccd(skeleton, pose, effector, target, base=0, pinned=False, limits=None, absorb=None,
        tol=1e-3, max_iter=20):
    """One-off convenience: returns (new Pose, CCDResult); joints may be names or indices."""
    from ..model.pose import Pose
    idx = lambda j: skeleton.index(j) if isinstance(j, str) else int(j)  # noqa: E731
    chain = CCDChain(skeleton.parents, idx(effector), idx(base), pinned, limits,
                     None if absorb is None else idx(absorb))
    out = Pose(pose.rotations.copy(), pose.translations.copy())
    return out, chain.solve(out.rotations, out.translations, target, tol, max_iter)

"""Continuity and plausibility of a motion, measured from world positions (numpy only).

Used by the acceptance tests of the controller and IK issues on simulate traces (or on any
(T, J, 3) world joint array sampled every dt seconds):
- root steps per frame (issue 4: no step above 1.5 x the fastest clip's speed x dt);
- joint accelerations per frame, the largest over a frame mask (transitions vs source clips);
- non-finite values;
- knees: signed flexion (bent forward > 0, hyper-extended or flipped backward < 0) and the
  bent knee's direction about the hip-ankle axis relative to the facing, with its steps;
- lateral drift of a path meant to be straight.
"""
from dataclasses import dataclass

import numpy as np

from ..errors import LocomotionError

KNEE_BACKWARD_DEG = 1.0     # a straight leg may read this far "backward" from rounding
KNEE_MAX_DEG = 160.0        # deeper than a full squat is not a locomotion pose
KNEE_BENT_DEG = 10.0        # below this a knee's direction is too ill-defined to judge
KNEE_MAX_AZIMUTH_DEG = 90.0 # a bent knee points into the facing's half-space
KNEE_MAX_SWING_DEG = 45.0   # per frame: more is a pole flip, not a motion


def as_joints(joints):
    """(T, J, 3) float world positions, or LocomotionError('joints')."""
    joints = np.asarray(joints, float)
    if joints.ndim != 3 or joints.shape[2] != 3:
        raise LocomotionError("joints", f"must be (T, J, 3), got shape {joints.shape}")
    return joints


def frame_mask(frames, T):
    """(T,) bool mask of the frames that count (all when None), or LocomotionError('frames')."""
    if frames is None:
        return np.ones(T, bool)
    frames = np.asarray(frames, bool)
    if frames.shape != (T,):
        raise LocomotionError("frames", f"must be a (T,) = ({T},) bool mask, got {frames.shape}")
    return frames


def root_steps(root_pos):
    """(T-1,) metres the root moves from each frame to the next (3-D)."""
    root_pos = np.asarray(root_pos, float)
    if root_pos.ndim != 2 or root_pos.shape[1] != 3:
        raise LocomotionError("root_pos", f"must be (T, 3), got shape {root_pos.shape}")
    return np.linalg.norm(np.diff(root_pos, axis=0), axis=1)


def max_root_step(root_pos):
    steps = root_steps(root_pos)
    return float(steps.max()) if len(steps) else 0.0


def joint_accelerations(joints, dt):
    """(T,) per frame the largest joint acceleration |p[k+1] - 2 p[k] + p[k-1]| / dt^2 (m/s^2);
    the first and last frames have no second difference and read 0."""
    joints = as_joints(joints)
    acc = np.zeros(joints.shape[0])
    if len(acc) >= 3:
        second = joints[2:] - 2.0 * joints[1:-1] + joints[:-2]
        acc[1:-1] = np.linalg.norm(second, axis=-1).max(axis=1) / dt ** 2
    return acc


def max_acceleration(joints, dt, frames=None):
    """The largest joint acceleration over the frames of a (T,) mask (all by default)."""
    acc = joint_accelerations(joints, dt)
    m = frame_mask(frames, len(acc))
    return float(acc[m].max()) if m.any() else 0.0


def nonfinite_frames(values):
    """Indices of the frames (first axis) holding a NaN or infinity anywhere."""
    v = np.asarray(values, float)
    bad = ~np.isfinite(v.reshape(len(v), -1)).all(axis=1) if v.ndim else ~np.isfinite(v[None])
    return np.flatnonzero(bad)


def all_finite(*arrays):
    return all(np.isfinite(np.asarray(a, float)).all() for a in arrays)


def leg_chains(skeleton, feet):
    """((hip, knee, ankle) left, (hip, knee, ankle) right): each ankle, its parent (knee) and
    grandparent (hip). feet: two (ankle, toe) pairs or an Annotation's feet dict."""
    if isinstance(feet, dict):
        feet = (feet["left"], feet["right"])
    P = skeleton.parents
    chains = []
    for ankle, _ in feet:
        knee = int(P[int(ankle)])
        if knee < 0 or P[knee] < 0:
            raise LocomotionError("feet", f"ankle {skeleton.names[ankle]} has no knee and hip "
                                  "above it")
        chains.append((int(P[knee]), knee, int(ankle)))
    return tuple(chains)


def facing(yaw):
    """(T, 3) unit facing (sin yaw, 0, cos yaw) of (T,) yaw."""
    yaw = np.asarray(yaw, float)
    return np.stack([np.sin(yaw), np.zeros_like(yaw), np.cos(yaw)], axis=-1)


def _unit(v):
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


@dataclass(frozen=True, eq=False)
class Knees:
    """flexion (T, L) degrees: 0 straight, > 0 bent with the knee ahead of the hip-ankle line
    (along the facing), < 0 bent backward (hyper-extended or flipped); azimuth (T, L) degrees:
    where the knee points about the hip-ankle axis, 0 = the facing, +-180 = behind (positive
    toward the character's left)."""
    flexion: np.ndarray
    azimuth: np.ndarray

    def bent(self, min_deg=KNEE_BENT_DEG):
        return np.abs(self.flexion) > min_deg

    def azimuth_steps(self, min_deg=KNEE_BENT_DEG):
        """(T, L): azimuth change from the previous frame (deg, wrapped), where both are bent."""
        d = np.zeros_like(self.azimuth)
        d[1:] = np.abs((np.diff(self.azimuth, axis=0) + 180.0) % 360.0 - 180.0)
        b = self.bent(min_deg)
        d[1:] *= b[1:] & b[:-1]
        d[0] = 0.0
        return d

    def report(self, backward_deg=KNEE_BACKWARD_DEG, max_deg=KNEE_MAX_DEG,
               max_azimuth=KNEE_MAX_AZIMUTH_DEG, max_swing=KNEE_MAX_SWING_DEG):
        """Figures and the verdict: no hyper-extension, flexion within range, bent knees ahead
        of the hip-ankle line and no pole flips between frames."""
        b = self.bent()
        az = np.abs(self.azimuth[b]).max() if b.any() else 0.0
        swing = self.azimuth_steps().max() if self.flexion.size else 0.0
        backward = int((self.flexion < -backward_deg).sum())
        over = int((self.flexion > max_deg).sum())
        ok = backward == 0 and over == 0 and az <= max_azimuth and swing <= max_swing
        return {"min_flexion": float(self.flexion.min()), "max_flexion": float(self.flexion.max()),
                "backward_frames": backward, "over_frames": over,
                "max_azimuth": float(az), "max_azimuth_step": float(swing), "ok": bool(ok)}


def knees(joints, legs, yaw):
    """Knees of (T, J, 3) world positions: legs are (hip, knee, ankle) triples, yaw (T,) the
    character's heading (facing = (sin yaw, 0, cos yaw))."""
    joints = as_joints(joints)
    fwd = facing(yaw)
    if fwd.shape != (joints.shape[0], 3):
        raise LocomotionError("yaw", f"must be (T,) = ({joints.shape[0]},), got {np.shape(yaw)}")
    flex, azim = [], []
    for hip, knee, ankle in legs:
        thigh = joints[:, knee] - joints[:, hip]
        shin = joints[:, ankle] - joints[:, knee]
        cos = (_unit(thigh) * _unit(shin)).sum(-1)
        angle = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
        axis = _unit(joints[:, ankle] - joints[:, hip])
        off = thigh - (thigh * axis).sum(-1, keepdims=True) * axis   # knee off the hip-ankle line
        ahead = _unit(fwd - (fwd * axis).sum(-1, keepdims=True) * axis)
        left = np.cross(ahead, axis)   # axis points down: forward x down = the character's left
        a, s = (off * ahead).sum(-1), (off * left).sum(-1)
        flex.append(np.where(a < 0, -angle, angle))
        azim.append(np.degrees(np.arctan2(s, a)))
    return Knees(np.stack(flex, axis=1), np.stack(azim, axis=1))


@dataclass(frozen=True)
class Drift:
    """max_lateral: largest sideways distance (m) from the line; distance: travel along it (m);
    ratio = max_lateral / distance."""
    max_lateral: float
    distance: float
    ratio: float


def lateral_drift(root_pos, direction=None):
    """How far a path meant to be straight strays sideways, on the ground plane: from the line
    through its first point along `direction` (x, z) (the intended one; default: toward its
    last point, which measures bending and wandering but not a constant heading error)."""
    p = np.asarray(root_pos, float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
        raise LocomotionError("root_pos", f"must be (T >= 2, 3), got shape {p.shape}")
    g = p[:, [0, 2]] - p[0, [0, 2]]
    d = g[-1] if direction is None else np.asarray(direction, float)
    n = np.linalg.norm(d)
    if not n > 0:
        raise LocomotionError("direction", "the path has no direction (zero length)")
    d = d / n
    along = g @ d
    lateral = np.abs(g[:, 0] * d[1] - g[:, 1] * d[0])
    dist = float(along[-1])
    return Drift(float(lateral.max()), dist, float(lateral.max() / dist) if dist > 0 else np.inf)

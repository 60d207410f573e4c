"""Keyframe playback: a sequence of (time, Pose) keys played back by interpolation.

    keys = Keyframes.from_poses([(0.0, pose_a), (0.4, pose_b), (1.0, pose_c)], smooth=True)
    pose = keys.sample(0.7)                       # a Pose
    keys.sample_into(out_rot, out_pos, times)     # (N, J, 4/3) for N characters, no allocation

`smooth=False` slerps rotations on the shorter arc and lerps translations (root too) between
neighbouring keys: continuous, with kinks at the keys. `smooth=True` is a C1 cubic Hermite
spline with Catmull-Rom tangents (see `locomotion.kernels.keyframes`). Both hit every key
exactly. Without `loop` the playback holds the first / last key outside the keyed range;
with `loop` it repeats every `period` seconds (default: last time - first time, so the last
key should repeat the first, as for clip cycles; a longer period adds a segment from the
last key back to the first).
"""
from dataclasses import dataclass

import numpy as np

from ..errors import LocomotionError
from ..kernels.keyframes import keyframes_into
from .pose import Pose
from .arrays import frozen


@dataclass(frozen=True, eq=False)
class Keyframes:
    """Frozen keys, float64, contiguous: times (K,) strictly increasing, rotations (K, J, 4)
    unit quaternions (normalised here), translations (K, J, 3)."""
    times: np.ndarray
    rotations: np.ndarray
    translations: np.ndarray
    smooth: bool = False
    loop: bool = False
    period: float = None

    def __post_init__(self):
        times = np.asarray(self.times, dtype=np.float64)
        rot = np.asarray(self.rotations, dtype=np.float64)
        pos = np.asarray(self.translations, dtype=np.float64)
        _check_keys(times, rot, pos)
        norms = np.linalg.norm(rot, axis=-1)
        bad = np.argwhere(~(norms > 1e-9))
        if len(bad):
            k, j = bad[0]
            raise LocomotionError(f"keys[{k}].rotations[{j}]", "is not a rotation (zero or non-finite quaternion)")
        rot = rot / norms[..., None]
        period = _check_period(times, self.loop, self.period)
        object.__setattr__(self, "times", frozen(times, np.float64))
        object.__setattr__(self, "rotations", frozen(rot, np.float64))
        object.__setattr__(self, "translations", frozen(pos, np.float64))
        object.__setattr__(self, "smooth", bool(self.smooth))
        object.__setattr__(self, "loop", bool(self.loop))
        object.__setattr__(self, "period", period)
        # the kernel's view: when looping over a longer period, the first key is appended at
        # t0 + period, so the last key always is the first one again
        if self.loop and len(times) > 1 and period > times[-1] - times[0]:
            times = np.append(times, times[0] + period)
            rot = np.concatenate([rot, rot[:1]])
            pos = np.concatenate([pos, pos[:1]])
        object.__setattr__(self, "_key_times", frozen(times, np.float64))
        object.__setattr__(self, "_key_rot", frozen(rot, np.float64))
        object.__setattr__(self, "_key_pos", frozen(pos, np.float64))

    @classmethod
    def from_poses(cls, keys, smooth=False, loop=False, period=None):
        """keys: a sequence of (time, Pose), in increasing time."""
        keys = list(keys)
        if not keys:
            raise LocomotionError("keys", "need at least one (time, Pose) key")
        J = keys[0][1].rotations.shape[0]
        for k, (_, pose) in enumerate(keys):
            if pose.rotations.shape[0] != J:
                raise LocomotionError(f"keys[{k}]", f"pose has {pose.rotations.shape[0]} joints, "
                                                    f"keys[0] has {J}")
        return cls(np.array([float(t) for t, _ in keys]), np.stack([p.rotations for _, p in keys]),
                   np.stack([p.translations for _, p in keys]), smooth, loop, period)

    @property
    def num_keys(self):
        return len(self.times)

    @property
    def num_joints(self):
        return self.rotations.shape[1]

    @property
    def duration(self):
        """Length of the keyed range, or of one loop."""
        return self.period if self.loop else float(self.times[-1] - self.times[0])

    def sample(self, t):
        """The interpolated Pose at time t (seconds)."""
        J = self.num_joints
        rot, pos = np.empty((1, J, 4)), np.empty((1, J, 3))
        keyframes_into(rot, pos, self._key_rot, self._key_pos, self._key_times,
                       np.array([float(t)]), self.smooth, self.loop)
        return Pose(rot[0], pos[0])

    def sample_into(self, out_rot, out_pos, times):
        """Batch playback: out_rot (N, J, 4), out_pos (N, J, 3) float64 at times (N,)."""
        times = np.ascontiguousarray(times, dtype=np.float64)
        N, J = times.shape[0], self.num_joints
        for name, a, shape in (("out_rot", out_rot, (N, J, 4)), ("out_pos", out_pos, (N, J, 3))):
            if a.shape != shape or a.dtype != np.float64 or not a.flags.c_contiguous:
                raise LocomotionError(name, f"need a contiguous float64 array {shape}, got {a.dtype} {a.shape}")
        keyframes_into(out_rot, out_pos, self._key_rot, self._key_pos, self._key_times, times,
                       self.smooth, self.loop)


def _check_keys(times, rot, pos):
    if times.ndim != 1 or times.shape[0] == 0:
        raise LocomotionError("keys", f"need at least one key time, got shape {times.shape}")
    K = times.shape[0]
    if rot.ndim != 3 or rot.shape[0] != K or rot.shape[2] != 4:
        raise LocomotionError("rotations", f"need ({K}, J, 4), got {rot.shape}")
    if pos.shape != rot.shape[:2] + (3,):
        raise LocomotionError("translations", f"need {rot.shape[:2] + (3,)}, got {pos.shape}")
    bad = np.nonzero(~np.isfinite(times))[0]
    if len(bad):
        raise LocomotionError(f"keys[{bad[0]}].time", f"{times[bad[0]]} is not finite")
    bad = np.nonzero(~(np.diff(times) > 0))[0]
    if len(bad):
        k = bad[0] + 1
        raise LocomotionError(f"keys[{k}].time", f"{times[k]} is not after keys[{k - 1}].time "
                                                 f"{times[k - 1]}: key times must increase")
    bad = np.nonzero(~np.isfinite(pos).all(axis=(1, 2)))[0]
    if len(bad):
        raise LocomotionError(f"keys[{bad[0]}].translations", "has a non-finite value")


def _check_period(times, loop, period):
    span = float(times[-1] - times[0])
    if not loop:
        if period is not None:
            raise LocomotionError("period", "is only used with loop=True")
        return None
    if period is None:
        return span
    period = float(period)
    if not (np.isfinite(period) and period > 0 and period >= span):
        raise LocomotionError("period", f"{period} must be positive and at least the keyed span {span}")
    return period

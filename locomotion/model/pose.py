"""Pose: one posture of a skeleton (the course's Posture), local space.

rotations    (J, 4) local rotations, w x y z; rotations[0] is the root orientation
translations (J, 3) local translations; translations[0] is the root position
Per-character and mutable, float64; the skeleton stays separate and shared.
"""
from dataclasses import dataclass

import numpy as np

from ..kernels.fk import fk_into
from ..kernels.sample import blend_into, sample_into


@dataclass(eq=False)
class Pose:
    rotations: np.ndarray
    translations: np.ndarray

    def __post_init__(self):
        self.rotations = np.ascontiguousarray(self.rotations, dtype=np.float64)
        self.translations = np.ascontiguousarray(self.translations, dtype=np.float64)
        J = self.rotations.shape[0]
        if self.rotations.shape != (J, 4) or self.translations.shape != (J, 3):
            raise ValueError(f"pose: rotations {self.rotations.shape}, translations {self.translations.shape}")

    @property
    def root_position(self):
        return self.translations[0]

    @property
    def root_rotation(self):
        return self.rotations[0]

    @classmethod
    def rest(cls, skeleton):
        J = skeleton.num_joints
        rot = np.zeros((J, 4))
        rot[:, 0] = 1.0
        return cls(rot, skeleton.offsets.copy())

    @classmethod
    def from_clip(cls, clip, t, loop=False):
        """The clip's posture at time t (seconds): slerp between neighbouring frames."""
        J = clip.skeleton.num_joints
        rot, pos = np.empty((1, J, 4)), np.empty((1, J, 3))
        sample_into(rot, pos, clip.rotations, clip.translations, np.array([float(t)]),
                    clip.frame_time, loop)
        return cls(rot[0], pos[0])

    def copy(self):
        return Pose(self.rotations.copy(), self.translations.copy())

    def world(self, skeleton):
        """World rotations (J, 4) and positions (J, 3)."""
        J = skeleton.num_joints
        rot, pos = np.empty((1, J, 4)), np.empty((1, J, 3))
        fk_into(rot, pos, self.rotations[None], self.translations[None], skeleton.parents)
        return rot[0], pos[0]


def blend(pose_a, pose_b, w):
    """Posture interpolation: shortest-arc slerp per joint, translations (root too) lerp.
    w = 0 gives pose_a, w = 1 gives pose_b."""
    J = pose_a.rotations.shape[0]
    rot, pos = np.empty((1, J, 4)), np.empty((1, J, 3))
    blend_into(rot, pos, pose_a.rotations[None], pose_a.translations[None],
               pose_b.rotations[None], pose_b.translations[None], np.array([float(w)]))
    return Pose(rot[0], pos[0])

"""Clip: a skeleton's motion, one local posture per frame."""
from dataclasses import dataclass

import numpy as np

from .. import quat
from ..kernels.fk import end_sites_into, fk_into
from .arrays import frozen
from .skeleton import Skeleton, body_root

# Length units a BVH file may use, metres per file unit. "asf" is the ASF/AMC convention
# (1/0.45 inch, ~5.64 cm) of CMU and the many datasets retargeted to its skeleton.
UNIT_SCALE = {"m": 1.0, "dm": 0.1, "cm": 0.01, "mm": 0.001, "in": 0.0254, "asf": 0.0254 / 0.45}
SCALED = "scaled"   # units of a clip given a plain scale (no named unit fits, or set by hand)


@dataclass(frozen=True, eq=False)
class Clip:
    """Frozen motion data in the source file's units and axes (float64, contiguous).

    rotations    (F, J, 4) local joint rotations, unit quaternions w x y z
    translations (F, J, 3) local joint translations: the offset, or the animated value where
                 the file animates that joint; translations[:, 0] is the root translation
    frame_time   seconds per frame; duration = (F - 1) * frame_time
    units        a UNIT_SCALE key as detected from the body's size, or "scaled"; up_axis 'Y' | 'Z'
    unit_scale   metres per file unit when set (> 0); else UNIT_SCALE[units]
    """
    skeleton: Skeleton
    rotations: np.ndarray
    translations: np.ndarray
    frame_time: float
    name: str = ""
    units: str = "m"
    up_axis: str = "Y"
    unit_scale: float = 0.0

    def __post_init__(self):
        J = self.skeleton.num_joints
        rot = frozen(self.rotations, np.float64)
        pos = frozen(self.translations, np.float64)
        if rot.ndim != 3 or rot.shape[1:] != (J, 4) or pos.shape != rot.shape[:2] + (3,):
            raise ValueError(f"clip {self.name}: rotations {rot.shape} / translations {pos.shape} "
                             f"do not fit a {J}-joint skeleton")
        if rot.shape[0] < 1 or not (self.frame_time > 0):
            raise ValueError(f"clip {self.name}: needs >= 1 frame and a positive frame time")
        object.__setattr__(self, "rotations", rot)
        object.__setattr__(self, "translations", pos)
        object.__setattr__(self, "frame_time", float(self.frame_time))
        if not (self.unit_scale > 0) and self.units not in UNIT_SCALE:
            raise ValueError(f"clip {self.name}: units {self.units!r} need a unit_scale")

    @property
    def num_frames(self):
        return self.rotations.shape[0]

    @property
    def duration(self):
        return (self.num_frames - 1) * self.frame_time

    @property
    def fps(self):
        return 1.0 / self.frame_time

    @property
    def root_translation(self):
        return self.translations[:, 0]

    @property
    def scale_to_metres(self):
        return float(self.unit_scale) if self.unit_scale > 0 else UNIT_SCALE[self.units]

    def with_units(self, units=None, scale_to_m=None, up_axis=None):
        """The same data read in other units (a UNIT_SCALE key, or a plain scale) or up axis."""
        if scale_to_m is not None:
            units, scale = SCALED, float(scale_to_m)
        else:
            units, scale = (units or self.units), (0.0 if units else self.unit_scale)
        return Clip(self.skeleton, self.rotations, self.translations, self.frame_time, self.name,
                    units, up_axis or self.up_axis, scale)

    def global_transforms(self):
        """World rotations (F, J, 4) and positions (F, J, 3) of every frame, in file units."""
        F, J = self.rotations.shape[:2]
        rot, pos = np.empty((F, J, 4)), np.empty((F, J, 3))
        fk_into(rot, pos, self.rotations, self.translations, self.skeleton.parents)
        return rot, pos

    def global_positions(self, end_sites=False):
        """(F, J[+E], 3) world positions in file units; end sites after the joints, file order."""
        rot, pos = self.global_transforms()
        if not end_sites or self.skeleton.num_end_sites == 0:
            return pos
        sites = np.empty((pos.shape[0], self.skeleton.num_end_sites, 3))
        end_sites_into(sites, rot, pos, self.skeleton.site_parents, self.skeleton.site_offsets)
        return np.concatenate([pos, sites], axis=1)

    def height(self):
        """Up-axis extent of the body's joints and end sites in the first frame, file units
        (dummy roots above the hips are left out: they sit at the origin, not on the body)."""
        return float(body_extent(self)[1 if self.up_axis == "Y" else 2])

    def to_metres_y_up(self):
        """The same motion in metres with +Y up: scale every translation, and for a Z-up file
        rotate the root's frame by -90 deg about X (Z up -> Y up, Y forward -> -Z... kept
        right-handed). Done once, when a clip enters the library."""
        s = self.scale_to_metres
        rot = self.rotations.copy()
        pos = self.translations * s
        if self.up_axis == "Z":
            c = quat.from_axis_angle((1.0, 0.0, 0.0), -np.pi / 2)
            rot[:, 0] = quat.mul(c, rot[:, 0])
            pos[:, 0] = quat.rotate(c, pos[:, 0])
        return Clip(self.skeleton.scaled(s), rot, pos, self.frame_time, self.name, "m", "Y")

    def frames(self, start, stop):
        """Sub-clip of frames [start, stop)."""
        return Clip(self.skeleton, self.rotations[start:stop], self.translations[start:stop],
                    self.frame_time, self.name, self.units, self.up_axis, self.unit_scale)


def body_extent(clip, frame=0):
    """Axis-aligned extent (3,) of the body's joints and end sites in one frame (file units)."""
    sk = clip.skeleton
    b = body_root(sk)
    p = clip.frames(frame, frame + 1).global_positions(end_sites=True)[0]
    keep = np.ones(len(p), bool)
    keep[:b] = False  # ancestors of the body root come first in topological order
    keep[sk.num_joints:] = sk.site_parents >= b
    p = p[keep]
    return p.max(axis=0) - p.min(axis=0)

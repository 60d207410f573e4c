"""Locomotion recorded in place (a treadmill walk of a game asset pack): the feet cycle under a
root that stays put. `with_root_motion` gives such a clip the travel its feet imply.

Detection: the body root's ground speed is under STATIONARY_SPEED body heights a second,
while the lowest foot point (the stance foot: heel or toe of either foot, whichever is
lowest) sweeps backwards at IN_PLACE_SPEED body heights a second or more, and each foot is
the lowest one for at least a quarter of the clip (the feet take turns).

Root motion: each frame the root moves by minus the stance point's horizontal step, so the
stance foot stands still in the world, as a planted foot does.
"""
import numpy as np

from ..model import Clip
from .features import STATIONARY_SPEED

IN_PLACE_SPEED = 0.25   # body heights per second the stance foot sweeps back (~0.4 m/s)
TAKE_TURNS = 0.25       # each foot is the stance foot in at least this share of the frames


def _stance_steps(positions, feet):
    """(F-1, 2) horizontal step of the stance point between frames, and (F,) which foot
    (0 left, 1 right) is lowest."""
    pts = positions[:, [feet["left"][0], feet["left"][1], feet["right"][0], feet["right"][1]]]
    low = np.argmin(pts[..., 1], axis=1)                     # (F,) of the four points
    idx = np.arange(len(low) - 1)
    step = pts[idx + 1, low[:-1]][:, [0, 2]] - pts[idx, low[:-1]][:, [0, 2]]
    return step, low // 2


def is_in_place(positions, hips, feet, frame_time, body_height):
    """Whether (F, J, 3) metres, Y-up positions are a gait recorded in place (`hips` the body
    root's index)."""
    F = positions.shape[0]
    if F < 3 or body_height <= 0:
        return False
    hips = positions[:, hips]
    duration = (F - 1) * frame_time
    root_speed = np.linalg.norm(np.diff(hips[:, [0, 2]], axis=0), axis=1).sum() / duration
    if root_speed >= STATIONARY_SPEED * body_height:
        return False
    step, foot = _stance_steps(positions, feet)
    sweep = np.linalg.norm(step.sum(axis=0)) / duration
    turns = min(float((foot == 0).mean()), float((foot == 1).mean()))
    return bool(sweep >= IN_PLACE_SPEED * body_height and turns >= TAKE_TURNS)


def with_root_motion(clip, positions, feet):
    """The metres, Y-up clip with root motion from its planted feet (see the module doc)."""
    step, _ = _stance_steps(positions, feet)
    travel = np.zeros((clip.num_frames, 3))
    travel[1:, [0, 2]] = -np.cumsum(step, axis=0)
    pos = clip.translations.copy()
    pos[:, 0] += travel
    return Clip(clip.skeleton, clip.rotations, pos, clip.frame_time, clip.name, clip.units,
                clip.up_axis, clip.unit_scale)


"""Wave: the idle's first posture held (legs at rest, no weight shift), the right arm raised
with the forearm swinging side to side in the frontal plane. An upper-body clip for a layer
(`play_layer("upper", "wave")`): 2 s, four waves, one seamless loop. Its role comes from its
sidecar (analysis/roles.py UPPER_BODY_ROLES: standing still, features would call it idle)."""
import numpy as np

from ..model import Clip

FRAMES = 121          # 2 s at 60 fps, frame 120 = frame 0
WAVES = 4             # forearm swings per loop
ARM_RAISE = np.radians(-45.0)     # the upper arm out and up, about +Z (T-pose arm along -X)
ELBOW = np.radians(-50.0)         # the forearm on up from the upper arm: about vertical
SWING = np.radians(25.0)          # the wave's amplitude either side
SIDECAR = {"role": "wave"}


def _about_z(angle):
    a = np.asarray(angle, float) * 0.5
    q = np.zeros(a.shape + (4,))
    q[..., 0], q[..., 3] = np.cos(a), np.sin(a)
    return q


def generate(idle):
    """The wave clip from the idle clip (its skeleton, first frame and frame time)."""
    names = idle.skeleton.names
    rot = np.repeat(idle.rotations[:1], FRAMES, axis=0)
    pos = np.repeat(idle.translations[:1], FRAMES, axis=0)
    phase = 2.0 * np.pi * WAVES * np.arange(FRAMES) / (FRAMES - 1)
    # eased into the raised arm over the first swing's quarter would fight the loop: the
    # layer's fade brings it in
    rot[:, names.index("RightArm")] = _about_z(np.full(FRAMES, ARM_RAISE))
    rot[:, names.index("RightForeArm")] = _about_z(ELBOW + SWING * np.sin(phase))
    rot[:, names.index("RightHand")] = _about_z(0.3 * SWING * np.sin(phase - 0.6))
    return Clip(idle.skeleton, rot, pos, idle.frame_time, "wave", idle.units, idle.up_axis,
                idle.unit_scale)

"""Measurements the controller tests share: joint accelerations of source clips and traces,
response times, transition windows (numpy only, independent of the controller's code)."""
import numpy as np

from locomotion.kernels.fk import fk_into
from locomotion.kernels.sample import sample_into


def clip_world_transforms(clip, hz):
    """World joint rotations (T, J, 4) and positions (T, J, 3) of a clip sampled at hz."""
    times = np.arange(int(clip.duration * hz) + 1) / hz
    J = clip.skeleton.num_joints
    rot, pos = np.zeros((len(times), J, 4)), np.zeros((len(times), J, 3))
    sample_into(rot, pos, clip.rotations, clip.translations, times, clip.frame_time, False)
    wr, wp = np.zeros_like(rot), np.zeros_like(pos)
    fk_into(wr, wp, rot, pos, clip.skeleton.parents)
    return wr, wp


def clip_world(clip, hz):
    """World joint positions (T, J, 3) of a clip sampled at hz (its own interpolation)."""
    return clip_world_transforms(clip, hz)[1]


def accelerations(pos, dt):
    """(T-2,) largest joint acceleration per frame (second difference), m/s^2."""
    return np.linalg.norm(pos[2:] - 2 * pos[1:-1] + pos[:-2], axis=-1).max(axis=1) / dt ** 2


def source_acceleration(library, names, hz):
    """The largest frame-to-frame joint acceleration inside the named clips."""
    return max(accelerations(clip_world(library.clips[n].clip, hz), 1.0 / hz).max()
               for n in names if n in library.clips)


def transition_frames(trace, hz, after_s=0.5):
    """(T,) bool: frames blending two clips, or within after_s of a state change (which
    covers inertialized switches), from two frames before the change on."""
    on = trace["weights"][:, 1] > 0.0
    st = trace["state"]
    for c in np.nonzero(st[1:] != st[:-1])[0] + 1:
        on[max(c - 2, 0): c + int(after_s * hz)] = True
    return on


def yaw_error(yaw, target):
    return np.abs((yaw - target + np.pi) % (2 * np.pi) - np.pi)


def first_time(t, mask, after):
    """Seconds from `after` until mask first holds (None if it never does)."""
    k = np.nonzero(mask & (t >= after))[0]
    return None if len(k) == 0 else float(t[k[0]] - after)


def speeds(trace):
    dt = trace["t"][1] - trace["t"][0]
    step = np.linalg.norm(np.diff(trace["root_pos"], axis=0), axis=1) / dt
    return np.concatenate([[0.0], step])

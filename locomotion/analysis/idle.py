"""A synthesized idle for a library that has none: the library's own double-support posture,
held, with breathing and a slow weight shift, as a seamless loop.

The posture is the walk's double-support frame with the feet closest together (the most
upright). Breathing pitches the spine joints (hips to head, exclusive) about the body's
left-right axis, BREATH_DEG at the chest over BREATH_S; the weight shift rolls the lowest
spine joint SHIFT_DEG to either side over the whole loop, the head turning back by the same so
the gaze stays level. The legs and the root are left alone, so the feet stay exactly planted.
Every motion has a whole number of periods in the loop: its last frame is its first.
"""
import numpy as np

from .. import quat
from ..model import Clip
from ..model.skeleton import body_root
from .feet import side_of

DURATION_S = 6.0
BREATH_S = 3.0
BREATH_DEG = 0.8
SHIFT_DEG = 1.2


def idle_frame(contacts, positions, feet):
    """The double-support frame whose ankles are closest horizontally, or None."""
    both = np.flatnonzero(contacts.all(axis=1))
    if len(both) == 0:
        return None
    d = positions[both, feet["left"][0]] - positions[both, feet["right"][0]]
    return int(both[np.argmin(np.hypot(d[:, 0], d[:, 2]))])


def _spine(skeleton, head_like):
    hips = body_root(skeleton)
    return skeleton.chain(head_like, hips)[1:]


def synthesize_idle(clip, ann, lateral_pairs, name="idle.synth"):
    """A looping idle Clip from a metres, Y-up gait clip and its annotation, or None when the
    clip has no double-support frame."""
    sk = clip.skeleton
    rot_ws, pos_ws = clip.global_transforms()
    f = idle_frame(ann.contacts, pos_ws, ann.feet)
    if f is None or not lateral_pairs:
        return None
    hips = body_root(sk)
    centre = [j for j in range(hips + 1, sk.num_joints)
              if not any(side_of(sk.names[k]) for k in sk.chain(j, hips))]
    if not centre:
        return None
    top = max(centre, key=lambda j: pos_ws[f, j, 1])   # the head: arms may be raised
    chain = [j for j in _spine(sk, top) if j != top]
    if not chain:
        return None
    left = sum(pos_ws[f, a] - pos_ws[f, b] for a, b in lateral_pairs)
    left[1] = 0.0
    left /= max(np.linalg.norm(left), 1e-9)
    forward = np.cross(left, [0.0, 1.0, 0.0])
    n = int(round(DURATION_S / clip.frame_time))
    t = np.arange(n + 1) * clip.frame_time
    breath = np.radians(BREATH_DEG) * np.sin(2 * np.pi * t / BREATH_S) / len(chain)
    shift = np.radians(SHIFT_DEG) * np.sin(2 * np.pi * t / DURATION_S)
    rot = np.repeat(clip.rotations[f:f + 1], n + 1, axis=0)
    pos = np.repeat(clip.translations[f:f + 1], n + 1, axis=0)

    def turn(j, axis_ws, angle):
        """local_j <- (G_parent^-1 R(axis, angle) G_parent) local_j, at the held frame."""
        g_par = rot_ws[f, sk.parents[j]]
        axis = quat.rotate(quat.inv(g_par), axis_ws)
        rot[:, j] = quat.mul(quat.from_axis_angle(axis, angle), rot[:, j])

    for j in chain:
        turn(j, left, breath)
    turn(chain[0], forward, shift)
    neck = sk.parents[top] if sk.parents[top] > hips else top
    turn(neck, forward, -shift)
    rot[-1] = rot[0]
    return Clip(sk, quat.normalize(rot), pos, clip.frame_time, name, clip.units, clip.up_axis,
                clip.unit_scale)

"""Motion connection: horizontal alignment of one motion's start onto another's end.

The course's connection is M = M_prev_end . M_next_begin^-1: the transform that maps where the
next clip begins onto where the previous one ends. Only its horizontal part is kept, a rotation
about +Y and a ground translation, so the path continues, the heading is kept and the
character never tilts or sinks: the height and tilt of the body come from the clip alone.
Looping a clip is connecting it to itself (M = M_end . M_begin^-1 at every seam).

A horizontal transform is a tuple (x, z, yaw). Every clip is stored against its *motion root*,
a smooth ground trajectory under the hips (`motion_root`): joint 0 becomes relative to it
(`relative_postures`), so placing a posture in the world is one horizontal transform.
"""
import math

import numpy as np

from .. import quat
from ..kernels.pipeline import connect_into


def rotate(yaw, x, z):
    """A ground vector rotated by yaw about +Y (yaw 0 keeps +Z, yaw pi/2 turns +Z into +X)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return c * x + s * z, -s * x + c * z


def compose(a, b):
    """a . b: b applied in a's frame."""
    rx, rz = rotate(a[2], b[0], b[1])
    return (a[0] + rx, a[1] + rz, a[2] + b[2])


def inverse(a):
    rx, rz = rotate(-a[2], a[0], a[1])
    return (-rx, -rz, -a[2])


def connect(prev_end, next_begin):
    """M = M_prev_end . M_next_begin^-1: maps the next motion's start onto the previous end."""
    return compose(prev_end, inverse(next_begin))


def apply(m, points):
    """Points (..., 3) mapped through a horizontal transform (y is kept)."""
    p = np.asarray(points, float)
    c, s = math.cos(m[2]), math.sin(m[2])
    out = p.copy()
    out[..., 0] = m[0] + c * p[..., 0] + s * p[..., 2]
    out[..., 2] = m[1] - s * p[..., 0] + c * p[..., 2]
    return out


def _apply_all(m, roots):
    """Horizontal transform m applied to (K, 3) roots (x, z, yaw)."""
    out = np.empty_like(roots)
    c, s = math.cos(m[2]), math.sin(m[2])
    out[:, 0] = m[0] + c * roots[:, 0] + s * roots[:, 1]
    out[:, 1] = m[1] - s * roots[:, 0] + c * roots[:, 1]
    out[:, 2] = roots[:, 2] + m[2]
    return out


def _box(x, width):
    csum = np.cumsum(np.concatenate([np.zeros((1,) + x.shape[1:]), x]), axis=0)
    return (csum[width:] - csum[:-width]) / width


def smooth_root(raw, width, periodic):
    """Moving average of a (F, 3) ground trajectory (x, z, yaw) over `width` frames.

    A periodic clip (one seamless loop: its last frame is the first moved by the loop's root
    motion G = M_last . M_first^-1) is padded with its own frames carried through G, so the
    smoothed root satisfies root[F-1] = G . root[0] exactly, turning loops included. Other
    clips shrink the window at their ends."""
    F = raw.shape[0]
    if F < 3 or width < 3:
        return raw.copy()
    if periodic:
        n = F - 1
        width = min(int(width), n - (1 - n % 2))
        width -= 1 - width % 2
        if width < 3:
            return raw.copy()
        r = width // 2
        g = connect(tuple(raw[n]), tuple(raw[0]))
        pad = np.concatenate([_apply_all(inverse(g), raw[n - r:n]), raw[:n], _apply_all(g, raw[:r])])
        out = _box(pad, width)
        return np.concatenate([out, _apply_all(g, out[:1])])
    r = int(width) // 2
    csum = np.cumsum(np.concatenate([np.zeros((1, 3)), raw]), axis=0)
    f = np.arange(F)
    h = np.minimum(np.minimum(f, F - 1 - f), r)
    return (csum[f + h + 1] - csum[f - h]) / (2 * h + 1)[:, None]


def motion_root(traj_pos, traj_yaw, frame_time, period, periodic):
    """(F, 3) motion root (x, z, yaw) of a clip: the hips' ground path and facing averaged over
    one gait period, so the per-step sway stays in the posture and the root moves smoothly
    (smooth roots make steering exact and the path independent of the step rate)."""
    raw = np.column_stack([np.asarray(traj_pos, float)[:, [0, 2]], np.asarray(traj_yaw, float)])
    width = max(1, int(round(period / frame_time)))
    return np.ascontiguousarray(smooth_root(raw, width | 1, periodic))


def relative_postures(clip, root, body):
    """Local postures (F, J, 4/3) stored against the motion root, the inverse of placing them
    in the world with `connect_into`. Joint 0 becomes the motion root itself (identity), and
    any dummy joints between it and the body root `body` (a mocap `joint_Root` left at the
    file's origin) are folded into the body root, so every stored joint moves with the body
    and blending two clips never lerps a far-away origin."""
    rot = np.array(clip.rotations, float, copy=True)
    pos = np.array(clip.translations, float, copy=True)
    world_rot, world_pos = clip.global_transforms()
    inv = quat.from_yaw(-root[:, 2])
    ground = np.column_stack([root[:, 0], np.zeros(len(root)), root[:, 1]])
    above = clip.skeleton.chain(body)[:-1] if body > 0 else []
    for j in above:
        rot[:, j] = (1.0, 0.0, 0.0, 0.0)
        pos[:, j] = 0.0
    rot[:, body] = quat.normalize(quat.mul(inv, world_rot[:, body]))
    pos[:, body] = quat.rotate(inv, world_pos[:, body] - ground)
    return np.ascontiguousarray(rot), np.ascontiguousarray(pos)


def place(rel_rot, rel_pos, m):
    """World-placed local posture(s) (N, J, 4/3) from motion-root relative ones and (N, 3)
    horizontal transforms (x, z, yaw)."""
    m = np.atleast_2d(np.asarray(m, float))
    rel_rot = np.ascontiguousarray(rel_rot, float)
    rel_pos = np.ascontiguousarray(rel_pos, float)
    out_rot, out_pos = np.empty_like(rel_rot), np.empty_like(rel_pos)
    root_pos = np.ascontiguousarray(np.column_stack([m[:, 0], np.zeros(len(m)), m[:, 1]]))
    connect_into(out_rot, out_pos, rel_rot, rel_pos, root_pos, np.ascontiguousarray(m[:, 2]))
    return out_rot, out_pos

"""Cycles prepared for synchronised blending: which events to synchronise, each clip's knot
times, and its frames re-expressed against its own ground trajectory.

A clip enters a blend as one cycle (one stride, R lift to the next R lift: the annotation's
best-looping stride). The blend shares a phase u in [0, M): at phase i every synchronised clip
is at its i-th knot, a local time taken from its key times (or from a DTW warp, see dtw.py).

Which events are knots: a walk's stride has its events in the order R lift, R down, L lift,
L down; a run's (with flight) in the order R lift, L down, L lift, R down. When every clip has
the same order, all four events are knots (M = 4, phase 0 = R lift), exactly the course's
five key times. When the orders differ (walk with run) no monotone map can match all four, so
only the foot-downs are knots (M = 2, phase 0 = R down): the footfalls, the part of a stride
one sees and hears, stay synchronised and the lifts fall between them.
"""
from dataclasses import dataclass, replace

import numpy as np

from .. import quat
from ..errors import LocomotionError
from ..io.bvh import body_root

ALL_EVENTS = (0, 1, 2, 3)   # key-time columns: R lift, R down, L lift, L down
DOWN_EVENTS = (1, 3)        # R down, L down
SYNC_MODES = ("auto", "all", "downs")


@dataclass(frozen=True, eq=False)
class Cycle:
    """One clip's part in a blend.

    span      (begin, end) seconds of the looped part of the clip (a stride, or all of it)
    knots     (M + 1,) local times at the shared phase knots, increasing, knots[-1] ==
              knots[0] + end - begin (times past `end` wrap to the span's start); None for a
              free-running clip (idle) that plays in real time without synchronising
    key_times (5,) the stride's key times (R lift, R down, L lift, L down, next R lift) or None
    """
    name: str
    source: object        # the LibraryClip
    span: tuple
    knots: object
    key_times: object

    @property
    def period(self):
        return self.span[1] - self.span[0]


def stride_row(lclip):
    """The key-time row (5,) of the clip's best-looping cycle, or None without full strides."""
    keys = np.asarray(lclip.ann.key_times, dtype=np.float64).reshape(-1, 5)
    if len(keys) == 0:
        return None
    i = int(np.argmin(np.abs(keys[:, 0] - lclip.ann.cycle[0])))
    return keys[i]


def sync_events(rows, mode="auto"):
    """Key-time columns synchronised across clips (see module doc), for (5,) rows."""
    if mode not in SYNC_MODES:
        raise LocomotionError("sync", f"unknown sync mode {mode!r} (have {', '.join(SYNC_MODES)})")
    if mode == "downs":
        return DOWN_EVENTS
    orders = {tuple(np.argsort(r[:4], kind="stable")) for r in rows}
    if len(orders) <= 1:
        return ALL_EVENTS
    if mode == "all":
        raise LocomotionError("sync", "the clips' strides order their events differently "
                              "(walk and run): only sync='downs' or 'auto' can match them")
    return DOWN_EVENTS


def key_cycle(name, lclip, events):
    """A Cycle whose knots are the stride's `events` in time order, starting at the first."""
    row = stride_row(lclip)
    if row is None:
        raise LocomotionError(name, "no detectable key times (no full stride: R lift, R down, "
                              "L lift, L down, R lift)")
    begin, end = float(row[0]), float(row[4])
    period = end - begin
    t = np.array([row[e] for e in events], dtype=np.float64)
    t = t[0] + np.mod(t - t[0], period)  # unwrap: each knot at or after the first
    if len(t) > 1 and not (np.diff(t) > 0).all():
        raise LocomotionError(name, f"key times {np.round(row, 3).tolist()} are not in stride order")
    return Cycle(name, lclip, (begin, end), np.append(t, t[0] + period), row)


def free_cycle(name, lclip, duration=None):
    """A free-running Cycle over the whole clip (idle: loops in real time, no knots)."""
    duration = lclip.clip.duration if duration is None else duration
    return Cycle(name, lclip, (0.0, float(duration)), None, stride_row(lclip))


def unrolled(lclip):
    """A looping clip (its last frame repeats the first) played twice in a row, the second time
    carried on from where the first ends (rotated and moved like its ground trajectory), so
    strides that cross the loop's seam lie inside the clip."""
    clip, F = lclip.clip, lclip.clip.num_frames
    traj, yaw = np.asarray(lclip.traj_pos, np.float64), np.asarray(lclip.traj_yaw, np.float64)
    turn = yaw[-1] - yaw[0]
    q = quat.from_yaw(turn)

    def carried(p):  # points of the first pass -> the second pass, on the ground plane
        return quat.rotate(q, p - traj[0] * (1, 0, 1)) + traj[-1] * (1, 0, 1)
    rot, pos = clip.rotations[1:].copy(), clip.translations[1:].copy()
    rot[:, 0] = quat.mul(q, rot[:, 0])
    pos[:, 0] = carried(pos[:, 0])
    clip2 = type(clip)(clip.skeleton, np.concatenate([clip.rotations, rot]),
                       np.concatenate([clip.translations, pos]), clip.frame_time, clip.name,
                       clip.units, clip.up_axis, clip.unit_scale)
    contacts = np.asarray(lclip.ann.contacts)
    return replace(lclip, clip=clip2, traj_pos=np.concatenate([traj, carried(traj[1:])]),
                   traj_yaw=np.concatenate([yaw, yaw[1:] + turn]),
                   ann=replace(lclip.ann, contacts=np.concatenate([contacts, contacts[1:]])))


def relative_frames(lclip, first, count):
    """Frames first .. first+count-1 of the clip with the body root (hips) re-expressed in the
    facing frame of the ground trajectory (standing on y = 0), joints above it set to identity.
    Returns rotations (count, J, 4), translations (count, J, 3)."""
    clip = lclip.clip
    b = body_root(clip.skeleton)
    rows = np.clip(np.arange(first, first + count), 0, clip.num_frames - 1)
    rot_ls = clip.rotations[rows].copy()
    pos_ls = clip.translations[rows].copy()
    rot_ws, pos_ws = clip.global_transforms() if b > 0 else (clip.rotations, clip.translations)
    frame_inv = quat.from_yaw(-np.asarray(lclip.traj_yaw)[rows])
    origin = np.asarray(lclip.traj_pos, dtype=np.float64)[rows].copy()
    origin[:, 1] = lclip.ann.ground
    rot_ls[:, b] = quat.mul(frame_inv, rot_ws[rows, b])
    pos_ls[:, b] = quat.rotate(frame_inv, pos_ws[rows, b] - origin)
    rot_ls[:, :b] = (1.0, 0.0, 0.0, 0.0)
    pos_ls[:, :b] = 0.0
    return rot_ls, pos_ls


def close_seam(rot, pos, times, begin, end):
    """Make the span loop: spread the pose mismatch between `end` and `begin` linearly over the
    span (rotation r -> r exp(s log(r_end^-1 r_begin)), s from 0 at begin to 1 at end), so
    wrapping from end to begin does not pop. rot/pos (C, J, 4/3) at `times` (C,), in place."""
    def at(t):
        f = np.interp(t, times, np.arange(len(times)))
        k = min(int(f), len(times) - 2)
        a = f - k
        return quat.slerp(rot[k], rot[k + 1], a), (1 - a) * pos[k] + a * pos[k + 1]
    (r0, p0), (r1, p1) = at(begin), at(end)
    gap_rot = quat.log(quat.mul(quat.inv(r1), r0))  # (J, 3)
    s = np.clip((times - begin) / (end - begin), 0.0, 1.0)[:, None, None]
    rot[:] = quat.mul(rot, quat.exp(s * gap_rot[None]))
    pos += s * (p0 - p1)[None]


def phase_of(cycle, t):
    """Phase in [0, M) at which a synchronised cycle reaches clip-local time t (any stride)."""
    k = np.asarray(cycle.knots)
    t = k[0] + np.mod(np.asarray(t, dtype=np.float64) - k[0], cycle.period)
    return np.interp(t, k, np.arange(len(k), dtype=np.float64))


def stance_phases(cycle):
    """(2, 2) per foot (left, right): (start, length) of its ground contact in phase units, from
    the stride's key times (right: R down -> next R lift; left: L down -> next L lift); lengths
    -1 when unknown (free-running clip, or no key times)."""
    out = np.full((2, 2), -1.0)
    if cycle.knots is None or cycle.key_times is None:
        return out
    M = len(cycle.knots) - 1
    row = cycle.key_times
    for foot, (down, lift) in enumerate(((row[3], row[2]), (row[1], row[4]))):
        start = phase_of(cycle, down)
        out[foot] = start, np.mod(phase_of(cycle, lift) - start, M)
    return out

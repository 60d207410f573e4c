"""Strides, their five key times, the cleanest loopable cycle and the default blend windows.

A stride runs from a right-foot lift to the next one. Its key times are, by column:
R lift, R down, L lift, L down, next R lift (seconds, clip-local). In a walk (double support)
the row increases left to right. In a run (a flight phase) the same events happen in the order
R lift, L down, L lift, R down, next R lift, so columns 1-3 decrease: the columns keep their
meaning (which foot, which event) and `order` gives the row's time order.
"""
import numpy as np

from .contacts import runs
from .features import to_facing

SEAM_VELOCITY_HORIZON_S = 0.1   # a velocity mismatch counts as the drift it makes in this time
WALK_ORDER = (0, 1, 2, 3, 4)    # R lift, R down, L lift, L down, R lift
RUN_ORDER = (0, 3, 2, 1, 4)     # R lift, L down, L lift, R down, R lift
LOOP_TOLERANCE = 0.002          # pose mismatch under this share of body height: a loop


def events(contacts, loop=False):
    """Per side, (downs, lifts) frame indices: a down starts a contact, a lift ends one.
    Contacts cut by the clip's first or last frame are not events (their true time is unseen),
    unless the clip loops (frame F-1 is frame 0 again, period P = F-1): then edges are found
    cyclically in [0, P) and repeated one period later, so a stride may run past the seam."""
    F = contacts.shape[0]
    out = []
    for i in (0, 1):
        if loop:
            c = contacts[:F - 1, i]
            prev = np.roll(c, 1)
            downs, lifts = np.flatnonzero(c & ~prev), np.flatnonzero(~c & prev)
            downs = np.concatenate([downs, downs + F - 1])
            lifts = np.concatenate([lifts, lifts + F - 1])
        else:
            r = runs(contacts[:, i])
            downs = r[:, 0][r[:, 0] > 0]
            lifts = r[:, 1][r[:, 1] < F]
        out.append((downs, lifts))
    return out


def is_loop(positions, traj, yaw, frame_time, body_height):
    """Whether the last frame repeats the first (up to where it stands and faces). Pose only:
    velocities at the two ends can only be differenced from opposite sides, which differ by
    the motion's acceleration even in a perfect loop."""
    F = positions.shape[0]
    if F < 3:
        return False
    e = seam_errors(positions, traj, yaw, [0], [F - 1], frame_time, velocity=False)[0]
    return bool(e < LOOP_TOLERANCE * body_height)


def _first_in(frames, a, b):
    inside = frames[(frames > a) & (frames < b)]
    return int(inside[0]) if len(inside) else -1


def strides(contacts, frame_time, loop=False):
    """(S, 5) key times in seconds of every full stride (all five events present). In a loop,
    one stride per R lift in [0, P): times past the clip's duration D mean t - D."""
    (l_down, l_lift), (r_down, r_lift) = events(contacts, loop)
    P = contacts.shape[0] - 1
    rows = []
    for a, b in zip(r_lift[:-1], r_lift[1:]):
        if loop and a >= P:
            break
        row = (a, _first_in(r_down, a, b), _first_in(l_lift, a, b), _first_in(l_down, a, b), b)
        if min(row) >= 0:
            rows.append(row)
    return np.asarray(rows, np.float64).reshape(-1, 5) * frame_time


def order(row):
    """Column indices of a key-time row in time order (WALK_ORDER or RUN_ORDER for clean gaits)."""
    return tuple(int(i) for i in np.argsort(row, kind="stable"))


def _local(positions, traj, yaw, frames):
    """Joint positions relative to the ground trajectory, in the facing frame (left, up, fwd)."""
    return to_facing(positions[frames] - traj[frames][:, None], yaw[frames])


def _local_velocity(positions, yaw, frames, frame_time):
    F = positions.shape[0]
    lo, hi = np.maximum(frames - 1, 0), np.minimum(frames + 1, F - 1)
    v = (positions[hi] - positions[lo]) / np.maximum(hi - lo, 1)[:, None, None] / frame_time
    return to_facing(v, yaw[frames])


def seam_errors(positions, traj, yaw, begin, end, frame_time, velocity=True):
    """(K,) metres: mean joint distance between the poses at frames begin and end (facing
    frame, relative to the trajectory) plus the velocity mismatch times a fixed horizon."""
    begin, end = np.asarray(begin, int), np.asarray(end, int)
    dp = _local(positions, traj, yaw, end) - _local(positions, traj, yaw, begin)
    err = np.linalg.norm(dp, axis=-1).mean(axis=1)
    if velocity:
        dv = (_local_velocity(positions, yaw, end, frame_time)
              - _local_velocity(positions, yaw, begin, frame_time))
        err += SEAM_VELOCITY_HORIZON_S * np.linalg.norm(dv, axis=-1).mean(axis=1)
    return err


def best_cycle(key_times, positions, traj, yaw, frame_time, loop=False):
    """(begin_s, end_s, seam_error_m) of the stride that loops best; the whole clip when
    there is no full stride. A loop's strides all cross its own seam (frame F-1 = frame 0), so
    their error is the clip's (pose only, see is_loop): its first stride is taken."""
    F = positions.shape[0]
    if len(key_times) == 0 or loop:
        e = seam_errors(positions, traj, yaw, [0], [F - 1], frame_time, velocity=not loop)[0]
        if len(key_times) == 0:
            return 0.0, (F - 1) * frame_time, float(e)
        return float(key_times[0, 0]), float(key_times[0, 4]), float(e)
    a = np.round(key_times[:, 0] / frame_time).astype(int)
    b = np.round(key_times[:, 4] / frame_time).astype(int)
    err = seam_errors(positions, traj, yaw, a, b, frame_time)
    i = int(np.argmin(err))
    return float(key_times[i, 0]), float(key_times[i, 4]), float(err[i])


def blend_windows(key_times, cycle, duration):
    """{"begin", "blend_end", "blend_begin", "end"}: begin = R lift, blend_end = the first foot
    down after it, blend_begin = the last foot down before the next R lift = end. In a walk those
    are R down and L down; in a run L down and R down (so the windows never overlap). Without a
    stride, the outer quarters of the clip."""
    begin, end = cycle[0], cycle[1]
    rows = key_times[np.isclose(key_times[:, 0], begin)] if len(key_times) else key_times
    if len(rows) == 0:
        q = 0.25 * (end - begin)
        return {"begin": begin, "blend_end": begin + q, "blend_begin": end - q, "end": end}
    r = rows[0]
    downs = sorted((r[1], r[3]))
    return {"begin": float(r[0]), "blend_end": float(downs[0]),
            "blend_begin": float(downs[1]), "end": float(r[4])}

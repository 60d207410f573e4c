"""Facing, ground trajectory and the per-clip features roles are assigned from.

Facing comes from the body's left-right span (hip joints, shoulders) crossed with up, never
from a local bone axis: forward = left x up, yaw = atan2(forward.x, forward.z) (0 faces +Z,
positive turns left). It is smoothed over a fixed time so the pelvis's per-step swing and the
shoulders' counter-swing do not show as turning.
"""
import numpy as np

from .contacts import min_flight_frames, runs

FACING_SMOOTH_S = 0.25      # Gaussian sigma of the facing smoothing
STATIONARY_SPEED = 0.1      # body heights per second under which a clip is not travelling
STATIONARY_TURN = 0.25      # rad/s under which a clip is not turning on the spot


def gaussian_smooth(x, sigma_frames):
    """Smooth a 1-D signal with a normalised Gaussian. The ends are padded by point reflection
    (2 x[0] - x[k]), so a steady trend (a constant turn) passes unchanged up to the last frame."""
    if sigma_frames <= 0.5 or x.shape[0] < 3:
        return x.copy()
    r = min(int(3 * sigma_frames), x.shape[0] - 1)
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma_frames) ** 2)
    k /= k.sum()
    pad = np.concatenate([2 * x[0] - x[r:0:-1], x, 2 * x[-1] - x[-2:-r - 2:-1]])
    return np.convolve(pad, k, mode="valid")


TOE_DISAGREE = np.pi / 4   # facing further than this from where the toes point is corrected


def _toe_offset(raw_yaw, positions, feet, contacts):
    """Mean angle from a facing to where the planted feet point (ankle to toe), or None when
    no foot is planted with a toe ahead of its ankle."""
    d = []
    for i, s in enumerate(("left", "right")):
        toe = positions[:, feet[s][1]] - positions[:, feet[s][0]]
        ok = contacts[:, i] & (np.hypot(toe[:, 0], toe[:, 2]) > 1e-6)
        d.append(np.arctan2(toe[ok, 0], toe[ok, 2]) - raw_yaw[ok])
    d = np.concatenate(d)
    if len(d) == 0:
        return None
    return float(np.arctan2(np.sin(d).mean(), np.cos(d).mean()))


def _yaw_of_span(span):
    # forward = left x up = (-left.z, 0, left.x) for up = +Y
    return np.unwrap(np.arctan2(-span[:, 2], span[:, 0]))


def facing_yaw(positions, pairs, frame_time, feet=None, contacts=None):
    """(F,) unwrapped facing yaw from (F, J, 3) Y-up positions and (left, right) joint pairs.

    With `feet` ({side: (ankle, toe)}) and `contacts` (F, 2), each pair is checked against
    where the planted feet point, which is forward on any skeleton: a pair whose facing is
    backwards (sides mislabelled) is flipped, one more than TOE_DISAGREE off sideways (not a
    left-right line) is dropped; with none left, the pairs' facing is turned onto the toes."""
    spans = []
    for left, right in pairs:
        d = positions[:, left] - positions[:, right]
        d[:, 1] = 0.0
        spans.append(d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9))
    if not spans:
        return np.zeros(positions.shape[0])
    checked = feet is not None and contacts is not None
    kept = []
    for d in spans if checked else ():
        off = _toe_offset(_yaw_of_span(d), positions, feet, contacts)
        if off is None or abs(off) <= TOE_DISAGREE:
            kept.append(d)
        elif abs(off) >= np.pi - TOE_DISAGREE:
            kept.append(-d)
    raw = _yaw_of_span(sum(kept) if kept else sum(spans))
    if checked and not kept:
        raw = raw + (_toe_offset(raw, positions, feet, contacts) or 0.0)
    return gaussian_smooth(raw, FACING_SMOOTH_S / frame_time)


def to_facing(v, yaw):
    """World vectors (F, K, 3) in the facing frame of yaw (F,): (left, up, forward) axes."""
    s, c = np.sin(yaw)[:, None], np.cos(yaw)[:, None]
    return np.stack([v[..., 0] * c - v[..., 2] * s, v[..., 1], v[..., 0] * s + v[..., 2] * c], -1)


def ground_trajectory(positions, hips):
    """(F, 3) the hips projected onto y = 0: the motion root the pose is expressed against."""
    traj = positions[:, hips].copy()
    traj[:, 1] = 0.0
    return traj


def travel(traj, yaw, frame_time, turn_span=None):
    """Speed (m/s over the clip's path), turn rate (rad/s) and direction of travel relative
    to facing (0 forward, +pi/2 to the left, +-pi backward), weighted by distance.
    The turn is measured over `turn_span` (first, last frame), e.g. whole strides, where the
    pelvis's swing is at the same phase at both ends; over the clip without one."""
    F = traj.shape[0]
    duration = (F - 1) * frame_time
    if F < 2:
        return 0.0, 0.0, 0.0
    step = np.diff(traj, axis=0)
    path = float(np.linalg.norm(step[:, [0, 2]], axis=1).sum())
    mid = 0.5 * (yaw[1:] + yaw[:-1])
    fwd = step[:, 0] * np.sin(mid) + step[:, 2] * np.cos(mid)
    left = step[:, 0] * np.cos(mid) - step[:, 2] * np.sin(mid)
    direction = float(np.arctan2(left.sum(), fwd.sum())) if path > 0 else 0.0
    a, b = turn_span if turn_span and turn_span[1] > turn_span[0] else (0, F - 1)
    return path / duration, float(yaw[b] - yaw[a]) / ((b - a) * frame_time), direction


def path_length(traj, a, b):
    """Ground distance along traj from frame a to b; past the last frame a loop wraps."""
    P = traj.shape[0] - 1
    if b > P:
        return path_length(traj, a, P) + path_length(traj, 0, b - P)
    return float(np.linalg.norm(np.diff(traj[a:b + 1, [0, 2]], axis=0), axis=1).sum())


def gait_rhythm(key_times, traj, frame_time):
    """Cadence (steps per second: two per stride) and stride length (m) from full strides."""
    if len(key_times) == 0:
        return 0.0, 0.0
    period = float(np.median(key_times[:, 4] - key_times[:, 0]))
    frames = np.round(key_times[:, [0, 4]] / frame_time).astype(int)
    lengths = [path_length(traj, a, b) for a, b in frames]
    return 2.0 / period, float(np.median(lengths))


def is_locomotion(num_strides, speed, turn_rate, body_height):
    """A cycle of steps that travels or turns; otherwise the clip is stationary (idle)."""
    moving = speed > STATIONARY_SPEED * body_height or abs(turn_rate) > STATIONARY_TURN
    return bool(num_strides > 0 and moving)


def flight_fraction(contacts, frame_time):
    """Share of frames in sustained flight (both feet off for `contacts.min_flight_frames` or
    more), between the first and last contact."""
    any_down = contacts.any(axis=1)
    idx = np.flatnonzero(any_down)
    if len(idx) < 2:
        return 0.0
    inside = ~any_down[idx[0]:idx[-1] + 1]
    shortest = min_flight_frames(frame_time)
    flying = sum(e - s for s, e in runs(inside) if e - s >= shortest)
    return float(flying / len(inside))


def stance_bounce(hip_height, contacts, loop, body_height):
    """Median over interior stances of (hip height at mid-stance - mean of its ends), in body
    heights: > 0 the body vaults over the stance leg (a walk), < 0 it sinks into it like a
    spring (a run, with or without flight). 0 when no stance lies inside the clip."""
    h, c = hip_height, contacts
    if loop and len(h) > 2:   # a loop's stances may cross the seam: look at two periods
        h, c = np.concatenate([h[:-1], h[:-1]]), np.concatenate([c[:-1], c[:-1]])
    vals = []
    for side in (0, 1):
        for s, e in runs(c[:, side]):
            if s > 0 and e < len(h) and e - s >= 3:
                vals.append(h[(s + e - 1) // 2] - 0.5 * (h[s] + h[e - 1]))
    return float(np.median(vals) / body_height) if vals and body_height > 0 else 0.0


def leg_bend(positions, skeleton, feet):
    """How bent the legs are: 1 - the median over frames of the straighter leg's hip-ankle
    span as a share of its thigh + shin (0 straight; a walk's stance leg keeps it near 0.02,
    a crouch above 0.1)."""
    spans = []
    for side in ("left", "right"):
        ankle = feet[side][0]
        knee = int(skeleton.parents[ankle])
        hip = int(skeleton.parents[knee])
        if knee < 0 or hip < 0:
            return 0.0
        length = (np.linalg.norm(positions[0, knee] - positions[0, hip])
                  + np.linalg.norm(positions[0, ankle] - positions[0, knee]))
        if length <= 0.0:
            return 0.0
        spans.append(np.linalg.norm(positions[:, ankle] - positions[:, hip], axis=-1) / length)
    return float(1.0 - np.median(np.maximum(*spans)))



def longest_flight(contacts, frame_time):
    """Seconds of the longest flight (both feet off) between the first and last contact: a
    run's last about 0.1 s, a jump's several times that."""
    any_down = contacts.any(axis=1)
    idx = np.flatnonzero(any_down)
    if len(idx) < 2:
        return 0.0
    return float(max([e - s for s, e in runs(~any_down[idx[0]:idx[-1] + 1])] + [0]) * frame_time)


def hip_rise(hip_height, body_height):
    """The hips' highest point above their median height, in body heights (a jump's flight
    lifts them ~0.13, a run's under 0.08)."""
    if body_height <= 0.0 or not len(hip_height):
        return 0.0
    return float((np.max(hip_height) - np.median(hip_height)) / body_height)

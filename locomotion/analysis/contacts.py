"""Foot contact labels from height above the ground and horizontal speed.

A foot is down while its heel (ankle) or its toe is both near the height that joint has when
planted and nearly still horizontally; "near" and "still" scale with the character's height,
speeds are per second (differences over a fixed time span, so the frame rate does not change the
thresholds), and flickers shorter than a fixed duration are cleaned away.
"""
import math

import numpy as np

# Thresholds as fractions of the character's height (metres per metre of body height).
HEIGHT_TOLERANCE = 0.03     # above the joint's planted height: ~5 cm on a 1.7 m person
SPEED_TOLERANCE = 0.35      # body heights per second: ~0.6 m/s on a 1.7 m person
LANDING_SLIDE = 2.0         # at the floor a heel may move (1 + this) x SPEED_TOLERANCE
GAP_FILL_S = 0.07           # a lift shorter than this inside a contact is noise
MIN_CONTACT_S = 0.05        # a contact shorter than this is noise
MIN_FLIGHT_S = 0.05         # both feet up for less than this (or 2 frames) is not a flight phase
PLANTED_PERCENTILE = 5.0    # a joint's planted height: its low percentile over the clip
SPEED_SPAN_S = 1.0 / 60.0   # half-width of the speed difference (>= 1 frame)


def horizontal_speed(points, frame_time):
    """(F, K) horizontal speed of (F, K, 3) points, central differences over ~SPEED_SPAN_S."""
    F = points.shape[0]
    if F < 2:
        return np.zeros(points.shape[:2])
    k = max(1, int(round(SPEED_SPAN_S / frame_time)))
    idx = np.arange(F)
    lo, hi = np.maximum(idx - k, 0), np.minimum(idx + k, F - 1)
    d = points[hi][..., [0, 2]] - points[lo][..., [0, 2]]
    return np.linalg.norm(d, axis=-1) / ((hi - lo)[:, None] * frame_time)


def planted_heights(heights):
    """(K,) the height each joint has when planted: a low percentile of its trajectory."""
    return np.percentile(heights, PLANTED_PERCENTILE, axis=0)


def runs(mask):
    """[start, end) frame ranges where a 1-D bool mask is True."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    edges = np.flatnonzero(m[1:] != m[:-1])
    return edges.reshape(-1, 2)


def clean(mask, frame_time):
    """Fill short gaps, then drop short contacts (durations in seconds, not frames)."""
    mask = np.asarray(mask, bool).copy()
    gap = int(round(GAP_FILL_S / frame_time))
    shortest = int(round(MIN_CONTACT_S / frame_time))
    r = runs(~mask)
    for s, e in r:
        if 0 < s and e < len(mask) and e - s <= gap:  # interior gaps only
            mask[s:e] = True
    for s, e in runs(mask):
        if e - s < shortest and 0 < s and e < len(mask):
            mask[s:e] = False
    return mask


def min_flight_frames(frame_time):
    """Frames both feet must be up for a flight phase: at least MIN_FLIGHT_S and 2 frames, so
    a 1-frame gap on a coarse frame grid (24 fps) is never flight."""
    return max(2, int(math.ceil(MIN_FLIGHT_S / frame_time - 1e-9)))


def bridge_short_flights(contacts, frame_time):
    """In place: both feet up for less than MIN_FLIGHT_S between one foot's lift and the other's
    strike is the frame grid, not a flight (a run's flight lasts ~0.1 s), and so is a lift on
    the very frame the other foot lands: the lifting foot is kept down through the other's
    landing frame, so a walk keeps (at least one frame of) double support."""
    shortest = min_flight_frames(frame_time)
    F = contacts.shape[0]
    for s, e in runs(~contacts.any(axis=1)):
        if 0 < s and e < F and e - s < shortest:
            lifted = 0 if contacts[s - 1, 0] else 1
            contacts[s:e + 1, lifted] = True
    prev, now = contacts[:-1], contacts[1:]
    for a in (0, 1):
        handover = prev[:, a] & ~now[:, a] & ~prev[:, 1 - a] & now[:, 1 - a]
        contacts[1:, a] |= handover


def detect(positions, feet, frame_time, body_height):
    """(F, 2) bool contacts (left, right) from (F, J, 3) metres, Y-up positions.

    Also returns the per-foot signals the plot shows: heights above planted (F, 2) and
    horizontal speeds (F, 2) of the foot's lower point (the lesser of heel and toe)."""
    joints = [feet["left"][0], feet["left"][1], feet["right"][0], feet["right"][1]]
    pts = positions[:, joints]                     # (F, 4, 3): L heel, L toe, R heel, R toe
    h = pts[..., 1] - planted_heights(pts[..., 1])
    v = horizontal_speed(pts, frame_time)
    # A heel touching down still slides a little (the ankle rolls over the heel, and the speed
    # difference spans neighbouring frames), so right at the floor more speed passes (the
    # fourth power keeps the slack to the last centimetre or so). Toes get none: a toe that
    # moves is pushing off.
    near = np.clip(1.0 - h / (HEIGHT_TOLERANCE * body_height), 0.0, 1.0)
    slack = 1.0 + LANDING_SLIDE * near ** 4 * np.array([1.0, 0.0, 1.0, 0.0])
    down = (near > 0) & (v < SPEED_TOLERANCE * body_height * slack)
    contacts = np.empty((positions.shape[0], 2), bool)
    for side in (0, 1):
        contacts[:, side] = clean(down[:, 2 * side] | down[:, 2 * side + 1], frame_time)
    bridge_short_flights(contacts, frame_time)
    height = np.minimum(h[:, 0::2], h[:, 1::2])
    speed = np.minimum(v[:, 0::2], v[:, 1::2])
    return contacts, height, speed


def ground_height(positions, feet, site_points=None):
    """Floor height (metres): the planted height of the lowest foot point (toe tips when the
    skeleton has end sites below the toes; joints sit inside the foot, so a floor under
    joint-only feet reads a few centimetres high)."""
    joints = [feet["left"][0], feet["left"][1], feet["right"][0], feet["right"][1]]
    h = positions[:, joints, 1]
    if site_points is not None and site_points.shape[1]:
        h = np.concatenate([h, site_points[..., 1]], axis=1)
    return float(planted_heights(h).min())


def ranges(contacts):
    """{"left": [[start, end), ...], "right": [...]} in frames, as plain ints."""
    return {side: [[int(s), int(e)] for s, e in runs(contacts[:, i])]
            for i, side in enumerate(("left", "right"))}


def from_ranges(r, num_frames):
    """Inverse of `ranges`: (F, 2) bool from frame ranges."""
    contacts = np.zeros((num_frames, 2), bool)
    for i, side in enumerate(("left", "right")):
        for s, e in r[side]:
            contacts[max(0, s):min(num_frames, e), i] = True
    return contacts

"""Foot skate and contact sliding, measured from world joint positions (issue 5's acceptance).

Foot skate: for each foot and frame take the foot's slower point (ankle or toe, horizontal
speed by central differences), and average that speed over the frames where that point is
within NEAR_GROUND x the character's height above the ground. Points high in the air (a swing
passing by) don't count; a heel rolling over or a toe pushing off counts through its slower
point, as a planted foot should have one point still. Reported per foot and combined (every
counted foot-frame of both feet weighs the same), in m/s, with the frames counted.

Contact speed: how fast a foot moves while given contact flags say it is down, from each step
(frame k-1 to k) whose both frames are flagged, so the approach before a touch-down and the
lift after it never leak in.

`feet` is two (ankle, toe) joint index pairs (left, right), or an Annotation's
{"left": (ankle, toe), "right": (ankle, toe)}. A trace (simulate's TRACE.npz) records only the
ankles; `trace_feet` finds each ankle's toe by name, and `library_ground` gives the floor the
library's clips (and so the trace) stand on.
"""
from dataclasses import dataclass

import numpy as np

from ..errors import LocomotionError
from .feet import is_toe, side_of
from .motion_quality import as_joints, frame_mask

NEAR_GROUND = 0.035   # fraction of the character's height (~6 cm on a 1.75 m person)
SAME_SPEED = 1e-6     # m/s: ankle and toe speeds closer than this are equal


@dataclass(frozen=True, eq=False)
class FootSpeed:
    """left / right / mean in m/s (nan when nothing was counted), frames (left, right) counted;
    speed (T, 2) the measured point's speed per frame, counted (T, 2) which frames entered."""
    left: float
    right: float
    mean: float
    frames: tuple
    speed: np.ndarray
    counted: np.ndarray

    def summary(self, scale=1.0):
        """Plain numbers (scale=100 gives cm/s) for reports and --json output."""
        def r(v):
            return None if np.isnan(v) else float(v) * scale
        return {"left": r(self.left), "right": r(self.right), "mean": r(self.mean),
                "frames": [int(f) for f in self.frames]}


def foot_pairs(feet):
    """((left ankle, left toe), (right ankle, right toe)) as ints."""
    if isinstance(feet, dict):
        feet = (feet["left"], feet["right"])
    try:
        pairs = tuple((int(a), int(t)) for a, t in feet)
    except (TypeError, ValueError):
        raise LocomotionError("feet", f"must be two (ankle, toe) index pairs, got {feet!r}") \
            from None
    if len(pairs) != 2:
        raise LocomotionError("feet", f"must be two (ankle, toe) pairs (left, right), "
                              f"got {len(pairs)}")
    return pairs


def _check(joints, dt, pairs, frames):
    joints = as_joints(joints)
    if not dt > 0:
        raise LocomotionError("dt", f"must be > 0, got {dt!r}")
    J = joints.shape[1]
    if any(not 0 <= j < J for p in pairs for j in p):
        raise LocomotionError("feet", f"joint index outside 0..{J - 1}: {pairs}")
    return joints, frame_mask(frames, joints.shape[0])


def _points(joints, pairs):
    """(T, 2, 2, 3): foot (left, right) x point (ankle, toe) x xyz."""
    return joints[:, np.array(pairs)]


def _result(speed, counted):
    n = counted.sum(axis=0)
    per = [float(speed[counted[:, f], f].mean()) if n[f] else float("nan") for f in (0, 1)]
    total = float(speed[counted].mean()) if n.sum() else float("nan")
    speed.flags.writeable = counted.flags.writeable = False
    return FootSpeed(per[0], per[1], total, (int(n[0]), int(n[1])), speed, counted)


def foot_skate(joints, dt, feet, height, ground=0.0, frames=None, band=NEAR_GROUND):
    """Issue 5's foot skate of (T, J, 3) world positions (metres, Y up) sampled every dt s.

    height: the character's height (m); ground: the floor's y (m), e.g. an Annotation's ground;
    frames: optional (T,) bool mask of frames that may count (e.g. a blend window)."""
    pairs = foot_pairs(feet)
    joints, frames = _check(joints, dt, pairs, frames)
    if not height > 0:
        raise LocomotionError("height", f"must be > 0, got {height!r}")
    pts = _points(joints, pairs)
    if len(pts) < 2:
        return _result(np.zeros((len(pts), 2)), np.zeros((len(pts), 2), bool))
    v = np.linalg.norm(np.gradient(pts[..., [0, 2]], dt, axis=0), axis=-1)   # (T, 2, 2)
    # Equal speeds (a foot standing still: both ~0, apart from rounding) pick the lower point.
    d = v[..., 1] - v[..., 0]
    lower = pts[..., 1, 1] < pts[..., 0, 1]
    slower = np.where(d < -SAME_SPEED, 1, np.where(d > SAME_SPEED, 0, lower))[..., None]
    speed = np.take_along_axis(v, slower, axis=2)[..., 0]
    above = np.take_along_axis(pts[..., 1], slower, axis=2)[..., 0] - ground
    counted = (above <= band * height) & frames[:, None]
    return _result(speed, counted)


def contact_speed(joints, dt, feet, contacts, frames=None, point="slower", horizontal=False):
    """Speed of each foot over steps inside its contacts: frame k counts |p[k] - p[k-1]| / dt
    when contacts[k - 1] and contacts[k] are both True (and frames[k]).

    contacts: (T, 2) bool (left, right); point: "slower" (of ankle and toe, per step),
    "ankle" or "toe"; horizontal: ignore vertical motion (default: the full 3-D motion)."""
    pairs = foot_pairs(feet)
    joints, frames = _check(joints, dt, pairs, frames)
    contacts = np.asarray(contacts, bool)
    if contacts.shape != (joints.shape[0], 2):
        raise LocomotionError("contacts", f"must be (T, 2) = ({joints.shape[0]}, 2), "
                              f"got {contacts.shape}")
    if point not in ("slower", "ankle", "toe"):
        raise LocomotionError("point", f"must be slower, ankle or toe, got {point!r}")
    pts = _points(joints, pairs)
    if horizontal:
        pts = pts[..., [0, 2]]
    v = np.zeros(pts.shape[:3])
    v[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=-1) / dt
    speed = v.min(axis=2) if point == "slower" else v[..., 0 if point == "ankle" else 1]
    counted = np.zeros((len(pts), 2), bool)
    counted[1:] = contacts[1:] & contacts[:-1] & frames[1:, None]
    return _result(speed, counted)


def trace_feet(trace):
    """((ankle, toe), (ankle, toe)) of a simulate trace: its `feet` ankles, each with the first
    toe-named joint of the same side after it (the ankle itself when there is none)."""
    names = [str(n) for n in trace["joint_names"]]
    pairs = []
    for ankle in (int(a) for a in trace["feet"]):
        side = side_of(names[ankle])
        toes = [j for j in range(ankle + 1, len(names))
                if is_toe(names[j]) and side_of(names[j]) == side]
        pairs.append((ankle, toes[0] if toes else ankle))
    return tuple(pairs)


def library_ground(library):
    """The floor of a ClipLibrary's clips (m): the median of their annotated grounds (the
    height of the lowest planted foot point), which a controller's trace keeps."""
    return float(np.median([lc.ann.ground for lc in library.clips.values()]))


def trace_dt(trace):
    t = np.asarray(trace["t"], float)
    if len(t) < 2:
        raise LocomotionError("t", "a trace needs at least two steps")
    return float(t[1] - t[0])


def trace_skate(trace, ground, frames=None, feet=None):
    """foot_skate of a simulate trace; ground: its floor's y, e.g. `library_ground(library)`
    of the library it played."""
    return foot_skate(trace["joints"], trace_dt(trace), feet or trace_feet(trace),
                      float(trace["height"]), ground, frames)


def trace_contact_speed(trace, frames=None, feet=None, **kw):
    """contact_speed of a simulate trace while its own `contacts` say a foot is down."""
    return contact_speed(trace["joints"], trace_dt(trace), feet or trace_feet(trace),
                         trace["contacts"], frames, **kw)


def trace_report(trace, ground):
    """Skate overall, inside and outside blends (weights[:, 1] > 0), and in-contact speed of a
    simulate trace, in cm/s."""
    blending = np.asarray(trace["weights"])[:, 1] > 0
    return {"skate": trace_skate(trace, ground).summary(100),
            "skate_in_blends": trace_skate(trace, ground, blending).summary(100),
            "skate_outside_blends": trace_skate(trace, ground, ~blending).summary(100),
            "in_contact": trace_contact_speed(trace).summary(100),
            "ground_m": float(ground), "height_m": float(trace["height"]),
            "steps": int(len(trace["t"]))}


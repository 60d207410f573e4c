"""Transition math: weight ramps, timing (overlap, end-pose, gait-phase sync, foot plants) and
inertialization (record an offset at a switch; the pipeline decays it).

Crossfade weight: w(t) rises monotonically from w_start to 1 over the duration, along a
linear or smooth (smoothstep, zero slope at both ends) ramp. An interrupted fade that turns
back to the clip it was leaving continues from 1 - w, so nothing pops.

Timing modes (from the course):
- overlap: both clips play during the window. With sync "window" the previous clip's
  blend_begin meets the next clip's begin and the window lasts prev end - prev blend_begin.
- endpose: the previous clip holds the posture it had when the window opened (its end with
  sync "window") and is blended into the start of the next one.
- inertialize: switch at once and let the difference decay (see kernels.pipeline).
"""
import math
from dataclasses import dataclass

import numpy as np

from ..kernels.pipeline import inertialize_record_into


def ramp(u, curve):
    """Monotone 0 -> 1 over u in [0, 1]."""
    u = min(1.0, max(0.0, u))
    return u if curve == "linear" else u * u * (3.0 - 2.0 * u)


@dataclass
class Fade:
    """A running crossfade of slot 0 into slot 1."""
    duration: float
    curve: str
    elapsed: float = 0.0
    w_start: float = 0.0
    loop: bool = False     # a clip being connected to itself

    def weight(self, elapsed=None):
        e = self.elapsed if elapsed is None else elapsed
        if self.duration <= 0.0:
            return 1.0
        return self.w_start + (1.0 - self.w_start) * ramp(e / self.duration, self.curve)

    @property
    def done(self):
        return self.elapsed >= self.duration - 1e-9


def window_duration(prev, nxt):
    """Overlap window length from the library's blend windows: the previous clip's
    [blend_begin, end], no longer than the next clip's [begin, blend_end]."""
    a = prev.blend["end"] - prev.blend["blend_begin"]
    b = nxt.blend["blend_end"] - nxt.blend["begin"]
    return max(0.0, min(a, b) if b > 0.0 else a)


def gait_phase(info, t):
    """Phase in [0, 1) of time t in a clip's gait cycle: 0 at a right-foot lift, 0.5 at the left
    lift (piecewise linear between them), None for a clip without strides."""
    if info.phase_keys is None:
        return None
    r0, l0, r1 = info.phase_keys
    period = r1 - r0
    u = (t - r0) % period + r0
    return 0.5 * (u - r0) / (l0 - r0) if u < l0 else 0.5 + 0.5 * (u - l0) / (r1 - l0)


def time_at_phase(info, phase):
    """The clip time in its cycle at a gait phase (inverse of `gait_phase`)."""
    r0, l0, r1 = info.phase_keys
    return r0 + 2.0 * phase * (l0 - r0) if phase < 0.5 else l0 + 2.0 * (phase - 0.5) * (r1 - l0)


def entry_time(prev, t_prev, nxt, sync):
    """Where the next clip starts: its begin, or the time at the previous clip's gait phase."""
    if sync in ("phase", "foot") and prev is not None:
        p = gait_phase(prev, t_prev)
        if p is not None and nxt.phase_keys is not None:
            return time_at_phase(nxt, p)
    return nxt.blend["begin"] if nxt.locomotion else nxt.cycle[0]


def crossed(t0, t1, mark, wrap=None):
    """If clip time moving from t0 to t1 in one step passed `mark`, how long ago (>= 0) it did,
    else None. `wrap` (begin, end): the step may have wrapped from end to begin."""
    if t1 >= t0 or wrap is None:
        return t1 - mark if t0 < mark <= t1 else None
    begin, end = wrap
    if t0 < mark <= end:
        return (end - mark) + (t1 - begin)
    if begin <= mark <= t1:
        return t1 - mark
    return None


def first_crossed(t0, t1, marks, wrap=None):
    """The largest `crossed` over several marks (the earliest one passed), or None."""
    best = None
    for m in marks:
        e = crossed(t0, t1, float(m), wrap)
        if e is not None and (best is None or e > best):
            best = e
    return best


def loop_mark(info, window):
    """(leave_at, enter_at) for a clip connected to itself with a crossfade of `window` s:
    the old instance leaves at cycle end - a while the new one enters a before the cycle
    begin, so both play the same gait phase during the blend. `a` is as centred as the clip's
    frames allow (0 when the cycle is the whole clip)."""
    b, e = info.cycle
    a = min(max(0.5 * window, window - (info.duration - e)), b)
    a = max(0.0, a)
    return e - a, b - a


# ---------------------------------------------------------------- inertialization
class Inertializer:
    """Records offsets at a switch into a character's buffers (the pipeline decays them)."""

    def __init__(self, bufs):
        self.b = bufs
        n, J = bufs.rel_rot.shape[:2]
        self.dst_rot, self.dst_pos = np.zeros((n, J, 4)), np.zeros((n, J, 3))
        self.dst_next_rot, self.dst_next_pos = np.zeros((n, J, 4)), np.zeros((n, J, 3))
        self.mask = np.zeros(n, np.uint8)
        self.delta = np.zeros((n, 3))

    def record(self, i, halflife, dt, motion):
        """Character i switched to the slots now in its buffers: offset = shown - new, for
        the posture, its velocity and the root's ground velocity. The new motion's velocity
        is taken forward (now -> one step on): a clip entered at its first frame has no past.
        `motion` gives the new slots' posture: pose_now(rot, pos) and
        pose_ahead(rot, pos, delta) one step on with the root step to it (playback.Playback)."""
        b = self.b
        motion.pose_now(self.dst_rot, self.dst_pos)
        motion.pose_ahead(self.dst_next_rot, self.dst_next_pos, self.delta)
        self.mask[:] = 0
        self.mask[i] = 1
        inertialize_record_into(b.off_rot, b.off_rot_vel, b.off_pos, b.off_pos_vel,
                                b.rel_rot, b.rel_pos, b.prev_rel_rot, b.prev_rel_pos,
                                self.dst_rot, self.dst_pos, self.dst_next_rot,
                                self.dst_next_pos, self.mask, dt)
        # shown ground velocity (clips + the offset still decaying) minus the new motion's
        b.root_off[i] = (b.last_delta[i, :2] - self.delta[i, :2]) / dt + b.root_off[i]
        b.root_off_vel[i] = 0.0
        b.halflife[i] = halflife


def wrap_angle(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi

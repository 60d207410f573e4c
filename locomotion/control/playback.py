"""Per-character runtime state: the pipeline buffers (arrays with a leading character axis)
and the playback bookkeeping of one character (state, running fade, pending request, queue).

The machine and the bank are shared data; everything that changes per character lives here.
A pending request is started when its sync point passes in the clip the character shows most
(its dominant slot); a start that fell inside the last step begins that far into the new clip
and its fade, so the path does not depend on the step rate.

A slot holds a bank clip (slot_clip >= 0), nothing (EMPTY) or a blend-space source (a code
<= -2, see blend_state.py), whose slot time is its phase; `info(slot)` gives a ClipInfo or a
BlendInfo, and `units` / `seconds` convert the few spans that cross between the two.
"""
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..kernels.pipeline import blend_slots_into, root_motion_into, sample_slots_into
from . import transition as T
from .blend_state import BlendInfo
from .transition import Fade, Inertializer

EMPTY = -1   # slot_clip of an empty slot


class Buffers:
    """Every per-character array of the pipeline, leading axis n (one character: n = 1)."""

    def __init__(self, n, J):
        self.n = n
        self.slot_clip = np.full((n, 2), -1, np.int64)
        self.slot_time = np.zeros((n, 2))
        self.slot_rate = np.ones((n, 2))
        self.slot_loop = np.zeros((n, 2), np.uint8)
        self.new_time = np.zeros((n, 2))
        self.weight = np.zeros(n)
        self.weight_mid = np.zeros(n)
        self.root_pos = np.zeros((n, 3))
        self.root_yaw = np.zeros(n)
        self.root_off = np.zeros((n, 2))
        self.root_off_vel = np.zeros((n, 2))
        self.halflife = np.full(n, 0.08)
        self.heading_step = np.full(n, np.nan)
        self.heading_rate = np.zeros(n)
        self.delta = np.zeros((n, 3))
        self.last_delta = np.zeros((n, 3))
        self.slot_rot, self.slot_pos = _identity((n, 2, J)), np.zeros((n, 2, J, 3))
        self.blend_rot, self.blend_pos = _identity((n, J)), np.zeros((n, J, 3))
        self.off_rot, self.off_rot_vel = np.zeros((n, J, 3)), np.zeros((n, J, 3))
        self.off_pos, self.off_pos_vel = np.zeros((n, J, 3)), np.zeros((n, J, 3))
        self.rel_rot, self.rel_pos = _identity((n, J)), np.zeros((n, J, 3))
        self.prev_rel_rot, self.prev_rel_pos = _identity((n, J)), np.zeros((n, J, 3))
        self.local_rot, self.local_pos = _identity((n, J)), np.zeros((n, J, 3))
        self.world_rot, self.world_pos = _identity((n, J)), np.zeros((n, J, 3))
        self.prev_world_rot, self.prev_world_pos = _identity((n, J)), np.zeros((n, J, 3))


def step_batch(bank, b, dt):
    """One step of the pose pipeline for every character of `b` with its slots as they are
    (no state machine): root motion, root integration, sample, blend, inertialize, connect,
    FK. The controller runs the same kernels stage by stage; this is the whole chain at once,
    as a crowd or a benchmark drives it."""
    from ..kernels import pipeline as P
    from ..kernels.fk import fk_into
    P.root_motion_into(b.delta, b.slot_time, b.slot_time, b.slot_clip, b.slot_rate,
                       b.slot_loop, b.weight, bank.traj, bank.clip_start, bank.clip_frames,
                       bank.clip_dt, bank.clip_wrap, dt)
    P.integrate_root_into(b.root_pos, b.root_yaw, b.root_off, b.root_off_vel, b.delta,
                          b.heading_step, b.halflife, dt)
    P.sample_slots_into(b.slot_rot, b.slot_pos, bank.rel_rot, bank.rel_pos, bank.clip_start,
                        bank.clip_frames, bank.clip_dt, b.slot_clip, b.slot_time)
    P.blend_slots_into(b.blend_rot, b.blend_pos, b.slot_rot, b.slot_pos, b.slot_clip, b.weight)
    P.inertialize_apply_into(b.rel_rot, b.rel_pos, b.off_rot, b.off_rot_vel, b.off_pos,
                             b.off_pos_vel, b.blend_rot, b.blend_pos, b.halflife, dt)
    P.connect_into(b.local_rot, b.local_pos, b.rel_rot, b.rel_pos, b.root_pos, b.root_yaw)
    fk_into(b.world_rot, b.world_pos, b.local_rot, b.local_pos, bank.skeleton.parents)


def _identity(lead):
    q = np.zeros(lead + (4,))
    q[..., 0] = 1.0
    return q


@dataclass
class Pending:
    """A requested switch waiting for its sync point."""
    state: str
    clip: int
    settings: object   # a machine.Transition (mode, duration, curve, sync, halflife)
    loop: bool
    armed: bool = False  # only clip time that passes after the request can trigger it


class Playback:
    """One character's playback of the shared machine over the shared bank (index i into
    the shared Buffers)."""

    def __init__(self, machine, bank, bufs, i, dt, sources=None):
        self.machine, self.bank, self.b, self.i, self.dt = machine, bank, bufs, i, dt
        self.sources = dict(sources or {})      # blend-space state -> BlendSource (shared)
        self.views = {s.code: BlendInfo(s, i, bank) for s in self.sources.values()}
        self.state = machine.initial
        self.time_in_state = 0.0
        self.fade = None
        self.pending = None
        self.queue = deque()
        self.resume_state = machine.initial
        self.last_times = np.zeros((2, 2))   # (t0, t1) per slot over the last step
        self.inert = Inertializer(bufs)
        self._tmp_rot = np.zeros_like(bufs.slot_rot)
        self._tmp_pos = np.zeros_like(bufs.slot_pos)
        self._tmp_time = np.zeros_like(bufs.slot_time)

    # ---------------------------------------------------------------- slots
    def clip_of(self, state):
        """What plays a state: a bank clip, a blend source's code, or None (unavailable)."""
        s = self.machine.states[state]
        if s.blend is not None:
            src = self.sources.get(state)
            return None if src is None else src.code
        return self.bank.by_role(s.role) if s.role else self.bank.index.get(s.clip)

    def info_of(self, clip):
        return self.bank.infos[clip] if clip >= 0 else self.views[clip]

    def info(self, slot):
        c = int(self.b.slot_clip[self.i, slot])
        return None if c == EMPTY else self.info_of(c)

    def dominant(self):
        return 1 if self.b.slot_clip[self.i, 1] != EMPTY and self.b.weight[self.i] >= 0.5 else 0

    def slot_weight(self, s, weight):
        """Share of slot s in the crossfade at slot-1 weight `weight`."""
        if self.b.slot_clip[self.i, 1] == EMPTY:
            return 1.0
        return weight if s == 1 else 1.0 - weight

    def set_slot(self, s, clip, t, loop, rate=1.0):
        b, i = self.b, self.i
        b.slot_clip[i, s], b.slot_time[i, s] = clip, t
        b.slot_loop[i, s], b.slot_rate[i, s] = int(loop), rate
        self.last_times[s] = t

    def clear_slot1(self):
        self.b.slot_clip[self.i, 1] = EMPTY
        self.b.weight[self.i] = 0.0
        self.fade = None

    def start(self, clip, t):
        self._prepare(clip)
        self.set_slot(0, clip, t, True)
        self.clear_slot1()
        self._enter(clip, t)

    def pose_now(self, out_rot, out_pos):
        """The blended (pre-offset) posture of the current slots at their times."""
        self._pose_slots(out_rot, out_pos, self.b.slot_time, False)

    def pose_ahead(self, out_rot, out_pos, out_delta):
        """The same one step on, and the root step (N, 3) to it: the new motion's velocity."""
        b, bank = self.b, self.bank
        root_motion_into(out_delta, self._tmp_time, b.slot_time, b.slot_clip, b.slot_rate,
                         b.slot_loop, b.weight, bank.traj, bank.clip_start, bank.clip_frames,
                         bank.clip_dt, bank.clip_wrap, self.dt)
        for src, s in self._playing():
            src.peek(self.i, self.dt, b.slot_rate[self.i, s] == 0.0)
            out_delta[self.i] += self._source_share(src, b.weight[self.i]) * src.ahead_delta[self.i]
        self._pose_slots(out_rot, out_pos, self._tmp_time, True)

    def _pose_slots(self, out_rot, out_pos, times, ahead):
        b, bank, i = self.b, self.bank, self.i
        sample_slots_into(self._tmp_rot, self._tmp_pos, bank.rel_rot, bank.rel_pos,
                          bank.clip_start, bank.clip_frames, bank.clip_dt, b.slot_clip, times)
        for src, _ in self._playing():
            st = src.ahead if ahead else src.state
            self._into_slots(src, self._tmp_rot, self._tmp_pos, st.rot[i], st.pos[i])
        blend_slots_into(out_rot, out_pos, self._tmp_rot, self._tmp_pos, b.slot_clip, b.weight)

    # ---------------------------------------------------------------- blend sources
    def _playing(self):
        """(source, first slot holding it) for the blend sources in this character's slots."""
        out = []
        for s in (0, 1):
            c = int(self.b.slot_clip[self.i, s])
            if c <= -2 and all(src.code != c for src, _ in out):
                out.append((self.views[c].source, s))
        return out

    def _source_share(self, src, weight):
        return sum(self.slot_weight(s, weight) for s in (0, 1)
                   if self.b.slot_clip[self.i, s] == src.code)

    def _into_slots(self, src, slot_rot, slot_pos, rot, pos):
        for s in (0, 1):
            if self.b.slot_clip[self.i, s] == src.code:
                slot_rot[self.i, s] = rot
                slot_pos[self.i, s] = pos

    def _prepare(self, clip):
        """A blend source about to enter: its speed spring and weights from where the
        character is (its last ground speed and turn rate)."""
        b, i = self.b, self.i
        if clip <= -2 and clip not in b.slot_clip[i]:   # one already playing keeps its own
            speed = float(np.hypot(b.last_delta[i, 0], b.last_delta[i, 1])) / self.dt
            self.views[clip].source.prepare(i, speed, float(b.heading_rate[i]))

    def _enter(self, clip, t):
        if clip <= -2:
            self.views[clip].source.enter(self.i, t)

    def advance_sources(self, inp, weight_mid):
        """Step the blend sources playing: weights from the input's speed and the steering's
        turn rate, phase into the slot times, root step added to the slots' delta."""
        b, i = self.b, self.i
        for src, s in self._playing():
            held = bool(b.slot_rate[i, s] == 0.0)
            if not held:
                src.drive(i, inp.magnitude, inp.run, float(b.heading_rate[i]), self.dt)
            src.step(i, self.dt, held)
            for k in (0, 1):
                if b.slot_clip[i, k] == src.code:
                    b.slot_time[i, k] = src.state.phase[i]
            share = self._source_share(src, weight_mid)
            d, out = src.delta[i], b.delta[i]
            out[0], out[1], out[2] = out[0] + share * d[0], out[1] + share * d[1], out[2] + share * d[2]

    def pose_sources(self):
        """The blend sources' postures (this step's weights) into their slots."""
        b, i = self.b, self.i
        for src, _ in self._playing():
            src.pose(i)
            self._into_slots(src, b.slot_rot, b.slot_pos, src.state.rot[i], src.state.pos[i])

    def units(self, info, seconds):
        """Seconds of playing time in a source's own time units (a blend's are phase units)."""
        return info.units(seconds) if isinstance(info, BlendInfo) else seconds

    def seconds(self, info, span):
        return info.seconds(span) if isinstance(info, BlendInfo) else span

    # ---------------------------------------------------------------- requests
    def request(self, state, clip, settings, loop):
        """Ask for a switch (replacing a different pending one); consumed by `trigger`."""
        p = self.pending
        if p is not None and p.state == state and p.clip == clip:
            return
        self.pending = Pending(state, clip, settings, loop)

    def cancel(self):
        self.pending = None

    def _sync_excess(self, p):
        """How long ago the pending request's sync point passed (None: not yet)."""
        sync = p.settings.sync
        if sync in ("none", "phase"):
            return 0.0
        if not p.armed:
            return None
        s = self.dominant()
        info, (t0, t1) = self.info(s), self.last_times[s]
        wrap = info.cycle if info.seamless and self.b.slot_loop[self.i, s] else None
        if sync == "foot":
            downs = info.downs
            if len(downs) == 0:
                return 0.0
            return self.seconds(info, T.first_crossed(t0, t1, downs, wrap))
        mark = info.blend["end"] if p.settings.mode == "endpose" else info.blend["blend_begin"]
        return self.seconds(info, T.crossed(t0, t1, mark, wrap))

    def trigger(self, on_switch):
        """Start the pending request if its sync point has passed, else a loop if one is due.
        `on_switch(old_state, new_state)` is called when the state changes."""
        p = self.pending
        if p is not None:
            excess = self._sync_excess(p)
            p.armed = True
            if excess is not None:
                self.pending = None
                old = self.state
                self.begin(p.clip, p.settings, excess, p.loop)
                self.state, self.time_in_state = p.state, 0.0
                if old != p.state:
                    on_switch(old, p.state)
                return
        self._loop_if_due()

    def _loop_settings(self, info):
        settings = self.machine.loop
        if settings.mode == "inertialize":
            return settings, 0.0
        window = (T.window_duration(info, info) if settings.duration == "window"
                  else float(settings.duration))
        return settings, window

    def _loop_if_due(self):
        """A looping clip that does not wrap by itself is connected to itself (crossfade or
        inertialized jump) when it nears its cycle end: the new instance enters at the same
        gait phase one cycle earlier."""
        b, i = self.b, self.i
        if self.fade is not None or not b.slot_loop[i, 0]:
            return
        info = self.info(0)
        if info.seamless:
            return
        settings, window = self._loop_settings(info)
        leave, enter = T.loop_mark(info, window)
        t0, t = self.last_times[0, 0], b.slot_time[i, 0]
        if t >= leave:
            late = t - max(leave, t0) if t0 < t else 0.0
            self.begin(info.index, settings, late, True, entry=enter + (t - leave),
                       loop_fade=True)

    def entry(self, clip, settings, late):
        """Time at which the next clip enters now, `late` seconds after its sync point: its
        begin or the shown clip's gait phase, kept before the clip's loop point."""
        b, i = self.b, self.i
        s = self.dominant()
        prev, nxt = self.info(s), self.info_of(clip)
        t_prev = b.slot_time[i, s] - self.units(prev, late)
        t = T.entry_time(prev, t_prev, nxt, settings.sync) + self.units(nxt, late)
        if not nxt.seamless:
            leave, _ = T.loop_mark(nxt, self._loop_settings(nxt)[1])
            period = nxt.cycle[1] - nxt.cycle[0]
            if t >= leave and t - period >= 0.0 and period > 0.0:
                t -= period
        elif nxt.cycle[1] > nxt.cycle[0]:
            t = nxt.cycle[0] + (t - nxt.cycle[0]) % (nxt.cycle[1] - nxt.cycle[0])
        return t

    # ---------------------------------------------------------------- switching
    def begin(self, clip, settings, late, loop, entry=None, loop_fade=False):
        """Switch to `clip` with a transition's settings, its sync point `late` s ago."""
        b, i = self.b, self.i
        nxt = self.info_of(clip)
        prev = self.info(self.dominant())
        if entry is None:
            self._prepare(clip)
            entry = self.entry(clip, settings, late)
        if settings.mode == "inertialize":
            self.set_slot(0, clip, entry, loop)
            self.clear_slot1()
            self._enter(clip, entry)
            self.inert.record(i, settings.halflife, self.dt, self)
            return
        if self.fade is None or not self._interrupt(clip, settings, loop_fade):
            if clip <= -2 and b.slot_clip[i, 0] == clip:
                b.slot_rate[i, 0] = 1.0   # one blend state per character: the kept one resumes
            else:
                duration = (T.window_duration(_windowed(prev), _windowed(nxt))
                            if settings.duration == "window" else float(settings.duration))
                self.set_slot(1, clip, entry, loop)
                self._enter(clip, entry)
                if settings.mode == "endpose":
                    b.slot_rate[i, 0] = 0.0
                self.fade = Fade(duration, settings.curve, late, 0.0, loop_fade)
                b.weight[i] = self.fade.weight()
        # whatever the switch changed at once (a held pose's stopped limbs, a late start's
        # first weight, a dropped slot) is absorbed by an offset that decays: no pop, no kink
        self.inert.record(i, settings.halflife, self.dt, self)

    def _interrupt(self, clip, settings, loop_fade):
        """A new switch while a fade runs. Back to the clip being left: reverse the fade from
        1 - w. Otherwise keep the dominant slot alone (the caller inertializes the dropped
        part) and start a fresh fade from it. True when the reversal handled it."""
        b, i = self.b, self.i
        w = b.weight[i]
        if (not loop_fade and not self.fade.loop and clip == b.slot_clip[i, 0]
                and settings.mode == "overlap" and b.slot_rate[i, 0] != 0.0):
            for arr in (b.slot_clip, b.slot_time, b.slot_rate, b.slot_loop):
                arr[i] = arr[i, ::-1].copy()
            self.last_times = self.last_times[::-1].copy()
            self.fade = Fade(float(settings.duration) if settings.duration != "window"
                             else self.fade.duration, settings.curve, 0.0, 1.0 - w)
            b.weight[i] = self.fade.weight()
            return True
        if self.dominant() == 1:
            self._promote_slot1()
        else:
            self.clear_slot1()
        return False

    # ---------------------------------------------------------------- per step
    def advance_fade(self):
        """Move the running fade on by one step; returns the mid-step weight for root motion."""
        if self.fade is None:
            return 0.0
        mid = self.fade.weight(self.fade.elapsed + 0.5 * self.dt)
        self.fade.elapsed += self.dt
        self.b.weight[self.i] = self.fade.weight()
        return mid

    def finish_fade(self):
        """A completed fade leaves slot 1 alone in slot 0."""
        if self.fade is not None and self.fade.done:
            self._promote_slot1()

    def _promote_slot1(self):
        """Slot 1's clip, time, loop and rate move into slot 0; slot 1 empties."""
        b, i = self.b, self.i
        self.set_slot(0, int(b.slot_clip[i, 1]), b.slot_time[i, 1], bool(b.slot_loop[i, 1]),
                      b.slot_rate[i, 1])
        self.last_times[0] = self.last_times[1]
        self.clear_slot1()


def _windowed(info):
    """The ClipInfo whose blend windows time a "window" transition (a blend: its main clip)."""
    return info.window_clip if isinstance(info, BlendInfo) else info

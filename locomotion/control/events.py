"""Events: what a crowd's step reports to the game's listeners, and the listeners.

    on(event, cb) / off(event, cb)        a crowd's callbacks get the character index i first
    state(previous_state, state, time)            the state changed (time: the step's start)
    footstep(foot, position, time)                a foot ("left"/"right") was planted
    clip_end(clip, time)                          a non-looping (or queued) clip finished: it
                                                  reached its end, or the slots let it go
                                                  before that (a queue moved on from it)
    transition(phase, from_state, to_state, mode, time)   "start" when a state change starts,
                                                  "end" when its crossfade is done (an
                                                  inertialized one ends as it starts; one
                                                  interrupted by the next ends then)
    notify(name, clip, clip_time, time)           playback passed a sidecar notify of a clip
                                                  (clip_time: the notify's), in either slot of
                                                  a crossfade or a blend space's member

Detection works on the step's arrays, for all characters at once, and only for the events
someone listens to (nothing runs when no one does): flags per row written by the step (the
state change, the planted feet, the switch's settings), the slots' clip times at the start
and end of the step (`watch`, inside the step, before a finished crossfade drops its clip),
and a small per-row record of the transition running. Python then calls the listeners for
the rows that have an event. When a listener raises, the others still run and the step is
complete; the first exception is raised from step/update once its events are all delivered,
the others chained to it (its __context__, in order).
"""
import inspect

import numpy as np

from ..errors import LocomotionError
from ..kernels import playback as KP
from .machine import MODES

EVENTS = {
    "state": ("previous_state", "state", "time"),
    "footstep": ("foot", "position", "time"),
    "clip_end": ("clip", "time"),
    "transition": ("phase", "from_state", "to_state", "mode", "time"),
    "notify": ("name", "clip", "clip_time", "time"),
}
FEET = ("left", "right")


class Listeners:
    """Callbacks per event, each called with (i, *args) or, registered by a Controller,
    with (*args)."""

    def __init__(self):
        self.calls = {e: [] for e in EVENTS}     # event -> [(callback, with_index)]
        self.errors = []

    def on(self, event, callback, with_index=True):
        self._check_event(event)
        if not callable(callback):
            raise LocomotionError("callback", f"must be callable, got {callback!r}")
        args = (("i",) if with_index else ()) + EVENTS[event]
        try:
            inspect.signature(callback).bind(*args)
        except TypeError:
            raise LocomotionError("callback", f"{event} listeners are called with "
                                  f"({', '.join(args)}); {callback!r} cannot take that") from None
        except ValueError:
            pass    # no signature to read (some builtins): trust it
        self.calls[event].append((callback, with_index))

    def off(self, event, callback):
        self._check_event(event)
        calls = self.calls[event]
        for k, (cb, _) in enumerate(calls):
            if cb is callback or cb == callback:
                del calls[k]
                return
        raise LocomotionError("callback", f"{callback!r} is not listening to {event!r}")

    @staticmethod
    def _check_event(event):
        if event not in EVENTS:
            raise LocomotionError("event", f"unknown event {event!r} (use "
                                  f"{', '.join(EVENTS)})")

    def wants(self, event):
        return bool(self.calls[event])

    def emit(self, event, i, *args):
        for cb, with_index in tuple(self.calls[event]):
            try:
                cb(int(i), *args) if with_index else cb(*args)
            except Exception as e:      # the others still run; raised after the step
                self.errors.append(e)

    def raise_errors(self):
        """Raise the first listener exception since the last call, the others chained."""
        if not self.errors:
            return
        errors, self.errors = self.errors, []
        for a, b in zip(errors, errors[1:]):
            a.__context__ = b
        raise errors[0]


class Watch:
    """What `dispatch` needs from inside a step: the clip ends and notifies the slots' and
    blend members' clip times passed (filled by `watch` only while someone listens)."""

    def __init__(self):
        self.clip_end = []     # (rows, clips)
        self.notify = []       # (rows, notify index)
        self.slots = None      # (clip, loop, time) of the slots after the last step

    def forget(self, s, rows):
        """The rows were reset or restored: their slots now are where they start from."""
        if self.slots is not None:
            for mine, now in zip(self.slots, (s.slot_clip, s.slot_loop, s.slot_time)):
                mine[rows] = now[rows]


def watch(crowd):
    """Inside the step, once the slots' times moved: the clips that reached their end and
    the notifies passed, per row."""
    s, store, w, L = crowd.s, crowd.store, crowd.watch, crowd.listeners
    w.clip_end.clear()
    w.notify.clear()
    t0, t1 = s.last_times[:, :, 0], s.slot_time
    clip = s.slot_clip
    if L.wants("clip_end"):
        c = np.maximum(clip, 0)
        end = (store.clip_frames[c] - 1) * store.clip_dt[c]
        done = (clip >= 0) & (s.slot_loop == 0) & (t0 < end) & (t1 >= end)
        rows, slot = np.nonzero(done)
        if rows.size:
            w.clip_end.append((rows, clip[rows, slot]))
    if L.wants("notify") and store.notify_clip.size:
        for slot in (0, 1):
            rows = np.flatnonzero(clip[:, slot] >= 0)
            if rows.size:
                c = clip[rows, slot]
                _passed(w, store, rows, c, t0[rows, slot], t1[rows, slot],
                        store.clip_wrap[c, 0], store.clip_wrap[c, 1])
        for k, src in enumerate(crowd.sources):
            _source_notifies(crowd, k, src)


def _source_notifies(crowd, k, src):
    """Notifies passed by the members of blend source k (weight > 0, not held)."""
    s, store, st = crowd.s, crowd.store, crowd.rows[k].state
    held_slot = s.slot_clip == src.code
    rows = np.flatnonzero(held_slot.any(1))
    if not rows.size:
        return
    first = np.argmax(held_slot[rows], 1)
    rows = rows[s.slot_rate[rows, first] != 0.0]
    for m, name in enumerate(src.set.names):
        c = store.index.get(name)
        if c is None or not (store.notify_clip == c).any():
            continue
        r = rows[s.src_w[rows, k, m] > 0.0]
        if r.size:
            _passed(crowd.watch, store, r, np.full(r.size, c), st.prev_times[r, m],
                    st.times[r, m], src.set.span_begin[m], src.set.span_end[m], st.wrap[r, m])


def _passed(w, store, rows, clip, t0, t1, begin, end, wrapped=None):
    """Record the notifies of `clip` (R,) in (t0, t1] (R,), or, where playback wrapped (the
    time went back, or `wrapped` (R,) says so), in (t0, end) and [begin, t1]."""
    back = (t1 < t0) if wrapped is None else wrapped
    for k in np.flatnonzero(np.isin(store.notify_clip, clip)):
        m = store.notify_t[k]
        straight = (t0 < m) & (m <= t1)
        round_the_end = ((t0 < m) & (m < end)) | ((begin <= m) & (m <= t1))
        hit = (clip == store.notify_clip[k]) & np.where(back, round_the_end, straight)
        if hit.any():
            w.notify.append((rows[hit], k))


def dispatch(crowd):
    """After the step: call the listeners of every event that happened, row by row."""
    s, L, names, now = crowd.s, crowd.listeners, crowd.state_names, crowd.time
    start = now - crowd.dt             # a switch starts the step
    if L.wants("state"):
        for r in np.flatnonzero(s.changed):
            L.emit("state", r, names[s.prev_state[r]], names[s.state[r]], start)
    if L.wants("transition"):
        _transitions(crowd, L, names, start, now)
    if L.wants("footstep"):
        who, foot = np.nonzero(s.planted)
        ankles = np.asarray(crowd.store.feet)
        for r, f in zip(who, foot):
            L.emit("footstep", r, FEET[f], s.world_pos[r, ankles[f]].copy(), now)
    infos = crowd.store.infos
    if L.wants("clip_end"):
        _let_go(crowd)
    for rows, clips in crowd.watch.clip_end:
        for r, c in zip(rows, clips):
            L.emit("clip_end", r, infos[c].name, now)
    for rows, k in crowd.watch.notify:
        st = crowd.store
        for r in rows:
            L.emit("notify", r, st.notify_name[k], infos[st.notify_clip[k]].name,
                   float(st.notify_t[k]), now)
    crowd.watch.clip_end.clear()
    crowd.watch.notify.clear()


def _let_go(crowd):
    """Non-looping clips the slots held after the last step, short of their end, that are
    in neither slot now: they finished there (a queued clip connected to the next)."""
    s, store, w = crowd.s, crowd.store, crowd.watch
    now = (s.slot_clip.copy(), s.slot_loop.copy(), s.slot_time.copy())
    before, w.slots = w.slots, now
    if before is None:
        return
    clip, loop, t = before
    c = np.maximum(clip, 0)
    short = (clip >= 0) & (loop == 0) & (t < (store.clip_frames[c] - 1) * store.clip_dt[c])
    gone = short & (clip != now[0][:, :1]) & (clip != now[0][:, 1:])
    rows, slot = np.nonzero(gone)
    reached = {(r, c) for rr, cc in w.clip_end for r, c in zip(rr.tolist(), cc.tolist())}
    keep = [k for k, (r, c) in enumerate(zip(rows.tolist(), clip[rows, slot].tolist()))
            if (r, c) not in reached]
    if keep:
        w.clip_end.append((rows[keep], clip[rows[keep], slot[keep]]))


def _transitions(crowd, L, names, start, now):
    """Start and end of state changes; s.transition (N, 4) holds the one running (active,
    from, to, mode)."""
    s, tr = crowd.s, crowd.s.transition
    for r in np.flatnonzero(s.changed | (tr[:, 0] != 0)):
        if tr[r, 0] and (s.changed[r] or s.fade[r, 0] == 0.0):
            tr[r, 0] = 0
            L.emit("transition", r, "end", names[tr[r, 1]], names[tr[r, 2]], MODES[tr[r, 3]],
                   now)
        if s.changed[r]:
            mode = int(crowd.tables.settings[s.rec[r] - 1, KP.S_MODE]) if s.rec[r] else \
                KP.INERTIALIZE
            old, new = int(s.prev_state[r]), int(s.state[r])
            L.emit("transition", r, "start", names[old], names[new], MODES[mode], start)
            if s.fade[r, 0] != 0.0:
                tr[r] = 1, old, new, mode
            else:
                L.emit("transition", r, "end", names[old], names[new], MODES[mode], now)

"""Crowd: the whole controller step for N characters as arrays (the Controller is a crowd of
one).

    from locomotion import ClipLibrary, Crowd
    crowd = Crowd(ClipLibrary.builtin(), 1000, hz=60)
    pose = crowd.update(frame_dt, move, run)     # move (N, 2), run (N,) bool; WorldPose (N, J, ...)

A step is a fixed list of kernel calls whatever N is (per-character Python work is none; a
blend-space state adds a few batched calls per source):
  1. input and state machine  steering, conditions, the compiled machine, queues, due switches
                              (kernels/playback.py), blend sources prepared and entered,
                              switches inertialized (offsets recorded for the rows that
                              switch), fades advanced, the input magnitude's cadence
                              and stride (control/analog.py), root motion, the motion
                              root moved
  2. sample                   both slots' clips (blend sources: their N-way blends; a
                              direction blend every row plays is posed as it steps, in 1)
  3. blend                    the slots' crossfade
  4. inertialize              offsets decayed (snapped to 0 once negligible) and added
  5. connect                  placed in the world: yaw and ground translation only (and
                              the facing-locked direction blends' orientation warp:
                              kernels/warp.py; its root turn is applied in stage 1)
  6. layers                   pose layers, the lean into turns (kernels/lean.py; the
                              machine's "lean") and look-at on the placed posture
                              (kernels/layers.py; rows with no layer on and no look-at skip it)
  7. fk                       world joint transforms (FK alone)
  8. foot lock                slowed strides warped (control/analog.py: the feet moved, or
                              with foot locking off the legs solved), planted feet held,
                              legs re-solved (ik/foot_lock.py); on
                              uneven ground (`ground=fn`) the ground is sampled once for
                              all characters, the pose raised onto it (control/
                              ground_follow.py) and the feet planted on it
then the step is published (completed fades, clocks, contacts, footsteps, state events).
`stage_seconds` holds the time each stage took in the last step (the profiler reads it).

Selecting characters: methods that act on some characters take `i`, an int, a slice, an index
array or a bool mask; array arguments are per selected row.

Layers and look-at (kernels/layers.py): `play_layer(i, name, clip, fade)`, `stop_layer`,
`set_layer_weight(i, name, w)` on the machine's layers; `look_at(i, targets, weight)`.

The game owns its characters: `teleport`, `correct` (control/placement.py), `set_play_rate`,
the readouts (`root_velocity`, `root_delta`, `render_root`, `local_pose`), `save` / `restore`
(control/snapshot.py: the per-character arrays live in one buffer) and events (`on`, `off`,
control/events.py: detected on the step's arrays while someone listens).
"""
import math
import time
from types import SimpleNamespace

import numba
import numpy as np

from ..errors import LocomotionError
from ..analysis.body_parts import BodyParts
from ..ik.foot_lock import FootLock
from ..kernels import layers as KL
from ..kernels import lean as KLean
from ..kernels import pipeline as P
from ..kernels import playback as KP
from ..kernels import rows as KR
from ..kernels import warp as KW
from ..kernels import bound as KB
from ..kernels import sources as KSrc
from ..kernels import switch as KSw
from ..kernels.sample import render_into
from ..kernels import travel as KT
from ..kernels import fk as fk_module
from ..kernels.fk import fk_into
from ..library import ClipLibrary
from . import events, placement, snapshot
from .analog import Analog
from .blend_state import SourceRows
from .ground_follow import GroundFollow
from .machine import Machine
from .state import QUEUE_SIZE, CrowdState, identity
from .store import ClipStore
from ..validation import boolean, integer, number, shown

MAX_MOVE = 1e6            # a move component beyond this is an error, not a direction
MAX_COORD = 1e9            # metres or radians: beyond this a position or yaw is nonsense
MAX_STEPS_PER_UPDATE = 8   # 60 Hz: frames longer than 133 ms lose the excess time
PARALLEL_MIN = 256         # characters from which the prange twins beat thread dispatch
STAGES = ("input_machine", "sample", "blend", "inertialize", "connect", "layers", "fk",
          "foot_lock")
LOOK_YAW_LIMIT_DEG, LOOK_PITCH_LIMIT_DEG = 70.0, 40.0   # the look-at chain's turn in total
LOOK_HALFLIFE = 0.1        # s: the look-at's easing in, out and after a moving target
LEAN_PELVIS_SHARE = 0.6    # of the lean, tilting the legs with it; the spine bends the rest
FOOTSTEP_STEPS = 600       # footsteps() keeps at most this many steps of footsteps
MIN_PLAY_RATE, MAX_PLAY_RATE = 0.25, 2.0
WARP_HALFLIFE = 0.1        # s: the orientation warp's easing
MAX_WARP_DEG = 45.0        # the most the lower body turns away from the chest
_WARP_LIMIT = np.radians(MAX_WARP_DEG)
PLAY_VIEWS = 64            # counts of rows playing the sources whose views are kept


class WorldPose:
    """A posture in the world: positions (..., J, 3) metres Y up, rotations (..., J, 4) w x y z
    (a leading N axis for a crowd), and the motion root it stands on: root_position (..., 3)
    and heading (...) wrapped to (-pi, pi] (None when not given)."""
    __slots__ = ("positions", "rotations", "root_position", "heading")

    def __init__(self, positions, rotations, root_position=None, heading=None):
        self.positions, self.rotations = positions, rotations
        self.root_position, self.heading = root_position, heading

    def __repr__(self):
        return f"WorldPose(positions={self.positions.shape}, rotations={self.rotations.shape})"


class FixedStep:
    """The fixed-step accumulator of `update`: whole steps of dt from the frame times, at
    most MAX_STEPS_PER_UPDATE per frame (a longer frame drops the rest of its time: the game
    slows down instead of spiralling into ever longer frames)."""

    def __init__(self, dt):
        self.dt, self.accumulator = dt, 0.0

    def steps(self, frame_dt):
        """How many steps this frame runs."""
        ok = frame_dt.__class__ is float and 0.0 <= frame_dt < math.inf   # (the usual case)
        self.accumulator += frame_dt if ok else number(frame_dt, "dt", 0.0,
                                                       what="a time in seconds")
        n = 0
        while self.accumulator >= self.dt and n < MAX_STEPS_PER_UPDATE:
            self.accumulator -= self.dt
            n += 1
        if n == MAX_STEPS_PER_UPDATE:
            self.accumulator = min(self.accumulator, self.dt)
        return n

    @property
    def alpha(self):
        """Where the frame lies between the last two steps (0..1)."""
        return self.accumulator / self.dt


def check_rate(hz, where="hz"):
    return number(hz, where, 1.0, 1000.0, what="a step rate")


class Crowd:
    """N characters on one library and machine, stepped together at a fixed rate."""

    def __init__(self, library, n, hz=60, machine=None, transition=None, footlock=True,
                 threads=None, ground=None):
        if not isinstance(library, ClipLibrary):
            raise LocomotionError("library", f"must be a ClipLibrary, got {shown(library)}")
        integer(n, "n", 1, what="a number of characters")
        if threads is not None:
            threads = integer(threads, "threads", 1, numba.config.NUMBA_NUM_THREADS,
                              what="a thread count")
        self.hz = check_rate(hz)
        self.dt = 1.0 / self.hz
        self.n, self.threads = int(n), threads
        self.library = library
        self.store = store = ClipStore.of(library)
        self.skeleton = store.skeleton
        machine = machine if isinstance(machine, Machine) else Machine.load(machine)
        self.machine = machine.with_mode(transition) if transition else machine
        named = store.sources(self.machine) if any(
            s.blend is not None for s in self.machine.states.values()) else {}
        self._named = named
        self.sources = tuple(dict.fromkeys(named.values()))   # blend source k has code -2 - k
        self.tables = self.machine.compile(self._clip_of)
        # some state the library plays is steered by its clip (its turn scaled: scale_turn_into)
        self._clip_steered = bool(((self.tables.state_steer == KP.STEER_CLIP)
                                   & (self.tables.state_clip != KP.EMPTY)).any())
        self.state_names = self.tables.state_names
        init = self.tables.state_clip[self.tables.initial]
        if init == KP.EMPTY:
            raise LocomotionError("machine.initial", f"the library has no clip for state "
                                  f"{self.machine.initial!r}")
        self._source_tables()
        self._P = self.tables.param.shape[0]
        self._trigger_cols = self.tables.triggers
        self._triggers = _columns(self._trigger_cols)
        self._footlock = boolean(footlock, "footlock")
        # rows are independent, so the parallel twins give the same bits for any thread count
        self.parallel = self.n >= PARALLEL_MIN and threads != 1
        self.k = _kernels(self.parallel)
        self.foot_lock = FootLock.for_controller(library, self.n, self.parallel)   # None: no legs
        # uneven ground (None: the flat floor y = 0, on the flat code path)
        self.ground = ground
        feet = None
        if self.footlock and self.foot_lock is not None:
            feet = (self.foot_lock.leg_joints[:, 2], self.foot_lock.toes)
        body = None if feet is None else self.foot_lock.body
        self.ground_follow = None if ground is None else GroundFollow(ground, self.n, feet, body)
        self._parents = np.ascontiguousarray(self.skeleton.parents)
        J = self.skeleton.num_joints
        self._layer_tables(J)
        self._warp_tables()
        self._lean_tables()
        self.s = CrowdState(self.n, J, len(self.sources), self._K, self._P, len(self.layer_names))
        self.rows = [SourceRows(src, self.n) for src in self.sources]
        self.layout = snapshot.Layout(self)    # the per-character arrays, in one buffer
        self._weight_views = [_contiguous(self.s.src_w[:, k, :len(src.set.names)])
                              for k, src in enumerate(self.sources)]
        self.listeners, self.watch = events.Listeners(), events.Watch()
        self._watching = False     # someone listens to clip_end or notify
        self._listening = False    # someone listens at all
        self.stage_seconds = dict.fromkeys(STAGES + ("total",), 0.0)
        self._no_facing = np.full(self.n, np.nan)
        self._scaled_rate = np.zeros((self.n, 2))   # root motion's slot rates x play rates
                                                    # (x cadences: Analog.scales writes it)
        self._switching = None     # _record's buffers (_switch_buffers)
        self._source_buffers()
        self._bind_decide()
        self._look_scratch = None   # (N, P, 4 / 3) the look-at chain's world transforms
        # some layer or look-at may be on (set by play_layer, look_at, restore; cleared by the
        # layer stage once it finds none): an idle stage costs one attribute test
        self._layering = True
        self._rated = False        # some play rate is not 1
        self._warping = False      # some warp or its rate may be non-zero (set by restore)
        self.analog = Analog.of(self)   # None: no walk to scale speeds from
        self._analog = False       # some character is slowed by its input's magnitude
        self._walled = False       # some character was pushed back by a correction
        self._hidden = True        # some teleport's hidden step may be left (s.hidden_step)
        self._matching = bool(self.store.matched.any())   # the library has starts or stops
        self._footsteps = []
        self._feet = np.array(self.store.feet, np.int64)     # (left, right) ankle joints
        self._locked = np.zeros((self.n, 2), np.bool_)      # the feet the foot lock holds
        self.keeps_footsteps = True    # False: footsteps() stays empty (a Controller's events)
        self.steps, self.time = 0, 0.0
        self.clock = FixedStep(self.dt)
        self._warm_up()
        self.reset(slice(None))

    # ---------------------------------------------------------------- setup
    def _clip_of(self, name):
        """What plays a state: a store clip, a blend source's code, or None (unavailable)."""
        s = self.machine.states[name]
        if s.blend is not None:
            src = self._named.get(name)
            if src is not None:
                return src.code
            return self.store.by_role(s.role) if s.role else None
        return self.store.by_role(s.role) if s.role else self.store.index.get(s.clip)

    def _source_tables(self):
        """The blend sources' tables padded to one shape for the kernels."""
        S = len(self.sources)
        self._K = K = max([len(s.set.names) for s in self.sources] + [1])
        M = max([s.seg_duration.shape[1] for s in self.sources] + [1])
        self.src_f = np.zeros((max(S, 1), K, KP.F_COLUMNS))
        self.src_seg = np.zeros((max(S, 1), K, M))
        self.src_period = np.ones(max(S, 1))
        for k, src in enumerate(self.sources):
            m = len(src.set.names)
            self.src_f[k, :m] = src.member_table
            self.src_seg[k, :m, :src.seg_duration.shape[1]] = src.seg_duration
            self.src_period[k] = src.period
        for a in (self.src_f, self.src_seg, self.src_period):
            a.flags.writeable = False

    def _layer_tables(self, J):
        """The machine's layers as the layer kernel's tables (masks resolved on this
        skeleton), and the look-at chain."""
        layers = self.machine.layers
        self.layer_names = tuple(l.name for l in layers)
        L = max(len(layers), 1)
        self.layer_masks = np.zeros((L, J), np.uint8)
        self.layer_modes = np.zeros(L, np.int64)
        self._layer_default = np.ones(L)
        feet = self.store.feet_of(self.library.by_role("walk") or self.library.by_role("idle")
                                  or next(iter(self.library.clips.values())))
        try:
            self.body = BodyParts(self.skeleton, ((feet[0], -1), (feet[1], -1)))
        except LocomotionError:
            self.body = None     # no legs and pelvis: no masks by body part, no look-at
        for k, layer in enumerate(layers):
            where = f"machine.layers[{k}].mask"
            if self.body is None:
                raise LocomotionError(where, "this library's skeleton has no legs to find "
                                      "its body parts from")
            self.layer_masks[k] = self.body.mask(list(layer.mask), where)
            self.layer_masks[k, 0] = 0      # the root carries the placement
            self.layer_modes[k] = KL.MODES.index(layer.mode)
            self._layer_default[k] = layer.weight
        if self.body is not None:
            self.look_path = np.ascontiguousarray(self.body.path[:np.flatnonzero(
                self.body.path == self.body.look_chain[-1])[0] + 1])
            chain = len(self.body.look_chain)
            self.look_from = len(self.look_path) - chain
            self.look_unit = 2.0 / (chain * (chain + 1))   # joint m of the chain turns m units
            self.look_forward = np.ascontiguousarray(self.body.forward)
        self.look_limits = np.radians([LOOK_YAW_LIMIT_DEG, LOOK_PITCH_LIMIT_DEG])
        for a in (self.layer_masks, self.layer_modes):
            a.flags.writeable = False

    def _warp_tables(self):
        """Orientation warping (kernels/warp.py) for the direction blends: the pelvis (joint
        0) and the spine up to the chest; None when nothing here is warped."""
        self._direction_sources = [k for k, src in enumerate(self.sources) if src.space is None]
        self._warp_chain = None
        if self._direction_sources and self.body is not None and self.body.pelvis == 0:
            path = self.body.path
            self._warp_chain = np.ascontiguousarray(path[:np.flatnonzero(
                path == self.body.chest)[0] + 1])
            self._warp_target = np.zeros(self.n)
            self._warp_delta = np.zeros((self.n, 3))

    def _source_buffers(self):
        """Which rows play each blend source this step (`_find_playing`): KSrc.playing_into's
        outputs, read as the leading part of each source's row."""
        S, N = len(self.sources), self.n
        self._play_rows, self._go_rows, self._go_first = (
            np.zeros((max(S, 1), N), np.int64) for _ in range(3))
        self._play_held = np.zeros((max(S, 1), N, 2), np.bool_)
        self._play_counts = np.zeros((S, 2), np.int64)
        self._nobody = [_NOT_PLAYING] * S
        self._plays = self._goes = self._nobody
        self._play_views = {}       # `_find_playing`'s views by counts
        self._posed = []            # sources posed by `_advance_sources` this step
        self._sourcing = False      # some row plays a source this step (`_find_playing`)
        self._directions = np.zeros(N)    # a direction blend's move directions (scratch)
        self._whole = True    # a source every row plays goes in one call (warm-up: both ways)
        self._deadzone = float(self.tables.steering[KP.ST_DEADZONE])

    def _lean_tables(self):
        """The lean's chain (the root .. the pelvis .. the chest) and each joint's share of
        the roll; no lean without the machine's "lean" or a body to find the spine of."""
        self._lean = None if self.body is None else self.machine.lean
        if self._lean is None:
            return
        P, pelvis = self.skeleton.parents, self.body.pelvis
        below = [pelvis]
        while P[below[-1]] >= 0:
            below.append(int(P[below[-1]]))
        spine = [int(j) for j in self.body.path[1:] if self.body.parts["spine"][j]]
        self.lean_chain = np.array(below[::-1] + spine, np.int64)
        self.lean_pelvis_at = len(below) - 1
        self.lean_shares = np.zeros(len(self.lean_chain))
        self.lean_shares[self.lean_pelvis_at] = LEAN_PELVIS_SHARE if spine else 1.0
        self.lean_shares[len(below):] = (1.0 - LEAN_PELVIS_SHARE) / max(len(spine), 1)
        for a in (self.lean_chain, self.lean_shares):
            a.flags.writeable = False

    def _bind_decide(self):
        """decide's arguments (and decide_switch's): arrays that stay put once the layout
        has re-homed them (only the SWAPPED pairs trade names, and none is here), so the
        step does not look up some sixty attributes for them."""
        s, t, store = self.s, self.tables, self.store
        self._decide_args = (
            s.go, s.go_late, s.go_entry, s.prep, s.state, s.time_in_state, s.resume, s.pend,
            s.pend_armed, s.queue, s.queue_head, s.queue_len, s.conds, s.heading_step,
            s.heading_rate, s.fade, s.slot_clip, s.slot_time, s.slot_loop, s.weight,
            s.last_times, s.root_yaw, s.move, s.run, s.facing, store.table, store.downs_packed,
            t.settings, t.tr, t.tr_from, t.tr_min, t.state_clip, t.state_steer, t.steering,
            self.src_f, s.src_w, self.src_seg, self.src_period, s.params, t.param, t.cmp,
            t.state_loop, s.latch, s.cut, s.cancel, s.contacts, s.last_delta, store.clip_turn,
            s.turn_scale, self.dt)
        self._decide_switch_args = self._decide_args + (
            self._trigger_cols, s.rec, s.enter_src, s.changed, s.prev_state, s.fade_curve,
            s.slot_rate, t.loop_settings, s.play_fade)
        # serial: one struct to unbox per step instead of 59 arrays (kernels/bound.py), which
        # finds the rows playing the sources too
        self._decide_bound = None if self.parallel else KB.bind_decide(
            *self._decide_switch_args, self._play_rows, self._play_held, self._go_rows,
            self._go_first, self._play_counts)

    def _warm_up(self):
        """Run the step (every kernel, a switch included) once on this crowd's buffers, so
        no JIT compile (or cache load) lands mid-frame; `reset` then starts over."""
        self.reset(slice(None))
        go = np.zeros((self.n, 2))
        go[:, 1] = 1.0
        for k in range(3):
            self._step(go, np.full(self.n, k == 2), np.full(self.n, np.nan))
        self._step(0.5 * go, np.full(self.n, False), np.full(self.n, np.nan))   # a slow stride
        if self.sources:    # facing held while moving sideways: a direction blend's kernels
            side = np.zeros((self.n, 2))
            side[:, 0] = 1.0
            for k in range(3):    # the calls for some rows, then those for every row
                self._whole = k == 2
                self._step(side, np.full(self.n, False), np.zeros(self.n))
        if self.layer_names or self.body is not None:    # compile the layer stage's kernels
            s = self.s
            s.look_goal[0] = 1.0
            s.layer_clip[0, 0] = 0 if self.layer_names else -1
            self._step(go, np.full(self.n, False), np.full(self.n, np.nan))
        self.render_pose(0.5)
        self.footsteps()
        # the bookkeeping kernels the steps may not have reached (none planted, none switched)
        s = self.s
        KR.footsteps(s.planted, s.world_pos, self._feet)
        KR.switch_rows(s.rec, s.enter_src, s.slot_clip)
        if self.foot_lock is not None:
            self.foot_lock.locked_into(self._locked)
        rows_of(np.zeros((1, 2)), (1, 2), "move", MAX_MOVE, broadcast=False)

    # ---------------------------------------------------------------- selection helpers
    def _rows(self, i):
        """Row indices (R,) of a selection: int, slice, index array or bool mask."""
        if isinstance(i, slice):
            return np.arange(self.n)[i]
        a = np.asarray(i)
        if a.dtype == np.bool_:
            if a.shape != (self.n,):
                raise LocomotionError("i", f"a mask must have shape ({self.n},), got {a.shape}")
            return np.flatnonzero(a)
        if not np.issubdtype(a.dtype, np.integer) or a.ndim > 1:
            raise LocomotionError("i", f"must be an int, a slice, an index array or a bool "
                                  f"mask, got {i!r}")
        a = a.reshape(-1)
        if ((a < -self.n) | (a >= self.n)).any():
            raise LocomotionError("i", f"index out of range for {self.n} characters")
        return np.unique(a % self.n) if a.size > 1 else a % self.n

    # ---------------------------------------------------------------- public API
    def reset(self, i, position=(0.0, 0.0, 0.0), heading=0.0):
        """Start the selected characters over in the initial state at ground positions
        ((3,) or (R, 3); y is ignored) and headings (scalar or (R,))."""
        rows = self._rows(i)
        R = len(rows)
        pos = rows_of(position, (R, 3), "position", MAX_COORD)
        yaw = rows_of(heading, (R,), "heading", MAX_COORD)
        s, t = self.s, self.tables
        fresh = CrowdState(1, self.skeleton.num_joints, len(self.sources), self._K,
                           self._P, len(self.layer_names))
        rate = s.play_rate[rows].copy()        # a setting of the character, not its state
        for name, a in s.arrays():
            a[rows] = getattr(fresh, name)[0]
        s.play_rate[rows] = rate
        s.params[rows] = t.param[:, KP.PT_DEFAULT]
        s.layer_weight[rows] = self._layer_default
        s.root_pos[rows, 0], s.root_pos[rows, 2] = pos[:, 0], pos[:, 2]
        s.root_pos[rows, 1] = placement.ground_height(self, pos[:, 0], pos[:, 2])
        s.root_yaw[rows] = yaw
        s.prev_root_pos[rows], s.prev_root_yaw[rows] = s.root_pos[rows], yaw
        s.state[rows] = s.resume[rows] = t.initial
        clip = int(t.state_clip[t.initial])
        if clip <= -2:        # a blend space: prepared at rest, entered at its begin
            k = -2 - clip
            w = self._weights(k, rows)
            self.sources[k].prepare(self.rows[k], rows, w, np.zeros(R), np.zeros(R),
                                    np.zeros(R))
            self._keep_weights(k, rows, w)
            begin = self._source_begin(k, rows)
            self.sources[k].enter(self.rows[k], rows, w, begin)
        else:
            c = self.store.infos[clip]
            begin = c.blend["begin"] if c.locomotion else c.cycle[0]
        s.slot_clip[rows, 0] = clip
        s.slot_time[rows, 0] = begin
        s.slot_loop[rows, 0] = 1
        s.last_times[rows, 0, 0] = begin
        s.last_times[rows, 0, 1] = begin
        self._pose_rows(rows)
        self.settle_ground(rows)
        if self.foot_lock is not None:
            self.foot_lock.reset(rows)
        self._labels()
        s.contacts[rows] = s.labels[rows]
        self.watch.forget(s, rows)
        if R == self.n:
            self.steps, self.time = 0, 0.0
            self.clock.accumulator = 0.0
            self._footsteps.clear()

    def ground_under_root(self, i):
        """(R,) heights of the ground under the selected characters' motion roots (0 on the
        flat floor): where a character placed there stands."""
        rows = self._rows(i)
        if self.ground_follow is None:
            return np.zeros(len(rows))
        return self.ground_follow.under(self.s.root_pos[rows][:, ::2])

    def settle_ground(self, rows):
        """Stand the rows' posed characters (their y as placed by `_pose_rows`, on y = 0, or
        as they stood) on the ground at the level a step gives them, previous pose
        included, with nothing left to ease in: after a reset (and a teleport)."""
        if self.ground_follow is None or not len(rows):
            return
        s = self.s
        y = self.ground_follow.settle(s, rows) - s.root_pos[rows, 1]
        s.root_pos[rows, 1] += y
        s.local_pos[rows, 0, 1] += y
        s.world_pos[rows, :, 1] += y[:, None]
        s.prev_world_pos[rows, :, 1] += y[:, None]

    def _follow_ground(self):
        """The foot lock's ground hook: the pose raised onto the ground, the feet's ground."""
        lock = self.foot_lock
        keep = lock.keep
        if not lock.primed.all():
            # at a character's first step its feet in contact start locked
            keep = np.where(lock.primed[:, None] == 0, self.s.labels, keep)
        return self.ground_follow.step(self.s, lock.corr, lock.corr_vel, keep, self.dt,
                                       lock.drop, lock.drop_vel)

    def _source_begin(self, k, rows):
        """The blend-window begin (phase) of source k at the rows' weights."""
        w = self.s.src_w[rows, k] * self.src_f[k, :, KP.F_SYNCED]
        return self.src_f[k, np.argmax(w, 1), KP.F_BEGIN]

    def queue(self, i, clip_or_role):
        """Play a clip (name or role) next for the selected characters, after what they have
        queued; consumed on the next step."""
        c = self.store.find(clip_or_role, "queue")
        rows = self._rows(i)
        s = self.s
        if (s.queue_len[rows] >= QUEUE_SIZE).any():
            raise LocomotionError("queue", f"at most {QUEUE_SIZE} clips can wait in a queue")
        slot = (s.queue_head[rows] + s.queue_len[rows]) % QUEUE_SIZE
        s.queue[rows, slot] = c
        s.queue_len[rows] += 1

    def play(self, i, clip_or_role, interrupt=True, fade=0.2):
        """Start a clip (name or role) on the next step for the selected characters, from
        whatever they play (queued clips are dropped): crossfaded over `fade` s, or
        inertialized when the machine's transitions are; the machine's state resumes when
        it ends (at its blend window). interrupt=False queues it instead (`queue`)."""
        if not boolean(interrupt, "interrupt"):
            return self.queue(i, clip_or_role)
        c = self.store.find(clip_or_role, "play")
        f = number(fade, "fade", 0.0, 10.0, what="a fade in seconds")
        rows = self._rows(i)
        s = self.s
        s.queue_len[rows] = 0
        s.queue[rows, s.queue_head[rows]] = c
        s.queue_len[rows] = 1
        s.cut[rows], s.cancel[rows], s.play_fade[rows] = 1, 0, f

    def cancel(self, i):
        """Stop the selected characters' queued and played clips (and a one-shot state):
        on the next step the machine's state returns, with a transition."""
        rows = self._rows(i)
        self.s.cut[rows], self.s.cancel[rows] = 0, 1

    def set(self, i, name, values):
        """Set a machine parameter (`parameters` in the machine file) for the selected
        characters: a bool or float, one or one per selected row (triggers: `trigger`)."""
        p, kind = self._parameter(name)
        if kind == "trigger":
            raise LocomotionError(name, "is a trigger: fire it with trigger(i, name)")
        rows = self._rows(i)
        a = np.asarray(values)
        if kind == "bool":
            if a.dtype != np.bool_:
                raise LocomotionError(name, f"is a bool parameter: give True/False (or one "
                                      f"per selected character), got {shown(values)}")
            try:
                a = np.broadcast_to(a, (len(rows),))
            except ValueError:
                raise LocomotionError(name, f"must be one value or {len(rows)}, got shape "
                                      f"{a.shape}") from None
            self.s.params[rows, p] = a
        else:
            self.s.params[rows, p] = rows_of(values, (len(rows),), name, MAX_COORD)

    def trigger(self, i, name):
        """Fire a trigger parameter for the selected characters: it holds until the
        transition it enables is chosen, or to the end of the next step."""
        p, kind = self._parameter(name)
        if kind != "trigger":
            raise LocomotionError(name, f"is a {kind} parameter, not a trigger: use set()")
        self.s.params[self._rows(i), p] = 1.0

    def parameter(self, name):
        """(N,) the characters' values of a machine parameter (a copy)."""
        p, kind = self._parameter(name)
        v = self.s.params[:, p].copy()
        return v if kind == "float" else v != 0.0

    def _parameter(self, name):
        params = self.machine.parameters
        if not isinstance(name, str) or name not in params:
            raise LocomotionError("parameter", f"unknown parameter {name!r} (the machine has: "
                                  f"{', '.join(params) or 'none'})")
        return list(params).index(name), params[name].type

    # ---------------------------------------------------------------- layers and look-at
    def _layer(self, name):
        if name not in self.layer_names:
            raise LocomotionError("layer", f"no layer {name!r} in the machine (layers: "
                                  f"{', '.join(self.layer_names) or 'none'})")
        return self.layer_names.index(name)

    def play_layer(self, i, name, clip, fade=0.2, loop=True):
        """Play a clip (name or role) on the selected characters' layer `name`, fading in
        over `fade` seconds from its start; it loops unless `loop` is False (a one-shot
        fades out by its end)."""
        l, c = self._layer(name), self.store.find(clip, "clip")
        fade = number(fade, "fade", 0.0, 10.0, what="a fade in seconds")
        rows = self._rows(i)
        s = self.s
        s.layer_clip[rows, l] = c
        s.layer_time[rows, l] = -self.dt      # the step advances it to 0 first
        s.layer_fade[rows, l] = 0.0
        s.layer_fade_rate[rows, l] = 1.0 / fade if fade > 0 else np.inf
        s.layer_loop[rows, l] = boolean(loop, "loop")
        self._layering = True

    def stop_layer(self, i, name, fade=0.2):
        """Fade the selected characters' layer `name` out over `fade` seconds."""
        l = self._layer(name)
        fade = number(fade, "fade", 0.0, 10.0, what="a fade in seconds")
        rows = self._rows(i)
        on = rows[self.s.layer_clip[rows, l] >= 0]
        self.s.layer_fade_rate[on, l] = -1.0 / fade if fade > 0 else -np.inf

    def set_layer_weight(self, i, name, w):
        """The selected characters' weight (scalar or (R,), 0..1) of layer `name`."""
        l, rows = self._layer(name), self._rows(i)
        a = rows_of(w, (len(rows),), "weight", 1.0)
        if (a < 0).any():
            raise LocomotionError("weight", "must be from 0 to 1")
        self.s.layer_weight[rows, l] = a

    def look_at(self, i, targets, weight=1.0):
        """Turn the selected characters' upper spine, neck and head toward world points
        ((3,) or (R, 3)), eased in; None releases them (eased out). The chain turns at most
        LOOK_YAW_LIMIT_DEG / LOOK_PITCH_LIMIT_DEG in total: a target beyond is clamped to
        the limit on the side it went past, never flipped."""
        rows = self._rows(i)
        if self.body is None:
            raise LocomotionError("look_at", "this library's skeleton has no legs to find its "
                                  "spine and head from")
        s = self.s
        if targets is None:
            s.look_goal[rows] = 0.0
            return
        self._layering = True
        s.look_target[rows] = rows_of(targets, (len(rows), 3), "target", MAX_COORD)
        w = rows_of(weight, (len(rows),), "weight", 1.0)
        if (w < 0).any():
            raise LocomotionError("weight", "must be from 0 to 1")
        s.look_goal[rows] = w

    def step(self, move, run, facing=None):
        """One fixed step for every character: move (N, 2) desired ground velocity direction
        (x, z), magnitude 0..1 (longer is clamped); run (N,) bool; facing (N,) yaw to keep,
        NaN for none. Then the events (a listener's exception is raised once all ran)."""
        m, r, f = self._inputs(move, run, facing)
        self.advance(m, r, f)
        self.listeners.raise_errors()

    def update(self, dt, move, run, facing=None):
        """Advance the wall-clock dt in fixed steps; the pose between the last two steps."""
        n = self.clock.steps(dt)
        if n:
            inputs = self._inputs(move, run, facing)
            for _ in range(n):
                self.advance(*inputs)
            self.listeners.raise_errors()
        return self.render_pose(self.clock.alpha)

    def advance(self, move, run, facing):
        """One step on checked inputs and its events delivered; listeners' exceptions are
        kept for `listeners.raise_errors()` (step and update raise them)."""
        self._step(move, run, facing)
        if self._listening:
            events.dispatch(self)

    # ---------------------------------------------------------------- events
    def on(self, event, callback):
        """Call callback(i, ...) on an event of character i (control/events.py: state,
        footstep, clip_end, transition, notify); refused at once if the event is unknown or
        callback cannot take its arguments."""
        self.listen(event, callback, True)

    def off(self, event, callback):
        """Stop calling a callback registered with `on`."""
        self.listeners.off(event, callback)
        self._listened()

    def listen(self, event, callback, with_index):
        self.listeners.on(event, callback, with_index)
        self._listened()

    def _listened(self):
        L = self.listeners
        self._watching = L.wants("clip_end") or L.wants("notify")
        self._listening = any(L.wants(e) for e in events.EVENTS)

    def render_pose(self, alpha):
        """The world pose interpolated between the last two steps (0: the previous one),
        with its motion root (`render_root`)."""
        s = self.s
        rot, pos = np.empty_like(s.world_rot), np.empty_like(s.world_pos)
        root, heading = np.empty((self.n, 3)), np.empty(self.n)
        render_into(rot, pos, root, heading, s.prev_world_rot, s.prev_world_pos, s.world_rot,
                    s.world_pos, s.prev_root_pos, s.root_pos, s.prev_root_yaw, s.root_yaw,
                    _alpha(alpha))
        return WorldPose(pos, rot, root, heading)

    def render_root(self, alpha):
        """(positions (N, 3), headings (N,)) of the motion roots between the last two steps,
        interpolated as `render_pose` is (positions lerped, headings the short way round),
        headings wrapped to (-pi, pi]."""
        s, a = self.s, _alpha(alpha)
        if self.n == 1:     # the same arithmetic on floats: a tenth of the numpy calls' cost
            b = 1.0 - a
            pos = np.array([[b * p + a * r for p, r in zip(s.prev_root_pos[0].tolist(),
                                                           s.root_pos[0].tolist())]])
            was = float(s.prev_root_yaw[0])
            turn = placement.wrap_yaw(float(s.root_yaw[0]) - was)
            return pos, np.array([placement.wrap_yaw(was + a * turn)])
        pos = (1.0 - a) * s.prev_root_pos + a * s.root_pos
        turn = placement.wrap_heading(s.root_yaw - s.prev_root_yaw)
        return pos, placement.wrap_heading(s.prev_root_yaw + a * turn)

    # ---------------------------------------------------------------- the game moves them
    def teleport(self, i, position, heading=None):
        """Move the selected characters to ground positions ((3,) or (R, 3); y comes from
        the ground), turned to headings (scalar or (R,); None keeps them), keeping what they
        are doing: state, clip phase, fade, foot-lock decisions (locked feet move along).
        The render interpolation is cleared, so nothing smears across the jump."""
        placement.teleport(self, self._rows(i), position, heading)
        self._hidden = True

    def correct(self, i, position):
        """The game's collision result for the last step: the selected characters' motion
        roots move to these ground positions ((3,) or (R, 3); y from the ground) and the
        next step continues from there, the posture following it. Planted feet stay planted
        for a correction under placement.STEP_OVER_M (5 cm) and step over for a longer one."""
        placement.correct(self, self._rows(i), position)
        self._walled = bool(self.s.wall[:, :2].any())

    # ---------------------------------------------------------------- save and restore
    def save(self, i=None):
        """A snapshot (bytes) of every per-character state: of the whole crowd and its clock
        (i None), or of the selected characters (to `restore` into rows later)."""
        rows = None if i is None else self._rows(i)
        return snapshot.save(self, rows, (self.steps, self.time, self.clock.accumulator))

    def restore(self, data, i=None):
        """Continue, bit for bit, from a snapshot of this crowd's library and machine: a whole
        crowd's (i None: its clock too), or characters' into the selected rows (as many as
        it holds, or one snapshot character into every selected row)."""
        rows = None if i is None else self._rows(i)
        flags, clock = snapshot.restore(self, data, rows)
        self.watch.forget(self.s, slice(None) if rows is None else rows)
        self._layering = self._warping = self._hidden = True
        if rows is None:
            self.steps, self.time, self.clock.accumulator = clock
            self._footsteps.clear()
            self._rated, self._walled = bool(flags & snapshot.RATED), bool(flags & snapshot.WALLED)
        else:
            self._rated = bool((self.s.play_rate != 1.0).any())
            self._walled = bool(self.s.wall[:, :2].any())
        return clock

    @property
    def play_rate(self):
        """(N,) playback rates: clip time and root motion scaled together (feet don't
        slide); set with `set_play_rate`."""
        return _readonly(self.s.play_rate)

    def set_play_rate(self, i, rate):
        """Play the selected characters' clips at `rate` (scalar or (R,), 0.25 .. 2)."""
        rows = self._rows(i)
        try:
            r = np.broadcast_to(np.asarray(rate, np.float64), (len(rows),))
        except (TypeError, ValueError):
            r = np.full(len(rows), np.nan)
        if isinstance(rate, bool) or not (np.isfinite(r).all() and (r >= MIN_PLAY_RATE).all()
                                          and (r <= MAX_PLAY_RATE).all()):
            raise LocomotionError("play_rate", f"must be a rate from {MIN_PLAY_RATE} to "
                                  f"{MAX_PLAY_RATE} (or one per selected character), got {rate!r}")
        self.s.play_rate[rows] = r
        self._rated = bool((self.s.play_rate != 1.0).any())

    def footsteps(self):
        """Footsteps since the previous call (at most FOOTSTEP_STEPS steps of them): arrays
        character (F,) int, foot (F,) int (0 left, 1 right), position (F, 3) of the ankle."""
        steps, self._footsteps = self._footsteps, []
        if not steps:
            return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3))
        # a list, not tuple(generator): that form leaks each step's tuple here (CPython 3.11)
        who, foot, pos = [np.concatenate(parts) for parts in zip(*steps)]
        return who, foot, pos

    @property
    def footlock(self):
        """Whether the foot-lock stage runs. Switched back on, it starts from the current
        pose: locks held from before it was off would pull the feet back to where they were."""
        return self._footlock

    @footlock.setter
    def footlock(self, on):
        on = boolean(on, "footlock")
        if on and not self._footlock and self.foot_lock is not None:
            self.foot_lock.reset()
        self._footlock = on

    # read-only outputs
    @property
    def positions(self):
        return _readonly(self.s.world_pos)

    @property
    def rotations(self):
        return _readonly(self.s.world_rot)

    @property
    def root_position(self):
        return _readonly(self.s.root_pos)

    @property
    def heading(self):
        """(N,) yaws wrapped to (-pi, pi] (the trace's root_yaw stays continuous)."""
        return placement.wrap_heading(self.s.root_yaw)

    @property
    def root_delta(self):
        """(N, 3) (dx, dz, dyaw) of the motion roots over the last step: world metres (a
        correction since included), radians."""
        s = self.s
        d = np.empty((self.n, 3))
        d[:, 0] = s.root_pos[:, 0] - s.prev_root_pos[:, 0]
        d[:, 1] = s.root_pos[:, 2] - s.prev_root_pos[:, 2]
        d[:, 2] = s.root_yaw - s.prev_root_yaw
        return d

    @property
    def root_velocity(self):
        """(N, 3) world velocities (m/s) of the motion roots over the last step."""
        return (self.s.root_pos - self.s.prev_root_pos) / self.dt

    def local_pose(self):
        """(rotations (N, J, 4), translations (N, J, 3)) local to each joint's parent, the
        root joint in the world: the final pose (after layers and foot locking), for
        skinning."""
        return self.s.local_rot.copy(), self.s.local_pos.copy()

    @property
    def lean(self):
        """(N,) radians each character leans into its turn (a roll about its forward,
        positive to its left: a left turn); 0 on a straight line or without the machine's
        "lean"."""
        return _readonly(self.s.lean)

    @property
    def state(self):
        """(N,) state ids; `state_names` decodes them (the last is the queue pseudo-state)."""
        return _readonly(self.s.state)

    @property
    def contacts(self):
        """(N, 2) bool (left, right): the feet foot locking holds, else the clips' labels."""
        return _readonly(self.s.contacts)

    @property
    def bytes_per_character(self):
        """Per-character state: the crowd's arrays, its blend sources' rows, its foot lock."""
        total = self.s.nbytes + sum(a.nbytes for r in self.rows for a in _row_arrays(r))
        if self.foot_lock is not None:
            total += self.foot_lock.nbytes
        if self.ground_follow is not None:
            total += self.ground_follow.nbytes
        return total // self.n

    # ---------------------------------------------------------------- one step
    def _inputs(self, move, run, facing):
        """Validated (N, 2) float, (N,) bool, (N,) float input arrays (NaN facing: none)."""
        N = self.n
        m = rows_of(move, (N, 2), "move", MAX_MOVE, broadcast=False)
        r = np.asarray(run)
        if r.shape != (N,) or r.dtype != np.bool_:
            raise LocomotionError("run", f"must be a ({N},) bool array")
        f = self._no_facing if facing is None else rows_of(facing, (N,), "facing", MAX_COORD,
                                                            broadcast=False, nan=True)
        return m, r, f

    def _step(self, move, run, facing):
        if self.parallel and self.threads is not None:
            was = numba.get_num_threads()
            numba.set_num_threads(self.threads)
            try:
                self._run_step(move, run, facing)
            finally:
                numba.set_num_threads(was)
        else:
            self._run_step(move, run, facing)

    def _run_step(self, move, run, facing):
        s, t, store, dt, k = self.s, self.tables, self.store, self.dt, self.k
        clock = time.perf_counter
        t0 = clock()
        if not k.inputs(s.move, s.run, s.facing, move, run, facing):
            bad = ~np.isfinite(np.asarray(move)).all(1)
            raise LocomotionError("move" if bad.any() else "facing",
                                  f"must be finite (character {int(np.argmax(bad))})"
                                  if bad.any() else "must be finite yaws or NaN (none)")
        if self._walled:
            self._walled = placement.slide_along_walls(s)
        if k.decide_switch is not None:    # serial: decide, triggers and switch in one call
            switched, playing = k.decide_switch(self._decide_bound)
            preps = switched < 0
        else:
            preps, switched = k.decide(*self._decide_args), -1
            if self._triggers is not None:     # a trigger no transition took is dropped
                s.params[:, self._triggers] = 0.0
        if preps:     # some character prepares a blend source before the switches
            self._prepare_sources()
        if switched < 0:
            switched = k.switch(s.rec, s.enter_src, s.changed, s.prev_state, s.go, s.go_late,
                                s.go_entry, s.state, s.time_in_state, s.pend, s.fade,
                                s.fade_curve, s.slot_clip, s.slot_time, s.slot_loop,
                                s.slot_rate, s.weight, s.last_times, store.table, t.settings,
                                self.src_f, s.src_w, self.src_seg, self.src_period,
                                t.loop_settings, s.play_fade)
            playing = -1
        if switched:      # the rows that switch: only they record offsets or enter a source
            switching, entering, sourced = KR.switch_rows(s.rec, s.enter_src, s.slot_clip)
        if self.sources:
            if switched and entering:
                self._enter_sources(switching)
            self._find_playing(playing)
        hidden = self._hidden and np.count_nonzero(s.hidden_step) != 0
        self._hidden = False       # root_step spends the hidden steps
        if self._matching:     # starts and stops play by distance (before the switch offsets)
            came_from = s.prev_root_pos
            if hidden:         # a teleport's rows: from where the last step started, moved
                came_from = came_from.copy()
                came_from[:, 0] -= s.hidden_step[:, 0]
                came_from[:, 2] -= s.hidden_step[:, 1]
            k.match_travel(s.slot_time, s.slot_travel, s.travel_clip, s.travel_time,
                           s.slot_clip, s.slot_rate, s.weight, s.last_delta, s.root_off,
                           s.root_pos, came_from, s.rec, store.matched, store.travel,
                           store.clip_start, store.clip_frames, store.clip_dt, dt)
        if self.analog is not None:     # (the slots' rates x cadences into _scaled_rate)
            self._analog = self.analog.scales(s, self._scaled_rate)
        if switched:
            self._record(switching, sourced)
        k.advance_fade(s.weight_mid, s.weight, s.fade, s.fade_curve, s.last_times, s.slot_time,
                       dt)
        # the slots' rates times the play rates (and the analog cadences), for this stage only
        rate = self._scaled_rate if self._analog or self._rated else s.slot_rate
        if self._rated and self.analog is None:
            np.multiply(s.slot_rate, s.play_rate[:, None], out=rate)
        k.root_motion(s.delta, s.slot_time, s.slot_time, s.slot_clip, rate,
                           s.slot_loop, s.weight_mid, store.traj, store.clip_start,
                           store.clip_frames, store.clip_dt, store.clip_wrap, dt)
        if self._clip_steered:
            KP.scale_turn_into(s.delta, s.turn_scale, s.state, t.state_steer)
        if self._matching:
            KR.copy_into(s.travel_time, s.slot_time)
        if self._sourcing:
            self._advance_sources()
        if self._watching:
            events.watch(self)
        # a shorter stride (analog): the root travels less per cycle
        k.root_step(s.delta, s.stride, self._analog, s.prev_root_pos, s.root_pos,
                    s.prev_root_yaw, s.root_yaw, s.hidden_step, hidden)
        delta = s.delta
        if self._warp_chain is not None:
            delta = self._warp_root()
        k.integrate_root(s.root_pos, s.root_yaw, s.root_off, s.root_off_vel, delta,
                         s.heading_step, s.halflife, dt)
        t1 = clock()
        k.sample(s.slot_rot, s.slot_pos, s.blend_rot, s.blend_pos, store.rel_rot, store.rel_pos,
                 store.rel_arc, store.clip_start, store.clip_frames, store.clip_dt, s.slot_clip,
                 s.slot_time)
        if self._sourcing:
            self._pose_sources()
        t2 = clock()
        k.blend(s.blend_rot, s.blend_pos, s.slot_rot, s.slot_pos, s.slot_clip, s.weight)
        t3 = clock()
        s.swap_rel()
        k.inertialize(s.rel_rot, s.rel_pos, s.off_rot, s.off_rot_vel, s.off_pos, s.off_pos_vel,
                      s.blend_rot, s.blend_pos, s.halflife, dt)
        t4 = clock()
        k.connect(s.local_rot, s.local_pos, s.rel_rot, s.rel_pos, s.root_pos, s.root_yaw)
        # (rows at 0 stay as they are)
        if self._warp_chain is not None and self._warping and np.count_nonzero(s.warp):
            k.warp_pose(s.local_rot, s.local_pos, s.root_pos, s.warp, self._warp_chain)
        t5 = clock()
        s.swap_world()
        self._layers()
        t5b = clock()
        k.fk(s.world_rot, s.world_pos, s.local_rot, s.local_pos, self._parents)
        t6 = clock()
        locking = self.footlock and self.foot_lock is not None
        warped = self._analog and self.foot_lock is not None
        if warped:    # legs IK: the foot lock's stage, whose one solve per leg carries it
            (self.analog.move_feet if locking else self.analog.warp)(s, self.foot_lock,
                                                                     self.parallel)
        self._labels()
        if locking:
            self.foot_lock(s, s.labels, dt, self.parallel,
                           None if self.ground_follow is None else self._follow_ground, warped)
        elif self.ground_follow is not None:
            self.ground_follow.step(s, None, None, None, dt)
        t7 = clock()
        self._publish()
        t8 = clock()
        st = self.stage_seconds
        st["input_machine"] = (t1 - t0) + (t8 - t7)
        st["sample"], st["blend"], st["inertialize"] = t2 - t1, t3 - t2, t4 - t3
        st["connect"], st["layers"] = t5 - t4, t5b - t5
        st["fk"], st["foot_lock"] = t6 - t5b, t7 - t6
        st["total"] = t8 - t0

    def _layers(self):
        """The layer stage: pose layers, the lean into turns, then look-at (so the gaze
        allows for the lean), on the placed local posture (each kernel only while some
        character has one on; the lean's whenever the machine has it)."""
        s, store, k = self.s, self.store, self.k
        layering = looking = False
        if self._layering:
            layering = bool(self.layer_names) and bool((s.layer_clip >= 0).any())
            looking = self.body is not None and bool(((s.look_goal != 0.0) | (s.look_w != 0.0)).any())
            self._layering = layering or looking
        if layering:
            k.layers(s.local_rot, s.layer_clip, s.layer_time, s.layer_fade, s.layer_fade_rate,
                     s.layer_weight, s.layer_loop, self.layer_masks, self.layer_modes,
                     store.rel_rot, store.clip_start, store.clip_frames, store.clip_dt,
                     store.clip_ref, self.dt)
        if self._lean is not None:
            ln = self._lean
            k.lean(s.local_rot, s.local_pos, s.lean, s.lean_vel, s.root_pos, s.prev_root_pos,
                   s.root_yaw, s.prev_root_yaw, self.lean_chain, self.lean_pelvis_at,
                   self.lean_shares, ln.gain, ln.max_roll, ln.halflife, self.dt)
        if looking:
            if self._look_scratch is None:
                P_ = len(self.look_path)
                self._look_scratch = identity((self.n, P_)), np.zeros((self.n, P_, 3))
            k.look(s.local_rot, s.local_pos, self.look_path, self.look_from, self.look_unit,
                   self.look_forward, s.look_target, s.look_goal, s.look_w, s.look_w_vel,
                   s.look_ang, s.look_ang_vel, s.look_raw, s.root_yaw, self.look_limits,
                   LOOK_HALFLIFE, *self._look_scratch, self.dt)

    def _labels(self):
        s = self.s
        self.k.contacts(s.labels, s.slot_clip, s.slot_time, s.weight, self.store.table,
                        self.store.contact_rows, self.store.clip_start, s.src_contacts)

    def _publish(self):
        s = self.s
        locking = self.footlock and self.foot_lock is not None
        planted = self.k.publish(s.contacts, s.planted, s.time_in_state, s.last_delta, s.delta,
                                 s.fade, s.slot_clip, s.slot_time, s.slot_loop, s.slot_rate,
                                 s.weight, s.last_times,
                                 self.foot_lock.locked_into(self._locked) if locking else
                                 s.labels, self.dt)
        self.steps += 1
        self.time = self.steps * self.dt
        if planted and self.keeps_footsteps:
            self._footsteps.append(KR.footsteps(s.planted, s.world_pos, self._feet))
            if len(self._footsteps) > FOOTSTEP_STEPS:
                del self._footsteps[0]

    # ---------------------------------------------------------------- switches
    def _record(self, rows, sourced):
        """Inertialize the rows that switched this step: offset = what was shown - the new
        motion, for the posture and its velocity (the new motion taken one step on: a clip
        entered at its first frame has no past), and the root's ground velocity. sourced:
        some of the rows plays a blend source in a slot."""
        s, store, dt, kn = self.s, self.store, self.dt, self.k
        (now_rot, now_pos, next_rot, next_pos, dst_rot, dst_pos, next_dst_rot, next_dst_pos,
         clip, times, rate, scaled, loop, w, ahead_delta, ahead_time) = self._switch_buffers(
            len(rows))
        # the new motion for the switching rows only (R, ...): never scattered into (N, ...)
        kn.switch_motion(now_rot, now_pos, next_rot, next_pos, dst_rot, dst_pos, next_dst_rot,
                         next_dst_pos, clip, times, rate, scaled, loop, w, ahead_delta,
                         ahead_time, rows, s.slot_clip, s.slot_time, s.slot_rate, s.slot_loop,
                         s.weight, s.cadence, s.play_rate,
                         KSw.RATE_CADENCE if self._analog else
                         KSw.RATE_PLAY if self._rated else KSw.RATE_AS_IS,
                         store.rel_rot, store.rel_pos, store.rel_arc, store.traj,
                         store.clip_start, store.clip_frames, store.clip_dt, store.clip_wrap, dt)
        if self.sources and sourced:
            for k, src in enumerate(self.sources):
                held_slot = clip == src.code
                sel = np.flatnonzero(held_slot[:, 0] | held_slot[:, 1])
                if not sel.size:
                    continue
                first = np.argmax(held_slot[sel], 1)
                r = rows[sel]
                rot, pos, delta = self._peek(k, r, rate[sel, first] == 0.0, first)
                ahead_delta[sel] += _share(held_slot[sel], clip[sel, 1] == -1,
                                           w[sel])[:, None] * delta
                st = self.rows[k].state
                for slot in (0, 1):
                    m = held_slot[sel, slot]
                    if not m.any():     # (a switch mostly has it in one slot)
                        continue
                    now_rot[sel[m], slot], now_pos[sel[m], slot] = st.rot[r[m]], st.pos[r[m]]
                    next_rot[sel[m], slot], next_pos[sel[m], slot] = rot[m], pos[m]
        kn.switch_record(s.off_rot, s.off_rot_vel, s.off_pos, s.off_pos_vel, s.rel_rot,
                         s.rel_pos, s.prev_rel_rot, s.prev_rel_pos, now_rot, now_pos, next_rot,
                         next_pos, dst_rot, dst_pos, next_dst_rot, next_dst_pos, clip, w,
                         ahead_delta, rows, s.stride, self._analog, s.last_delta, s.root_off,
                         s.root_off_vel, s.halflife, self.tables.settings, KP.S_HALFLIFE,
                         s.rec, dt)

    def _switch_buffers(self, R):
        """`_record`'s buffers for R switching rows (switch_motion_into writes them): the
        slots' postures now and one step on, the new motion's, the rows' slots gathered and
        the root step ahead. Kept between steps, grown to the most rows a step switched: a
        step where thousands switch at once then costs no fresh pages (milliseconds at
        10,000 characters)."""
        if self._switching is None or self._switching[0].shape[0] < R:
            J = self.skeleton.num_joints
            self._switching = tuple(np.empty((R,) + shape, dtype) for shape, dtype in (
                ((2, J, 4), float), ((2, J, 3), float), ((2, J, 4), float), ((2, J, 3), float),
                ((J, 4), float), ((J, 3), float), ((J, 4), float), ((J, 3), float),
                ((2,), np.int64), ((2,), float), ((2,), float), ((2,), float),
                ((2,), np.uint8), ((), float), ((3,), float), ((2,), float)))
        if self._switching[0].shape[0] == R:
            return self._switching
        return [a[:R] for a in self._switching]

    def _pose_rows(self, rows):
        """The rows' posture now (no time passes), as the previous one too: after a reset."""
        s, store = self.s, self.store
        sub = CrowdState(len(rows), self.skeleton.num_joints, len(self.sources), self._K,
                         self._P)
        for name in ("slot_clip", "slot_time", "weight", "root_pos", "root_yaw", "off_rot",
                     "off_rot_vel", "off_pos", "off_pos_vel", "halflife"):
            getattr(sub, name)[:] = getattr(s, name)[rows]
        P.sample_slots_into(sub.slot_rot, sub.slot_pos, sub.blend_rot, sub.blend_pos,
                            store.rel_rot, store.rel_pos, store.rel_arc, store.clip_start,
                            store.clip_frames, store.clip_dt, sub.slot_clip, sub.slot_time)
        for k, src in enumerate(self.sources):
            st = self.rows[k].state
            for slot in (0, 1):
                m = sub.slot_clip[:, slot] == src.code
                sub.slot_rot[m, slot], sub.slot_pos[m, slot] = st.rot[rows[m]], st.pos[rows[m]]
        P.blend_slots_into(sub.blend_rot, sub.blend_pos, sub.slot_rot, sub.slot_pos,
                           sub.slot_clip, sub.weight)
        P.inertialize_apply_into(sub.rel_rot, sub.rel_pos, sub.off_rot, sub.off_rot_vel,
                                 sub.off_pos, sub.off_pos_vel, sub.blend_rot, sub.blend_pos,
                                 sub.halflife, 0.0)
        P.connect_into(sub.local_rot, sub.local_pos, sub.rel_rot, sub.rel_pos, sub.root_pos,
                       sub.root_yaw)
        fk_into(sub.world_rot, sub.world_pos, sub.local_rot, sub.local_pos, self._parents)
        for name, other in (("rel_rot", "prev_rel_rot"), ("rel_pos", "prev_rel_pos"),
                            ("world_rot", "prev_world_rot"), ("world_pos", "prev_world_pos"),
                            ("local_rot", None), ("local_pos", None), ("blend_rot", None),
                            ("blend_pos", None), ("slot_rot", None), ("slot_pos", None)):
            getattr(s, name)[rows] = getattr(sub, name)
            if other:
                getattr(s, other)[rows] = getattr(sub, name)

    # ---------------------------------------------------------------- blend sources
    def _weights(self, k, rows):
        """(R, K_k) source k's weights of the rows: every row's (in order) as a view of
        src_w where that is contiguous (written in place, `_keep_weights` then has nothing
        to do), else a copy."""
        if len(rows) == self.n and self._weight_views[k] is not None:
            return self._weight_views[k]
        return np.ascontiguousarray(self.s.src_w[rows, k, :len(self.sources[k].set.names)])

    def _keep_weights(self, k, rows, w):
        """Store the rows' weights w of source k (from `_weights`)."""
        if w is not self._weight_views[k]:
            self.s.src_w[rows, k, :w.shape[1]] = w

    def _prepare_sources(self):
        s = self.s
        for k, src in enumerate(self.sources):
            rows = np.flatnonzero(s.prep == k)
            if rows.size:
                w = self._weights(k, rows)
                speed = turn = direction = None      # (what this kind of source starts from)
                if src.space is None:
                    direction = self._move_direction(rows)
                    direction[np.isnan(direction)] = 0.0   # np.nan_to_num (never infinite)
                else:
                    speed = np.hypot(s.last_delta[rows, 0], s.last_delta[rows, 1]) / self.dt
                    turn = s.heading_rate[rows]
                src.prepare(self.rows[k], rows, w, speed, turn, direction)
                self._keep_weights(k, rows, w)

    def _enter_sources(self, switching):
        """Enter the blend sources the switching rows (those with s.rec set) switch to."""
        s = self.s
        entering = s.enter_src[switching]
        for k, src in enumerate(self.sources):
            rows = switching[entering == k]
            if rows.size:
                slot = (s.slot_clip[rows, 1] == src.code).astype(np.int64)
                src.enter(self.rows[k], rows, self._weights(k, rows), s.slot_time[rows, slot])

    def _by_rate(self, rows, slot):
        """(part of rows, rate) groups of rows playing at one rate: their play rates (and
        analog cadences) in `slot` (R,), the slot each row's source is in (one group at 1.0
        unless a play rate was set or a character is slowed)."""
        if not (self._rated or self._analog):
            return ((slice(None), 1.0),)
        if len(rows) == 1:     # one row, one group (fancy indexing, np.unique, masks: ~10 us)
            n = rows[0]
            return ((slice(None), float(self.s.cadence[n, slot[0]] if self._analog
                                        else self.s.play_rate[n])),)
        rates = self.s.cadence[rows, slot] if self._analog else self.s.play_rate[rows]
        return [(rates == r, float(r)) for r in np.unique(rates)]

    def _peek(self, k, rows, held, slot):
        """Source k's `peek` (posture and root step one step on) at the rows' rates."""
        src, w, dt = self.sources[k], self._weights(k, rows), self.dt
        groups = self._by_rate(rows, slot)
        if len(groups) == 1:      # every row at one rate (and 1.0 * dt is dt)
            return src.peek(self.rows[k], rows, w, held, groups[0][1] * dt)
        J = self.skeleton.num_joints
        rot, pos, delta = identity((len(rows), J)), np.zeros((len(rows), J, 3)), np.zeros((len(rows), 3))
        for part, rate in groups:
            rot[part], pos[part], delta[part] = src.peek(self.rows[k], rows[part], w[part],
                                                         held[part], rate * dt)
        return rot, pos, delta

    def _find_playing(self, playing=-1):
        """The rows playing each source, once the step's switches are made (the slots' clips
        and rates hold until the step is published), and those of them not held; `playing`
        how many play one, when decide_switch_bound found them (-1: found here)."""
        s = self.s
        if playing < 0:
            playing = KSrc.playing_into(self._play_rows, self._play_held, self._go_rows,
                                        self._go_first, self._play_counts, s.slot_clip,
                                        s.slot_rate)
        if not playing:
            self._plays = self._goes = self._nobody
            self._sourcing = False
            return
        self._sourcing = True
        # the views depend on the counts alone: made once per counts seen (a few, mostly)
        key = self._play_counts.tobytes()
        views = self._play_views.get(key)
        if views is None:
            counts = self._play_counts.tolist()
            views = ([(self._play_rows[k, :c], self._play_held[k, :c])
                      for k, (c, _) in enumerate(counts)],
                     [(self._go_rows[k, :g], self._go_first[k, :g])
                      for k, (_, g) in enumerate(counts)])
            if len(self._play_views) < PLAY_VIEWS:
                self._play_views[key] = views
        self._plays, self._goes = views

    def _playing(self, k):
        """Rows playing source k, and whether each has it in slot 0 / slot 1."""
        return self._plays[k]

    def _advance_sources(self):
        """Step the blend sources playing: weights from the input's speed and the steering's
        turn rate, phase into the slot times, root step added to the slots' delta."""
        s, dt = self.s, self.dt
        posed = self._posed = []
        for k, src in enumerate(self.sources):
            rows, held_slot = self._playing(k)
            if not rows.size:
                continue
            go, first = self._goes[k]
            sr = self.rows[k]
            if (go.size == self.n and src.space is None and self._whole
                    and self._weight_views[k] is not None):
                rates = self._by_rate(go, first)
                if len(rates) == 1:      # one rate: stepped and posed in one call
                    src.step_every_row(sr, rows, self._weight_views[k], dt, rates[0][1] * dt, s,
                                       held_slot, self._deadzone, self._directions, k)
                    posed.append(k)
                    continue
            if go.size:
                w = self._weights(k, go)
                if src.space is None:      # a direction blend follows the direction alone
                    mag = run = turn = None
                else:
                    mag, run = np.hypot(s.move[go, 0], s.move[go, 1]), s.run[go]
                    turn = s.heading_rate[go]
                src.drive(sr, go, w, mag, run, turn, dt, self._move_direction(go))
                self._keep_weights(k, go, w)
                for part, rate in self._by_rate(go, first):
                    src.step(sr, go[part], w[part], rate * dt)
            KSrc.source_slots_into(s.slot_time, s.delta, rows, held_slot, s.slot_clip,
                                   s.weight_mid, sr.state.phase, sr.delta)

    def _move_direction(self, rows):
        """(R,) the rows' move directions relative to their held facing (else heading), NaN
        without input: what a direction blend follows."""
        s, out = self.s, np.empty(len(rows))
        KSrc.move_direction_into(out, rows, s.move, s.facing, s.root_yaw, self._deadzone)
        return out

    def _warp_root(self):
        """The warp's target per character: what the direction blends playing (their share
        of the crossfade) still miss of their direction; the warp eased toward it; the root
        steps turned by it (a scratch array: last_delta keeps the clips' own)."""
        s = self.s
        plays = [k for k in self._direction_sources
                 if self._playing(k)[0].size] if self._sourcing else ()
        if not plays and not self._warping:
            return s.delta     # no warp and none wanted: the kernel would copy delta as it is
        target = self._warp_target
        target[:] = 0.0
        for k in plays:
            rows, held_slot = self._playing(k)
            # the input's direction (the blend follows it more slowly), else the blend's
            KSrc.warp_target_into(target, rows, held_slot, s.slot_clip, s.weight_mid, s.move,
                                  s.facing, s.root_yaw, self._deadzone, self.rows[k].direction,
                                  s.src_w, k, self.sources[k].displacement, _WARP_LIMIT)
        self.k.warp_root(self._warp_delta, s.warp, s.warp_vel, target, s.delta, WARP_HALFLIFE,
                         self.dt)
        self._warping = bool(plays) or bool(np.count_nonzero(s.warp) or
                                            np.count_nonzero(s.warp_vel))
        return self._warp_delta

    def _pose_sources(self):
        """The blend sources' postures (this step's weights) into their slots."""
        s = self.s
        for k, src in enumerate(self.sources):
            rows, held_slot = self._playing(k)
            if not rows.size or k in self._posed:     # (posed as it stepped)
                continue
            if rows.size == self.n and self._whole and self._weight_views[k] is not None:
                src.pose_every_row(self.rows[k], rows, self._weight_views[k], s, k, held_slot)
                continue
            src.pose(self.rows[k], rows, self._weights(k, rows))
            st = self.rows[k].state
            KSrc.source_pose_into(s.slot_rot, s.slot_pos, s.src_contacts, k, rows, held_slot,
                                  st.rot, st.pos, st.contacts)


def rows_of(v, shape, where, bound, broadcast=True, nan=False):
    """float64 array of `shape` from v (broadcast to it when `broadcast`): finite numbers
    within +-bound (NaN allowed when `nan`), else a LocomotionError naming `where`."""
    try:
        a = np.asarray(v)
        if a.dtype == object or a.dtype.kind not in "biuf" or a.dtype == np.bool_:
            raise TypeError
        if not (a.dtype == np.float64 and a.flags.c_contiguous and a.flags.writeable):
            a = a.astype(np.float64)   # (the kernels take one array type: no recompile)
        a = np.broadcast_to(a, shape) if broadcast else a
    except (TypeError, ValueError, OverflowError):
        raise LocomotionError(where, f"must be numbers of shape {shape}"
                              f"{' (or broadcastable to it)' if broadcast else ''}, got "
                              f"{shown(v)}") from None
    if a.shape != shape:
        raise LocomotionError(where, f"must have shape {shape}, got {a.shape}")
    if a.flags.c_contiguous and a.flags.writeable:    # (one kernel type: no compile)
        if KR.within(a.reshape(-1), bound):
            return a
    elif (np.abs(a) <= bound).all():
        return a
    bad = ~(np.abs(a) <= bound)
    if nan:
        bad &= ~np.isnan(a)
    if bad.any():
        raise LocomotionError(where, f"must be finite numbers within +-{bound:g}, got "
                              f"{shown(a[bad][0])}")
    return a


def _kernels(parallel):
    """The batch kernels a crowd's step calls: the prange twins for a large crowd."""
    def pick(module, name):
        return getattr(module, name + "_par" if parallel else name)
    return SimpleNamespace(
        decide=pick(KP, "decide_into"), root_motion=pick(P, "root_motion_into"),
        integrate_root=pick(P, "integrate_root_into"), sample=pick(P, "sample_slots_into"),
        blend=pick(P, "blend_slots_into"), inertialize=pick(P, "inertialize_apply_into"),
        connect=pick(P, "connect_into"), fk=pick(fk_module, "fk_into"),
        layers=pick(KL, "layers_into"), look=pick(KL, "look_into"),
        lean=pick(KLean, "lean_into"),
        switch_motion=pick(KSw, "switch_motion_into"),
        switch_record=pick(KSw, "switch_record_into"), warp_root=pick(KW, "warp_root_into"),
        warp_pose=pick(KW, "warp_pose_into"), inputs=pick(KP, "inputs_into"),
        switch=pick(KP, "switch_into"), match_travel=pick(KT, "match_travel_into"),
        advance_fade=pick(KP, "advance_fade_into"), root_step=pick(KP, "root_step_into"),
        contacts=pick(KP, "contacts_into"), publish=pick(KP, "publish_into"),
        decide_switch=None if parallel else KB.decide_switch_bound)


_NOT_PLAYING = (np.zeros(0, np.int64), np.zeros((0, 2), np.bool_))


def _share(held_slot, single, weight):
    """(R,) share of a blend source in its rows' crossfade: held_slot (R, 2) which slots hold
    it, single (R,) slot 1 empty (slot 0 then counts fully), weight (R,) slot 1's weight."""
    w0 = np.where(single, 1.0, 1.0 - weight)
    w1 = np.where(single, 1.0, weight)
    return np.where(held_slot[:, 0], w0, 0.0) + np.where(held_slot[:, 1], w1, 0.0)


def _columns(cols):
    """Index columns (sorted) as a slice when they run consecutively (basic indexing: no
    fancy-index overhead per step), None when there are none."""
    if not cols.size:
        return None
    if (np.diff(cols) == 1).all():
        return slice(int(cols[0]), int(cols[-1]) + 1)
    return cols


def _contiguous(view):
    """The view itself when C-contiguous (the kernels take it as it is), else None."""
    return view if view.flags.c_contiguous else None


def _alpha(alpha):
    return min(1.0, max(0.0, float(alpha)))


def _readonly(a):
    v = a.view()
    v.flags.writeable = False
    return v


def _row_arrays(rows):
    st = rows.state
    return [getattr(st, n) for n in vars(st) if isinstance(getattr(st, n), np.ndarray)] + [
        a for _, a in rows.own_arrays()]

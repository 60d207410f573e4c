"""Blend-space states: a machine state that plays a BlendSet (blend/interp.py) whose weights
follow the desired speed, and optionally the turn rate, every step, so the speed changes
continuously instead of switching clips.

A state {"blend_space": {"clips": [...], "params": [...]}} (machine.BlendSpec) becomes one
BlendSource per library (ClipStore.sources), shared by every character: its BlendSet,
BlendSpace and tables are built once, and each crowd keeps its characters' playback of it in
a SourceRows (phase, clip times, posture, springs, last root step; weights live in the
crowd's src_w). Every method works on a set of rows at once; every member clip is
first re-expressed against the bank's motion root (the smoothed ground path the clip states
play on) at the clip's own height, so the blend at weight 1 is the clip state's posture and a
transition between the two compares like with like. Members the library lacks are dropped,
and so is a param the remaining members barely span (MIN_SPAN: e.g. turn_rate without turn
clips); with fewer than two members or no param left the state is unavailable and the
machine's rules fall through, as for a missing role.

Desired speed: the input's magnitude (0..1) scales the top speed of the gait asked for,
    target = |move| * (run_speed if Input.run else walk_speed),
walk_speed being the speed of the member that is the library's walk (else the slowest
member), run_speed that of the fastest member; clamped to [slowest straight member, fastest]
(below the walk only slower turn clips could slow it, and their blend bends the weights
sharply; the crowd's analog speed, control/analog.py, slows the whole blend below it). The turn rate asked for is the steering's (its heading spring's rate), so a turn
leans into the turn clips while the steering keeps the heading; it is clamped to the band the
blend reaches at the current speed (`turn_band`, tabulated once), so a sharp turn never trades
speed for lean. Both follow critically damped springs (`halflife`): the steering's rate leaps
within a step when the input turns, and weights that followed it would snap to a turn clip.
Weights are solved at the springs' mid-step values, from scratch every step: they are then a
function of the target alone (no solver history), so paths agree across step rates.

In the pipeline a source occupies a slot like a clip: slot_clip holds its code (-2 - k; -1 is
an empty slot), slot_time its phase (BlendSet's shared stride phase, in knot units), and each
step its motion-root relative posture and root step (the blend's per-step root motion, in the
character frame) enter the slots' crossfade, the inertialization and the root integration as
a clip's do. The playback kernels read a source through `member_table` (kernels/playback.py
F_* columns), `seg_duration` and `period`, with the character's weights.
"""
from dataclasses import replace

import numpy as np

from ..blend.blend_space import AXES, blend_features
from ..blend.cycles import phase_of
from ..blend.interp import BlendSet
from ..errors import LocomotionError
from ..kernels import bound as KB
from ..kernels import playback as KP
from ..kernels import sources as KSrc

MIN_SPAN = {"speed": 0.1, "turn_rate": 0.1}   # m/s, rad/s across the members, or the param goes
MAX_DIRECTION_GAP = np.radians(100.0)   # a direction blend needs a member at least this often
BAND_SPEEDS = 33        # speeds at which the reachable turn band is tabulated
MARKS = KP.MARKS   # a clip's blend windows (annotation)


def code_of(k):
    """slot_clip value of blend source k (-1 is an empty slot, >= 0 a bank clip)."""
    return -2 - k


def build_sources(machine, bank, library):
    """{state name: BlendSource} for the machine's blend-space states the library can play;
    states with the same blend space share one source (e.g. the direction blend every
    facing-locked state plays: switching among them keeps it playing)."""
    out, built = {}, {}
    for name, state in machine.states.items():
        if state.blend is not None:
            if state.blend not in built:
                built[state.blend] = BlendSource.build(len(set(built.values()) - {None}), name,
                                                       state.blend, bank, library)
            if built[state.blend] is not None:
                out[name] = built[state.blend]
    return out


def _members(spec, bank, library):
    """{clip name: LibraryClip on the bank's motion root} for the listed clips the library has
    (a name is a clip's first, else a role's, as ClipStore.find)."""
    out = {}
    for c in spec.clips:
        name = c if c in library.clips else library.roles.get(c)
        if name is None or name not in library.clips or name in out:
            continue
        k = bank.index[name]
        s, F = bank.clip_start[k], bank.clip_frames[k]
        root = bank.traj[s:s + F]
        lc = library.clips[name]
        out[name] = replace(lc, traj_pos=np.column_stack([root[:, 0], np.zeros(F), root[:, 1]]),
                            traj_yaw=root[:, 2].copy(), ann=replace(lc.ann, ground=0.0))
    return out


class SourceRows:
    """n characters' playback of one BlendSource: a BlendState (phase, clip times, posture,
    contacts) plus the speed and turn-rate springs and the last root step."""

    def __init__(self, source, n):
        self.state = source.set.new_state(n)
        self.speed, self.speed_rate = np.zeros(n), np.zeros(n)
        self.turn, self.turn_rate = np.zeros(n), np.zeros(n)
        self.direction, self.direction_rate = np.zeros(n), np.zeros(n)
        self.delta = np.zeros((n, 3))
        # the every-row calls' arguments, bound at their first step (kernels/bound.py): the
        # arrays stay put from then on (the crowd's layout re-homed them before)
        self.step_bound = self.pose_bound = None

    def take(self, rows):
        """The rows' BlendState as a new, contiguous one."""
        sub = _Rows()
        for name in _STATE_FIELDS:
            setattr(sub, name, getattr(self.state, name)[rows])
        return sub

    def view(self, rows):
        """The rows' BlendState to step in place and `put` back: the state itself when rows
        are every row (sorted, as np.flatnonzero gives them), else `take`'s copy."""
        if len(rows) == self.state.phase.shape[0]:
            return self.state
        return self.take(rows)

    def put(self, rows, sub, names=None):
        if sub is self.state:
            return
        for name in names or _STATE_FIELDS:
            getattr(self.state, name)[rows] = getattr(sub, name)

    def own_arrays(self):
        """(name, array) of the springs and last root step (a snapshot's part)."""
        return [(n, getattr(self, n)) for n in ("speed", "speed_rate", "turn", "turn_rate",
                                                 "direction", "direction_rate", "delta")]

    def state_arrays(self):
        """(name, array) of the BlendState a snapshot keeps: not the members' sampled
        postures (clip_rot, clip_pos), which each pose overwrites."""
        return [(n, getattr(self.state, n)) for n in _STATE_FIELDS
                if n not in ("clip_rot", "clip_pos")]


_STATE_FIELDS = ("phase", "times", "prev_times", "wrap", "root_pos", "root_yaw", "rot", "pos",
                 "contacts", "clip_rot", "clip_pos")


def widest_gap(directions):
    """The widest angle (rad) between circularly adjacent directions."""
    d = np.sort(np.mod(directions, 2.0 * np.pi))
    return float(np.max(np.diff(np.append(d, d[0] + 2.0 * np.pi))))


class _Rows:
    """A BlendState of some rows (the BlendSet kernels take any object with its arrays)."""


class BlendSource:
    """One blend-space state: the shared BlendSet / BlendSpace and the tables the playback
    kernels read. Per-character playback lives in SourceRows."""

    @classmethod
    def build(cls, k, name, spec, bank, library):
        """The source, or None when the library cannot play it (see module doc)."""
        where = f"states.{name}.blend_space"
        members = _members(spec, bank, library)
        if len(members) < 2:
            return None
        try:
            bset = BlendSet.from_library(members, sync=spec.sync)
            feats = blend_features(np.eye(len(members)), *bset.cycle_summary())
            if spec.params == ("direction",):
                if widest_gap(feats[:, AXES.index("direction")]) > MAX_DIRECTION_GAP:
                    return None     # e.g. walk and walk_back without strafes: no blend between
                return cls(k, name, spec, bset, None, feats, bank, library)
            axes = tuple(p for p in spec.params
                         if np.ptp(feats[:, AXES.index(p)]) >= MIN_SPAN[p])
            if not axes:
                return None
            space = bset.blend_space(axes)
        except LocomotionError as e:
            raise LocomotionError(f"{where}.clips", f"{e.where}: {e.what}") from None
        return cls(k, name, spec, bset, space, feats, bank, library)

    def __init__(self, k, name, spec, bset, space, feats, bank, library):
        self.code, self.name, self.spec = code_of(k), name, spec
        self.set, self.space = bset, space
        self.axes = space.axes if space is not None else ("direction",)
        K = len(bset.names)
        self.members = tuple(bank.index[m] for m in bset.names)   # bank clips, for windows
        speed = feats[:, 0]
        walk = [j for j, m in enumerate(bset.names) if library.roles.get("walk") == m]
        straight = np.abs(feats[:, AXES.index("turn_rate")]) < MIN_SPAN["turn_rate"]
        self.walk_speed = float(speed[walk[0]] if walk else speed.min())
        self.run_speed = float(speed.max())
        self.low = float(speed[straight].min() if straight.any() else speed.min())
        self.high = self.run_speed
        # travel direction per step (not a turning cycle's chord, which points half its turn
        # aside): what steering subtracts so the character travels where the stick points
        self.directions = np.array([bank.infos[c].direction for c in self.members])
        # a direction blend: its members' cycle displacements (left, forward), whose weighted
        # sum points where the blend travels (each member's stride stretched to the blended
        # cycle: blend_features), and the members around the circle
        self.displacement = np.ascontiguousarray(bset.cycle_summary()[1])
        heading = feats[:, AXES.index("direction")]
        self.around = np.argsort(heading)
        self.around_dir = heading[self.around]
        self._phase_tables(bank)
        self._turn_band()
        self.member_table = self._member_table()
        self._warm_up()

    def _phase_tables(self, bank):
        """Per member: phase of its R and L lifts (unwrapped against the first), segment
        durations, and its blend windows' marks (begin, blend_end, blend_begin, end) in phase,
        so transitions and queued clips meet the blend where they would meet that clip."""
        bset = self.set
        self.period = float(bset.knot_u[-1])
        self.seg_duration = np.diff(np.asarray(bset.knot_t), axis=1)       # (K, M) s
        lifts = np.full((len(bset.names), 2), np.nan)
        for j, c in enumerate(bset.cycles):
            if c.knots is not None and c.key_times is not None:
                lifts[j] = phase_of(c, [c.key_times[0], c.key_times[2]])
        known = ~np.isnan(lifts[:, 0])
        if known.any():
            ref, M = lifts[np.argmax(known)], self.period
            lifts[known] = ref + np.mod(lifts[known] - ref + 0.5 * M, M) - 0.5 * M
        self.lifts, self.has_lifts = np.nan_to_num(lifts), known
        synced = np.asarray(bset.synced)
        self.marks = np.zeros((len(bset.names), len(MARKS)))
        for j, c in enumerate(bset.cycles):
            if c.knots is not None:
                blend = bank.infos[self.members[j]].blend
                self.marks[j] = np.mod(phase_of(c, [blend[m] for m in MARKS]), self.period)
        self.marks[~synced] = self.marks[int(np.argmax(synced))]

    def _turn_band(self):
        """Per tabulated speed, the turn rates (min, max) the blend produces while keeping
        that speed (within 1%), found by bisection outwards from straight."""
        self.band_speed = np.linspace(self.low, self.high, BAND_SPEEDS)
        self.band = np.zeros((BAND_SPEEDS, 2))
        if "turn_rate" not in self.axes:
            return
        sp = self.space
        j = self.axes.index("turn_rate")
        lo, hi = sp.low[j], sp.high[j]
        for r, v in enumerate(self.band_speed):
            for side, edge in ((0, lo), (1, hi)):
                a, b = 0.0, edge                      # a reaches, b does not (or is the edge)
                if self._keeps_speed(v, b):
                    a = b
                for _ in range(12 if a != b else 0):
                    m = 0.5 * (a + b)
                    a, b = (m, b) if self._keeps_speed(v, m) else (a, m)
                self.band[r, side] = a

    def _keeps_speed(self, speed, turn):
        target = [speed if a == "speed" else turn for a in self.axes]
        got = self.space.produced(self.space.weights(target)[None])[0]
        return abs(got[self.axes.index("speed")] - speed) <= 0.01 * speed if "speed" in self.axes else True

    def turn_band(self, speed):
        """(min, max) turn rates (R,) reachable at speeds (R,) (interpolated in the table)."""
        f = (speed - self.low) / (self.high - self.low) * (BAND_SPEEDS - 1)
        k = np.clip(f.astype(np.int64), 0, BAND_SPEEDS - 2)
        a = np.clip(f - k, 0.0, 1.0)
        lo = self.band[k, 0] + a * (self.band[k + 1, 0] - self.band[k, 0])
        hi = self.band[k, 1] + a * (self.band[k + 1, 1] - self.band[k, 1])
        return lo, hi

    def _member_table(self):
        """Per member, what the playback kernels read (kernels.playback F_* columns)."""
        t = np.zeros((len(self.set.names), KP.F_COLUMNS))
        # a direction blend travels where the input points relative to the facing its
        # states keep: no member direction for the steering to subtract (their weighted
        # mean, across +-pi, would be meaningless)
        t[:, KP.F_DIRECTION] = self.directions if self.space is not None else 0.0
        t[:, KP.F_LIFT_R], t[:, KP.F_LIFT_L] = self.lifts[:, 0], self.lifts[:, 1]
        t[:, KP.F_HAS_LIFTS] = self.has_lifts
        t[:, KP.F_BEGIN:KP.F_END + 1] = self.marks
        t[:, KP.F_SYNCED] = self.set.synced
        stance = np.asarray(self.set.stance)                              # (K, 2, 2)
        t[:, KP.F_STANCE_L], t[:, KP.F_KNOWN_L] = stance[:, 0, 0], stance[:, 0, 1] >= 0.0
        t[:, KP.F_STANCE_R], t[:, KP.F_KNOWN_R] = stance[:, 1, 0], stance[:, 1, 1] >= 0.0
        t[:, KP.F_CLIP] = self.members
        return t

    def _warm_up(self):
        """Every kernel once, with the argument types of the calls per step (numba compiles
        writable and read-only arrays separately), so none compiles mid-frame."""
        rows = SourceRows(self, 1)
        w = np.zeros((1, len(self.set.names)))
        self.prepare(rows, np.zeros(1, np.int64), w, np.array([self.low]), np.zeros(1),
                     np.zeros(1))
        self.drive(rows, np.zeros(1, np.int64), w, np.ones(1), np.zeros(1, bool), np.zeros(1),
                   1.0 / 60.0, np.zeros(1))
        self.peek(rows, np.zeros(1, np.int64), w, np.zeros(1, bool), 1.0 / 60.0)

    # ---------------------------------------------------------------- per step, over rows
    def prepare(self, sr, rows, w, speed, turn_rate, direction):
        """About to enter: start the springs at the characters' speeds (clamped to the
        members' range) and turn rates (to the band there), or a direction blend's at the
        move directions (R,) relative to the facing, and solve the weights w (R, K)."""
        if self.space is None:
            sr.direction[rows], sr.direction_rate[rows] = direction, 0.0
            KSrc.direction_weights_into(w, np.ascontiguousarray(direction, np.float64),
                                        self.around, self.around_dir)
            return
        v = np.clip(speed, self.low, self.high)
        lo, hi = self.turn_band(v)
        u = np.clip(turn_rate, lo, hi)
        sr.speed[rows], sr.speed_rate[rows] = v, 0.0
        sr.turn[rows], sr.turn_rate[rows] = u, 0.0
        self._solve(w, v, u)

    def enter(self, sr, rows, w, phase):
        """Start playing at phases: clip times from them and the posture. (The root step
        comes with the first step: a source is only held, end-pose, after it has played.)"""
        sub = sr.view(rows)
        sub.phase[:] = phase
        self.set.advance_checked(sub, w, 0.0)             # clip times at the phase, nothing moves
        self._pose(sub, w)
        sr.put(rows, sub)

    def drive(self, sr, rows, w, magnitude, run, turn_rate, dt, direction):
        """Follow the desired speeds and turn rates (a direction blend: the move directions
        relative to the facing, NaN for none: hold) over the step and solve this step's
        weights w (R, K) at the springs' mid-step values."""
        if self.space is None:     # the short way round, the spring kept in (-pi, pi]
            KSrc.direction_drive_into(w, sr.direction, sr.direction_rate, rows, direction,
                                      float(self.spec.halflife), dt, self.around, self.around_dir)
            return
        target = np.clip(magnitude * np.where(run, self.run_speed, self.walk_speed), self.low,
                         self.high)
        h = self.spec.halflife
        v, dv, u, du = sr.speed[rows], sr.speed_rate[rows], sr.turn[rows], sr.turn_rate[rows]
        mid_v = v.copy()
        KP.follow_into(mid_v, dv.copy(), target, h, 0.5 * dt)
        lo, hi = self.turn_band(mid_v)
        turn_rate = np.clip(turn_rate, lo, hi)
        mid_u = u.copy()
        KP.follow_into(mid_u, du.copy(), turn_rate, h, 0.5 * dt)
        np.clip(mid_u, lo, hi, out=mid_u)
        KP.follow_into(v, dv, target, h, dt)
        KP.follow_into(u, du, turn_rate, h, dt)
        sr.speed[rows], sr.speed_rate[rows], sr.turn[rows], sr.turn_rate[rows] = v, dv, u, du
        self._solve(w, mid_v, mid_u)

    def _solve(self, w, speed, turn_rate):
        """Weights for (speed, turn rate) rows inside the band (the caller clamps)."""
        t = np.ascontiguousarray(np.column_stack(
            [speed if a == "speed" else turn_rate for a in self.axes]))
        self.space.solve_into(w, np.clip(t, self.space.low, self.space.high), t)

    def step(self, sr, rows, w, dt):
        """Advance the rows one step; their root steps (dx, dz, dyaw) in the character frame
        land in sr.delta. (Held rows, end-pose blending, are not passed: they keep their
        phase and last root step.) Stepped in place, the state's root is left at the step,
        which `pose` zeroes again, as it is in a copy's rows."""
        sub = sr.view(rows)
        self.set.advance_checked(sub, w, dt, from_zero=True)
        KSrc.step_delta_into(sr.delta, rows, sub.root_pos, sub.root_yaw)
        sr.put(rows, sub, ("phase", "times", "prev_times", "wrap"))

    def step_every_row(self, sr, rows, w, dt, step_dt, s, held, deadzone, direction, k):
        """A direction blend (source k) that every row of crowd state `s` plays, none held,
        at one rate: `drive` over dt and `step` of step_dt, then the phase and root step into
        the slots (held (N, 2) the slots holding it), then `pose_every_row`, in one kernel
        call (KSrc.direction_step_into, KSrc.posed_into) instead of six; direction (N,)
        scratch for the move directions. w: the weights, in place."""
        if sr.step_bound is None:
            st, bs = sr.state, self.set
            sr.step_bound = KB.bind_direction_step(
                direction, w, sr.direction, sr.direction_rate, float(self.spec.halflife),
                self.around, self.around_dir, st.phase, st.times, st.prev_times, st.wrap,
                st.root_pos, st.root_yaw, bs.knot_u, bs.knot_t, bs.synced, bs.span_begin,
                bs.span_end, bs.traj, bs.first, bs.count, bs.t0, bs.frame_time, sr.delta,
                rows, held, s.move, s.facing, s.root_yaw, deadzone, s.slot_time, s.delta,
                s.slot_clip, s.weight_mid, dt)
        KB.direction_step_posed_bound(sr.step_bound, self._pose_bound(sr, rows, w, s, k, held),
                                      step_dt)

    def pose_every_row(self, sr, rows, w, s, k, held):
        """`pose` of every row of crowd state `s`, then the posture and contacts into the
        slots holding source k (held (N, 2)), in one kernel call (KSrc.posed_into)."""
        KB.posed_bound(self._pose_bound(sr, rows, w, s, k, held))

    def _pose_bound(self, sr, rows, w, s, k, held):
        """`pose_every_row`'s arguments, bound at the first call."""
        if sr.pose_bound is None:
            st, bs = sr.state, self.set
            sr.pose_bound = KB.bind_posed(
                s.slot_rot, s.slot_pos, s.src_contacts, k, rows, held, st.rot, st.pos,
                st.clip_rot, st.clip_pos, st.contacts, st.root_pos, st.root_yaw, st.phase,
                st.times, w, bs.frames_rot, bs.frames_pos, bs.first, bs.count, bs.t0,
                bs.frame_time, bs.body_root, bs.knot_u, bs.stance, bs.labels)
        return sr.pose_bound

    def pose(self, sr, rows, w):
        """The motion-root relative postures at the current phases into sr.state.rot / pos."""
        sub = sr.view(rows)
        self._pose(sub, w)
        sr.put(rows, sub, ("rot", "pos", "contacts", "clip_rot", "clip_pos"))

    def peek(self, sr, rows, w, held, dt):
        """(rot, pos, delta) of the rows one step on and the root step to it, from a copy:
        what inertialization needs of a new motion (held rows keep pose and step)."""
        sub = sr.take(rows)
        delta = sr.delta[rows]        # (a copy: rows index it)
        go = ~np.asarray(held, bool)
        if go.all():      # every row goes on: the copy itself steps
            self.set.advance_checked(sub, w, dt, from_zero=True)
            delta = np.column_stack([sub.root_pos[:, 0], sub.root_pos[:, 2], sub.root_yaw])
            self._pose(sub, w)        # (from the origin: the root step is taken first)
            return sub.rot, sub.pos, delta
        if go.any():
            part = _Rows()
            for name in _STATE_FIELDS:
                setattr(part, name, getattr(sub, name)[go])
            self.set.advance_checked(part, w[go], dt, from_zero=True)
            delta[go] = np.column_stack([part.root_pos[:, 0], part.root_pos[:, 2], part.root_yaw])
            self._pose(part, w[go])
            sub.rot[go], sub.pos[go] = part.rot, part.pos
        return sub.rot, sub.pos, delta

    def _pose(self, sub, w):
        self.set.pose_checked(sub, w, from_zero=True)

    # ---------------------------------------------------------------- what readers show
    def label(self, w):
        """The members playing at weights w (K,), e.g. "walk+run" (those above 0.1%)."""
        return "+".join(n for n, x in zip(self.set.names, w) if x > 1e-3) or self.set.names[0]

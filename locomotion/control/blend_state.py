"""Blend-space states: a machine state that plays a BlendSet (blend/interp.py) whose weights
follow the desired speed, and optionally the turn rate, every step, so the speed changes
continuously instead of switching clips.

A state {"blend_space": {"clips": [...], "params": [...]}} (machine.BlendSpec) becomes one
BlendSource per controller. Its BlendSet and BlendSpace are built once; every member clip is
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
sharply). The turn rate asked for is the steering's (its heading spring's rate), so a turn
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
a clip's do. `BlendInfo` is what playback reads of one character's source (a ClipInfo's
fields, times in phase units, with `units` / `seconds` to convert).
"""
import math
from dataclasses import replace

import numpy as np

from ..blend.blend_space import AXES, blend_features
from ..blend.cycles import phase_of
from ..blend.interp import BlendSet
from ..errors import LocomotionError

MIN_SPAN = {"speed": 0.1, "turn_rate": 0.1}   # m/s, rad/s across the members, or the param goes
BAND_SPEEDS = 33        # speeds at which the reachable turn band is tabulated
MARKS = ("begin", "blend_end", "blend_begin", "end")   # a clip's blend windows (annotation)


def code_of(k):
    """slot_clip value of blend source k (-1 is an empty slot, >= 0 a bank clip)."""
    return -2 - k


def follow(value, rate, target, halflife, dt):
    """(value, rate) after dt of a critically damped spring pulling value onto target (exact
    for any dt, as steering.heading_step)."""
    y = 2.0 * math.log(2.0) / halflife
    j0 = value - target
    j1 = rate + j0 * y
    e = math.exp(-y * dt)
    return target + e * (j0 + j1 * dt), e * (rate - j1 * y * dt)


def build_sources(machine, bank, library, n):
    """{state name: BlendSource} for the machine's blend-space states the library can play."""
    out = {}
    for name, state in machine.states.items():
        if state.blend is not None:
            src = BlendSource.build(len(out), name, state.blend, bank, library, n)
            if src is not None:
                out[name] = src
    return out


def _members(spec, bank, library):
    """{clip name: LibraryClip on the bank's motion root} for the listed clips the library has
    (a name is a clip's first, else a role's, as ClipBank.find)."""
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


class BlendSource:
    """One blend-space state for n characters: the shared BlendSet / BlendSpace and each
    character's playback (phase, clip times, weights, speed spring, last root step)."""

    @classmethod
    def build(cls, k, name, spec, bank, library, n):
        """The source, or None when the library cannot play it (see module doc)."""
        where = f"states.{name}.blend_space"
        members = _members(spec, bank, library)
        if len(members) < 2:
            return None
        try:
            bset = BlendSet.from_library(members, sync=spec.sync)
            feats = blend_features(np.eye(len(members)), *bset.cycle_summary())
            axes = tuple(p for p in spec.params
                         if np.ptp(feats[:, AXES.index(p)]) >= MIN_SPAN[p])
            if not axes:
                return None
            space = bset.blend_space(axes)
        except LocomotionError as e:
            raise LocomotionError(f"{where}.clips", f"{e.where}: {e.what}") from None
        return cls(k, name, spec, bset, space, feats, bank, library, n)

    def __init__(self, k, name, spec, bset, space, feats, bank, library, n):
        self.code, self.name, self.spec = code_of(k), name, spec
        self.set, self.space, self.axes = bset, space, space.axes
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
        self._phase_tables(bank)
        self._turn_band()
        self.state, self.ahead = bset.new_state(n), bset.new_state(n)
        self.weights = np.tile(np.eye(K)[0], (n, 1))
        self.speed, self.speed_rate = np.zeros(n), np.zeros(n)   # the springs: value, rate
        self.turn, self.turn_rate = np.zeros(n), np.zeros(n)
        self.delta, self.ahead_delta = np.zeros((n, 3)), np.zeros((n, 3))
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
        self._band = [(0.0, 0.0)] * BAND_SPEEDS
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
        self._band = [tuple(map(float, row)) for row in self.band]

    def _keeps_speed(self, speed, turn):
        target = [speed if a == "speed" else turn for a in self.axes]
        got = self.space.produced(self.space.weights(target)[None])[0]
        return abs(got[self.axes.index("speed")] - speed) <= 0.01 * speed if "speed" in self.axes else True

    def turn_band(self, speed):
        """(min, max) turn rate reachable at a speed (interpolated in the table; plain floats,
        it runs every step)."""
        f = (speed - self.low) / (self.high - self.low) * (BAND_SPEEDS - 1)
        k = min(max(int(f), 0), BAND_SPEEDS - 2)
        a = min(max(f - k, 0.0), 1.0)
        lo0, hi0 = self._band[k]
        lo1, hi1 = self._band[k + 1]
        return lo0 + a * (lo1 - lo0), hi0 + a * (hi1 - hi0)

    def _warm_up(self):
        """Every kernel once, with the argument types of the calls per step (numba compiles
        writable and read-only arrays separately), so none compiles mid-frame."""
        self._solve(0, self.low, 0.0)
        self._advance(self.ahead, 1.0 / 60.0)
        self._pose(self.ahead)

    # ---------------------------------------------------------------- per step
    def prepare(self, i, speed, turn_rate):
        """About to enter: start the speed spring at the character's speed (clamped to the
        members' range) and solve the weights there from scratch."""
        v = min(max(speed, self.low), self.high)
        lo, hi = self.turn_band(v)
        self.speed[i], self.speed_rate[i] = v, 0.0
        self.turn[i], self.turn_rate[i] = min(max(turn_rate, lo), hi), 0.0
        self._solve(i, v, self.turn[i])

    def enter(self, i, phase):
        """Start playing at a phase: clip times from it and the posture. (Its root step comes
        with its first step: a source is only held, end-pose, after it has played.)"""
        st = self.state
        st.phase[i] = phase
        self._advance(st, 0.0)                      # clip times at the phase, nothing moves
        self.pose(i)

    def desired_speed(self, magnitude, run):
        """The input's speed (module doc), clamped to what the blend can do."""
        target = magnitude * (self.run_speed if run else self.walk_speed)
        return min(max(target, self.low), self.high)

    def drive(self, i, magnitude, run, turn_rate, dt):
        """Follow the desired speed and turn rate over the step and solve this step's weights
        (at the springs' mid-step values)."""
        target = self.desired_speed(magnitude, run)
        h = self.spec.halflife
        v, dv = float(self.speed[i]), float(self.speed_rate[i])
        u, du = float(self.turn[i]), float(self.turn_rate[i])
        mid_v = follow(v, dv, target, h, 0.5 * dt)[0]
        lo, hi = self.turn_band(mid_v)
        turn_rate = min(max(turn_rate, lo), hi)
        mid_u = min(max(follow(u, du, turn_rate, h, 0.5 * dt)[0], lo), hi)
        self.speed[i], self.speed_rate[i] = follow(v, dv, target, h, dt)
        self.turn[i], self.turn_rate[i] = follow(u, du, turn_rate, h, dt)
        self._solve(i, mid_v, mid_u)

    def _solve(self, i, speed, turn_rate):
        """Weights for a (speed, turn rate) inside the band (the caller clamps)."""
        self.weights[i] = self.space.weights(
            [speed if a == "speed" else turn_rate for a in self.axes])

    def step(self, i, dt, held):
        """Advance one step (a held source, end-pose blending, keeps its phase and last root
        step); the root step (dx, dz, dyaw) in the character frame lands in delta[i]."""
        if held:
            return
        st = self.state
        st.root_pos[i], st.root_yaw[i] = 0.0, 0.0
        self._advance(st, dt)
        self.delta[i] = st.root_pos[i, 0], st.root_pos[i, 2], st.root_yaw[i]

    def pose(self, i):
        """The motion-root relative posture at the current phase into state.rot / pos."""
        st = self.state
        st.root_pos[i], st.root_yaw[i] = 0.0, 0.0
        self._pose(st)

    def peek(self, i, dt, held):
        """The posture one step on (ahead.rot / pos) and the root step to it (ahead_delta),
        from a copy: what inertialization needs of a new motion."""
        st, a = self.state, self.ahead
        for name in ("phase", "times", "prev_times", "wrap", "rot", "pos", "contacts"):
            np.copyto(getattr(a, name), getattr(st, name))
        if held:
            self.ahead_delta[i] = self.delta[i]
            return
        a.root_pos[i], a.root_yaw[i] = 0.0, 0.0
        self._advance(a, dt)
        self.ahead_delta[i] = a.root_pos[i, 0], a.root_pos[i, 2], a.root_yaw[i]
        a.root_pos[i], a.root_yaw[i] = 0.0, 0.0
        self._pose(a)

    # BlendSet.advance / pose validate the weights on every call (~6 us each); these come
    # from the blend space (finite, in [0, 1], contiguous (n, K)), so go to the kernels' part
    def _advance(self, state, dt):
        self.set._advance(state, self.weights, dt)

    def _pose(self, state):
        self.set._pose(state, self.weights)

    # ---------------------------------------------------------------- what playback reads
    def seconds_per_unit(self, i):
        """Seconds one phase unit lasts now (the blended duration of the current segment)."""
        w = self.weights[i] * np.asarray(self.set.synced)
        total = w.sum()
        if total <= 0.0:
            return 1.0
        seg = min(int(self.state.phase[i]), self.seg_duration.shape[1] - 1)
        return float(w @ self.seg_duration[:, seg] / total)

    def phase_keys(self, i):
        """(R lift, L lift, next R lift) phases of the blended stride, or None."""
        w = self.weights[i] * self.has_lifts
        total = w.sum()
        if total <= 0.0:
            return None
        r, left = (w @ self.lifts) / total
        return (float(r), float(r + np.mod(left - r, self.period)), float(r + self.period))

    def downs(self, i):
        """Phases at which a foot is planted: the blended stance starts (sorted)."""
        stance = np.asarray(self.set.stance)                              # (K, 2, 2)
        out = []
        for foot in (0, 1):
            w = self.weights[i] * (stance[:, foot, 1] >= 0.0)
            if w.sum() > 0.0:
                out.append(np.mod(w @ stance[:, foot, 0] / w.sum(), self.period))
        return np.sort(np.array(out))

    def direction(self, i):
        return float(self.weights[i] @ self.directions)

    def dominant_clip(self, i):
        """Bank index of the member with the most weight."""
        return self.members[int(np.argmax(self.weights[i]))]

    def blend_marks(self, i):
        """{begin, blend_end, blend_begin, end} in phase: those of the synchronised member
        with the most weight."""
        w = self.weights[i] * np.asarray(self.set.synced)
        return dict(zip(MARKS, self.marks[int(np.argmax(w))].tolist()))

    def label(self, i):
        """The members playing, e.g. "walk+run" (those above 0.1% weight)."""
        w = self.weights[i]
        return "+".join(n for n, x in zip(self.set.names, w) if x > 1e-3) or self.set.names[0]


class BlendInfo:
    """Character i's blend source as playback reads a clip (a ClipInfo's fields), in phase
    units: a seamless cycle [0, period) of the blended stride."""
    seamless = True
    locomotion = True
    role = None

    def __init__(self, source, i, bank):
        self.source, self.i, self.bank = source, i, bank
        self.index = source.code
        self.cycle = (0.0, source.period)

    @property
    def blend(self):
        return self.source.blend_marks(self.i)

    @property
    def name(self):
        return self.source.label(self.i)

    @property
    def phase_keys(self):
        return self.source.phase_keys(self.i)

    @property
    def downs(self):
        return self.source.downs(self.i)

    @property
    def direction(self):
        return self.source.direction(self.i)

    @property
    def window_clip(self):
        """The ClipInfo whose blend windows time transitions of "window" duration."""
        return self.bank.infos[self.source.dominant_clip(self.i)]

    def contacts_at(self, t):
        c = self.source.state.contacts[self.i]
        return bool(c[0]), bool(c[1])

    def units(self, seconds):
        """Seconds of playing time as phase units, at the current weights."""
        return seconds / self.source.seconds_per_unit(self.i)

    def seconds(self, units):
        return None if units is None else units * self.source.seconds_per_unit(self.i)

    def local_time(self):
        """Local time (s) of the member with the most weight."""
        k = int(np.argmax(self.source.weights[self.i]))
        return float(self.source.state.times[self.i, k])

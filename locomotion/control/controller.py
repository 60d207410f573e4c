"""Controller: the fixed-timestep locomotion controller a game embeds, a crowd of one.

    from locomotion import ClipLibrary, Controller, Input
    ctrl = Controller(ClipLibrary.builtin(), hz=60)
    pose = ctrl.update(frame_dt, Input(move=(x, z), run=False))   # WorldPose to draw

`update(dt, input)` runs whole fixed steps from an accumulator, at most MAX_STEPS_PER_UPDATE
per call (a longer frame drops the rest of its time: the game slows down instead of spiralling
into ever longer frames), and returns the posture interpolated between the last two steps by
the leftover fraction. `step(input)` runs exactly one step.

Coordinates: world metres, +Y up; heading is a yaw about +Y with facing (sin yaw, 0, cos yaw),
so yaw 0 faces +Z and positive yaw turns left. `root_position` is the character's motion root:
the smoothed ground point under the hips (y = 0, or the followed ground height with
`ground=fn`); `heading` its yaw.

Uneven ground: `ground=fn`, fn(x, z) -> height (or (height, normal)) over single points and
arrays (locomotion/ground.py has flat, slope, stairs and heightfield). The motion root
follows the ground's height, smoothed; feet are planted on the ground under them, soles
turned to its normal (at most 25 degrees), and the pelvis goes down where a leg would not
reach. The function is called once per step for all the points it needs.

Events: `on("state", cb)` calls cb(previous_state, state, time) when the state changes;
`on("footstep", cb)` calls cb(foot, position, time) when a foot ("left"/"right") is planted,
position being the ankle's world position (3,). `queue(clip_or_role)` plays clips next, in
order, each once, connected at the blend windows as the course's demo does; the state
machine resumes when the queue is empty (input is ignored meanwhile, state "queue").

A state of the machine may be a blend space (control/blend_state.py): the input's magnitude
and run flag set a desired speed, the steering's turn rate a desired turn rate, and the state
plays the BlendSet whose weights give them, re-solved every step.

Foot locking runs by default (`ctrl.foot_lock`, ik/foot_lock.py; None when the library's clips
give no legs); `footlock=False` (the CLI's --no-footlock) skips it. While it runs, `contacts`
(and footsteps) are the feet it holds locked, which do stand still; otherwise they are the
contact labels of the clip shown most.

Everything runs in a `Crowd` of one character (control/crowd.py): one code path.
"""
import math
from dataclasses import dataclass

import numpy as np

from ..errors import LocomotionError
from .crowd import MAX_STEPS_PER_UPDATE, Crowd, FixedStep, WorldPose, check_rate

__all__ = ["Controller", "Input", "WorldPose", "MAX_STEPS_PER_UPDATE"]


@dataclass(frozen=True)
class Input:
    """move: desired velocity direction on the ground (x, z), magnitude 0..1 (longer is
    clamped); run: prefer running; facing: optional yaw to keep (strafe / walk back)."""
    move: tuple = (0.0, 0.0)
    run: bool = False
    facing: object = None

    def __post_init__(self):
        try:
            x, z = (float(v) for v in self.move)
        except (TypeError, ValueError):
            raise LocomotionError("move", f"must be two numbers (x, z), got {self.move!r}") from None
        if not (math.isfinite(x) and math.isfinite(z)):
            raise LocomotionError("move", "must be finite")
        m = math.hypot(x, z)
        if m > 1.0:
            x, z = x / m, z / m
        object.__setattr__(self, "move", (x, z))
        object.__setattr__(self, "run", bool(self.run))
        if self.facing is not None:
            try:
                f = float(self.facing)
            except (TypeError, ValueError):
                f = math.nan
            if not math.isfinite(f):
                raise LocomotionError("facing", f"must be a finite yaw in radians, got {self.facing!r}")
            object.__setattr__(self, "facing", f)

    @property
    def magnitude(self):
        return math.hypot(*self.move)


class Controller:
    def __init__(self, library, hz=60, machine=None, transition=None, footlock=True,
                 ground=None):
        check_rate(hz)
        self.crowd = Crowd(library, 1, hz, machine, transition, footlock, ground=ground)
        c = self.crowd
        self.library, self.store, self.skeleton = library, c.store, c.skeleton
        self.machine, self.hz, self.dt = c.machine, c.hz, c.dt
        self.footlock, self.foot_lock = c.footlock, c.foot_lock
        self._callbacks = {"state": [], "footstep": []}
        self._move, self._run, self._facing = np.zeros((1, 2)), np.zeros(1, bool), np.zeros(1)
        self.reset()

    # ---------------------------------------------------------------- public API
    def reset(self, position=(0.0, 0.0, 0.0), heading=0.0):
        """Start over in the initial state at a ground position and heading."""
        self.crowd.reset(0, position, heading)
        self.clock = FixedStep(self.dt)
        self.steps, self.time = 0, 0.0
        self.input = Input()

    def on(self, event, callback):
        if event not in self._callbacks:
            raise LocomotionError("event", f"unknown event {event!r} (use state, footstep)")
        self._callbacks[event].append(callback)

    def queue(self, clip_or_role):
        """Play a clip (name or role) next; consumed on the next step."""
        self.crowd.queue(0, clip_or_role)

    def update(self, dt, inp=None):
        """Advance the wall-clock dt in fixed steps; the render pose between the last two."""
        for _ in range(self.clock.steps(dt)):
            self.step(inp)
        return self.render_pose(self.clock.alpha)

    def step(self, inp=None):
        """One fixed step (the stages: control/crowd.py)."""
        if inp is not None:
            self.input = inp if isinstance(inp, Input) else Input(*inp)
        i = self.input
        self._move[0] = i.move
        self._run[0] = i.run
        self._facing[0] = math.nan if i.facing is None else i.facing
        self.crowd.step(self._move, self._run, self._facing)
        self.steps += 1
        self.time = self.steps * self.dt
        self._emit()
        return self.pose

    def render_pose(self, alpha):
        p = self.crowd.render_pose(alpha)
        return WorldPose(p.positions[0], p.rotations[0])

    @property
    def accumulator(self):
        """Wall-clock time not yet stepped (less than one step after `update`)."""
        return self.clock.accumulator

    @property
    def pose(self):
        """World pose of the last step."""
        s = self.crowd.s
        return WorldPose(s.world_pos[0].copy(), s.world_rot[0].copy())

    @property
    def root_position(self):
        return self.crowd.s.root_pos[0].copy()

    @property
    def heading(self):
        return float(self.crowd.s.root_yaw[0])

    @property
    def state(self):
        return self.crowd.state_names[int(self.crowd.s.state[0])]

    @property
    def contacts(self):
        c = self.crowd.s.contacts[0]
        return bool(c[0]), bool(c[1])

    @property
    def queued(self):
        """Names of the clips waiting to play: a queued switch not yet started, then the
        queue in order."""
        s, infos = self.crowd.s, self.store.infos
        names = []
        if s.pend[0, 0] and s.pend[0, 1] == len(self.crowd.state_names) - 1:
            names.append(infos[s.pend[0, 2]].name)
        head, n = int(s.queue_head[0]), int(s.queue_len[0])
        return names + [infos[s.queue[0, (head + k) % s.queue.shape[1]]].name for k in range(n)]

    @property
    def active_clips(self):
        """[(clip name, local time s, weight)] of the slots playing now (a blend-space slot:
        its members with weight joined by '+', the local time of the main one)."""
        s, out = self.crowd.s, []
        for slot in (0, 1):
            c = int(s.slot_clip[0, slot])
            if c == -1:
                continue
            w = 1.0 if s.slot_clip[0, 1] == -1 else (float(s.weight[0]) if slot else
                                                    1.0 - float(s.weight[0]))
            if c >= 0:
                out.append((self.store.infos[c].name, float(s.slot_time[0, slot]), w))
            else:
                k = -2 - c
                src = self.crowd.sources[k]
                sw = s.src_w[0, k, :len(src.set.names)]
                main = int(np.argmax(sw))
                out.append((src.label(sw), float(self.crowd.rows[k].state.times[0, main]), w))
        return out

    @property
    def blend_weights(self):
        """{clip name: weight} of the blend space the character shows most ({} if none)."""
        s = self.crowd.s
        dom = 1 if s.slot_clip[0, 1] != -1 and s.weight[0] >= 0.5 else 0
        c = int(s.slot_clip[0, dom])
        if c >= 0:
            return {}
        src = self.crowd.sources[-2 - c]
        return dict(zip(src.set.names, s.src_w[0, -2 - c, :len(src.set.names)].tolist()))

    @property
    def sources(self):
        """{state name: BlendSource} of the machine's blend-space states the library plays."""
        return {src.name: src for src in self.crowd.sources}

    # ---------------------------------------------------------------- events
    def _emit(self):
        s, cb = self.crowd.s, self._callbacks
        if s.changed[0] and cb["state"]:
            names = self.crowd.state_names
            old, new = names[int(s.prev_state[0])], names[int(s.state[0])]
            for f in cb["state"]:
                f(old, new, self.time - self.dt)   # the switch starts the step
        who, foot, pos = self.crowd.footsteps()     # drained every step: nothing piles up
        if cb["footstep"]:
            for side, p in zip(foot, pos):
                for f in cb["footstep"]:
                    f(("left", "right")[side], p.copy(), self.time)

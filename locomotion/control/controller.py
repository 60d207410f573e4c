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

Events (control/events.py): `on("state", cb)` calls cb(previous_state, state, time) when
the state changes; `on("footstep", cb)` calls cb(foot, position, time) when a foot
("left"/"right") is planted, position being the ankle's world position (3,); also clip_end,
transition and notify; `off(event, cb)`.

The game owns the character (control/placement.py, control/snapshot.py): `teleport`,
`correct`, `play_rate`, the readouts `root_velocity`, `root_delta`, `render_root`,
`local_pose`, and `save` / `restore`. `queue(clip_or_role)` plays clips next, in
order, each once, connected at the blend windows as the course's demo does; the state
machine resumes when the queue is empty (input is ignored meanwhile, state "queue").
`play(clip)` starts one now instead, `cancel()` returns to the machine. The machine's
parameters are the game's inputs: `set(name, value)`, `trigger(name)`.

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
from ..validation import boolean, number, shown, vector
from . import placement, snapshot
from .crowd import MAX_MOVE, MAX_STEPS_PER_UPDATE, Crowd, FixedStep, WorldPose, check_rate

__all__ = ["Controller", "Input", "WorldPose", "MAX_STEPS_PER_UPDATE", "MAX_MOVE"]


@dataclass(frozen=True)
class Input:
    """move: desired velocity direction on the ground (x, z), magnitude 0..1 (longer is
    clamped); run: prefer running; facing: optional yaw to keep (strafe / walk back)."""
    move: tuple = (0.0, 0.0)
    run: bool = False
    facing: object = None

    def __post_init__(self):
        x, z = (float(v) for v in vector(self.move, 2, "move", MAX_MOVE, "two numbers (x, z)"))
        m = math.hypot(x, z)
        if m > 1.0:
            x, z = x / m, z / m
        object.__setattr__(self, "move", (x, z))
        object.__setattr__(self, "run", boolean(self.run, "run"))
        if self.facing is not None:
            object.__setattr__(self, "facing", number(self.facing, "facing",
                                                      what="a yaw in radians"))

    @classmethod
    def checked(cls, move, run, facing):
        """An Input of values already checked (a restored one): no validation."""
        inp = object.__new__(cls)
        for name, v in (("move", move), ("run", run), ("facing", facing)):
            object.__setattr__(inp, name, v)
        return inp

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
        self.foot_lock = c.foot_lock
        c.keeps_footsteps = False      # footsteps are events here (`on("footstep", cb)`)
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
        """Call callback(...) on an event (control/events.py): state(previous_state, state,
        time), footstep(foot, position, time), clip_end(clip, time), transition(phase,
        from_state, to_state, mode, time), notify(name, clip, clip_time, time). An unknown
        event or a callback that cannot take those arguments is refused here."""
        self.crowd.listen(event, callback, False)

    def off(self, event, callback):
        """Stop calling a callback registered with `on`."""
        self.crowd.off(event, callback)

    def queue(self, clip_or_role):
        """Play a clip (name or role) next; consumed on the next step."""
        self.crowd.queue(0, clip_or_role)

    def play(self, clip_or_role, interrupt=True, fade=0.2):
        """Start a clip now from any state (crossfaded over `fade` s, or inertialized when
        the machine's transitions are); the machine resumes when it ends. interrupt=False
        queues it (`queue`)."""
        self.crowd.play(0, clip_or_role, interrupt, fade)

    def cancel(self):
        """Stop queued and played clips (and a one-shot state): the machine's state returns
        on the next step, with a transition."""
        self.crowd.cancel(0)

    def set(self, name, value):
        """Set a machine parameter (a bool or a float; see the machine's "parameters")."""
        self.crowd.set(0, name, value)

    def trigger(self, name):
        """Fire a trigger parameter: consumed by the transition it enables, else dropped at
        the end of the next step."""
        self.crowd.trigger(0, name)

    def parameter(self, name):
        """A machine parameter's value now (a trigger: whether it is still set)."""
        v = self.crowd.parameter(name)[0]
        return bool(v) if isinstance(v, np.bool_) else float(v)

    def play_layer(self, name, clip, fade=0.2, loop=True):
        """Play a clip (name or role) on the machine's layer `name` (Crowd.play_layer)."""
        self.crowd.play_layer(0, name, clip, fade, loop)

    def stop_layer(self, name, fade=0.2):
        """Fade layer `name` out over `fade` seconds."""
        self.crowd.stop_layer(0, name, fade)

    def set_layer_weight(self, name, w):
        """Layer `name`'s weight, 0..1."""
        self.crowd.set_layer_weight(0, name, w)

    def look_at(self, target, weight=1.0):
        """Turn the upper spine, neck and head toward a world point (3,), eased in; None
        releases it (Crowd.look_at: limits, clamping)."""
        self.crowd.look_at(0, target, weight)

    def update(self, dt, inp=None):
        """Advance the wall-clock dt in fixed steps; the render pose between the last two.
        A listener's exception is raised after the frame's steps (and their events)."""
        for _ in range(self.clock.steps(dt)):
            self._advance(inp)
        self.crowd.listeners.raise_errors()
        return self.render_pose(self.clock.alpha)

    def step(self, inp=None):
        """One fixed step (the stages: control/crowd.py), then its events."""
        self._advance(inp)
        self.crowd.listeners.raise_errors()
        return self.pose

    def _advance(self, inp):
        if inp is not None:
            if not isinstance(inp, (Input, tuple, list)):
                raise LocomotionError("input", f"must be an Input or (move, run[, facing]), "
                                      f"got {shown(inp)}")
            self.input = inp if isinstance(inp, Input) else Input(*inp)
        i, move = self.input, self._move
        move[0, 0], move[0, 1] = i.move     # floats, not a tuple row: a tenth of the cost
        self._run[0] = i.run
        self._facing[0] = math.nan if i.facing is None else i.facing
        self.crowd.advance(self._move, self._run, self._facing)
        self.steps += 1
        self.time = self.steps * self.dt

    def render_pose(self, alpha):
        """The pose between the last two steps (alpha 0: the previous one), with its motion
        root (`render_root`)."""
        p = self.crowd.render_pose(alpha)
        return WorldPose(p.positions[0], p.rotations[0], p.root_position[0], float(p.heading[0]))

    def render_root(self, alpha):
        """(position (3,), heading) of the motion root between the last two steps, as
        `render_pose` interpolates (the heading the short way round, wrapped to (-pi, pi])."""
        pos, heading = self.crowd.render_root(alpha)
        return pos[0], float(heading[0])

    def teleport(self, position, heading=None):
        """Move the character to a ground position (y from the ground), turned to `heading`
        (None: as it is), carrying on with what it was doing (Crowd.teleport)."""
        self.crowd.teleport(0, position, heading)

    def correct(self, position):
        """The game's collision result for the last step: the motion root continues from this
        ground position (Crowd.correct)."""
        self.crowd.correct(0, position)

    def save(self):
        """A snapshot (bytes, a few kB) of everything that changes in this character, its
        clock and held input: not the library, the machine or the callbacks."""
        return snapshot.save(self.crowd, None, (self.steps, self.time, self.clock.accumulator))

    def restore(self, data):
        """Continue, bit for bit, from `save()` of a controller on the same library and
        machine (LocomotionError for any other snapshot)."""
        self.steps, self.time, self.clock.accumulator = self.crowd.restore(data)
        s = self.crowd.s
        facing = float(s.facing[0])
        self.input = Input.checked((float(s.move[0, 0]), float(s.move[0, 1])), bool(s.run[0]),
                                   None if math.isnan(facing) else facing)

    @property
    def play_rate(self):
        """Clip time and root motion scaled together, 0.25 .. 2 (1: as recorded)."""
        return float(self.crowd.s.play_rate[0])

    @play_rate.setter
    def play_rate(self, rate):
        self.crowd.set_play_rate(0, rate)

    @property
    def root_velocity(self):
        """(3,) world velocity (m/s) of the motion root over the last step."""
        return self.crowd.root_velocity[0]

    @property
    def root_delta(self):
        """(dx, dz, dyaw) of the motion root over the last step (world metres, radians)."""
        return self.crowd.root_delta[0]

    def local_pose(self):
        """(rotations (J, 4), translations (J, 3)) local to each parent (the root joint in
        the world), after layers and foot locking: for skinning."""
        rot, pos = self.crowd.local_pose()
        return rot[0], pos[0]

    @property
    def footlock(self):
        """Whether foot locking runs; set it back on and it starts from the current pose."""
        return self.crowd.footlock

    @footlock.setter
    def footlock(self, on):
        self.crowd.footlock = on

    @property
    def accumulator(self):
        """Wall-clock time not yet stepped (less than one step after `update`)."""
        return self.clock.accumulator

    @property
    def pose(self):
        """World pose of the last step."""
        s = self.crowd.s
        return WorldPose(s.world_pos[0].copy(), s.world_rot[0].copy(), s.root_pos[0].copy(),
                         self.heading)

    @property
    def root_position(self):
        return self.crowd.s.root_pos[0].copy()

    @property
    def heading(self):
        """Yaw of the motion root wrapped to (-pi, pi] (a trace's root_yaw is continuous)."""
        return placement.wrap_yaw(float(self.crowd.s.root_yaw[0]))

    @property
    def lean(self):
        """Radians the character leans into its turn (positive to its left), see Crowd.lean."""
        return float(self.crowd.s.lean[0])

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
        return dict(self.crowd._named)

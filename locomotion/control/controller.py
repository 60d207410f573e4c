"""Controller: the fixed-timestep locomotion controller a game embeds.

    from locomotion import ClipLibrary, Controller, Input
    ctrl = Controller(ClipLibrary.builtin(), hz=60)
    pose = ctrl.update(frame_dt, Input(move=(x, z), run=False))   # WorldPose to draw

`update(dt, input)` runs whole fixed steps from an accumulator, at most MAX_STEPS_PER_UPDATE
per call (a longer frame drops the rest of its time: the game slows down instead of spiralling
into ever longer frames), and returns the posture interpolated between the last two steps by
the leftover fraction. `step(input)` runs exactly one step.

Coordinates: world metres, +Y up; heading is a yaw about +Y with facing (sin yaw, 0, cos yaw),
so yaw 0 faces +Z and positive yaw turns left. `root_position` is the character's motion root:
the smoothed ground point under the hips (y = 0); `heading` its yaw.

Events: `on("state", cb)` calls cb(previous_state, state, time) when the state changes;
`on("footstep", cb)` calls cb(foot, position, time) when a foot ("left"/"right") is planted,
position being the ankle's world position (3,). `queue(clip_or_role)` plays clips next, in
order, each once, connected at the blend windows as the course's demo does; the state
machine resumes when the queue is empty (input is ignored meanwhile, state "queue").

A state of the machine may be a blend space (control/blend_state.py): the input's magnitude
and run flag set a desired speed, the steering's turn rate a desired turn rate, and the state
plays the BlendSet whose weights give them, re-solved every step.

Foot locking runs in stage 11 by default: `ctrl.foot_lock` is a `FootLock` (ik/foot_lock.py;
None when the library's clips give no legs), or any callable `foot_lock(bufs, contacts, dt)`
that corrects `bufs.local_rot` (N, J, 4) after FK and refreshes `bufs.world_rot` /
`bufs.world_pos`. `footlock=False` (the CLI's --no-footlock) skips it. While it runs,
`contacts` (and footsteps) are the feet it holds locked, which do stand still; otherwise they
are the contact labels of the clip shown most.
"""
import math
from dataclasses import dataclass

import numpy as np

from ..errors import LocomotionError
from ..ik.foot_lock import FootLock
from ..kernels import pipeline as P
from ..kernels.fk import fk_into
from ..kernels.sample import blend_into
from . import steering as S
from .bank import ClipBank
from .blend_state import build_sources
from .machine import Machine
from .playback import EMPTY, Buffers, Playback

MAX_STEPS_PER_UPDATE = 8   # 60 Hz: frames longer than 133 ms lose the excess time
QUEUE_STATE = "queue"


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


@dataclass(frozen=True)
class WorldPose:
    positions: np.ndarray   # (J, 3) world metres, Y up
    rotations: np.ndarray   # (J, 4) world rotations w x y z


class Controller:
    def __init__(self, library, hz=60, machine=None, transition=None, footlock=True):
        if not (isinstance(hz, (int, float)) and 1 <= hz <= 1000):
            raise LocomotionError("hz", f"must be a step rate between 1 and 1000, got {hz!r}")
        self.library = library
        self.bank = ClipBank(library)
        self.skeleton = self.bank.skeleton
        machine = machine if isinstance(machine, Machine) else Machine.load(machine)
        self.machine = machine.with_mode(transition) if transition else machine
        self.hz, self.dt = float(hz), 1.0 / float(hz)
        self.footlock = bool(footlock)
        self.foot_lock = FootLock.for_controller(library)   # stage 11, warmed up
        self._callbacks = {"state": [], "footstep": []}
        self._parents = np.ascontiguousarray(self.skeleton.parents)
        self.bufs = Buffers(1, self.skeleton.num_joints)
        self.sources = build_sources(self.machine, self.bank, library, 1)   # warmed up
        self._warm_up()
        self.reset()

    # ---------------------------------------------------------------- public API
    def reset(self, position=(0.0, 0.0, 0.0), heading=0.0):
        """Start over in the initial state at a ground position and heading."""
        J = self.skeleton.num_joints
        self.bufs = b = Buffers(1, J)
        b.root_pos[0] = (position[0], 0.0, position[2])
        b.root_yaw[0] = heading
        self.play = Playback(self.machine, self.bank, b, 0, self.dt, self.sources)
        clip = self.play.clip_of(self.machine.initial)
        if clip is None:
            raise LocomotionError("machine.initial", f"the library has no clip for state "
                                  f"{self.machine.initial!r}")
        info = self.play.info_of(clip)
        self.play.start(clip, info.blend["begin"] if info.locomotion else info.cycle[0])
        self.time, self.accumulator, self.steps = 0.0, 0.0, 0
        self.input = Input()
        self._pose_now(0.0)
        np.copyto(b.prev_rel_rot, b.rel_rot)
        np.copyto(b.prev_rel_pos, b.rel_pos)
        np.copyto(b.prev_world_rot, b.world_rot)
        np.copyto(b.prev_world_pos, b.world_pos)
        self.contacts = self._contacts()

    def on(self, event, callback):
        if event not in self._callbacks:
            raise LocomotionError("event", f"unknown event {event!r} (use state, footstep)")
        self._callbacks[event].append(callback)

    def queue(self, clip_or_role):
        """Play a clip (name or role) next; consumed on the next step."""
        self.play.queue.append(self.bank.find(clip_or_role, "queue"))

    def update(self, dt, inp=None):
        """Advance the wall-clock dt in fixed steps; the render pose between the last two."""
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt >= 0):
            raise LocomotionError("dt", f"must be a finite time >= 0, got {dt!r}")
        self.accumulator += dt
        n = 0
        while self.accumulator >= self.dt and n < MAX_STEPS_PER_UPDATE:
            self.step(inp)
            self.accumulator -= self.dt
            n += 1
        if n == MAX_STEPS_PER_UPDATE:
            self.accumulator = min(self.accumulator, self.dt)
        return self.render_pose(self.accumulator / self.dt)

    def render_pose(self, alpha):
        b = self.bufs
        rot, pos = np.empty_like(b.world_rot), np.empty_like(b.world_pos)
        blend_into(rot, pos, b.prev_world_rot, b.prev_world_pos, b.world_rot, b.world_pos,
                   np.array([min(1.0, max(0.0, alpha))]))
        return WorldPose(pos[0], rot[0])

    @property
    def pose(self):
        """World pose of the last step."""
        return WorldPose(self.bufs.world_pos[0].copy(), self.bufs.world_rot[0].copy())

    @property
    def root_position(self):
        return self.bufs.root_pos[0].copy()

    @property
    def heading(self):
        return float(self.bufs.root_yaw[0])

    @property
    def state(self):
        return self.play.state

    @property
    def active_clips(self):
        """[(clip name, local time s, weight)] of the slots playing now (a blend-space slot:
        its members with weight joined by '+', the local time of the main one)."""
        b, out = self.bufs, []
        for s in (0, 1):
            c = int(b.slot_clip[0, s])
            if c != EMPTY:
                w = self.play.slot_weight(s, float(b.weight[0]))
                info = self.play.info_of(c)
                t = float(b.slot_time[0, s]) if c >= 0 else info.local_time()
                out.append((info.name, t, w))
        return out

    @property
    def blend_weights(self):
        """{clip name: weight} of the blend space the character shows most ({} if none)."""
        c = int(self.bufs.slot_clip[0, self.play.dominant()])
        if c >= 0:
            return {}
        src = self.play.info_of(c).source
        return dict(zip(src.set.names, src.weights[0].tolist()))

    # ---------------------------------------------------------------- one step
    def step(self, inp=None):
        """One fixed step, as the stages of the pipeline."""
        inp = self._stage_read_input(inp)                    # 1. read input
        conds = self._stage_steer(inp)                       # 2. steer
        self._stage_machine(conds)                           # 3. state machine tick
        self._stage_trigger()                                # 4. start due switches / loops
        self._stage_advance()                                # 5. advance clips, root motion
        self._stage_integrate_root()                         # 6. move the motion root
        self._stage_sample_blend()                           # 7. sample and blend
        self._stage_inertialize()                            # 8. inertialization offsets
        self._stage_connect()                                # 9. connect (horizontal align)
        self._stage_fk()                                     # 10. forward kinematics
        self._stage_foot_lock()                              # 11. foot lock and IK
        self._stage_publish()                                # 12. publish pose and events
        return self.pose

    def _stage_read_input(self, inp):
        if inp is not None:
            self.input = inp if isinstance(inp, Input) else Input(*inp)
        return self.input

    def _stage_steer(self, inp):
        p, b, st = self.play, self.bufs, self.machine.steering
        info = p.info(0)
        done = not b.slot_loop[0, 0] and b.slot_time[0, 0] >= info.blend["blend_begin"]
        conds = S.conditions(inp, float(b.root_yaw[0]), st, bool(done))
        if p.state == QUEUE_STATE:
            b.heading_step[0] = np.nan      # a queued clip turns as it was recorded
            b.heading_rate[0] = 0.0
            return conds
        steer = self.machine.states[p.state].steer
        b.heading_step[0], b.heading_rate[0] = S.step_heading(
            inp, steer, float(b.root_yaw[0]), float(b.heading_rate[0]), self._travel_direction(),
            st, self.dt)
        return conds

    def _travel_direction(self):
        b, p = self.bufs, self.play
        d0 = p.info(0).direction
        if b.slot_clip[0, 1] == EMPTY:
            return d0
        return d0 + float(b.weight[0]) * S.wrap_angle(p.info(1).direction - d0)

    def _stage_machine(self, conds):
        p = self.play
        if p.state == QUEUE_STATE or (p.pending is not None and p.pending.state == QUEUE_STATE):
            if p.pending is None:
                nxt = p.queue.popleft() if p.queue else None
                state = QUEUE_STATE if nxt is not None else p.resume_state
                clip = nxt if nxt is not None else p.clip_of(state)
                p.request(state, clip, self.machine.queue, nxt is None)
            return
        if p.queue:
            p.resume_state = p.state
            p.request(QUEUE_STATE, p.queue.popleft(), self.machine.queue, False)
            return
        t = self.machine.choose(p.state, conds, p.time_in_state,
                                lambda name: p.clip_of(name) is not None)
        if t is None:
            p.cancel()
        else:
            p.request(t.target, p.clip_of(t.target), t, True)

    def _stage_trigger(self):
        self.play.trigger(self._emit_state)

    def _stage_advance(self):
        p, b, bank = self.play, self.bufs, self.bank
        b.weight_mid[0] = p.advance_fade()
        p.last_times[:, 0] = b.slot_time[0]
        P.root_motion_into(b.delta, b.slot_time, b.slot_time, b.slot_clip, b.slot_rate,
                           b.slot_loop, b.weight_mid, bank.traj, bank.clip_start,
                           bank.clip_frames, bank.clip_dt, bank.clip_wrap, self.dt)
        p.advance_sources(self.input, b.weight_mid[0])
        p.last_times[:, 1] = b.slot_time[0]

    def _stage_integrate_root(self):
        b = self.bufs
        P.integrate_root_into(b.root_pos, b.root_yaw, b.root_off, b.root_off_vel, b.delta,
                              b.heading_step, b.halflife, self.dt)

    def _stage_sample_blend(self):
        b, bank = self.bufs, self.bank
        P.sample_slots_into(b.slot_rot, b.slot_pos, bank.rel_rot, bank.rel_pos, bank.clip_start,
                            bank.clip_frames, bank.clip_dt, b.slot_clip, b.slot_time)
        self.play.pose_sources()
        P.blend_slots_into(b.blend_rot, b.blend_pos, b.slot_rot, b.slot_pos, b.slot_clip,
                           b.weight)

    def _stage_inertialize(self, dt=None):
        b = self.bufs
        np.copyto(b.prev_rel_rot, b.rel_rot)
        np.copyto(b.prev_rel_pos, b.rel_pos)
        P.inertialize_apply_into(b.rel_rot, b.rel_pos, b.off_rot, b.off_rot_vel, b.off_pos,
                                 b.off_pos_vel, b.blend_rot, b.blend_pos, b.halflife,
                                 self.dt if dt is None else dt)

    def _stage_connect(self):
        b = self.bufs
        P.connect_into(b.local_rot, b.local_pos, b.rel_rot, b.rel_pos, b.root_pos, b.root_yaw)

    def _stage_fk(self):
        b = self.bufs
        np.copyto(b.prev_world_rot, b.world_rot)
        np.copyto(b.prev_world_pos, b.world_pos)
        fk_into(b.world_rot, b.world_pos, b.local_rot, b.local_pos, self._parents)

    def _stage_foot_lock(self):
        if self.footlock and self.foot_lock is not None:
            self.foot_lock(self.bufs, self._contacts(), self.dt)

    def _stage_publish(self):
        b = self.bufs
        self.play.finish_fade()
        self.play.time_in_state += self.dt
        np.copyto(b.last_delta, b.delta)
        self.steps += 1
        self.time = self.steps * self.dt
        before, self.contacts = self.contacts, self._reported_contacts()
        for side, foot in enumerate(("left", "right")):
            if self.contacts[side] and not before[side] and self._callbacks["footstep"]:
                pos = b.world_pos[0, self.bank.feet[side]].copy()
                for cb in self._callbacks["footstep"]:
                    cb(foot, pos, self.time)

    # ---------------------------------------------------------------- helpers
    def _reported_contacts(self):
        """The feet foot locking holds locked when it runs, else the labels (`_contacts`)."""
        locked = getattr(self.foot_lock, "locked", None) if self.footlock else None
        if locked is None:
            return self._contacts()
        return bool(locked[0, 0]), bool(locked[0, 1])

    def _contacts(self):
        p = self.play
        s = p.dominant()
        return p.info(s).contacts_at(float(self.bufs.slot_time[0, s]))

    def _emit_state(self, old, new):
        for cb in self._callbacks["state"]:
            cb(old, new, self.time)

    def _pose_now(self, dt):
        self._stage_sample_blend()
        self._stage_inertialize(dt)
        self._stage_connect()
        self._stage_fk()

    def _warm_up(self):
        """Run every kernel once (compiles, or loads numba's cache) so no JIT lands mid-frame."""
        b, bank = self.bufs, self.bank
        self.play = Playback(self.machine, self.bank, b, 0, self.dt)   # reset() makes the real one
        b.slot_clip[0, 0] = 0
        P.root_motion_into(b.delta, b.new_time, b.slot_time, b.slot_clip, b.slot_rate,
                           b.slot_loop, b.weight, bank.traj, bank.clip_start, bank.clip_frames,
                           bank.clip_dt, bank.clip_wrap, self.dt)
        P.integrate_root_into(b.root_pos, b.root_yaw, b.root_off, b.root_off_vel, b.delta,
                              b.heading_step, b.halflife, self.dt)
        self._pose_now(self.dt)
        mask = np.zeros(1, np.uint8)
        P.inertialize_record_into(b.off_rot, b.off_rot_vel, b.off_pos, b.off_pos_vel,
                                  b.rel_rot, b.rel_pos, b.prev_rel_rot, b.prev_rel_pos,
                                  b.rel_rot, b.rel_pos, b.prev_rel_rot, b.prev_rel_pos, mask,
                                  self.dt)
        self.render_pose(0.5)

"""Analog speed: the input's magnitude sets the speed continuously, from a slow walk up to the
walk, and with run held up to the run (kernels/stride.py: cadence and stride warping).

    target speed = |move| x walk speed                 without run
                 = max(|move| x run speed, walk speed)  with run held
below the machine's deadzone the character stands (the machine's idle). A looping locomotion
clip plays at sigma x its own speed, sigma = |move|, or with run held max(|move|, walk speed /
its speed) (so 1 for the walk and slower gaits), within [stride.SIGMA_MIN, 1]: a strafe or a
walk back at half magnitude goes at half its speed, the run held at half magnitude at half
the run's speed but never below the walk's. Between walk and run with run held the machine
plays the run, warped; a blend-space state (blend_state.py) blends its members by the same
target from the walk's speed up, and is slowed below it as a clip is.

A library without a walk role has no walk speed to scale from: it plays as before.
"""
import numpy as np

from ..kernels import stride as KS

MIN_GAIT_SPEED = 0.2   # m/s: a looping clip slower than this (a shuffle on the spot) is not slowed


class Analog:
    """A crowd's analog-speed tables: per clip the sigma floor with run held (0: the clip is
    not scaled), the steering's deadzone; None from `of` when the library has no walk."""

    @classmethod
    def of(cls, crowd):
        walk = crowd.store.by_role("walk")
        if walk is None or crowd.store.infos[walk].speed < MIN_GAIT_SPEED:
            return None
        return cls(crowd, crowd.store.infos[walk].speed)

    def __init__(self, crowd, walk_speed):
        self.walk_speed = walk_speed
        self.floor = np.array([min(1.0, walk_speed / c.speed)
                               if c.locomotion and c.speed >= MIN_GAIT_SPEED else 0.0
                               for c in crowd.store.infos])
        self.src_ratio = np.array([walk_speed / src.low if src.low >= MIN_GAIT_SPEED else 0.0
                                   for src in crowd.sources] or [0.0])
        for a in (self.floor, self.src_ratio):
            a.flags.writeable = False
        self.deadzone = crowd.machine.steering.deadzone
        self.dt = crowd.dt
        self.parallel = crowd.parallel

    def scales(self, s, scaled_rate):
        """This step's slot cadences (s.cadence) and stride factors (s.stride) from the
        input, the slots' rates times the cadences into scaled_rate (N, 2); whether any
        character is slowed."""
        # looked up per call (not held): the profiler times the kernels it finds in modules
        analog_into = KS.analog_into_par if self.parallel else KS.analog_into
        return analog_into(s.cadence, s.stride, s.analog, s.move, s.run, s.slot_clip,
                           s.slot_loop, s.weight, s.play_rate, self.floor, self.src_ratio,
                           self.deadzone, KS.HALFLIFE, self.dt, s.slot_rate, scaled_rate)

    @staticmethod
    def move_feet(s, lock, parallel):
        """Shorten the posed characters' strides with foot locking on (after FK, before the
        foot lock): the animated feet move (their shifts in lock.stride_off), the foot lock's
        IK carries them (`lock(..., warped=True)`)."""
        move = KS.stride_feet_into_par if parallel else KS.stride_feet_into
        move(s.world_pos, lock.stride_off, s.stride, s.delta, s.root_pos, s.root_yaw,
             lock.leg_joints, lock.toes)

    @staticmethod
    def warp(s, lock, parallel):
        """Shorten the posed characters' strides with foot locking off (after FK). The legs
        are solved exactly (no rest zone: a shortened leg is within its reach, and a soft
        zone here would lift every near-straight leg a few mm before the foot lock's own)."""
        warp = KS.stride_warp_into_par if parallel else KS.stride_warp_into
        warp(s.local_rot, s.local_pos, s.world_rot, s.world_pos, s.stride, s.delta, s.root_pos,
             s.root_yaw, lock.target, lock.pole, lock.foot_goal, lock.foot_weight, lock.reached,
             lock.parents, lock.leg_joints, lock.knee_axes, lock.soften, 0.0)

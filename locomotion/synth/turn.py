"""Turning on the spot, played once: from standing the feet step around the body's centre
while the body turns by the clip's angle, and the character stands again facing the new
way. The foot on the side of the turn opens first (a left turn steps the left foot out);
the feet take turns, each planted flat and still while it bears weight; the pelvis sways
over the standing foot. The body's centre never moves, so the root barely translates.

A 90 degree turn takes three steps (lead foot half way, trail foot all the way, lead foot
closing), a 180 degree turn five (a quarter of the angle each, the lead foot closing): no
foot turns more than 90 degrees in one step. Right turns are the same programme with the
sides swapped, so they mirror the left ones exactly."""
import math
from dataclasses import replace

import numpy as np

from .gait import GaitSpec
from .jump import StillUpperBody
from .rot import ry, smoothstep
from .skeleton import ANKLE_HEIGHT, HIP_DROP, SHIN, THIGH

FPS = 60
FIRST_LIFT = 1 / FPS   # s: the first foot leaves this soon after the clip starts
SWING = 11 / FPS       # s: each step's swing (on whole frames: crisp contact labels)
DOUBLE = 3 / FPS       # s: both feet down between steps
HOLD = 12 / FPS        # s: standing still after the last step
LIFT = 0.12            # m: swing clearance (stepping on the spot lifts the feet clearly)
RAMP = 0.25            # share of the turn's time its rate takes to build up (and to settle)
SWAY = 0.015           # m: the pelvis moves over the standing foot during a step
DIP = 0.008            # m: the knees give a little during each step
STAND_KNEE = math.radians(12.0)
TURN = GaitSpec("turn_in_place", step_width=0.11, toe_out=8.0, sway=0.0, pelvis_yaw=0.0,
                pelvis_list=2.0, pelvis_tilt=3.0, lean=1.0, arm_swing=0.0, arm_forward=3.0,
                arm_abduct=7.0, elbow=14.0, elbow_swing=0.0)


def steps_for(angle):
    """[(side, share of the angle its foot lands at), ...]: side +1 left, -1 right; the foot
    on the side of the turn leads."""
    lead = 1 if angle > 0 else -1
    shares = (0.5, 1.0, 1.0) if abs(angle) <= math.pi / 2 + 1e-9 else (0.25, 0.5, 0.75, 1.0, 1.0)
    return [(lead if k % 2 == 0 else -lead, s) for k, s in enumerate(shares)]


def step_times(k):
    """(lift, down) seconds of step k."""
    lift = FIRST_LIFT + k * (SWING + DOUBLE)
    return lift, lift + SWING


def duration(angle):
    return step_times(len(steps_for(angle)) - 1)[1] + HOLD


def spec(name, angle):
    return replace(TURN, name=name, cycle_frames=int(round(duration(angle) * FPS)))


def sidecar(name, angle):
    """The clip's sidecar: its role (features alone say only "turn_in_place_left"), not
    locomotion and no stride (it enters at its start, it has no gait phase), and its blend
    windows: it is left once the last
    foot is down, the body facing the new way."""
    last = step_times(len(steps_for(angle)) - 1)[1]
    return {"role": name, "locomotion": False, "key_times": [],
            "blend": {"begin": 0.0, "blend_end": step_times(0)[1], "blend_begin": last,
                      "end": duration(angle)}}


class TurnFoot:
    """Planted at its home spot under the body turned to each step's share of the angle,
    swung flat between plants."""

    def __init__(self, spec, side, angle):
        self.side = side
        self.home = np.array([side * spec.step_width, ANKLE_HEIGHT, 0.0])
        self.toe_out = side * np.radians(spec.toe_out)
        # (lift, down, body yaw before, body yaw after) of this foot's steps
        self.moves, before = [], 0.0
        for k, (s, share) in enumerate(steps_for(angle)):
            if s == side:
                self.moves.append(step_times(k) + (before, share * angle))
                before = share * angle

    def plant(self, yaw):
        return ry(yaw) @ self.home, yaw + self.toe_out

    def pose(self, t):
        yaw = 0.0
        for lift, down, y0, y1 in self.moves:
            if t <= lift + 1e-9:     # the lift-off instant is still in contact
                break
            if t < down - 1e-9:
                s = (t - lift) / (down - lift)
                (a0, f0), (a1, f1) = self.plant(y0), self.plant(y1)
                g = smoothstep(s)
                ankle = a0 + (a1 - a0) * g
                ankle[1] += LIFT * np.sin(np.pi * s)   # crisp lift and strike
                return ankle, ry(f0 + (f1 - f0) * g), 0.0, False
            yaw = y1
        ankle, f = self.plant(yaw)
        return ankle, ry(f), 0.0, True


def turned(u):
    """Share of the turn done at u (0..1 of its time): the rate eases in over RAMP, holds,
    eases out over RAMP (a smoothed trapezoid, so its peak is only 1 / (1 - RAMP) of the
    mean rate)."""
    u = np.clip(np.asarray(u, dtype=np.float64), 0.0, 1.0)

    def ramp(x):    # integral of smoothstep(x / RAMP) from 0 to x, x in [0, RAMP]
        v = x / RAMP
        return RAMP * (v ** 3 - 0.5 * v ** 4)
    low, high = np.minimum(u, RAMP), np.maximum(u, 1.0 - RAMP)
    done = ramp(low) + (np.clip(u, RAMP, 1.0 - RAMP) - RAMP) + (RAMP * 0.5 - ramp(1.0 - high))
    return done / (1.0 - RAMP)


def _bump(t, a, b):
    """0 -> 1 -> 0 over [a, b], smooth, 0 outside."""
    u = np.clip((np.asarray(t, dtype=np.float64) - a) / (b - a), 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(2.0 * np.pi * u))


class TurnProgram(StillUpperBody):
    """A turn on the spot as `body.assemble` reads it: played once, its hips height given."""
    loop = False

    def __init__(self, spec, angle):
        self.spec, self.angle = spec, angle
        self.feet = {+1: TurnFoot(spec, +1, angle), -1: TurnFoot(spec, -1, angle)}
        self.steps = steps_for(angle)
        self.end = step_times(len(self.steps) - 1)[1]

    def path(self, t):
        """The centre stays put; the body turns smoothly over the steps."""
        t = np.asarray(t, dtype=np.float64)
        return np.zeros(t.shape + (3,)), self.angle * turned(t / self.end)

    def _swings(self, t):
        """(sway towards the standing foot in the body frame, dip) at t."""
        sway, dip = 0.0 * np.asarray(t, dtype=np.float64), 0.0
        for k, (side, _) in enumerate(self.steps):
            lift, down = step_times(k)
            b = _bump(t, lift - DOUBLE, down + DOUBLE)
            sway = sway - side * SWAY * b
            dip = dip + DIP * b
        return sway, dip

    def heights(self, times):
        stand = ANKLE_HEIGHT + (THIGH + SHIN) * np.cos(0.5 * STAND_KNEE) + HIP_DROP
        return np.array([stand - self._swings(t)[1] for t in times])

    def pelvis(self, t):
        sway = self._swings(t)[0]
        z = 0.0 * np.asarray(t, dtype=np.float64)
        # the swing side's hip drops a little (the stance hip takes the weight)
        lst = np.radians(self.spec.pelvis_list) * sway / SWAY
        return z, sway, z, lst

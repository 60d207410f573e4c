"""Gait model: the body's ground path, footsteps planned on it, and the feet between steps.

Time t = 0 is a right-foot lift-off; one gait cycle lasts T = cycle_frames * frame_time.
Per cycle the right foot swings over [0, sigma*T] and stands over [sigma*T, T]; the left foot
does the same half a cycle later. Each stance has one footstep, planted in world space where
the body's path will be at mid-stance (plus the foot's sideways offset), so the planted foot
never moves while the body passes over it. The foot rolls over its sole during stance: after
strike it turns about the heel (toe up -> flat), before lift about the ball (heel rises), and
the swing joins the two footsteps with a smooth arc that keeps position, pitch and their rates
continuous at lift-off and strike.
"""
from dataclasses import dataclass

import numpy as np

from .rot import hermite, rx, ry, smoothstep
from .skeleton import ANKLE_HEIGHT, HEEL, TOE_OFFSET

FPS = 60
BALL = np.array(TOE_OFFSET)                    # toe joint: the pivot of heel rise
UNDER_ANKLE = np.array([0.0, -ANKLE_HEIGHT, 0.0])  # pivot of a foot that neither rolls nor tips


@dataclass(frozen=True)
class GaitSpec:
    """Everything one cyclic clip is generated from (angles in degrees, lengths in metres)."""
    name: str
    speed: float = 0.0            # m/s along the path
    direction: float = 0.0        # travel direction relative to facing, rad (+pi/2 = left)
    turn_rate: float = 0.0        # rad/s, + = left (counter-clockwise from above)
    cycle_frames: int = 64        # frames per gait cycle (two steps), even
    swing_frames: int = 24        # frames each foot is in the air per cycle
    step_width: float = 0.10      # foot centre's sideways offset from the path
    lead: float = 0.0             # strafing: the leading foot plants this much further out
    plant_shift: float = 0.0      # footsteps this far ahead (along travel) of mid-stance body
    toe_out: float = 6.0
    strike_pitch: float = 15.0    # toe up at strike (negative: toe strikes first)
    toeoff_pitch: float = -45.0   # heel up at lift (positive: the heel leaves last)
    heel_rocker: float = 0.15     # fraction of stance rolling about the heel
    heel_off: float = 0.55        # fraction of stance when the heel (or toe) starts to rise
    lift: float = 0.06            # swing clearance of the foot's pivot
    swing_late: float = 0.0       # 0..1: the swing foot moves later (lands closer under the body)
    # stance knee flexion (deg) at fractions of stance: the pelvis height follows from it
    stance_knee: tuple = ((0.0, 8.0), (0.15, 16.0), (0.45, 8.0), (0.8, 10.0), (1.0, 35.0))
    reach: float = 0.998          # no leg ever reaches further than this fraction of its length
    height_harmonics: int = 6     # smoothness of the pelvis height over the loop
    bounce: float = 0.0           # > 0 (runs): pelvis height is a bounce of this half-amplitude,
                                  # lowest at mid-stance, as high as the legs allow
    sway: float = 0.025           # pelvis sideways half-amplitude, towards the stance foot
    pelvis_yaw: float = 5.0       # pelvis turns forward with the swinging leg
    pelvis_list: float = 4.0      # swing-side hip drops
    pelvis_tilt: float = 4.0      # forward tilt of the pelvis
    lean: float = 3.0             # trunk forward lean (degrees, spread over the spine)
    counter: float = 1.5          # thorax yaw = -(counter - 1) * pelvis yaw, seen from above
    arm_swing: float = 18.0       # shoulder flexion half-amplitude
    arm_forward: float = 2.0      # mean shoulder flexion
    arm_abduct: float = 8.0
    elbow: float = 15.0           # mean elbow flexion
    elbow_swing: float = 10.0     # extra elbow flexion as the arm swings forward
    head_pitch: float = 0.0       # head's pitch in world (looks ahead, level)

    @property
    def frame_time(self):
        return 1.0 / FPS

    @property
    def period(self):
        return self.cycle_frames / FPS

    @property
    def sigma(self):
        return self.swing_frames / self.cycle_frames

    @property
    def cadence(self):
        return 2.0 / self.period


def body_path(spec, t):
    """Ground point c (..., 3) and facing yaw (...) of the body at times t (array)."""
    t = np.asarray(t, dtype=np.float64)
    d, v, w = spec.direction, spec.speed, spec.turn_rate
    if w == 0.0:
        c = np.stack([v * t * np.sin(d), 0.0 * t, v * t * np.cos(d)], axis=-1)
        return c, 0.0 * t
    yaw = w * t
    r = v / w
    c = np.stack([r * (np.cos(d) - np.cos(yaw + d)), 0.0 * t, r * (np.sin(yaw + d) - np.sin(d))], axis=-1)
    return c, yaw


ROLL_RATE = 0.6   # slope of _roll at 1: the roll is still turning when the foot lifts/strikes


def _roll(u):
    """0 -> 1 with zero slope at 0 and slope ROLL_RATE at 1 (mix of smoothstep and u^2)."""
    b = ROLL_RATE / 2.0
    return (1.0 - b) * u * u * (3.0 - 2.0 * u) + b * u * u


def _clearance(s):
    """Swing height profile, 0 at both ends, peak early in the swing (toe clear of the
    ground as the leg swings through). It leaves the ground briskly but with zero slope at 0
    and lands with a little downward speed (slope -0.8 pi at 1), so contacts are crisp."""
    return np.sin(np.pi * s ** 0.8) ** (1.5 - 0.5 * s)


def _pivot(pitch):
    """Sole point the foot turns about: heel when toe-up, ball when heel-up."""
    if pitch > 0:
        return HEEL
    if pitch < 0:
        return BALL
    return UNDER_ANKLE


class Foot:
    """One foot's planned footsteps and its pose at any time. side +1 = left, -1 = right."""

    def __init__(self, spec, side):
        self.spec, self.side = spec, side
        T = spec.period
        self.lift0 = 0.0 if side < 0 else 0.5 * T      # first lift-off time
        self.swing = spec.sigma * T
        self.stance = T - self.swing
        self.on, self.off = np.radians(spec.strike_pitch), np.radians(spec.toeoff_pitch)
        self.d_on = spec.heel_rocker * self.stance
        self.d_off = (1.0 - spec.heel_off) * self.stance
        # pitch rates at strike and lift (rad/s) of the stance roll; the swing starts and ends
        # with them so the foot's turning never jerks
        self.rate_on = -ROLL_RATE * self.on / self.d_on if self.on else 0.0
        self.rate_off = ROLL_RATE * self.off / self.d_off if self.off else 0.0

    def plant(self, k):
        """Flat-foot ankle position (3,) and yaw of the footstep of stance k."""
        sp = self.spec
        T = sp.period
        mid = self.lift0 + k * T + self.swing + 0.5 * self.stance
        c, yaw = body_path(sp, mid)
        travel = np.array([np.sin(sp.direction), 0.0, np.cos(sp.direction)])
        side_x = self.side * sp.step_width
        along = sp.plant_shift + sp.lead * self.side * travel[0]
        local = np.array([side_x, ANKLE_HEIGHT, 0.0]) + along * travel
        return c + ry(float(yaw)) @ local, float(yaw) + self.side * np.radians(sp.toe_out)

    def stance_phase(self, t):
        """Fraction of the current stance elapsed at time t, or None while swinging."""
        tau = (t - self.lift0) % self.spec.period
        if tau < self.swing - 1e-9:
            return None
        return (tau - self.swing) / self.stance

    def stance_pitch(self, u):
        """Foot pitch (rad, + = toe up) u seconds after strike."""
        if u < self.d_on:
            return self.on * _roll(1.0 - u / self.d_on)
        rise = u - (self.stance - self.d_off)
        if rise > 0:
            return self.off * _roll(rise / self.d_off)
        return 0.0

    def pose(self, t):
        """(ankle position (3,), foot rotation (3,3), toe pitch in world, in contact)."""
        T = self.spec.period
        k = int(np.floor((t - self.lift0) / T + 1e-9))
        tau = t - self.lift0 - k * T
        if tau >= self.swing - 1e-9:
            return self._stance(k, tau - self.swing) + (True,)
        return self._swing(k, tau / self.swing) + (False,)

    def _stance(self, k, u):
        ankle0, yaw = self.plant(k)
        pitch = self.stance_pitch(u)
        p = _pivot(pitch)
        flat, rolled = ry(yaw), ry(yaw) @ rx(-pitch)
        ankle = ankle0 + flat @ p - rolled @ p
        return ankle, rolled, max(pitch, 0.0)

    def _swing(self, k, s):
        (a0, yaw0), (a1, yaw1) = self.plant(k - 1), self.plant(k)
        p0, p1 = _pivot(self.off), _pivot(self.on)
        w0, w1 = a0 + ry(yaw0) @ p0, a1 + ry(yaw1) @ p1
        late = self.spec.swing_late   # 4s^3 - 3s^4: still at both ends, fastest at s = 2/3
        g = (1.0 - late) * smoothstep(s) + late * s ** 3 * (4.0 - 3.0 * s)
        pivot_local = p0 + (p1 - p0) * g
        pivot = w0 + (w1 - w0) * g
        pivot[1] = w0[1] + (w1[1] - w0[1]) * g + self.spec.lift * _clearance(s)
        pitch = hermite(self.off, self.rate_off * self.swing, self.on, self.rate_on * self.swing, s)
        rot = ry(yaw0 + (yaw1 - yaw0) * g) @ rx(-pitch)
        ankle = pivot - rot @ pivot_local
        # toes stay flat on the ground at an end of the swing where the sole turned about the ball
        k_toe = (1.0 - (self.off < 0) * (1.0 - smoothstep(s / 0.6))
                 - (self.on < 0) * smoothstep((s - 0.6) / 0.4))
        return ankle, rot, pitch * k_toe


def pelvis_curves(spec, t):
    """Per-time pelvis offsets in the body frame: (bob, sway, yaw, list) (m, m, rad, rad).
    The gait's bob is 0 here: its height comes from the legs (`body.solve_heights`)."""
    p = np.asarray(t) / spec.period
    sg = spec.sigma
    mid_right = (sg + 1.0) / 2.0
    fwd = np.cos(spec.direction)
    bob = 0.0 * p
    sway = -spec.sway * np.cos(2 * np.pi * (p - mid_right))
    yaw = np.radians(spec.pelvis_yaw) * fwd * np.cos(2 * np.pi * (p - sg))
    lst = np.radians(spec.pelvis_list) * np.cos(2 * np.pi * (p - sg / 2.0))
    return bob, sway, yaw, lst


def bounce_curve(spec, t):
    """A run's vertical bounce: lowest at each mid-stance, highest in each flight (m)."""
    p = np.asarray(t) / spec.period
    mid_right = (spec.sigma + 1.0) / 2.0
    return -spec.bounce * np.cos(4 * np.pi * (p - mid_right))


def arm_phase(spec, t):
    """Left shoulder's forward swing (rad): forward-most at right heel strike; right is opposite."""
    p = np.asarray(t) / spec.period
    return np.radians(spec.arm_swing) * np.cos(spec.direction) * np.cos(2 * np.pi * (p - spec.sigma))



class GaitProgram:
    """A cyclic gait as the body assembler reads it (see `body.assemble`)."""

    def __init__(self, spec):
        self.spec = spec
        self.feet = {+1: Foot(spec, +1), -1: Foot(spec, -1)}

    def path(self, t):
        return body_path(self.spec, t)

    def pelvis(self, t):
        return pelvis_curves(self.spec, t)

    def arms(self, t):
        return arm_phase(self.spec, t)

    def breath(self, t):
        return 0.0

    def shrug(self, t):
        return 0.0

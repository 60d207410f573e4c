"""A standing jump from a walk, played once: take-off (a dip, then the legs push), a ballistic
flight with both feet off the ground and tucked, a landing that absorbs the fall, standing
again. The body drifts forward slowly on the ground and quickly in the air, so the feet stay
planted while they bear weight (each footprint lies mid-way along its ground phase)."""
import numpy as np

from .gait import GaitSpec
from .rot import hermite, rx, ry, smoothstep
from .skeleton import ANKLE_HEIGHT, HIP_DROP, SHIN, THIGH

GRAVITY = 9.81
TAKE_OFF, LANDING, END = 0.30, 0.70, 1.20      # seconds: flight is [TAKE_OFF, LANDING]
RAMP = 0.15                                     # s: the forward speed ramps in / out
DRIFT, LEAP = 0.15, 1.5                         # m/s on the ground; added in the air
DIP, ABSORB = 0.10, 0.14                        # m: the hips sink before / after the flight
STAND_KNEE = np.radians(15.0)                   # knee flexion standing
CLEARANCE = 0.18                                # m: the feet tuck up in the air
TAKE_OFF_DROP = 0.03                            # m: hips below standing as the feet leave
JUMP = GaitSpec("jump", speed=0.0, cycle_frames=int(round(END * 60)), step_width=0.11,
                toe_out=6.0, sway=0.0, pelvis_yaw=0.0, pelvis_list=0.0, pelvis_tilt=6.0,
                lean=8.0, arm_swing=0.0, arm_forward=10.0, arm_abduct=10.0, elbow=30.0,
                elbow_swing=0.0)


def _ramp_integral(u):
    """Integral of smoothstep from 0 to u (u in [0, 1])."""
    return u ** 3 - 0.5 * u ** 4


def distance(t):
    """Metres travelled along +Z by time t: DRIFT throughout, plus LEAP ramped in over
    [TAKE_OFF - RAMP, TAKE_OFF] and out over [LANDING, LANDING + RAMP]."""
    t = np.asarray(t, dtype=np.float64)
    a, b = TAKE_OFF - RAMP, LANDING
    up = np.clip((t - a) / RAMP, 0.0, 1.0)
    down = np.clip((t - b) / RAMP, 0.0, 1.0)
    extra = RAMP * _ramp_integral(up) + np.clip(t - TAKE_OFF, 0.0, b - TAKE_OFF) \
        + np.where(t > b, RAMP * (down - _ramp_integral(down)), 0.0)
    return DRIFT * t + LEAP * extra


def standing_height():
    """Hips (root) height standing with knees at STAND_KNEE over the feet."""
    return ANKLE_HEIGHT + (THIGH + SHIN) * np.cos(0.5 * STAND_KNEE) + HIP_DROP


def hips_height(t):
    """Hips height at t: a dip, the push (leaving at the flight's vertical speed), a
    ballistic flight, the landing absorbed, standing again; continuous in velocity."""
    hs = standing_height()
    h0 = hs - TAKE_OFF_DROP
    flight = LANDING - TAKE_OFF
    v = 0.5 * GRAVITY * flight
    if TAKE_OFF < t < LANDING:
        s = t - TAKE_OFF
        return h0 + v * s - 0.5 * GRAVITY * s * s
    keys = ([(0.0, hs, 0.0), (0.5 * TAKE_OFF, hs - DIP, 0.0), (TAKE_OFF, h0, v)]
            if t <= TAKE_OFF else
            [(LANDING, h0, -v), (LANDING + 0.15, hs - ABSORB, 0.0), (END, hs, 0.0)])
    for (ta, ha, va), (tb, hb, vb) in zip(keys, keys[1:]):
        if ta <= t <= tb:
            d = tb - ta
            return hermite(ha, va * d, hb, vb * d, (t - ta) / d)
    return hs


class JumpFoot:
    """Planted before take-off and after landing (each footprint mid-way along its ground
    phase), tucked and carried forward in between."""

    def __init__(self, spec, side):
        self.side = side
        self.yaw = side * np.radians(spec.toe_out)
        x = side * spec.step_width
        z0 = 0.5 * float(distance(0.0) + distance(TAKE_OFF))
        z1 = 0.5 * float(distance(LANDING) + distance(END))
        self.a0 = np.array([x, ANKLE_HEIGHT, z0])
        self.a1 = np.array([x, ANKLE_HEIGHT, z1])

    def pose(self, t):
        if t <= TAKE_OFF:
            return self.a0.copy(), ry(self.yaw), 0.0, True
        if t >= LANDING:
            return self.a1.copy(), ry(self.yaw), 0.0, True
        u = (t - TAKE_OFF) / (LANDING - TAKE_OFF)
        ankle = self.a0 + (self.a1 - self.a0) * smoothstep(u)
        # the legs leave with the hips (as long as at take-off), then tuck
        ankle[1] += hips_height(t) - hips_height(TAKE_OFF) + CLEARANCE * np.sin(np.pi * u)
        pitch = -0.4 * np.sin(np.pi * u) ** 2                # toes point down in the air
        return ankle, ry(self.yaw) @ rx(-pitch), 0.0, False

    def stance_phase(self, t):
        return None if TAKE_OFF < t < LANDING else 0.5


class StillUpperBody:
    """A program whose arms hang, with no breathing or shrug (the jump, the turns)."""

    def arms(self, t):
        return 0.0 * np.asarray(t, dtype=np.float64)

    def breath(self, t):
        return 0.0

    def shrug(self, t):
        return 0.0


class JumpProgram(StillUpperBody):
    """The jump as `body.assemble` reads it: played once (no seam), its hips height given."""
    loop = False

    def __init__(self, spec=JUMP):
        self.spec = spec
        self.feet = {+1: JumpFoot(spec, +1), -1: JumpFoot(spec, -1)}

    def path(self, t):
        t = np.asarray(t, dtype=np.float64)
        d = distance(t)
        return np.stack([0.0 * t, 0.0 * t, d], axis=-1), 0.0 * t

    def heights(self, times):
        return np.array([hips_height(t) for t in times])

    def pelvis(self, t):
        z = 0.0 * np.asarray(t, dtype=np.float64)
        return z, z, z, z

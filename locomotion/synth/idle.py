"""Standing idle: feet fixed, a slow weight shift from foot to foot, breathing in the chest
and shoulders, arms hanging and barely moving. One breath and one weight shift per loop."""
import numpy as np

from .gait import GaitSpec
from .rot import ry
from .skeleton import ANKLE_HEIGHT

IDLE = GaitSpec("idle", cycle_frames=240, step_width=0.11, toe_out=8.0,
                stance_knee=((0.0, 8.0), (1.0, 8.0)), sway=0.015, pelvis_yaw=0.0, pelvis_list=1.0, pelvis_tilt=3.0, lean=1.0,
                arm_swing=1.0, arm_forward=3.0, arm_abduct=6.0, elbow=12.0, elbow_swing=0.0)
BREATH_PITCH = np.radians(0.8)   # chest extension at full inhale
SHRUG = np.radians(1.2)          # clavicles rise with the inhale


class StandingFoot:
    def __init__(self, spec, side):
        yaw = side * np.radians(spec.toe_out)
        self.ankle = np.array([side * spec.step_width, ANKLE_HEIGHT, 0.0])
        self.rot = ry(yaw)

    def pose(self, t):
        return self.ankle.copy(), self.rot.copy(), 0.0, True

    def stance_phase(self, t):
        return 0.5


class IdleProgram:
    def __init__(self, spec=IDLE):
        self.spec = spec
        self.feet = {+1: StandingFoot(spec, +1), -1: StandingFoot(spec, -1)}

    def _phase(self, t):
        return 2.0 * np.pi * np.asarray(t) / self.spec.period

    def path(self, t):
        t = np.asarray(t, dtype=np.float64)
        return np.zeros(t.shape + (3,)), 0.0 * t

    def pelvis(self, t):
        p = self._phase(t)
        sway = self.spec.sway * np.sin(p)          # weight onto the left foot, then the right
        bob = -0.004 * (1.0 - np.cos(p)) * 0.5 - 0.002 * np.cos(2 * p)  # knees soften mid-shift
        lst = -np.radians(self.spec.pelvis_list) * np.sin(p)   # loaded hip rises
        return bob, sway, 0.0 * p, lst

    def arms(self, t):
        return np.radians(self.spec.arm_swing) * np.sin(self._phase(t) + 1.0)

    def breath(self, t):
        return -BREATH_PITCH * 0.5 * (1.0 - np.cos(self._phase(t)))

    def shrug(self, t):
        return SHRUG * 0.5 * (1.0 - np.cos(self._phase(t)))

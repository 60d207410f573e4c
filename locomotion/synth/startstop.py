"""Starts and stops: a gait (walk or run) begun from the idle stance or brought to rest in it,
played once. The body's speed ramps smoothly (smoothstep) between 0 and the gait's speed while
the feet keep the gait's cadence; every footstep is planted where the body will be at
mid-stance, so planted feet never move. The pose blends between the idle's first frame and the
gait by the share of the gait's speed reached (g = v / V), so:
  a start stands in the idle's first pose, then its last stride is the gait's exactly (it
    continues into the loop at the same gait phase);
  a stop's first stride is the gait's exactly (entered at the walk's phase), then two or three
    slowing steps bring the feet side by side at the idle's stance, and it ends in the idle's
    first pose, held.
"""
from dataclasses import dataclass, replace

import numpy as np

from .. import quat
from ..model.clip import Clip
from .body import _hips, _root, pose_frame, solve_heights
from .gait import ROLL_RATE, Foot, GaitProgram, arm_phase, pelvis_curves
from .idle import IDLE, IdleProgram
from .skeleton import ANKLE_HEIGHT, SHIN, THIGH, build_skeleton

LEAD = 0.25           # s: a start stands still this long before the right foot lifts
EARLY = 0.2           # s: the body starts to move (leans in) this long before that first lift
HOLD = 0.6            # s: a stop holds the idle pose at its end (the blend into idle)
SETTLE = 0.2          # s: from the last footstep of a stop to the held pose
FINAL_MARGIN = 0.3    # cycles: a stop's stance whose middle comes this close to rest is its last
DIP_FRAMES = 21       # frames a dip of the hips (a leg at full stretch) is spread over
REACH_SLACK = 0.0015  # m: the legs' IK reaches this much past the gait's reach
# the pose fields blended between the idle's and the gait's values
BLENDED = ("step_width", "plant_shift", "toe_out", "pelvis_tilt", "lean", "counter",
           "arm_swing", "arm_forward", "arm_abduct", "elbow", "elbow_swing", "head_pitch")


@dataclass(frozen=True)
class RampSpec:
    """One start or stop: its gait (a CATALOGUE name), which it is, the ramp's length in gait
    cycles and (a start) the strides from the first lift to its end (the last one the
    gait's, whole)."""
    name: str
    gait: str
    start: bool
    ramp_cycles: float
    strides: int = 0


RAMPS = {
    "start_walk": RampSpec("start_walk", "walk", True, 0.75, 2),
    "start_run": RampSpec("start_run", "run", True, 1.5, 3),
    "stop_walk": RampSpec("stop_walk", "walk", False, 0.75),
    "stop_run": RampSpec("stop_run", "run", False, 1.5),
}


def _ramp_integral(u):
    """Integral of smoothstep from 0 to u (u in [0, 1])."""
    return u ** 3 - 0.5 * u ** 4


class RampFoot(Foot):
    """A gait foot whose footsteps follow the ramping body (stance k follows lift k, as in
    `Foot`): before a start's first lift it stands where the idle's foot stands; from a stop's
    last stance on (the first whose middle comes within FINAL_MARGIN cycles of rest) it stands
    there at rest. The strike and lift pitches scale with g."""

    def __init__(self, program, spec, side):
        super().__init__(spec, side)
        self.program = program
        T = spec.period
        self.lift0 += program.t1
        self.last = None
        if not program.ramp.start:
            mids = self.lift0 + np.arange(8) * T + self.swing + 0.5 * self.stance
            self.last = int(np.flatnonzero(mids >= program.t_b - FINAL_MARGIN * T)[0])
        self.full_on, self.full_off = self.on, self.off

    def strike(self, k):
        return self.lift0 + k * self.spec.period + self.swing

    def _standing(self, k):
        """Whether stance k is the idle's stance (a start's before lifting, a stop's at rest)."""
        return k < 0 if self.program.ramp.start else k >= self.last

    def _pitches(self, k):
        """Strike and lift pitch of stance k (0 where it has none)."""
        g, start = self.program.g, self.program.ramp.start
        on = 0.0 if start and k < 0 else self.full_on * float(g(self.strike(k)))
        off = 0.0 if not start and k >= self.last else \
            self.full_off * float(g(self.lift0 + (k + 1) * self.spec.period))
        return on, off

    def _set(self, on, off):
        self.on, self.off = on, off
        self.rate_on = -ROLL_RATE * on / self.d_on if on else 0.0
        self.rate_off = ROLL_RATE * off / self.d_off if off else 0.0

    def plant(self, k):
        p = self.program
        if self._standing(k):
            z = 0.0 if p.ramp.start else p.rest
            return (np.array([self.side * IDLE.step_width, ANKLE_HEIGHT, z]),
                    self.side * np.radians(IDLE.toe_out))
        mid = self.lift0 + k * self.spec.period + self.swing + 0.5 * self.stance
        sp = p.spec_at(mid)
        local = np.array([self.side * sp.step_width, ANKLE_HEIGHT, sp.plant_shift])
        return np.array([0.0, 0.0, float(p.distance(mid))]) + local, \
            self.side * np.radians(sp.toe_out)

    def pose(self, t):
        T = self.spec.period
        k = int(np.floor((t - self.lift0) / T + 1e-9))
        if self.program.ramp.start and k < 0:
            k = -1
        elif not self.program.ramp.start and k >= self.last and t >= self.strike(self.last) - 1e-9:
            k = self.last
        u = t - self.strike(k)
        if u >= -1e-9 or (self.program.ramp.start and k < 0):
            self._set(*self._pitches(k))
            return self._stance(k, u) + (True,)
        self._set(self._pitches(k)[0], self._pitches(k - 1)[1])
        return self._swing(k, (t - self.lift0 - k * T) / self.swing) + (False,)


class RampProgram:
    """A start or stop as the body assembler's pieces read it (see `assemble`)."""
    loop = False

    def __init__(self, ramp, gait_spec):
        self.ramp, self.gait = ramp, gait_spec
        self.idle = IdleProgram(IDLE)
        self.walker = GaitProgram(gait_spec)
        T, V = gait_spec.period, gait_spec.speed
        self.D = ramp.ramp_cycles * T
        if ramp.start:
            self.t1 = LEAD                       # the first (right) lift; gait time 0 there
            self.t_a = LEAD - EARLY
            self.t_b = self.t_a + self.D
            self.end = self.t1 + ramp.strides * T
            self.rest = None
        else:
            self.t1 = 0.0                        # gait time = clip time
            # one whole stride of the gait first: slowing from the middle of the stance its
            # second half steps onto
            swing = gait_spec.sigma * T
            self.t_a = 0.5 * T + swing + 0.5 * (T - swing)
            self.t_b = self.t_a + self.D
            self.rest = V * self.t_a + 0.5 * V * self.D
        self.spec = gait_spec
        self.feet = {+1: RampFoot(self, gait_spec, +1), -1: RampFoot(self, gait_spec, -1)}
        if not ramp.start:
            last = max(f.strike(f.last) for f in self.feet.values())
            self.end = max(last, self.t_b) + SETTLE + HOLD
        skel = build_skeleton()
        n = gait_spec.cycle_frames
        self.gait_heights = solve_heights(self.walker, np.arange(n) * gait_spec.frame_time, skel)
        self.idle_height = float(solve_heights(self.idle, np.arange(IDLE.cycle_frames)
                                               * IDLE.frame_time, skel)[0])

    @property
    def frames(self):
        return int(round(self.end * 60)) + 1

    def g(self, t):
        """Share of the gait's speed reached at t (the pose blend weight)."""
        u = np.clip((np.asarray(t, dtype=np.float64) - self.t_a) / self.D, 0.0, 1.0)
        s = u * u * (3.0 - 2.0 * u)
        return s if self.ramp.start else 1.0 - s

    def distance(self, t):
        """Metres travelled along +Z by clip time t."""
        V, D = self.gait.speed, self.D
        t = np.asarray(t, dtype=np.float64)
        u = np.clip((t - self.t_a) / D, 0.0, 1.0)
        if self.ramp.start:
            return V * D * _ramp_integral(u) + V * np.maximum(t - self.t_b, 0.0)
        return V * np.minimum(t, self.t_a) + V * D * (u - _ramp_integral(u))

    def spec_at(self, t):
        """The gait's spec with the pose fields blended towards the idle's by g(t)."""
        w = float(self.g(t))
        fields = {f: (1.0 - w) * getattr(IDLE, f) + w * getattr(self.gait, f) for f in BLENDED}
        return replace(self.gait, **fields)

    def tau(self, t):
        return np.asarray(t, dtype=np.float64) - self.t1

    def path(self, t):
        t = np.asarray(t, dtype=np.float64)
        return np.stack([0.0 * t, 0.0 * t, self.distance(t)], axis=-1), 0.0 * t

    def pelvis(self, t):
        w = self.g(t)
        idle = self.idle.pelvis(0.0)
        gait = pelvis_curves(self.gait, self.tau(t))
        return tuple((1.0 - w) * a + w * b for a, b in zip(idle, gait))

    def arms(self, t):
        w = self.g(t)
        return (1.0 - w) * self.idle.arms(0.0) + w * arm_phase(self.gait, self.tau(t))

    def breath(self, t):
        return 0.0

    def shrug(self, t):
        return 0.0

    def height(self, f):
        """Hips standing height at frame f: the gait's at its phase, blended by g."""
        t = f / 60.0
        n = self.gait.cycle_frames
        w = float(self.g(t))
        fg = int(round(self.tau(t) * 60)) % n
        return (1.0 - w) * self.idle_height + w * float(self.gait_heights[fg])


def _hips_heights(prog, skel):
    """Per frame, the blended standing height (`RampProgram.height`) lowered where a leg would
    stretch past the gait's reach (the trailing foot of a brisk first step): the dip is
    spread smoothly over the frames around it, so the hips never jolt."""
    F = prog.frames
    want = np.array([prog.height(f) for f in range(F)])
    limit = np.empty(F)
    reach = prog.gait.reach * (THIGH + SHIN)
    for f in range(F):
        t = f / 60.0
        pos, rot = _root(_At(prog, t), t, 0.0)
        hips = _hips(pos, rot, skel)
        gaps = [prog.feet[side].pose(t)[0] - hips[side] for side in (+1, -1)]
        limit[f] = min(g[1] + np.sqrt(max(reach ** 2 - g[0] ** 2 - g[2] ** 2, 0.0)) for g in gaps)
    window = np.hanning(DIP_FRAMES + 2)[1:-1]
    window /= window.sum()
    dip = np.zeros(F)
    for _ in range(50):
        over = np.maximum(want - dip - limit - REACH_SLACK, 0.0)
        if over.max() <= 0.0:
            break
        wide = np.lib.stride_tricks.sliding_window_view(
            np.pad(dip + 1.5 * over, DIP_FRAMES // 2, mode="edge"), DIP_FRAMES).max(axis=1)
        dip = np.convolve(wide, window, "same")
    return want - dip


class _At:
    """The program as the body's pose functions read it at one time: its spec blended."""

    def __init__(self, program, t):
        self.spec = program.spec_at(t)
        self.feet = program.feet
        self.path, self.pelvis, self.arms = program.path, program.pelvis, program.arms
        self.breath, self.shrug = program.breath, program.shrug


def program(name):
    from . import CATALOGUE
    ramp = RAMPS[name]
    return RampProgram(ramp, CATALOGUE[ramp.gait])


def generate(name):
    """The clip `name` (metres, Y up, 60 fps, played once)."""
    prog = program(name)
    skel = build_skeleton()
    F = prog.frames
    heights = _hips_heights(prog, skel)
    rots = np.zeros((F, skel.num_joints, 3, 3))
    trans = np.repeat(skel.offsets[None], F, axis=0)
    for f in range(F):
        t = f / 60.0
        trans[f, 0], rots[f] = pose_frame(_At(prog, t), t, heights[f], skel)
    q = quat.normalize(quat.from_matrix(rots))
    return Clip(skel, q, trans, 1.0 / 60.0, name, "m", "Y")


def gait_from(name):
    """The time from which a start is its gait's loop exactly (the pose relative to the
    hips' ground point, at the gait's phase): where it is done and hands over to the loop."""
    from . import generate as generate_loop
    prog = program(name)
    n = prog.gait.cycle_frames
    pos = generate(name).global_positions()
    loop = generate_loop(prog.ramp.gait).global_positions()
    f = np.arange(len(pos))
    k = (f - int(round(prog.t1 * 60))) % n
    body = pos - pos[:, :1] * np.array([1.0, 0.0, 1.0])
    ref = loop[k] - loop[k, :1] * np.array([1.0, 0.0, 1.0])
    off = np.flatnonzero(np.abs(body - ref).max(axis=(1, 2)) > 1e-9)
    return (off[-1] + 1) / 60.0


def contact_frames(name):
    """(F, 2) bool (left, right): the frames each foot stands (the generator's truth)."""
    prog = program(name)
    return np.array([[prog.feet[+1].pose(f / 60.0)[3], prog.feet[-1].pose(f / 60.0)[3]]
                     for f in range(prog.frames)])


def sidecar(name):
    """The clip's sidecar: its role, contacts, strides, the gait stride it shares with the
    loop (`cycle`, for phase sync) and its blend windows (a start is done half a stride
    before its end, a stop once it holds the idle's pose)."""
    from .__init__ import _ranges
    prog = program(name)
    T, dt = prog.gait.period, 1.0 / 60.0
    n = prog.frames
    duration = (n - 1) * dt
    c = contact_frames(name)
    contacts = {side: [[int(x) for x in r] for r in _ranges(list(np.flatnonzero(c[:, i])), n)]
                for i, side in enumerate(("left", "right"))}
    swing = prog.feet[-1].swing
    first = prog.t1 if prog.ramp.start else 0.0
    strides = [first + k * T for k in range(prog.ramp.strides if prog.ramp.start else 1)]
    keys = [[r, r + swing, r + 0.5 * T, r + (0.5 * T + swing) % T, r + T] for r in strides]
    cycle = strides[-1] if prog.ramp.start else 0.0
    done = gait_from(name) if prog.ramp.start else duration - HOLD + 0.1
    return {"role": name, "locomotion": True, "contacts": contacts,
            "key_times": [[round(x, 9) for x in row] for row in keys],
            "cycle": {"begin": round(cycle, 9), "end": round(cycle + T, 9), "seam_error": 0.0},
            "blend": {"begin": 0.0, "blend_end": round(min(0.3, duration), 9),
                      "blend_begin": round(done, 9), "end": round(duration, 9)}}

"""Foot locking: planted feet hold still through playback and transitions (the controller's
stage 11), legs re-solved with two-bone IK, feet kept above the ground, pelvis lowered when
the planted legs would over-stretch.

Per foot, a small state machine (`kernels.foot_lock`, one kernel call per step for N
characters):

    unlocked --contact starts--> locked: the foot's slower point (ankle or toe) is pinned
    locked --contact ends / drift past radius / leg beyond reach--> unlocked: the correction
        that held the foot eases back to the animation on a critically damped spring that
        starts at the correction's velocity (inertialization), so the foot leaves from rest

While locked the foot keeps its animated rotation and pivots about its pin point, so a foot
rolling heel to toe, or under a body turning on the spot, turns about the point that is on the
ground rather than sliding. Contacts come from the clip library's labels of the clip shown
most (the controller's `contacts`, switching at the middle of a crossfade); a foot whose pose
differs between the two clips of a blend is held where it landed and released smoothly.

    ctrl.foot_lock = FootLock.for_controller(library, ctrl.bank)   # warmed up, reads ahead
    # each step the controller calls lock(bufs, contacts, dt); --no-footlock skips it
(not attached by default yet: near full extension the knees still pop past the controller's
acceleration bound, see tests/test_foot_lock.py)
"""
import numpy as np

from ..io.bvh import body_root
from ..kernels import foot_lock as K
from .ground import rest_heights
from .two_bone import _subtree_stop, legs_of

__all__ = ["FootLock"]

RADIUS = 0.2           # unlock when the correction passes this x the character's height
MAX_LAG = 0.08         # a landing that holds the foot back more than this x the height fails
MAX_DROP = 0.03        # the pelvis goes down at most this x the character's height
HALFLIFE = 0.08        # s, an unlocked foot's correction halves this fast (and faster)
STEP_MAX = 0.06        # a released foot catching up steps at most this x the height high
PIVOT = 1.0            # share of the steering's yaw correction turned about the held feet
PIVOT_HALFLIFE = 0.5   # s, the body drifts back onto the motion root this fast
DROP_HALFLIFE = 0.03   # s, the pelvis follows the drop it needs on a spring this fast


class FootLock:
    """Foot-lock job for `num_characters` characters sharing one skeleton.

    legs: two `Leg`s (left, right); toes: their toe joints; rest (L, 2): the ankle's and
    toe's lowest heights above the ground y = 0; height: the character's height (m), which
    scales `radius` and `max_drop`. Call it after FK, as the controller's stage 11:
    `lock(bufs, contacts, dt)`, or `run(rot_ls, pos_ls, rot_ws, pos_ws, contacts, dt)`."""

    def __init__(self, skeleton, legs, toes, rest, height, num_characters=1, radius=RADIUS,
                 max_lag=MAX_LAG, max_drop=MAX_DROP, halflife=HALFLIFE,
                 drop_halflife=DROP_HALFLIFE, soften=0.97, near=K.NEAR, step_max=STEP_MAX,
                 pivot=PIVOT, pivot_halflife=PIVOT_HALFLIFE):
        if len(legs) != 2 or len(toes) != 2:
            raise ValueError("foot locking needs two legs (left, right) and their two toes")
        for name, v in (("height", height), ("halflife", halflife),
                        ("drop_halflife", drop_halflife), ("radius", radius)):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0, got {v!r}")
        if not (np.isfinite(max_drop) and max_drop >= 0):
            raise ValueError(f"max_drop must be >= 0, got {max_drop!r}")
        if not 0.0 < soften <= 1.0:
            raise ValueError(f"soften must be in (0, 1], got {soften}")
        parents = np.ascontiguousarray(skeleton.parents, dtype=np.int32)
        for g, t in zip(legs, toes):
            if not (g.ankle < int(t) < g.stop and int(parents[t]) == g.ankle):
                raise ValueError(f"joint {t} is not a child of ankle {g.ankle}")
        self.skeleton, self.legs = skeleton, tuple(legs)
        self.parents = parents
        self.leg_joints = np.array([(g.hip, g.knee, g.ankle, g.stop) for g in legs], np.int32)
        self.toes = np.array(toes, np.int64)
        self.knee_axes = np.array([g.knee_axis for g in legs], np.float64)
        self.rest = np.ascontiguousarray(rest, dtype=np.float64).reshape(2, 2)
        self.height = float(height)
        self.body = body_root(skeleton)
        self.body_stop = _subtree_stop(parents, self.body)
        self.radius, self.max_drop = radius * self.height, max_drop * self.height
        self.max_lag, self.near = max_lag * self.height, near * self.height
        self.step_max = step_max * self.height
        self.pivot, self.pivot_halflife = float(pivot), float(pivot_halflife)
        self.halflife, self.drop_halflife = float(halflife), float(drop_halflife)
        self.soften = float(soften)
        self.num_characters = N = int(num_characters)
        self.contact = np.zeros((N, 2), np.bool_)
        self._bufs = None
        self.bank = None
        self._alloc(N)

    def _alloc(self, N):
        self.phase = np.zeros((N, 2), np.uint8)
        self.phase_time = np.zeros((N, 2))
        self.keep = np.zeros((N, 2))
        self.keep_from = np.zeros((N, 2))
        self.lag = np.zeros((N, 2))
        self.pin_point = np.zeros((N, 2), np.int64)
        self.corr = np.zeros((N, 2, 3))
        self.corr_vel = np.zeros((N, 2, 3))
        self.prev_anim = np.zeros((N, 2, 2, 3))
        self.was_contact = np.zeros((N, 2), np.bool_)
        self.fresh = np.zeros((N, 2), np.bool_)
        self.drop = np.zeros(N)
        self.drop_vel = np.zeros(N)
        self.body_off = np.zeros((N, 2))
        self.body_off_vel = np.zeros((N, 2))
        self.primed = np.zeros(N, np.uint8)
        self.to_contact = np.full((N, 2), np.inf)
        self.prev_weight = np.zeros(N)
        self.reached = np.zeros((N, 2), np.bool_)
        self.target = np.zeros((N, 2, 3))
        self.pole = np.zeros((N, 2, 3))
        self.foot_goal = np.zeros((N, 2, 4))
        self.foot_weight = np.zeros((N, 2))

    @classmethod
    def from_library(cls, library, num_characters=1, bank=None, **kw):
        """Legs, knee axes and resting foot heights from the library's walk (or first) clip.
        With the controller's ClipBank, `__call__` also reads the contact labels ahead (the
        clips playing, from the buffers) so feet come to rest before they touch down."""
        lc = library.by_role("walk") or next(iter(library.clips.values()))
        sk = library.skeleton
        R, X = lc.clip.global_transforms()
        feet = (lc.ann.feet["left"], lc.ann.feet["right"])
        legs = legs_of(sk, [a for a, _ in feet], R, X)
        rest = [rest_heights(X, a, t) for a, t in feet]
        height = lc.ann.body_height or lc.clip.height()
        lock = cls(sk, legs, [t for _, t in feet], rest, height, num_characters, **kw)
        if bank is not None:
            lock.use_bank(bank)
        return lock

    @classmethod
    def for_controller(cls, library, bank):
        """The controller's default job (warmed up), or None when the library's clips give no
        usable legs (no knee ever bends, no toe below an ankle): nothing to lock then."""
        try:
            lock = cls.from_library(library, bank=bank)
        except ValueError:
            return None
        lock.warm_up()
        return lock

    def use_bank(self, bank):
        """Read the contact labels' future from a ClipBank's clips (see `__call__`)."""
        self.bank = bank
        self._labels = np.ascontiguousarray(np.concatenate(
            [np.asarray(info.contacts, np.bool_) for info in bank.infos]))
        if len(self._labels) != int(bank.clip_frames.sum()):
            raise ValueError("the bank's contact labels do not match its clips' frames")

    def reset(self):
        """Forget every lock (a character placed somewhere new)."""
        for a in (self.phase, self.phase_time, self.keep, self.keep_from, self.lag,
                  self.pin_point, self.corr, self.corr_vel, self.drop, self.drop_vel,
                  self.body_off, self.body_off_vel,
                  self.primed, self.was_contact, self.fresh, self.prev_weight):
            a.fill(0)
        self.to_contact.fill(np.inf)

    # ---------------------------------------------------------------- per step
    def __call__(self, bufs, contacts, dt):
        """The controller's stage 11 hook: correct `bufs` (local/world rot/pos) in place.
        With a bank, the time to each foot's next contact comes from the labels of the clip
        shown most at the slots' coming times (`to_contact`). New buffers (the controller was
        reset) start with no lock."""
        if bufs is not self._bufs:
            self.check(bufs.local_rot, bufs.local_pos, bufs.world_rot, bufs.world_pos)
            self.reset()
            self._bufs = bufs
        if self.bank is not None:
            b, k = bufs, self.bank
            K.time_to_contact_into(self.to_contact, b.slot_clip, b.slot_time, b.slot_rate,
                                   b.weight, self.prev_weight, self._labels, k.clip_start,
                                   k.clip_frames, k.clip_dt, k.clip_wrap, K.LEAD_S, float(dt))
            np.copyto(self.prev_weight, b.weight)
        if self.pivot > 0.0:
            K.pivot_body_into(bufs.local_pos, bufs.world_pos, self.body_off, self.body_off_vel,
                              bufs.root_pos, bufs.heading_step, bufs.delta, bufs.prev_world_pos,
                              self.keep, self.pin_point, self.leg_joints, self.toes, self.pivot,
                              self.pivot_halflife, float(dt))
        self.run(bufs.local_rot, bufs.local_pos, bufs.world_rot, bufs.world_pos, contacts, dt,
                 check=False)

    def check(self, rot_ls, pos_ls, rot_ws, pos_ws):
        N, J = self.num_characters, self.parents.shape[0]
        for name, a, w in (("rot_ls", rot_ls, 4), ("pos_ls", pos_ls, 3),
                           ("rot_ws", rot_ws, 4), ("pos_ws", pos_ws, 3)):
            if not (isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous
                    and a.shape == (N, J, w) and a.flags.writeable):
                raise ValueError(f"{name} must be a writeable C-contiguous float64 "
                                 f"({N}, {J}, {w}) array")

    def run(self, rot_ls, pos_ls, rot_ws, pos_ws, contacts, dt, check=True):
        """Lock, drop the pelvis, lift, solve the legs: rot_ls, pos_ls (body root) and the
        world pose change in place. contacts: (N, 2) bool (left, right), or (left, right)
        for one character. Returns `locked` (N, 2)."""
        if check:
            self.check(rot_ls, pos_ls, rot_ws, pos_ws)
            if not (np.isfinite(dt) and dt > 0):
                raise ValueError(f"dt must be > 0, got {dt!r}")
            c = np.asarray(contacts, np.bool_)
            N = self.num_characters
            if c.shape not in ((2,), (N, 2)) or (c.ndim == 1 and N != 1):
                raise ValueError(f"contacts must be ({N}, 2) bool, got shape {c.shape}")
        if self.num_characters == 1 and len(contacts) == 2 and np.ndim(contacts[0]) == 0:
            self.contact[0, 0], self.contact[0, 1] = contacts[0], contacts[1]
        else:
            np.copyto(self.contact, contacts)
        K.foot_lock_into(rot_ls, pos_ls, rot_ws, pos_ws, self.phase, self.phase_time, self.keep,
                         self.keep_from, self.lag, self.pin_point, self.corr, self.corr_vel,
                         self.prev_anim, self.was_contact, self.fresh, self.drop,
                         self.drop_vel, self.primed, self.reached, self.target, self.pole,
                         self.foot_goal, self.foot_weight, self.contact, self.to_contact,
                         self.parents, self.leg_joints, self.toes, self.knee_axes, self.rest,
                         self.body, self.body_stop, self.radius, self.max_lag, self.near,
                         self.step_max, self.max_drop, self.soften, self.halflife, self.drop_halflife,
                         float(dt))
        return self.locked

    @property
    def locked(self):
        """(N, 2) bool: which feet are pinned now."""
        return self.phase == K.LOCKED

    def warm_up(self):
        """Compile (or load numba's cache for) the kernel on a rest pose; state is reset."""
        J = self.parents.shape[0]
        N = self.num_characters
        rot = np.zeros((N, J, 4))
        rot[..., 0] = 1.0
        pos = np.broadcast_to(self.skeleton.offsets, (N, J, 3)).astype(np.float64)
        from ..kernels.fk import fk_into
        rw, pw = np.empty_like(rot), np.empty_like(pos)
        fk_into(rw, pw, rot, pos, self.parents)
        self.run(rot, pos, rw, pw, np.ones((N, 2), np.bool_), 1.0 / 60.0)
        self.reset()

"""Foot locking: planted feet hold still through playback and transitions (the controller's
stage 11, on by default), legs re-solved with two-bone IK, feet kept above the ground, the
pelvis lowered when the planted legs would over-stretch.

Per foot, a small state machine (`kernels.foot_lock`, one kernel call per step for N
characters) sets a hold share `keep` and a world offset of the whole foot:

    swing --contact label on, foot near the floor--> landing: the
        foot's horizontal motion fades out over LAND_S, so it comes to rest -> locked
    locked: the pin point (the toe once it is down, the heel while it alone is down) holds
        still in 3-D; these are the feet the controller reports in contact
    locked --label ends / past radius / beyond the IK's exact zone--> lifting: the hold
        lets go as the foot rises off the floor (within LIFT_S), then the offset decays on a
        critically damped spring from its own velocity (inertialization); a foot that has a
        long way to catch up is lifted on the way (a step) instead of sliding

While locked the foot keeps its animated rotation and pivots about its pin point, so a foot
rolling heel to toe turns about the point on the ground. When the steering turns the body
faster than the clips do (its root-yaw correction), the body turns about the held feet (a
ground offset of the pose that drifts back onto the motion root), so a planted foot pivots
under a body turning on the spot instead of sliding. Contact labels are the clip library's,
of the clip shown most (the controller passes them).

On uneven ground the controller passes `ground=` (control/ground_follow.py): the floor
under each foot is the ground there, soles turn to its normal (at most MAX_TILT), and the
pelvis may go down as far as the lowest foot's ground lies below the root's.

    lock = FootLock.for_controller(library)   # what Controller does; warmed up
    lock(bufs, contacts, dt)                              # stage 11; --no-footlock skips it
    lock(bufs, contacts, dt, parallel=True)               # a large batch, over threads
"""
import numpy as np

from ..io.bvh import body_root
from ..kernels import foot_lock as K
from ..kernels import rows as KR
from ..kernels import stride as KS
from ..kernels.fk import fk_into
from .ground import rest_heights
from .two_bone import legs_of, subtree_stop

__all__ = ["FootLock"]

RADIUS = 0.2           # unlock when the correction passes this x the character's height
MAX_LAG = 0.08         # a landing that holds the foot back more than this x the height fails
MAX_DROP = 0.03        # the pelvis goes down at most this x the character's height
HALFLIFE = 0.08        # s, an unlocked foot's correction halves this fast (and faster)
STEP_MAX = 0.06        # a released foot catching up steps at most this x the height high
PIVOT = 1.0            # share of the steering's yaw correction turned about the held feet
PIVOT_HALFLIFE = 0.5   # s, the body drifts back onto the motion root this fast
DROP_HALFLIFE = 0.03   # s, the pelvis follows the drop it needs on a spring this fast
# per-character arrays each step overwrites before reading: no part of a snapshot
SCRATCH = ("contact", "reached", "target", "pole", "foot_goal", "foot_weight", "stride_off",
           "pace")
MAX_TILT = 25.0        # degrees: on uneven ground a sole turns to the normal at most this far


def clip_pace(s, out):
    """Into `out` (N,): the rate crowd state `s`'s characters' clips play at this step while
    the analog stage slows some (s.cadence: its cadence x the play rate per slot), its slots'
    rates by their blend weights."""
    KS.clip_pace_into(out, s.cadence, s.weight, s.slot_clip)
    return out


class FootLock:
    """Foot-lock job for `num_characters` characters sharing one skeleton.

    legs: two `Leg`s (left, right); toes: their toe joints; rest (L, 2): the ankle's and
    toe's lowest heights above the ground y = 0; height: the character's height (m), which
    scales radius, max_lag, max_drop, near (a foot lands only with a point this close to its
    rest) and step_max; pivot in [0, 1] the share of the steering's yaw correction turned
    about the held feet. Call it after FK, as the controller's stage 11:
    `lock(bufs, contacts, dt)`, or `run(rot_ls, pos_ls, rot_ws, pos_ws, contacts, dt)` (no
    pivot: that needs the controller's buffers). `parallel=True` on either runs the kernels'
    `_par` twins, the characters spread over numba's threads: the same results, faster for
    a large batch (for a few characters the thread dispatch costs more than it saves)."""

    def __init__(self, skeleton, legs, toes, rest, height, num_characters=1, radius=RADIUS,
                 max_lag=MAX_LAG, max_drop=MAX_DROP, halflife=HALFLIFE,
                 drop_halflife=DROP_HALFLIFE, soften=0.97, near=K.NEAR, step_max=STEP_MAX,
                 pivot=PIVOT, pivot_halflife=PIVOT_HALFLIFE, max_tilt=MAX_TILT):
        if len(legs) != 2 or len(toes) != 2:
            raise ValueError("foot locking needs two legs (left, right) and their two toes")
        for name, v in (("height", height), ("halflife", halflife),
                        ("drop_halflife", drop_halflife), ("radius", radius),
                        ("max_lag", max_lag), ("near", near),
                        ("pivot_halflife", pivot_halflife)):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0, got {v!r}")
        for name, v in (("max_drop", max_drop), ("step_max", step_max)):
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be >= 0, got {v!r}")
        if not 0.0 <= max_tilt <= 90.0:
            raise ValueError(f"max_tilt must be in [0, 90] degrees, got {max_tilt!r}")
        if not 0.0 <= pivot <= 1.0:
            raise ValueError(f"pivot must be in [0, 1], got {pivot!r}")
        if not 0.0 < soften <= 1.0:
            raise ValueError(f"soften must be in (0, 1], got {soften}")
        parents = np.ascontiguousarray(skeleton.parents, dtype=np.int32)
        for g, t in zip(legs, toes):
            if not (g.ankle < int(t) < g.stop and int(parents[t]) == g.ankle):
                raise ValueError(f"joint {t} is not a child of ankle {g.ankle}")
        self.skeleton, self.legs = skeleton, tuple(legs)
        self.parents = parents
        self.leg_joints = np.array([(g.hip, g.knee, g.ankle, g.stop) for g in legs], np.int32)
        (h0, _, _, s0), (h1, _, _, s1) = self.leg_joints
        if h0 < s1 and h1 < s0:     # the kernels solve the two legs interleaved
            raise ValueError(f"the legs' joints [{h0}, {s0}) and [{h1}, {s1}) overlap")
        self.toes = np.array(toes, np.int64)
        self.knee_axes = np.array([g.knee_axis for g in legs], np.float64)
        self.rest = np.ascontiguousarray(rest, dtype=np.float64).reshape(2, 2)
        self.height = float(height)
        self.body = body_root(skeleton)
        self.body_stop = subtree_stop(parents, self.body)
        self.radius, self.max_drop = radius * self.height, max_drop * self.height
        self.max_lag, self.near = max_lag * self.height, near * self.height
        self.step_max = step_max * self.height
        self.pivot, self.pivot_halflife = float(pivot), float(pivot_halflife)
        self.halflife, self.drop_halflife = float(halflife), float(drop_halflife)
        self.soften = float(soften)
        self.max_tilt = float(np.radians(max_tilt))
        self.num_characters = N = int(num_characters)
        self.contact = np.zeros((N, 2), np.bool_)
        self._bufs = None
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
        self.reached = np.zeros((N, 2), np.bool_)
        self.target = np.zeros((N, 2, 3))
        self.pole = np.zeros((N, 2, 3))
        self.foot_goal = np.zeros((N, 2, 4))
        self.foot_weight = np.zeros((N, 2))
        self.stride_off = np.zeros((N, 2, 2))   # the stride warp's feet shifts (kernels/stride.py)
        self._no_stride = np.zeros((0, 2, 2))
        self.pace = np.ones(N)   # clip_pace's
        # uneven ground's scratch, allocated on first use
        self.floor, self.tilt = np.zeros((0, 2, 2)), np.zeros((0, 2, 4))

    @classmethod
    def from_library(cls, library, num_characters=1, **kw):
        """Legs, knee axes and resting foot heights from the library's walk (or first) clip."""
        lc = library.by_role("walk") or next(iter(library.clips.values()))
        sk = library.skeleton
        R, X = lc.clip.global_transforms()
        feet = (lc.ann.feet["left"], lc.ann.feet["right"])
        legs = legs_of(sk, [a for a, _ in feet], R, X)
        rest = [rest_heights(X, a, t) for a, t in feet]
        height = lc.ann.body_height or lc.clip.height()
        return cls(sk, legs, [t for _, t in feet], rest, height, num_characters, **kw)

    @classmethod
    def for_controller(cls, library, num_characters=1, parallel=False):
        """The controller's default job (warmed up), or None when the library's clips give no
        usable legs (no knee ever bends, no toe below an ankle): nothing to lock then."""
        try:
            lock = cls.from_library(library, num_characters)
        except ValueError:
            return None
        lock.warm_up(parallel)
        return lock

    def reset(self, rows=slice(None)):
        """Forget the locks of some characters (all by default): placed somewhere new."""
        for a in (self.phase, self.phase_time, self.keep, self.keep_from, self.lag,
                  self.pin_point, self.corr, self.corr_vel, self.drop, self.drop_vel,
                  self.body_off, self.body_off_vel,
                  self.primed, self.was_contact, self.fresh):
            a[rows] = 0

    def move(self, rows, rigid):
        """The rows were moved rigidly (a teleport): their pins, offsets and last animated
        feet move along, so each lock holds on as it was. `rigid` maps world `points`,
        ground `vectors` and `rotations` with a leading axis of len(rows)."""
        for a in (self.corr, self.corr_vel, self.body_off, self.body_off_vel):
            a[rows] = rigid.vectors(a[rows])
        for a in (self.prev_anim, self.target, self.pole):
            a[rows] = rigid.points(a[rows])
        self.foot_goal[rows] = rigid.rotations(self.foot_goal[rows])

    def release(self, rows):
        """The rows' planted (locked or landing) feet start lifting: the body was moved too
        far to hold them, so they step over to it."""
        held = (self.phase[rows] == K.LOCKED) | (self.phase[rows] == K.LANDING)
        r, leg = np.nonzero(held)
        r = np.asarray(rows)[r]
        self.phase[r, leg] = K.LIFTING
        self.phase_time[r, leg] = 0.0
        self.keep_from[r, leg] = self.keep[r, leg]

    def state_arrays(self):
        """(name, array) of the per-character state a snapshot keeps: not the scratch each
        step overwrites before reading it (the labels copied in, the IK job's rows)."""
        return [(k, a) for k, a in vars(self).items() if isinstance(a, np.ndarray)
                and a.shape[:1] == (self.num_characters,) and k not in SCRATCH]

    @property
    def nbytes(self):
        """Bytes of per-character state and scratch, all characters."""
        return sum(a.nbytes for a in vars(self).values()
                   if isinstance(a, np.ndarray) and a.shape[:1] == (self.num_characters,))

    # ---------------------------------------------------------------- per step
    def __call__(self, bufs, contacts, dt, parallel=False, ground=None, warped=False):
        """The controller's stage 11 hook: correct `bufs` (local/world rot/pos) in place: the
        body pivots about last step's held feet (`pivot`), then `run`. New buffers (the
        controller was reset) start with no lock. ground: None (flat), or a function called
        after the pivot with no arguments that returns `run`'s (ground, normal, drop_band) and
        (N,) bool which characters stand on flat ground (their legs solve as on the flat floor);
        warped: as for `run`."""
        self.pivot_body(bufs, dt, parallel)
        # feet land and lift at the clips' pace: a slowed clip plants them as at full rate.
        # Unless the analog stage slowed some row (`warped`), every slot plays at the play rate
        # (s.cadence holds it only while the stage runs: a library without a walk has none)
        pace = clip_pace(bufs, self.pace) if warped else bufs.play_rate
        contacts = self._contact(contacts)     # (`run` without its checks and `locked`)
        if ground is None:
            self._solve(bufs.local_rot, bufs.local_pos, bufs.world_rot, bufs.world_pos,
                        contacts, dt, parallel, None, None, pace, None, warped, None)
        else:
            g, nrm, band, flat = ground()
            self._solve(bufs.local_rot, bufs.local_pos, bufs.world_rot, bufs.world_pos,
                        contacts, dt, parallel, g, nrm, pace, band, warped, flat)

    def pivot_body(self, bufs, dt, parallel=False):
        """The first half of the hook: the body turns about last step's held feet."""
        if bufs is not self._bufs:
            self.check(bufs.local_rot, bufs.local_pos, bufs.world_rot, bufs.world_pos)
            self.reset()
            self._bufs = bufs
        if self.pivot > 0.0:
            pivot_body = K.pivot_body_into_par if parallel else K.pivot_body_into
            pivot_body(bufs.local_pos, bufs.world_pos, self.body_off, self.body_off_vel,
                       bufs.root_pos, bufs.heading_step, bufs.delta, bufs.prev_world_pos,
                       self.keep, self.pin_point, self.leg_joints, self.toes, self.pivot,
                       self.pivot_halflife, float(dt))

    def check(self, rot_ls, pos_ls, rot_ws, pos_ws):
        N, J = self.num_characters, self.parents.shape[0]
        for name, a, w in (("rot_ls", rot_ls, 4), ("pos_ls", pos_ls, 3),
                           ("rot_ws", rot_ws, 4), ("pos_ws", pos_ws, 3)):
            if not (isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous
                    and a.shape == (N, J, w) and a.flags.writeable):
                raise ValueError(f"{name} must be a writeable C-contiguous float64 "
                                 f"({N}, {J}, {w}) array")

    def run(self, rot_ls, pos_ls, rot_ws, pos_ws, contacts, dt, check=True, parallel=False,
            ground=None, normal=None, pace=None, drop_band=None, warped=False, flat=None):
        """Lock, drop the pelvis, lift, solve the legs: rot_ls, pos_ls (body root) and the
        world pose change in place. contacts: (N, 2) bool (left, right), or (left, right)
        for one character. Uneven ground: ground (N, 2, 4) per foot the ground heights under
        its ankle and toe, the foot's ground level over the root's and 1 where the ground
        under ankle and toe is at the foot's level (it lands as on the flat floor), else 0;
        normal (N, 2, 3) unit
        normals under the feet (None: the flat floor y = 0); pace (N,) the rate each
        character's clips play at (None: 1), which the landing and lifting times follow;
        drop_band (N, 2) the pelvis drops this step may move within (None: any). warped: the
        stride warp moved the animated feet by `stride_off` (control/analog.py
        `Analog.move_feet`): the legs solve from the ankles FK placed to the moved feet.
        flat (N,) bool: which characters' ground is flat (their legs solve as on the flat
        floor; None: none). Returns `locked` (N, 2)."""
        if check:
            self.check(rot_ls, pos_ls, rot_ws, pos_ws)
            if not (np.isfinite(dt) and dt > 0):
                raise ValueError(f"dt must be > 0, got {dt!r}")
            c = np.asarray(contacts, np.bool_)
            N = self.num_characters
            if c.shape not in ((2,), (N, 2)) or (c.ndim == 1 and N != 1):
                raise ValueError(f"contacts must be ({N}, 2) bool, got shape {c.shape}")
        contact = self._contact(contacts)
        if check and ground is not None:
            N = self.num_characters
            for name, a, w in (("ground", ground, 4), ("normal", normal, 3)):
                if not (isinstance(a, np.ndarray) and a.dtype == np.float64
                        and a.flags.c_contiguous and a.shape == (N, 2, w)):
                    raise ValueError(f"{name} must be a C-contiguous float64 ({N}, 2, {w}) array")
        self._solve(rot_ls, pos_ls, rot_ws, pos_ws, contact, dt, parallel, ground, normal, pace,
                    drop_band, warped, flat)
        return self.locked

    def _contact(self, contacts):
        """contacts as an (N, 2) bool C-contiguous array: itself when it is one (read in
        place: the controller's labels), else copied into scratch."""
        contact = self.contact
        if (isinstance(contacts, np.ndarray) and contacts.dtype == np.bool_
                and contacts.shape == contact.shape and contacts.flags.c_contiguous):
            return contacts
        if self.num_characters == 1 and len(contacts) == 2 and np.ndim(contacts[0]) == 0:
            contact[0, 0], contact[0, 1] = contacts[0], contacts[1]
        else:
            np.copyto(contact, contacts)
        return contact

    def _solve(self, rot_ls, pos_ls, rot_ws, pos_ws, contact, dt, parallel, ground, normal, pace,
               drop_band, warped, flat):
        """`run` on checked arguments, contact (N, 2) bool C-contiguous."""
        foot_lock = K.foot_lock_into_par if parallel else K.foot_lock_into
        args = (rot_ls, pos_ls, rot_ws, pos_ws, self.phase, self.phase_time, self.keep,
                self.keep_from, self.lag, self.pin_point, self.corr, self.corr_vel,
                self.prev_anim, self.was_contact, self.fresh, self.drop, self.drop_vel,
                self.primed, self.reached, self.target, self.pole, self.foot_goal,
                self.foot_weight, contact, self.parents, self.leg_joints, self.toes,
                self.knee_axes, self.rest, self.body, self.body_stop, self.radius,
                self.max_lag, self.near, self.step_max, self.max_drop, self.soften,
                self.halflife, self.drop_halflife, float(dt))
        stride_off = self.stride_off if warped else self._no_stride
        N = self.num_characters
        pace = np.ones(N) if pace is None else np.ascontiguousarray(pace, np.float64)
        if ground is None:
            foot_lock(*args, stride_off, pace)
            return
        if self.floor.shape[0] != N:
            self.floor, self.tilt = np.zeros((N, 2, 2)), np.zeros((N, 2, 4))
        on_ground = K.foot_lock_ground_into_par if parallel else K.foot_lock_ground_into
        band = np.zeros((0, 2)) if drop_band is None else drop_band
        flat = np.zeros(N, np.bool_) if flat is None else np.ascontiguousarray(flat, np.bool_)
        on_ground(*args, ground, normal, self.floor, self.tilt, self.max_tilt, stride_off, pace,
                  band, flat)

    @property
    def locked(self):
        """(N, 2) bool: which feet are pinned now."""
        return self.phase == K.LOCKED

    def locked_into(self, out):
        """`locked` into out (N, 2) bool (a kernel's pass, no new array); returns out."""
        KR.equal_into(out, self.phase, K.LOCKED)
        return out

    def warm_up(self, parallel=False):
        """Compile (or load numba's cache for) the kernels on a rest pose, the `_par` twins
        too when `parallel`; state is reset."""
        J = self.parents.shape[0]
        N = self.num_characters
        for par in (False, True) if parallel else (False,):
            rot = np.zeros((N, J, 4))
            rot[..., 0] = 1.0
            # a copy per character (broadcast_to(...).astype() kept the broadcast strides:
            # not C-contiguous, so the job refused it for more than one character)
            pos = np.repeat(np.asarray(self.skeleton.offsets, np.float64)[None], N, axis=0)
            rw, pw = np.empty_like(rot), np.empty_like(pos)
            fk_into(rw, pw, rot, pos, self.parents)
            self.run(rot, pos, rw, pw, np.ones((N, 2), np.bool_), 1.0 / 60.0, parallel=par)
            pivot_body = K.pivot_body_into_par if par else K.pivot_body_into
            pivot_body(pos, pw, self.body_off, self.body_off_vel, np.zeros((N, 3)), np.zeros(N),
                       np.zeros((N, 3)), pw.copy(), self.keep, self.pin_point, self.leg_joints,
                       self.toes, self.pivot, self.pivot_halflife, 1 / 60)
        self.reset()

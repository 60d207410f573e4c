"""Ground following for a crowd: the ground function sampled once per step for every
character (its motion root and, with foot locking, each foot's ankle, toe and the point the
foot is heading for), the motion root raised onto its followed ground level and each foot's
level handed to the foot lock (kernels/ground.py, kernels/foot_lock.py).

    follow = GroundFollow(ground_fn, n, feet=(ankles, toes), body=lock.body)
    feet_ground, feet_normal, drop_band, flat = follow.step(crowd_state, lock.corr, lock.corr_vel,
                                                      lock.keep, dt, lock.drop, lock.drop_vel)
"""
import numpy as np

from ..ground import Sampler
from ..kernels.foot_lock import DROP_SPEED, HEEL_BACK_M
from ..kernels.ground import ground_follow_into

ROOT_HALFLIFE = 0.18  # s: the root eases onto a new ground height (a stair) this fast
FOOT_HALFLIFE = 0.025  # s: a foot's ground level eases onto a new height this fast
ROOT_SPEED = 0.8       # m/s: the root's level moves at most this fast (or as the slope does)
AHEAD_S = 0.1          # s: a swinging foot follows the ground where it will be this much later
# the root's level is the ground's mean over this window along its way (m): on stairs a ramp
WINDOW_M = np.array([-0.3, -0.15, 0.0, 0.15, 0.3])
MOVING_M = 0.002       # m per step: from this the window lies along the motion, not the facing
ABOVE_FEET_M = 0.05    # ... but at most this much above the ground under the lower ankle
TOE_FRONT_M = 0.03     # a swinging toe's floor: the higher ground, under it or this far on
LEVEL_M = 1e-4         # a foot's ground this close to its level is level: as on the flat floor
# m/s: the pelvis rises or falls at most this fast (just under 2 cm a step at 60 Hz): the
# root's level and then the pelvis drop are held back so far that they and the clip's bob add
# up to no more (on stairs the bob's fall would otherwise ride on the descent and a stair's
# easing); the root leaves room for the drop at its present rate
PELVIS_SPEED = 1.19
WALK_SPEED = 2.0       # m/s: ... while the root walks (a run down stairs must fall faster)


def _unit(v):
    """Horizontal directions (..., 2) of vectors v (..., 2)."""
    return v / np.maximum(np.hypot(v[..., 0], v[..., 1]), 1e-9)[..., None]


class GroundFollow:
    """State (N rows) and samples of ground following; feet (ankles (L,), toes (L,)) or None
    (the root only: no foot lock); body the pelvis joint (with feet: the foot lock's body
    root, whose drop `step` is given), whose height change a step PELVIS_SPEED bounds."""

    def __init__(self, fn, n, feet=None, body=None):
        self.sampler = Sampler(fn)
        self.fn = fn
        self.ankles, self.toes = (np.asarray(f, np.int64) for f in (feet or ((), ())))
        L = len(self.ankles)
        W = self.window = len(WINDOW_M)
        # the root's window, then per foot: ankle, toe, ahead, toe front, heel back; then
        # each toe where it was (last step's pose)
        P = W + 6 * L
        self.columns = np.array([0] + [W + 2 + 5 * leg for leg in range(L)], np.int64)
        self.off, self.off_vel = np.zeros((n, 1 + L)), np.zeros((n, 1 + L))
        self.prev_h, self.prev_xz = np.zeros((n, 1 + L)), np.zeros((n, 1 + L, 2))
        self.primed = np.zeros(n, np.uint8)
        self.xz = np.zeros((n, P, 2))
        self.lift = np.zeros((n, L))
        self.body = body
        self.band = np.zeros((n if body is not None else 0, 2))
        self.drop_band = np.zeros_like(self.band)
        self.feet_ground, self.feet_normal = np.zeros((n, L, 4)), np.zeros((n, L, 3))

    def under(self, xz):
        """Ground heights (R,) at ground points (R, 2)."""
        return self.sampler(xz[:, 0], xz[:, 1])[0]

    def settle(self, s, rows):
        """The ground level (R,) the rows' roots stand at as a step would place them (not
        moving); they start from there with nothing to ease (after a reset or a move)."""
        root = s.root_pos[rows][:, ::2]
        way = np.stack([np.sin(s.root_yaw[rows]), np.cos(s.root_yaw[rows])], -1)
        xz = root[:, None] + WINDOW_M[:, None] * way[:, None]
        W, L = self.window, len(self.ankles)
        if L:   # the ankles' floor, as in step for standing feet
            xz = np.concatenate([xz, s.world_pos[rows][:, self.ankles][..., ::2]], 1)
        h, normal = self.sampler(xz[..., 0], xz[..., 1])
        self.primed[rows] = 0
        return self._root_level(h[:, :W], h[:, W:], normal[:, W:], way)[0]

    def _root_level(self, window, ankles, ankle_normals, way):
        """The root's level (R,) and its normal (R, 3) from the heights of its window
        (R, W) and under the ankles (R, L) (normals (R, L, 3)): the window's mean, its
        least-squares slope along the way as the normal (so a ramp is followed, not eased
        into), but low enough for the lower leg (on stairs: the one on the lower step)."""
        rise = window @ WINDOW_M / (WINDOW_M @ WINDOW_M)
        n = np.stack([-rise * way[:, 0], np.ones_like(rise), -rise * way[:, 1]], -1)
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
        level = window.mean(1)
        if ankles.shape[1]:
            k = np.argmin(ankles, 1)
            low = ankles[np.arange(len(k)), k] + ABOVE_FEET_M
            under = low < level
            level = np.where(under, low, level)
            n = np.where(under[:, None], ankle_normals[np.arange(len(k)), k], n)
        return level, n

    def step(self, s, corr, corr_vel, keep, dt, drop=None, drop_vel=None):
        """Raise the connected pose of crowd state `s` (after FK) onto the ground (root_pos y,
        local_pos joint 0, world_pos); returns the feet's (ground (N, L, 4), normal (N, L, 3))
        and the pelvis drops the lock may move within ((N, 2), or (0, 2): any) and (N,) bool
        which characters stand on flat ground (all of this step's samples at one height)
        for the foot lock, sampled where each foot will be with its correction `corr` (N, L,
        3) moving at corr_vel: the ground under ankle and toe, and the foot's level over the
        root's, the ground's ahead of a swinging foot, under a held one (keep (N, L) the
        lock's hold shares), and 1 where the ground
        under ankle and toe is at that level. drop, drop_vel (N,): the foot lock's pelvis
        drop and its rate (with `body`: the pelvis's height change a step is bounded)."""
        xz, W = self.xz, self.window
        F = W + 5 * len(self.ankles)
        root = s.root_pos[:, ::2]
        way = root - self.prev_xz[:, 0]
        length = np.hypot(way[:, 0], way[:, 1])
        moving = (length > MOVING_M) & (self.primed == 1)
        way = np.where(moving[:, None], way / np.maximum(length, 1e-12)[:, None],
                       np.stack([np.sin(s.root_yaw), np.cos(s.root_yaw)], -1))
        xz[:, :W] = root[:, None] + WINDOW_M[:, None] * way[:, None]
        if len(self.ankles) and corr is None:
            # foot locking switched off: the feet are where they are posed, none held
            L = len(self.ankles)
            corr = corr_vel = np.zeros((len(root), L, 3))
            keep = np.zeros((len(root), L))
        if len(self.ankles):
            # where the lock will put them: the correction a step on at its rate
            c = corr[..., ::2] + corr_vel[..., ::2] * dt
            a = s.world_pos[:, self.ankles][..., ::2] + c
            t = s.world_pos[:, self.toes][..., ::2] + c
            # the level is the ankle's: the sole turns to the normal about it
            was = s.prev_world_pos[:, self.ankles][..., ::2]
            xz[:, W:F:5], xz[:, W + 1:F:5] = a, t
            xz[:, W + 2:F:5] = a + (a - was) * ((1.0 - keep)[..., None] * (AHEAD_S / dt))
            # a swinging toe about to pass a riser's edge is on the step already
            along = _unit(t - a)
            xz[:, W + 3:F:5] = t + along * ((1.0 - keep) * TOE_FRONT_M)[..., None]
            # a heel just past a stair's edge (walking down) rests on the edge, as a heel is
            # not a point. Only 1 cm back, so a foot that is really past the edge still lands
            # on the lower step, which the leg may not reach yet (the root and the rate-capped
            # pelvis drop still lower): the foot lock's IK then lifts the ankle rather than
            # let it fall short farther back than this, over the upper step, into it. Locked
            # too: a foot that landed on the edge (a start's first step) would otherwise sink
            # toward the lower step once held, and its lock break
            xz[:, W + 4:F:5] = a - along * HEEL_BACK_M
            # a fully held foot whose pin passes to the toe holds the toe where it was, not
            # where the foot's roll about the ankle takes it: its floor is the lower of both
            xz[:, F:] = s.prev_world_pos[:, self.toes][..., ::2]
        h, normal = self.sampler(xz[..., 0], xz[..., 1])
        flat = np.ptp(h, 1) <= LEVEL_M
        h[:, W:F:5] = np.maximum(h[:, W:F:5], h[:, W + 4:F:5])
        level, n = self._root_level(h[:, :W], h[:, W:F:5], normal[:, W:F:5], way)
        h[:, 0], normal[:, 0], xz[:, 0] = level, n, root
        band, drop_band = self.band, self.drop_band
        bounded = len(band) and drop is not None
        if bounded:
            # the levels keeping the pelvis (as placed with last step's drop) within a step
            # of where it was, less what the drop moves at its rate; a row not primed starts
            pelvis = s.prev_world_pos[:, self.body, 1]
            step = PELVIS_SPEED * dt - np.minimum(np.abs(drop_vel), DROP_SPEED) * dt
            step = np.where((self.primed == 1) & (length <= WALK_SPEED * dt), step, np.inf)
            at = pelvis - s.world_pos[:, self.body, 1] + drop
            band[:, 0], band[:, 1] = at - step, at + step
        ground_follow_into(s.root_pos, s.local_pos, s.world_pos, self.lift, self.off,
                           self.off_vel, self.prev_h, self.prev_xz, self.primed, h, normal, xz,
                           self.columns, ROOT_HALFLIFE, FOOT_HALFLIFE, ROOT_SPEED, dt,
                           band if bounded else band[:0])
        if bounded:
            # then the drops keeping the pelvis so placed within a step of where it was
            step = np.where(np.isfinite(band[:, 0]), PELVIS_SPEED * dt, np.inf)
            at = s.world_pos[:, self.body, 1] - pelvis
            drop_band[:, 0], drop_band[:, 1] = at - step, at + step
        g = self.feet_ground
        toe = np.maximum(h[:, W + 1:F:5], h[:, W + 3:F:5])
        if len(self.ankles):
            toe = np.where(keep >= 1.0, np.minimum(toe, h[:, F:]), toe)
        g[..., 0], g[..., 1] = h[:, W:F:5], toe
        g[..., 2] = self.lift
        if len(self.ankles):
            # a held foot's level is the ground under its ankle (by the hold share): it lands
            # where it stands, not where it was heading
            g[..., 2] += keep * (g[..., 0] - s.root_pos[:, 1:2] - g[..., 2])
            # a foot whose ground is level at its level stands as on the flat floor
            level = s.root_pos[:, 1:2] + g[..., 2]
            g[..., 3] = np.maximum(np.abs(g[..., 0] - level), np.abs(g[..., 1] - level)) <= LEVEL_M
        self.feet_normal[:] = normal[:, W + 2:F:5]
        return g, self.feet_normal, drop_band if bounded else drop_band[:0], flat

    def state_arrays(self):
        """(name, array) of the per-character state a snapshot keeps (the springs and what
        they follow from); the samples and the levels handed on are rewritten every step."""
        return [(k, getattr(self, k)) for k in ("off", "off_vel", "prev_h", "prev_xz", "primed")]

    @property
    def nbytes(self):
        return sum(a.nbytes for a in (self.off, self.off_vel, self.prev_h, self.prev_xz,
                                      self.primed, self.xz, self.lift, self.feet_ground,
                                      self.feet_normal, self.band, self.drop_band))

"""The game moves the character: `teleport` (a rigid move of everything it is doing) and
`correct` (the game's collision result for the last step), plus the ground height they place
the motion root on and the heading readout's wrap.

teleport: every world-space piece of a character's state goes through one rigid transform
(a turn about +Y at the old motion root, then the move): the motion root, the posture, the
foot lock's pins, offsets and last animated feet, its body offset. Everything relative to the
motion root (clip times, fades, inertialization offsets, blend sources) is kept as it is, so
the character carries on exactly as one that had been there all along; the render
interpolation is cleared (previous = current), so nothing smears across the jump.

correct: only the motion root moves, now; the posture follows at the next step, which is
placed from the corrected root like any other (so the render interpolation stays smooth and
the foot lock sees the body move: a locked foot holds its place in the world). A correction
of STEP_OVER_M or more in one call releases the planted feet instead: they step over.
A correction that pushes the root back against its step is a wall: the input's part into it
is taken out of the following steps (the character slides along it, or stops when it walks
straight into it, rather than walking in place with its feet sliding), until the input
turns away from it or the root leaves it (WALL_LEAVE_M off it, WALL_SPAN_M along it).
"""
import math

import numpy as np

from ..errors import LocomotionError
from ..quat import from_yaw, mul

STEP_OVER_M = 0.05     # a correction this long (m, on the ground) in one step: feet step over
WALL_LEAVE_M = 0.05    # a wall is forgotten once the root is this far off it ...
WALL_SPAN_M = 0.5      # ... or this far along it from where it last pushed back


def ground_height(crowd, x, z):
    """Height (m) of the crowd's ground under world points (x, z) (arrays): the flat floor
    y = 0, or its ground function (`Crowd(ground=fn)`)."""
    x, z = np.broadcast_arrays(np.asarray(x, np.float64), np.asarray(z, np.float64))
    if crowd.ground_follow is None:
        return np.zeros(x.shape)
    return crowd.ground_follow.under(np.stack([x.ravel(), z.ravel()], -1)).reshape(x.shape)


def wrap_heading(yaw):
    """Yaws (array) wrapped into (-pi, pi] (the trace's root_yaw stays continuous)."""
    return -((np.pi - np.asarray(yaw, np.float64)) % (2.0 * np.pi) - np.pi)


def wrap_yaw(yaw):
    """One yaw (float) wrapped as wrap_heading does, bit for bit."""
    return -((math.pi - yaw) % (2.0 * math.pi) - math.pi)


def ground_points(crowd, position, R, field="position"):
    """(R, 3) finite positions ((3,) or (R, 3)), y replaced by the ground height under them."""
    try:
        p = np.array(np.broadcast_to(np.asarray(position, np.float64), (R, 3)))
    except (ValueError, TypeError):
        raise LocomotionError(field, f"must be (x, y, z) or ({R}, 3) positions") from None
    if not np.isfinite(p).all():
        raise LocomotionError(field, "must be finite")
    p[:, 1] = ground_height(crowd, p[:, 0], p[:, 2])
    return p


def headings(heading, R, default):
    """(R,) finite yaws, or `default` (R,) when heading is None."""
    if heading is None:
        return default.copy()
    try:
        h = np.array(np.broadcast_to(np.asarray(heading, np.float64), (R,)))
    except (ValueError, TypeError):
        raise LocomotionError("heading", f"must be a yaw in radians or ({R},) yaws") from None
    if not np.isfinite(h).all():
        raise LocomotionError("heading", "must be finite")
    return h


class Rigid:
    """A rigid move of R characters: points p -> rot(turn) (p - old) + new, turn about +Y
    (old, new (R, 3), turn (R,)). Arrays passed in have the leading axis R."""

    def __init__(self, old, new, turn):
        self.old, self.new, self.turn = old, new, turn
        self.c, self.s = np.cos(turn), np.sin(turn)
        self.q = from_yaw(turn)

    @staticmethod
    def _lead(a, ndim):
        """a (R, ...) shaped to broadcast against an array of ndim dimensions."""
        return a.reshape(a.shape[:1] + (1,) * (ndim - a.ndim) + a.shape[1:])

    def vectors(self, v):
        """Ground vectors (R, ..., 3) or (R, ..., 2) (x, z) turned."""
        out = v.copy()
        x, z = v[..., 0], v[..., -1]
        c, s = self._lead(self.c, x.ndim), self._lead(self.s, x.ndim)
        out[..., 0], out[..., -1] = c * x + s * z, -s * x + c * z
        return out

    def points(self, p):
        """World points (R, ..., 3) moved."""
        return self.vectors(p - self._lead(self.old, p.ndim)) + self._lead(self.new, p.ndim)

    def rotations(self, q):
        """World rotations (R, ..., 4) turned."""
        turn = np.broadcast_to(self._lead(self.q, q.ndim), q.shape)
        return mul(np.ascontiguousarray(turn), q)


def teleport(crowd, rows, position, heading=None):
    """Move the rows (a rigid move of their whole state; see the module docstring)."""
    s, R = crowd.s, len(rows)
    new = ground_points(crowd, position, R)
    yaw = headings(heading, R, s.root_yaw[rows])
    m = Rigid(s.root_pos[rows].copy(), new, yaw - s.root_yaw[rows])
    # the step just made, turned, still counts for a stop's distance and a wall (see correct)
    s.hidden_step[rows] = m.vectors(last_step(s, rows))
    s.root_pos[rows] = new
    s.root_yaw[rows] = yaw
    s.prev_root_pos[rows], s.prev_root_yaw[rows] = new, yaw
    s.wall[rows] = 0.0       # walls are where the game said, not here
    s.world_pos[rows] = m.points(s.world_pos[rows])
    s.world_rot[rows] = m.rotations(s.world_rot[rows])
    s.local_pos[rows, 0] = m.points(s.local_pos[rows, 0])
    s.local_rot[rows, 0] = m.rotations(s.local_rot[rows, 0])
    s.prev_world_pos[rows], s.prev_world_rot[rows] = s.world_pos[rows], s.world_rot[rows]
    if crowd.foot_lock is not None:
        crowd.foot_lock.move(rows, m)
    crowd.settle_ground(rows)     # uneven ground: stood at the level a step gives, no easing


def correct(crowd, rows, position):
    """Move the rows' motion roots to the game's positions; the posture follows next step."""
    s, R = crowd.s, len(rows)
    new = ground_points(crowd, position, R)
    new[:, 1] = s.root_pos[rows, 1]     # the level stays: the ground follow eases it on
    d = new - s.root_pos[rows]
    step = last_step(s, rows)
    s.root_pos[rows] = new
    length = np.hypot(d[:, 0], d[:, 2])
    back = (length > 1e-9) & (d[:, 0] * step[:, 0] + d[:, 2] * step[:, 1] < 0.0)
    r = rows[back]
    s.wall[r, 0], s.wall[r, 1] = d[back, 0] / length[back], d[back, 2] / length[back]
    s.wall[r, 2], s.wall[r, 3] = new[back, 0], new[back, 2]
    far = length >= STEP_OVER_M
    if far.any() and crowd.foot_lock is not None:
        crowd.foot_lock.release(rows[far])
    return d


def last_step(s, rows):
    """(R, 2) the rows' last ground step (x, z), a teleport's jump left out."""
    return (s.root_pos[rows][:, [0, 2]] - s.prev_root_pos[rows][:, [0, 2]]
            + s.hidden_step[rows])


def slide_along_walls(s):
    """Take the part into its wall out of each walled character's input (s.move, in place);
    forget walls the input turns away from or the root has left. Whether any wall is left."""
    rows = np.flatnonzero((s.wall[:, 0] != 0.0) | (s.wall[:, 1] != 0.0))
    nx, nz = s.wall[rows, 0], s.wall[rows, 1]
    into = s.move[rows, 0] * nx + s.move[rows, 1] * nz
    ox, oz = s.root_pos[rows, 0] - s.wall[rows, 2], s.root_pos[rows, 2] - s.wall[rows, 3]
    off = ox * nx + oz * nz
    along = np.abs(oz * nx - ox * nz)
    gone = (into >= 0.0) | (off > WALL_LEAVE_M) | (along > WALL_SPAN_M)
    push = rows[~gone]
    s.move[push, 0] -= into[~gone] * nx[~gone]
    s.move[push, 1] -= into[~gone] * nz[~gone]
    s.wall[rows[gone]] = 0.0
    return bool(push.size)

"""Dynamic time warping: time-align a clip to a reference cycle by pose similarity, for clips
whose key times are unknown or do not match the reference's well.

The pose distance is the mean squared distance of the joints, each expressed against the clip's
own ground trajectory in its facing frame (left, up, forward), so it ignores where in the room
and which way the take was captured. The warp (a monotone path through the frame-by-frame cost
matrix, accumulated by `kernels.blend.dtw_accumulate_into`) replaces the piecewise-linear key-time
map: the reference's phase knots are refined (REFINE knots per segment) and the aligned clip's
knot times are read off the warp.

- A clip with a stride (a known cycle) is aligned with both ends closed, trying every frame of
  its cycle as the start, so the loop stays exactly one cycle long.
- A clip without key times is aligned by subsequence DTW (free start and end): the stretch of it
  that best matches the reference cycle becomes its loop.
"""
import numpy as np

from ..analysis.features import to_facing
from ..errors import LocomotionError
from ..io.bvh import body_root
from ..kernels.blend import dtw_accumulate_into
from .cycles import Cycle, stride_row

REFINE = 8   # knots per reference segment on a DTW-aligned grid


def facing_positions(lclip):
    """(F, J', 3) positions of the body's joints (the hips and below: dummy roots above them
    sit at the origin, not on the body) relative to the ground trajectory, facing frame."""
    b = body_root(lclip.clip.skeleton)
    p = lclip.clip.global_positions()[:, b:] - np.asarray(lclip.traj_pos)[:, None, :]
    return to_facing(p, np.asarray(lclip.traj_yaw))


def pose_cost(a, b):
    """(A, B) mean squared joint distance between feature frames a (A, J, 3) and b (B, J, 3)."""
    fa, fb = a.reshape(len(a), -1), b.reshape(len(b), -1)
    d = (fa * fa).sum(1)[:, None] + (fb * fb).sum(1)[None, :] - 2.0 * fa @ fb.T
    return np.ascontiguousarray(np.maximum(d, 0.0) / a.shape[1])


def dtw_path(cost, open_begin=False, open_end=False):
    """Cheapest slope-constrained monotone path through cost (A, B) from row 0 to row A-1
    (see `dtw_accumulate_into`); closed ends start at (0, 0) and end at (A-1, B-1), open ones
    anywhere in the first / last row (the end minimising cost per unit of path length).
    Returns (rows, cols, normalised cost); raises when no path fits the slope limits."""
    cost = np.ascontiguousarray(cost, dtype=np.float64)
    A, B = cost.shape
    acc, step, origin = np.empty((A, B)), np.empty((A, B), np.int8), np.empty((A, B), np.int64)
    dtw_accumulate_into(acc, step, origin, cost, open_begin)
    walked = A + np.arange(B) - origin[-1] + 1.0  # rows + columns of each end's path
    ends = acc[-1] / walked
    b = int(np.argmin(ends)) if open_end else B - 1
    if not np.isfinite(ends[b]):
        raise LocomotionError("dtw", f"no warp with slope in [1/2, 2] between {A} and {B} frames")
    total = float(ends[b])
    a, rows, cols = A - 1, [A - 1], [b]
    while step[a, b] >= 0:
        k = step[a, b]
        if k:  # the middle cell the step passes through
            rows.append(a if k == 1 else a - 1)
            cols.append(b - 1 if k == 1 else b)
        a, b = (a - 1, b - 1) if k == 0 else (a - 1, b - 2) if k == 1 else (a - 2, b - 1)
        rows.append(a)
        cols.append(b)
    return np.array(rows[::-1]), np.array(cols[::-1]), total


def warp(rows, cols, A):
    """(A,) column (fractional) matched to each row: the mean over the path, made strictly
    increasing and rescaled to run exactly from the path's first to its last column."""
    sums = np.bincount(rows, weights=cols, minlength=A)
    w = sums / np.maximum(np.bincount(rows, minlength=A), 1)
    lo, hi = float(cols[0]), float(cols[-1])  # the path's own ends, not the end rows' means
    w = w + 1e-3 * np.arange(A)  # plateaus (one column matched to several rows) get a slope
    return lo + (w - w[0]) * (hi - lo) / max(w[-1] - w[0], 1e-12)


def _wrapped_frames(lclip, span, times):
    """Nearest frame indices of clip-local times wrapped into span."""
    b, e = span
    t = b + np.mod(times - b, e - b)
    return np.clip(np.round(t / lclip.clip.frame_time).astype(int), 0, lclip.clip.num_frames - 1)


def align_to(ref, name, lclip):
    """A Cycle for `lclip` whose knots follow ref's (refined) knots through a DTW warp."""
    ref_lc, dt_ref = ref.source, ref.source.clip.frame_time
    ref_t = ref.knots[0] + np.arange(int(round(ref.period / dt_ref)) + 1) * dt_ref
    ref_f = facing_positions(ref_lc)[_wrapped_frames(ref_lc, ref.span, ref_t)]
    feats, dt = facing_positions(lclip), lclip.clip.frame_time
    row = stride_row(lclip)
    if row is not None:
        span = (float(row[0]), float(row[4]))
        n = int(round((span[1] - span[0]) / dt))
        best = None
        for s in range(n):  # every start frame of its cycle, both ends closed
            t = span[0] + (s + np.arange(n + 1)) * dt
            r, c, total = dtw_path(pose_cost(ref_f, feats[_wrapped_frames(lclip, span, t)]))
            if best is None or total < best[0]:
                best = (total, t[0] + dt * warp(r, c, len(ref_t)))
        clip_t = best[1]
    else:
        r, c, _ = dtw_path(pose_cost(ref_f, feats), open_begin=True, open_end=True)
        clip_t = dt * warp(r, c, len(ref_t))
        span = (float(clip_t[0]), float(clip_t[-1]))
        if span[1] - span[0] < 4 * dt:
            raise LocomotionError(name, "DTW found no stretch of this clip like the reference cycle")
    u_ref = np.interp(ref_t, ref.knots, np.arange(len(ref.knots)))
    grid = np.arange((len(ref.knots) - 1) * REFINE + 1) / REFINE
    knots = np.interp(grid, u_ref, clip_t)
    return Cycle(name, lclip, span, knots, row)


def refined(cycle):
    """The same cycle on the REFINE-times finer knot grid (piecewise linear, same timing)."""
    if cycle.knots is None:
        return cycle
    M = len(cycle.knots) - 1
    knots = np.interp(np.arange(M * REFINE + 1) / REFINE, np.arange(M + 1), cycle.knots)
    return Cycle(cycle.name, cycle.source, cycle.span, knots, cycle.key_times)


def align_cycles(cycles, items):
    """Fill the None entries of `cycles` (clips to align by DTW) against the first key-aligned
    cycle, and refine the others to the same knot grid."""
    ref = next((c for c in cycles if c is not None and c.knots is not None), None)
    if ref is None:
        raise LocomotionError("align", "DTW needs a reference: at least one clip aligned by its "
                                       "key times")
    return [refined(c) if c is not None else align_to(ref, name, lc)
            for c, (name, lc) in zip(cycles, items)]

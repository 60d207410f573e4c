"""Motion-interpolation kernels (numba): N-way posture blending, synchronised phase, packed
clip sampling, root integration, contact votes and DTW accumulation (blend-space weights are
in kernels/blend_space.py).

Layouts (leading character axis N, K clips, J joints):
- rotations (N, K, J, 4) w x y z, translations (N, K, J, 3), weights (N, K), any scale;
- a *packed* set of K clips keeps every clip's frames in one array (P, J, 4/3): clip k owns rows
  first[k] .. first[k] + count[k] - 1, row first[k] sits at clip-local time t0[k], frames are
  frame_time[k] apart (clips may have different rates);
- a phase u in [0, knot_u[-1]) is shared by the synchronised clips; knot_u (M+1,) are the phases
  where every clip k has a known local time knot_t[k] (M+1,) (the five key times, or a DTW warp).
"""
import math

from numba import njit

from .quat import q_exp, q_log, q_mul, q_normalize, q_rotate, q_slerp
from .sample import frame_and_alpha, traj_segment
from .spring import h_compose

MEAN_ITERATIONS = 12   # Gauss-Newton steps for the log-map mean; 2-3 suffice for real postures
MEAN_TOLERANCE = 1e-20  # squared step (half-angle rad): |step| < 1e-10 counts as converged


# ---------------------------------------------------------------- N-way log-map blending
@njit(cache=True, inline="always")
def _weighted_mean(rots, n, j, weights, wsum):
    """Weighted geodesic (Karcher) mean of rots[n, :, j] on the unit quaternions.

    Start from the sign-aligned, normalised weighted sum, then iterate m <- m exp(sum w log(m^-1 q))
    until the weighted log differences cancel: that fixed point is the weighted mean of Park, Shin
    & Shin (2002). For two rotations the start lies on their geodesic and one step lands on the
    slerp point, so two-way blends equal slerp to rounding. The result is kept in the hemisphere
    of the first rotation with weight, as slerp(a, b, t) stays in a's."""
    K = rots.shape[1]
    ref = -1
    for k in range(K):
        if weights[n, k] > 0.0:
            ref = k
            break
    rw, rx, ry, rz = rots[n, ref, j, 0], rots[n, ref, j, 1], rots[n, ref, j, 2], rots[n, ref, j, 3]
    mw, mx, my, mz = 0.0, 0.0, 0.0, 0.0
    for k in range(K):
        w = weights[n, k] / wsum
        if w <= 0.0:
            continue
        qw, qx, qy, qz = rots[n, k, j, 0], rots[n, k, j, 1], rots[n, k, j, 2], rots[n, k, j, 3]
        if qw * rw + qx * rx + qy * ry + qz * rz < 0.0:
            w = -w
        mw, mx, my, mz = mw + w * qw, mx + w * qx, my + w * qy, mz + w * qz
    if mw * mw + mx * mx + my * my + mz * mz < 1e-24:  # antipodal inputs cancel: start at ref
        mw, mx, my, mz = rw, rx, ry, rz
    mw, mx, my, mz = q_normalize(mw, mx, my, mz)
    for _ in range(MEAN_ITERATIONS):
        vx, vy, vz = 0.0, 0.0, 0.0
        for k in range(K):
            w = weights[n, k] / wsum
            if w <= 0.0:
                continue
            dw, dx, dy, dz = q_mul(mw, -mx, -my, -mz, rots[n, k, j, 0], rots[n, k, j, 1],
                                   rots[n, k, j, 2], rots[n, k, j, 3])
            lx, ly, lz = q_log(dw, dx, dy, dz)  # shorter arc: q and -q count as one rotation
            vx, vy, vz = vx + w * lx, vy + w * ly, vz + w * lz
        ew, ex, ey, ez = q_exp(vx, vy, vz)
        mw, mx, my, mz = q_mul(mw, mx, my, mz, ew, ex, ey, ez)
        mw, mx, my, mz = q_normalize(mw, mx, my, mz)
        if vx * vx + vy * vy + vz * vz < MEAN_TOLERANCE:
            break
    if mw * rw + mx * rx + my * ry + mz * rz < 0.0:
        mw, mx, my, mz = -mw, -mx, -my, -mz
    return mw, mx, my, mz


@njit(cache=True)
def nway_into(out_rot, out_pos, rots, poss, weights):
    """Blend K postures per character: rotations by the weighted log-map mean, translations
    linearly. out (N, J, 4/3); rots/poss (N, K, J, 4/3); weights (N, K) >= 0, normalised here.
    A character whose weights are all zero gets the first clip's posture."""
    N, K, J = rots.shape[0], rots.shape[1], rots.shape[2]
    for n in range(N):
        wsum = 0.0
        for k in range(K):
            if weights[n, k] > 0.0:
                wsum += weights[n, k]
        if wsum <= 0.0:
            out_rot[n] = rots[n, 0]
            out_pos[n] = poss[n, 0]
            continue
        for j in range(J):
            out_rot[n, j, 0], out_rot[n, j, 1], out_rot[n, j, 2], out_rot[n, j, 3] = \
                _weighted_mean(rots, n, j, weights, wsum)
            for c in range(3):
                acc = 0.0
                for k in range(K):
                    if weights[n, k] > 0.0:
                        acc += weights[n, k] * poss[n, k, j, c]
                out_pos[n, j, c] = acc / wsum


# ---------------------------------------------------------------- packed clips
@njit(cache=True)
def sample_packed_into(out_rot, out_pos, frames_rot, frames_pos, first, count, t0, frame_time,
                       times, weights):
    """Sample clip k of a packed set at times[n, k] into out (N, K, J, 4/3), clamped to the clip's
    packed frames. Clips with weight 0 are skipped (their slot keeps what it held)."""
    N, K, J = out_rot.shape[0], out_rot.shape[1], out_rot.shape[2]
    for n in range(N):
        for k in range(K):
            if weights[n, k] <= 0.0:
                continue
            f, a = frame_and_alpha(times[n, k] - t0[k], frame_time[k], count[k], False)
            r0 = first[k] + f
            r1 = first[k] + min(f + 1, count[k] - 1)
            for j in range(J):
                out_rot[n, k, j, 0], out_rot[n, k, j, 1], out_rot[n, k, j, 2], out_rot[n, k, j, 3] = \
                    q_slerp(frames_rot[r0, j, 0], frames_rot[r0, j, 1], frames_rot[r0, j, 2],
                            frames_rot[r0, j, 3], frames_rot[r1, j, 0], frames_rot[r1, j, 1],
                            frames_rot[r1, j, 2], frames_rot[r1, j, 3], a)
                for c in range(3):
                    out_pos[n, k, j, c] = (1.0 - a) * frames_pos[r0, j, c] + a * frames_pos[r1, j, c]


@njit(cache=True, inline="always")
def _segment(u, knot_u):
    """Index i with knot_u[i] <= u < knot_u[i + 1] (binary search, clamped to the last segment)."""
    lo, hi = 0, knot_u.shape[0] - 2
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if knot_u[mid] <= u:
            lo = mid
        else:
            hi = mid - 1
    return lo


@njit(cache=True)
def advance_phase_into(phase, weights, knot_u, knot_t, synced, dt):
    """Advance each character's shared phase by dt seconds of the *blended* timing: segment i of
    the blend lasts the weighted mean of the synchronised clips' durations of that segment, so
    the phase (in segment units) never jumps when the weights change; it wraps at knot_u[-1].
    Characters with no weight on a synchronised clip keep their phase."""
    N, K, M = phase.shape[0], knot_t.shape[0], knot_u.shape[0] - 1
    for n in range(N):
        ws = 0.0
        for k in range(K):
            if synced[k] and weights[n, k] > 0.0:
                ws += weights[n, k]
        if ws <= 0.0:
            continue
        u, left = phase[n], dt
        i = _segment(u, knot_u)
        for _ in range(4 * M + 4):  # bounded: dt is far below one cycle in practice
            du = knot_u[i + 1] - knot_u[i]
            d = 0.0
            for k in range(K):
                if synced[k] and weights[n, k] > 0.0:
                    d += weights[n, k] * (knot_t[k, i + 1] - knot_t[k, i])
            d /= ws
            need = (knot_u[i + 1] - u) * d / du  # seconds to the end of this segment
            if left < need:
                u += left * du / d
                break
            left -= need
            i += 1
            u = knot_u[i]
            if i == M:
                i, u = 0, knot_u[0]
        phase[n] = u


@njit(cache=True)
def clip_times_into(out_t, out_wrap, phase, knot_u, knot_t, synced, span_begin, span_end, dt):
    """Each clip's local time in its span [begin, end): synchronised clips map the phase through
    their knots (piecewise linear, then wrapped into the span); the others (idle) advance in real
    time and loop. out_t holds the previous times on entry; out_wrap[n, k] says the step passed
    the span's end (time only moves forward, so the new time is then below the old one)."""
    N, K = out_t.shape[0], out_t.shape[1]
    for n in range(N):
        i = _segment(phase[n], knot_u)
        s = (phase[n] - knot_u[i]) / (knot_u[i + 1] - knot_u[i])
        for k in range(K):
            begin, length = span_begin[k], span_end[k] - span_begin[k]
            if synced[k]:
                t = knot_t[k, i] + s * (knot_t[k, i + 1] - knot_t[k, i])
            else:
                t = out_t[n, k] + dt
            if length > 0.0:
                t -= math.floor((t - begin) / length) * length
            else:  # a one-frame clip (empty span) holds its only posture
                t = begin
            out_wrap[n, k] = t < out_t[n, k]
            out_t[n, k] = t


# ---------------------------------------------------------------- root motion
@njit(cache=True)
def root_motion_into(root_pos, root_yaw, traj, first, count, t0, frame_time, span_begin,
                     span_end, t_prev, t_new, wrap, weights):
    """Integrate each character's ground root by the weighted per-step motion of its clips.

    Each clip's step (t_prev -> t_new, through its span's end when it wrapped) is expressed in
    that clip's own facing frame at t_prev, so the blend is of *velocities*, not of absolute
    positions: weights may change every step without the root jumping. traj (P, 3) packs
    (x, z, unwrapped yaw) per frame; root_pos (N, 3) and root_yaw (N,) are updated in place."""
    N, K = root_pos.shape[0], t_prev.shape[1]
    for n in range(N):
        wsum, dx, dz, dyaw = 0.0, 0.0, 0.0, 0.0
        for k in range(K):
            w = weights[n, k]
            if w <= 0.0:
                continue
            f, c, ft, z = first[k], count[k], frame_time[k], t0[k]   # clip time t is row t - z
            if wrap[n, k]:   # the seam: the motion to the span's end, then on from its begin
                x1, z1, y1 = traj_segment(traj, f, c, ft, t_prev[n, k] - z, span_end[k] - z)
                x2, z2, y2 = traj_segment(traj, f, c, ft, span_begin[k] - z, t_new[n, k] - z)
                sx, sz, sy = h_compose(x1, z1, y1, x2, z2, y2)
            else:
                sx, sz, sy = traj_segment(traj, f, c, ft, t_prev[n, k] - z, t_new[n, k] - z)
            wsum += w
            dx, dz, dyaw = dx + w * sx, dz + w * sz, dyaw + w * sy
        if wsum <= 0.0:
            continue
        dx, dz, dyaw = dx / wsum, dz / wsum, dyaw / wsum
        c, s = math.cos(root_yaw[n]), math.sin(root_yaw[n])
        root_pos[n, 0] += dx * c + dz * s
        root_pos[n, 2] += -dx * s + dz * c
        root_yaw[n] += dyaw


@njit(cache=True)
def contacts_into(out, phase, knot_u, stance, labels, first, count, t0, frame_time, times,
                  weights):
    """Foot contacts (N, 2) of the blend.

    Synchronised clips contribute their stance intervals in phase, stance (K, 2, 2) = (start,
    length) per foot (length < 0: none known): the blend's interval is the weighted mean of
    theirs (starts unwrapped against each other when packing), so contacts follow the blended
    key times. Other clips vote with their labels (P, 2) at the nearest frame. A foot is planted
    when more than half of the weight says so."""
    N, K = out.shape[0], times.shape[1]
    M = knot_u[knot_u.shape[0] - 1]
    for n in range(N):
        for foot in range(2):
            wsum, ws, vote, start, length = 0.0, 0.0, 0.0, 0.0, 0.0
            for k in range(K):
                w = weights[n, k]
                if w <= 0.0:
                    continue
                wsum += w
                if stance[k, foot, 1] >= 0.0:
                    ws += w
                    start += w * stance[k, foot, 0]
                    length += w * stance[k, foot, 1]
                else:
                    f = int(math.floor((times[n, k] - t0[k]) / frame_time[k] + 0.5))
                    vote += w * labels[first[k] + min(max(f, 0), count[k] - 1), foot]
            if ws > 0.0:
                into = phase[n] - start / ws
                into -= math.floor(into / M) * M
                if into < length / ws:
                    vote += ws
            out[n, foot] = wsum > 0.0 and vote > 0.5 * wsum


@njit(cache=True)
def place_root_into(rot, pos, root_pos, root_yaw, body_root):
    """Put a blended posture whose body root (hips) is relative to the facing frame at the
    integrated ground root: with dummy joints above the hips, joint 0 becomes that ground
    frame (a motion root) and the joints between stay identity; otherwise the hips are moved
    into it. rot (N, J, 4), pos (N, J, 3) in place."""
    for n in range(rot.shape[0]):
        h = 0.5 * root_yaw[n]
        fw, fy = math.cos(h), math.sin(h)
        if body_root > 0:
            rot[n, 0, 0], rot[n, 0, 1], rot[n, 0, 2], rot[n, 0, 3] = fw, 0.0, fy, 0.0
            for c in range(3):
                pos[n, 0, c] = root_pos[n, c]
            continue
        px, py, pz = q_rotate(fw, 0.0, fy, 0.0, pos[n, 0, 0], pos[n, 0, 1], pos[n, 0, 2])
        pos[n, 0, 0], pos[n, 0, 1], pos[n, 0, 2] = root_pos[n, 0] + px, root_pos[n, 1] + py, root_pos[n, 2] + pz
        rot[n, 0, 0], rot[n, 0, 1], rot[n, 0, 2], rot[n, 0, 3] = q_mul(
            fw, 0.0, fy, 0.0, rot[n, 0, 0], rot[n, 0, 1], rot[n, 0, 2], rot[n, 0, 3])


# ---------------------------------------------------------------- a step and a pose in one call
@njit(cache=True)
def advance_into(phase, times, prev_times, wrap, root_pos, root_yaw, weights, knot_u, knot_t,
                 synced, span_begin, span_end, traj, first, count, t0, frame_time, dt,
                 from_zero):
    """BlendSet.advance's kernels in one call (each array unboxed once, not up to three
    times): prev_times <- times, the phase, the clip times, the root (from the origin when
    `from_zero`: the step's root step alone)."""
    if from_zero:
        root_pos[:] = 0.0
        root_yaw[:] = 0.0
    prev_times[:] = times
    advance_phase_into(phase, weights, knot_u, knot_t, synced, dt)
    clip_times_into(times, wrap, phase, knot_u, knot_t, synced, span_begin, span_end, dt)
    root_motion_into(root_pos, root_yaw, traj, first, count, t0, frame_time, span_begin,
                     span_end, prev_times, times, wrap, weights)


@njit(cache=True)
def pose_into(rot, pos, clip_rot, clip_pos, contacts, root_pos, root_yaw, phase, times, weights,
              frames_rot, frames_pos, first, count, t0, frame_time, body_root, knot_u, stance,
              labels, from_zero):
    """BlendSet.pose's kernels in one call: the clips sampled, blended, placed on the root
    (at the origin when `from_zero`: motion-root relative), the contacts."""
    if from_zero:
        root_pos[:] = 0.0
        root_yaw[:] = 0.0
    sample_packed_into(clip_rot, clip_pos, frames_rot, frames_pos, first, count, t0,
                       frame_time, times, weights)
    nway_into(rot, pos, clip_rot, clip_pos, weights)
    place_root_into(rot, pos, root_pos, root_yaw, body_root)
    contacts_into(contacts, phase, knot_u, stance, labels, first, count, t0, frame_time, times,
                  weights)


# ---------------------------------------------------------------- dynamic time warping
@njit(cache=True)
def dtw_accumulate_into(acc, step, origin, cost, open_begin):
    """Accumulated cost (A, B) of the cheapest monotone path through cost (A, B) with the
    slope-constrained symmetric steps of Sakoe & Chiba (P = 1): (1, 1) weighted 2, and (1, 2) /
    (2, 1) through their middle cell, so the warp's slope stays in [1/2, 2] and the total is
    comparable per unit of (rows + columns) walked. step[a, b] records the step taken (0 diag,
    1 = (1, 2), 2 = (2, 1), -1 start), origin[a, b] the column the path started at. With
    open_begin a path may start at any column of row 0 (subsequence alignment)."""
    A, B = cost.shape[0], cost.shape[1]
    inf = math.inf
    for a in range(A):
        for b in range(B):
            acc[a, b], step[a, b], origin[a, b] = inf, -1, b
    acc[0, 0] = cost[0, 0]
    if open_begin:
        for b in range(B):
            acc[0, b] = cost[0, b]
    for a in range(1, A):
        for b in range(1, B):
            best, k = acc[a - 1, b - 1] + 2.0 * cost[a, b], 0
            if b >= 2:
                c = acc[a - 1, b - 2] + 2.0 * cost[a, b - 1] + cost[a, b]
                if c < best:
                    best, k = c, 1
            if a >= 2:
                c = acc[a - 2, b - 1] + 2.0 * cost[a - 1, b] + cost[a, b]
                if c < best:
                    best, k = c, 2
            acc[a, b], step[a, b] = best, k
            if best < inf:
                pa, pb = (a - 1, b - 1) if k == 0 else (a - 1, b - 2) if k == 1 else (a - 2, b - 1)
                origin[a, b] = origin[pa, pb]

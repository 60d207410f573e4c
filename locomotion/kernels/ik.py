"""Inverse kinematics kernels (numba): CCD over a joint path, two-bone legs, ground helpers.

Quaternions are w x y z. Vectors inside the kernels are plain 3-tuples so LLVM keeps them in
registers. The Python side (`locomotion.ik`) validates shapes and builds the path arrays once.

CCD walks a *path* of joints from the base to the effector (built by `locomotion.ik.ccd`):
node i is either the parent of node i-1 ("up", towards the tree root) or its child ("down").
Rotating node i's local rotation pivots about node i's world position; for a down node the
far side is its subtree, for an up node it is the parent side (the rest of the body, root
included), because the base end is the one that holds still.
"""
import math

from numba import njit

from .chunks import all_rows
from .fk import fk_joint, fk_pose
from .quat import EPS, q_axis_angle, q_mul, q_normalize, q_rotate, q_slerp
from .spring import smoothstep

FREE, HINGE, CONE = 0, 1, 2  # joint limit kinds
POLE_FADE = 0.01  # two-bone: the pole twist fades in over knee/pole offsets of 0..1% thigh


# ---------------------------------------------------------------- tuple helpers (inlined)
@njit(cache=True, inline="always")
def _sub(a, b):
    return a[0] - b[0], a[1] - b[1], a[2] - b[2]


@njit(cache=True, inline="always")
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, inline="always")
def _cross(a, b):
    return a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]


@njit(cache=True, inline="always")
def _axpy(s, a, b):
    return s * a[0] + b[0], s * a[1] + b[1], s * a[2] + b[2]


@njit(cache=True, inline="always")
def _qm(a, b):
    return q_mul(a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3])


@njit(cache=True, inline="always")
def _qc(q):
    return q[0], -q[1], -q[2], -q[3]


@njit(cache=True, inline="always")
def _qr(q, v):
    return q_rotate(q[0], q[1], q[2], q[3], v[0], v[1], v[2])


@njit(cache=True, inline="always")
def _qn(q):
    return q_normalize(q[0], q[1], q[2], q[3])


@njit(cache=True, inline="always")
def _axis_angle(a, angle):
    return q_axis_angle(a[0], a[1], a[2], angle)


@njit(cache=True, inline="always")
def half_angle(c, s):
    """(cos, sin) of half the angle whose (cos, sin) are (c, s) (a unit pair), the half angle
    in (-pi/2, pi/2]: square roots on the well-conditioned side, then the double-angle rule."""
    if c >= 0.0:
        ch = math.sqrt(0.5 * (1.0 + c))
        return ch, s / (2.0 * ch)
    sh = math.copysign(math.sqrt(0.5 * (1.0 - c)), s)
    return s / (2.0 * sh), sh


@njit(cache=True, inline="always")
def _arc(u, v):
    """Shortest rotation taking direction u to direction v (identity if either is ~0)."""
    nu, nv = math.sqrt(_dot(u, u)), math.sqrt(_dot(v, v))
    if nu < EPS or nv < EPS:
        return 1.0, 0.0, 0.0, 0.0
    k = 1.0 / (nu * nv)
    d = _dot(u, v) * k
    c = _cross(u, v)
    if d < -1.0 + 1e-12:  # opposite: any axis normal to u does it
        a = _cross(u, (1.0, 0.0, 0.0)) if abs(u[0]) < 0.9 * nu else _cross(u, (0.0, 1.0, 0.0))
        return q_normalize(0.0, a[0], a[1], a[2])
    return q_normalize(1.0 + d, c[0] * k, c[1] * k, c[2] * k)


@njit(cache=True, inline="always")
def _hinge_arc(u, v, h):
    """Rotation about unit axis h that best turns u towards v (both projected normal to h)."""
    up = _axpy(-_dot(u, h), h, u)
    vp = _axpy(-_dot(v, h), h, v)
    angle = math.atan2(_dot(h, _cross(up, vp)), _dot(up, vp))
    return _axis_angle(h, angle)


@njit(cache=True, inline="always")
def _rot_dist2(q, u, v):
    r = _sub(_qr(q, u), v)
    return _dot(r, r)


@njit(cache=True, inline="always")
def _lookahead_ball(u, v, c):
    """Rotation of u (effector seen from the pivot) that puts the effector at the distance
    |v - c| from c (the next pivot in the sweep, seen from this one), on the point of that
    circle nearest to v (the target): the next pivot's aim then lands exactly."""
    r1, dc = math.sqrt(_dot(u, u)), math.sqrt(_dot(c, c))
    if r1 < EPS or dc < 1e-9:
        return _arc(u, v)
    w = _sub(v, c)
    ch = (c[0] / dc, c[1] / dc, c[2] / dc)
    cos_a = min(1.0, max(-1.0, (r1 * r1 + dc * dc - _dot(w, w)) / (2.0 * r1 * dc)))
    m = _axpy(-_dot(v, ch), ch, v)
    if _dot(m, m) < 1e-18:
        m = _axpy(-_dot(u, ch), ch, u)
    nm = math.sqrt(_dot(m, m))
    if nm < 1e-9:
        return _arc(u, v)
    s = r1 * math.sqrt(1.0 - cos_a * cos_a) / nm
    return _arc(u, _axpy(s, m, (r1 * cos_a * ch[0], r1 * cos_a * ch[1], r1 * cos_a * ch[2])))


@njit(cache=True, inline="always")
def _lookahead_hinge(u, v, c, h):
    """As `_lookahead_ball` for a rotation about unit axis h: |R(a) u - c| = |v - c| has
    the solutions a = psi +- b; keep the one nearer the target (or the closest distance)."""
    par = _dot(h, u)
    perp = _axpy(-par, h, u)
    hu = _cross(h, u)
    qa, qb, qc = -par * _dot(c, h), -_dot(c, perp), -_dot(c, hu)
    r = math.sqrt(qb * qb + qc * qc)
    if r < 1e-12:
        return _hinge_arc(u, v, h)
    w = _sub(v, c)
    cos_b = min(1.0, max(-1.0, (_dot(w, w) - _dot(u, u) - _dot(c, c) - 2.0 * qa) / (2.0 * r)))
    psi, b = math.atan2(qc, qb), math.acos(cos_b)
    q1, q2 = _axis_angle(h, psi + b), _axis_angle(h, psi - b)
    return q1 if _rot_dist2(q1, u, v) <= _rot_dist2(q2, u, v) else q2


@njit(cache=True, inline="always")
def _limit(q, kind, a, lo, hi, swing_max):
    """Clamp a local rotation: HINGE keeps only the twist about a, within [lo, hi];
    CONE bounds the swing of a to swing_max and the twist about a to [lo, hi]."""
    w, x, y, z = q
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    p = x * a[0] + y * a[1] + z * a[2]
    twist = 2.0 * math.atan2(p, w)
    tw = _axis_angle(a, min(hi, max(lo, twist)))
    if kind == HINGE:
        return tw
    if p * p + w * w < 1e-18:  # a swung by 180 degrees: twist undefined, take none
        sw = (w, x, y, z)
    else:
        sw = _qm((w, x, y, z), _qc(_qn((w, p * a[0], p * a[1], p * a[2]))))
    s = math.sqrt(sw[1] * sw[1] + sw[2] * sw[2] + sw[3] * sw[3])
    if 2.0 * math.atan2(s, abs(sw[0])) > swing_max:
        k = math.sin(0.5 * swing_max) / s * (1.0 if sw[0] >= 0.0 else -1.0)
        sw = (math.cos(0.5 * swing_max), sw[1] * k, sw[2] * k, sw[3] * k)
    return _qm(sw, tw)


# ---------------------------------------------------------------- CCD
@njit(cache=True, inline="always")
def _ccd_step(rot_ls, work_rot, work_pos, n, path, up, i, nxt, t, parent_rot,
              limit_kind, limit_axis, limit_range):
    """One CCD update at path node i, clamp, move the far side. nxt < 0: aim the effector at
    t (the course's step); else look ahead to pivot nxt, the next one the sweep visits."""
    P = path.shape[0]
    j = path[i]
    pivot = (work_pos[i, 0], work_pos[i, 1], work_pos[i, 2])
    wi = (work_rot[i, 0], work_rot[i, 1], work_rot[i, 2], work_rot[i, 3])
    # the frame the local rotation is expressed in: the parent's (next node when going up)
    if up[i]:
        ref = (work_rot[i + 1, 0], work_rot[i + 1, 1], work_rot[i + 1, 2], work_rot[i + 1, 3])
    elif i > 0:
        ref = (work_rot[i - 1, 0], work_rot[i - 1, 1], work_rot[i - 1, 2], work_rot[i - 1, 3])
    else:
        ref = parent_rot
    u = _sub((work_pos[P - 1, 0], work_pos[P - 1, 1], work_pos[P - 1, 2]), pivot)
    v = _sub(t, pivot)
    kind = limit_kind[j]
    axis = (limit_axis[j, 0], limit_axis[j, 1], limit_axis[j, 2])
    if nxt >= 0:
        c = _sub((work_pos[nxt, 0], work_pos[nxt, 1], work_pos[nxt, 2]), pivot)
        q = _lookahead_hinge(u, v, c, _qr(ref, axis)) if kind == HINGE else _lookahead_ball(u, v, c)
    else:
        q = _hinge_arc(u, v, _qr(ref, axis)) if kind == HINGE else _arc(u, v)
    if up[i]:  # the parent side turns by q: local = ref^-1 q^-1 w_i
        loc = _qm(_qc(ref), _qm(_qc(q), wi))
    else:
        loc = _qm(_qc(ref), _qm(q, wi))
    if kind != FREE:
        loc = _limit(loc, kind, axis, limit_range[j, 0], limit_range[j, 1], limit_range[j, 2])
    loc = _qn(loc)
    rot_ls[n, j, 0], rot_ls[n, j, 1], rot_ls[n, j, 2], rot_ls[n, j, 3] = loc
    # the rotation actually applied (after the limit), in world space
    if up[i]:
        q = _qm(_qm(wi, _qc(loc)), _qc(ref))
        first = i + 1
    else:
        q = _qm(_qm(ref, loc), _qc(wi))
        first = i
    for k in range(first, P):
        work_rot[k, 0], work_rot[k, 1], work_rot[k, 2], work_rot[k, 3] = _qn(
            _qm(q, (work_rot[k, 0], work_rot[k, 1], work_rot[k, 2], work_rot[k, 3])))
    for k in range(i + 1, P):
        d = _qr(q, _sub((work_pos[k, 0], work_pos[k, 1], work_pos[k, 2]), pivot))
        work_pos[k, 0], work_pos[k, 1], work_pos[k, 2] = pivot[0] + d[0], pivot[1] + d[1], pivot[2] + d[2]


@njit(cache=True, inline="always")
def _absorb(rot_ls, pos_ls, rot_ws, pos_ws, work_rot, work_pos, n, parents, absorb, lca):
    """Re-pose joint absorb[0] (an ancestor of the path's top joint, absorb[-1]) so FK puts the
    top joint where CCD moved it; joints in between keep their local transforms."""
    rw, rx, ry, rz = 1.0, 0.0, 0.0, 0.0
    t = (0.0, 0.0, 0.0)
    for k in range(1, absorb.shape[0]):  # top joint's transform relative to absorb[0]
        j = absorb[k]
        t = _axpy(1.0, _qr((rw, rx, ry, rz), (pos_ls[n, j, 0], pos_ls[n, j, 1], pos_ls[n, j, 2])), t)
        rw, rx, ry, rz = _qm((rw, rx, ry, rz), (rot_ls[n, j, 0], rot_ls[n, j, 1], rot_ls[n, j, 2], rot_ls[n, j, 3]))
    wr = _qn(_qm((work_rot[lca, 0], work_rot[lca, 1], work_rot[lca, 2], work_rot[lca, 3]), (rw, -rx, -ry, -rz)))
    xr = _axpy(-1.0, _qr(wr, t), (work_pos[lca, 0], work_pos[lca, 1], work_pos[lca, 2]))
    r = absorb[0]
    p = parents[r]
    if p >= 0:  # the parent sits above the path, so its world transform did not change
        pr = (rot_ws[n, p, 0], rot_ws[n, p, 1], rot_ws[n, p, 2], rot_ws[n, p, 3])
        wr = _qm(_qc(pr), wr)
        xr = _qr(_qc(pr), _sub(xr, (pos_ws[n, p, 0], pos_ws[n, p, 1], pos_ws[n, p, 2])))
    rot_ls[n, r, 0], rot_ls[n, r, 1], rot_ls[n, r, 2], rot_ls[n, r, 3] = wr
    pos_ls[n, r, 0], pos_ls[n, r, 1], pos_ls[n, r, 2] = xr


@njit(cache=True)
def ccd_into(rot_ls, pos_ls, out_rot_ws, out_pos_ws, out_iters, out_reached, out_error,
             work_rot, work_pos, target, parents, path, up, pivot, lookahead, absorb, lca,
             limit_kind, limit_axis, limit_range, tol, max_iter):
    """CCD per character, in place on rot_ls/pos_ls (N, J, 4/3); out_*_ws get the final FK.

    path (P,) joints base -> effector; up[i] = 1 if path[i+1] is path[i]'s parent; pivot[i] = 1
    where node i may rotate; lookahead[i] = the pivot visited after node i (see `_ccd_step`)
    or -1 for the course's plain aim; absorb (A,) joints from the re-posed ancestor down to path[lca]
    (empty when the base is an ancestor of the effector). A sweep visits the pivots from the
    effector back to the base; stops after the sweep that brings the error below tol or after
    max_iter sweeps. work_rot (P, 4), work_pos (P, 3) are scratch."""
    P = path.shape[0]
    for n in range(rot_ls.shape[0]):
        fk_pose(out_rot_ws, out_pos_ws, rot_ls, pos_ls, parents, n)
        for i in range(P):
            for c in range(4):
                work_rot[i, c] = out_rot_ws[n, path[i], c]
            for c in range(3):
                work_pos[i, c] = out_pos_ws[n, path[i], c]
        p = parents[path[0]]
        parent_rot = (1.0, 0.0, 0.0, 0.0)
        if p >= 0:
            parent_rot = (out_rot_ws[n, p, 0], out_rot_ws[n, p, 1], out_rot_ws[n, p, 2], out_rot_ws[n, p, 3])
        t = (target[n, 0], target[n, 1], target[n, 2])
        it = 0
        while it < max_iter:
            e = _sub((work_pos[P - 1, 0], work_pos[P - 1, 1], work_pos[P - 1, 2]), t)
            if _dot(e, e) < tol * tol:
                break
            for i in range(P - 2, -1, -1):
                if pivot[i]:
                    _ccd_step(rot_ls, work_rot, work_pos, n, path, up, i, lookahead[i], t, parent_rot,
                              limit_kind, limit_axis, limit_range)
            it += 1
        if absorb.shape[0] > 0:
            _absorb(rot_ls, pos_ls, out_rot_ws, out_pos_ws, work_rot, work_pos, n, parents, absorb, lca)
        fk_pose(out_rot_ws, out_pos_ws, rot_ls, pos_ls, parents, n)
        e = _sub((out_pos_ws[n, path[P - 1], 0], out_pos_ws[n, path[P - 1], 1], out_pos_ws[n, path[P - 1], 2]), t)
        out_error[n] = math.sqrt(_dot(e, e))
        out_iters[n] = it
        out_reached[n] = out_error[n] < tol


# ---------------------------------------------------------------- two-bone (hip, knee, ankle)
@njit(cache=True, inline="always")
def _soften(d, d_min, d_max, start):
    """Distance the leg is asked to span, and whether it is the target's own (to 1 nm).
    Past `start` the span approaches d_max along 1 - exp (value and slope continuous), so the
    knee straightens smoothly and never locks straight (ozz's soften)."""
    span = d
    if d > start:
        rest = d_max - start
        span = start + rest * (1.0 - math.exp((start - d) / rest)) if rest > EPS else min(d, d_max)
    elif d < d_min:
        span = d_min
    return span, abs(d - span) <= 1e-9


@njit(cache=True, inline="always")
def _two_bone(a, b, c, knee_rot, t, pole, knee_axis, soften, min_rest):
    """World-space hip rotation, world knee rotation, (cos, sin) of half the knee's flexion
    change and the reached flag for one leg.

    The knee turns only about its hinge (knee_axis in the knee's frame, positive = flexion),
    solved exactly in 3D: |thigh + R(phi) shin|^2 = base + 2 r cos(phi - psi), phi = psi + bend
    with bend >= 0, so the knee never flips or over-straightens. The hip then turns the ankle
    onto the target and twists about hip->target so the knee points towards the pole.
    In stages (`_leg_reach` ... `_leg_twist`), which two legs can run interleaved
    (`leg_pair_ik_rows`)."""
    sp = _leg_span(_leg_reach(a, b, c, knee_rot, t, knee_axis), soften, min_rest)
    kn = _leg_knee(sp)
    am = _leg_pole_weight(sp, _leg_aim(sp, kn), pole)
    return _leg_twist(am), kn[1], kn[2], kn[3], sp[9]


@njit(cache=True, inline="always")
def _leg_reach(a, b, c, knee_rot, t, knee_axis):
    """Two-bone stage 1: the knee's hinge, the leg's reach about it, the target's distance."""
    h = _qr(knee_rot, knee_axis)
    thigh, shin = _sub(b, a), _sub(c, b)
    along = _dot(h, shin)
    perp = _axpy(-along, h, shin)
    q_a = along * _dot(thigh, h)
    q_b, q_c = _dot(thigh, perp), _dot(thigh, _cross(h, shin))
    r = math.sqrt(q_b * q_b + q_c * q_c)
    base = _dot(thigh, thigh) + _dot(shin, shin) + 2.0 * q_a
    to_t = _sub(t, a)
    return h, thigh, shin, q_b, q_c, r, base, to_t, math.sqrt(_dot(to_t, to_t))


@njit(cache=True, inline="always")
def _leg_span(re, soften, min_rest):
    """Two-bone stage 2: the distance the leg is asked to span (and whether it is exact)."""
    h, thigh, shin, q_b, q_c, r, base, to_t, d = re
    d_max = math.sqrt(max(base + 2.0 * r, 0.0))
    # the soft zone starts at soften * full reach, or at the leg's current extension if that
    # is farther: a target where the (animated) ankle already is comes out exact, so turning
    # IK on over an animation cannot pop; a target past the soft start only straightens it.
    # It keeps at least min_rest x full reach, though: a zone narrower than that would turn
    # the knee ever faster for the same target motion as the leg nears straight
    ext = _axpy(1.0, thigh, shin)
    start = min((1.0 - min_rest) * d_max, max(soften * d_max, math.sqrt(_dot(ext, ext))))
    span, reached = _soften(d, math.sqrt(max(base - 2.0 * r, 0.0)), d_max, start)
    return h, thigh, shin, q_b, q_c, r, base, to_t, d, reached, span


@njit(cache=True, inline="always")
def _leg_knee(sp):
    """Two-bone stage 3: the knee's turn, (cos, sin) of its half angle."""
    h, thigh, shin, q_b, q_c, r, base, to_t, d, reached, span = sp
    # phi = psi + bend, psi = atan2(q_c, q_b), bend = acos(cos_bend) in [0, pi], taken as
    # (cos, sin) pairs by the angle-sum rule, then halved for the quaternion: no libm call
    c_half, s_half = 1.0, 0.0
    if r > EPS:
        cb = min(1.0, max(-1.0, (span * span - base) / (2.0 * r)))
        sb = math.sqrt((1.0 - cb) * (1.0 + cb))
        cpsi, spsi = q_b / r, q_c / r
        c_half, s_half = half_angle(cpsi * cb - spsi * sb, spsi * cb + cpsi * sb)
    knee_q = (c_half, h[0] * s_half, h[1] * s_half, h[2] * s_half)
    return _axpy(1.0, _qr(knee_q, shin), thigh), knee_q, c_half, s_half  # hip -> ankle now


@njit(cache=True, inline="always")
def _leg_aim(sp, kn):
    """Two-bone stage 4: the hip's turn of the ankle onto the goal (the target, or as near
    as the leg spans)."""
    to_t, d, span = sp[7], sp[8], sp[10]
    to_c = kn[0]
    if d > EPS:
        goal = (to_t[0] * span / d, to_t[1] * span / d, to_t[2] * span / d)
    else:
        goal = to_c
    return _arc(to_c, goal), goal


@njit(cache=True, inline="always")
def _leg_pole_weight(sp, am, pole):
    """Two-bone stage 5: what the twist about hip->goal that turns the knee towards the
    pole needs, and its weight."""
    thigh = sp[1]
    hip_q, goal = am
    g = math.sqrt(_dot(goal, goal))
    u, kp, pp, w = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0
    if g > EPS:  # twist about hip->goal so the knee's offset from that line faces the pole
        u = (goal[0] / g, goal[1] / g, goal[2] / g)
        k = _qr(hip_q, thigh)
        kp = _axpy(-_dot(k, u), u, k)
        pp = _axpy(-_dot(pole, u), u, pole)
        # a knee offset or pole (off the hip-ankle line) under 1% of the thigh has no
        # reliable direction (a straight leg): fade the twist out instead of switching it off
        fade = POLE_FADE * math.sqrt(_dot(thigh, thigh))
        w = smoothstep(math.sqrt(_dot(kp, kp)) / fade) * smoothstep(math.sqrt(_dot(pp, pp)) / fade)
    return hip_q, u, kp, pp, w


@njit(cache=True, inline="always")
def _leg_twist(pw):
    """Two-bone stage 6: the hip's rotation with the twist towards the pole (weight w)."""
    hip_q, u, kp, pp, w = pw
    if w > 0.0:
        sin_t, cos_t = _dot(u, _cross(kp, pp)), _dot(kp, pp)
        if w >= 1.0:  # the whole twist: (cos, sin) of it halved, as for the knee
            n = math.sqrt(sin_t * sin_t + cos_t * cos_t)
            tw = (1.0, 0.0, 0.0, 0.0)
            if n > 0.0:
                ch, sh = half_angle(cos_t / n, sin_t / n)
                tw = (ch, u[0] * sh, u[1] * sh, u[2] * sh)
        else:
            tw = _axis_angle(u, w * math.atan2(sin_t, cos_t))
        hip_q = _qn(_qm(tw, hip_q))
    return hip_q


@njit(cache=True, inline="always")
def _foot_delta(hip_q, knee_q, foot_rot, foot_goal, weight):
    """Local correction for the foot so its world rotation moves towards foot_goal by weight."""
    if weight <= 0.0:
        return 1.0, 0.0, 0.0, 0.0
    carried = _qm(hip_q, _qm(knee_q, foot_rot))
    full = _qn(_qm(_qc(carried), foot_goal))
    if weight >= 1.0:
        return full
    return q_slerp(1.0, 0.0, 0.0, 0.0, full[0], full[1], full[2], full[3], weight)


@njit(cache=True)
def two_bone_into(out_hip_delta, out_knee_delta, out_foot_delta, out_reached,
                  hip_pos, knee_pos, ankle_pos, hip_rot, knee_rot, ankle_rot,
                  target, pole, foot_goal, foot_weight, knee_axis, soften):
    """Rows of legs (N, ...), world-space inputs -> local corrections (ozz's two-bone job).

    The caller applies them as local_new = local_old * delta for the hip, knee and ankle
    joints. knee_axis (N, 3) unit, in the knee's frame; pole (N, 3) world direction the knee
    should point to (zero: keep the current leg plane); foot_goal (N, 4) world rotation the
    ankle joint should end with, blended in by foot_weight (N,) (0 = keep its local rotation).
    out_reached[i] is True when the ankle lands exactly on the target."""
    for i in range(out_reached.shape[0]):
        kr = (knee_rot[i, 0], knee_rot[i, 1], knee_rot[i, 2], knee_rot[i, 3])
        hr = (hip_rot[i, 0], hip_rot[i, 1], hip_rot[i, 2], hip_rot[i, 3])
        axis = (knee_axis[i, 0], knee_axis[i, 1], knee_axis[i, 2])
        hip_q, knee_q, c_half, s_half, reached = _two_bone(
            (hip_pos[i, 0], hip_pos[i, 1], hip_pos[i, 2]),
            (knee_pos[i, 0], knee_pos[i, 1], knee_pos[i, 2]),
            (ankle_pos[i, 0], ankle_pos[i, 1], ankle_pos[i, 2]), kr,
            (target[i, 0], target[i, 1], target[i, 2]), (pole[i, 0], pole[i, 1], pole[i, 2]),
            axis, soften, 0.0)
        out_hip_delta[i, 0], out_hip_delta[i, 1], out_hip_delta[i, 2], out_hip_delta[i, 3] = \
            _qn(_qm(_qc(hr), _qm(hip_q, hr)))
        out_knee_delta[i, 0], out_knee_delta[i, 1], out_knee_delta[i, 2], out_knee_delta[i, 3] = \
            c_half, axis[0] * s_half, axis[1] * s_half, axis[2] * s_half
        out_foot_delta[i, 0], out_foot_delta[i, 1], out_foot_delta[i, 2], out_foot_delta[i, 3] = _foot_delta(
            hip_q, knee_q, (ankle_rot[i, 0], ankle_rot[i, 1], ankle_rot[i, 2], ankle_rot[i, 3]),
            (foot_goal[i, 0], foot_goal[i, 1], foot_goal[i, 2], foot_goal[i, 3]), foot_weight[i])
        out_reached[i] = reached


@njit(cache=True, inline="always")
def _post_mul(rot_ls, n, j, d):
    q = _qn(_qm((rot_ls[n, j, 0], rot_ls[n, j, 1], rot_ls[n, j, 2], rot_ls[n, j, 3]), d))
    rot_ls[n, j, 0], rot_ls[n, j, 1], rot_ls[n, j, 2], rot_ls[n, j, 3] = q


@njit(cache=True)
def legs_ik_rows(rot_ls, rot_ws, pos_ws, out_reached, pos_ls, parents, target, pole, foot_goal,
                 foot_weight, legs, knee_axis, soften, min_rest, start, stop):
    """`legs_ik_into` for characters [start, stop) (also the foot lock's last stage)."""
    for n in range(start, stop):
        for leg in range(legs.shape[0]):
            hip, knee, ankle = legs[leg, 0], legs[leg, 1], legs[leg, 2]
            hr = (rot_ws[n, hip, 0], rot_ws[n, hip, 1], rot_ws[n, hip, 2], rot_ws[n, hip, 3])
            axis = (knee_axis[leg, 0], knee_axis[leg, 1], knee_axis[leg, 2])
            hip_q, knee_q, c_half, s_half, reached = _two_bone(
                (pos_ws[n, hip, 0], pos_ws[n, hip, 1], pos_ws[n, hip, 2]),
                (pos_ws[n, knee, 0], pos_ws[n, knee, 1], pos_ws[n, knee, 2]),
                (pos_ws[n, ankle, 0], pos_ws[n, ankle, 1], pos_ws[n, ankle, 2]),
                (rot_ws[n, knee, 0], rot_ws[n, knee, 1], rot_ws[n, knee, 2], rot_ws[n, knee, 3]),
                (target[n, leg, 0], target[n, leg, 1], target[n, leg, 2]),
                (pole[n, leg, 0], pole[n, leg, 1], pole[n, leg, 2]), axis, soften, min_rest)
            fd = _foot_delta(
                hip_q, knee_q,
                (rot_ws[n, ankle, 0], rot_ws[n, ankle, 1], rot_ws[n, ankle, 2], rot_ws[n, ankle, 3]),
                (foot_goal[n, leg, 0], foot_goal[n, leg, 1], foot_goal[n, leg, 2], foot_goal[n, leg, 3]),
                foot_weight[n, leg])
            _post_mul(rot_ls, n, hip, _qm(_qc(hr), _qm(hip_q, hr)))
            _post_mul(rot_ls, n, knee, (c_half, axis[0] * s_half, axis[1] * s_half, axis[2] * s_half))
            _post_mul(rot_ls, n, ankle, fd)
            for j in range(hip, legs[leg, 3]):
                fk_joint(rot_ws, pos_ws, rot_ls, pos_ls, parents, n, j)
            out_reached[n, leg] = reached


@njit(cache=True, inline="always")
def _leg_reach_at(rot_ws, pos_ws, target, knee_axis, n, leg, hip, knee, ankle):
    """`_leg_reach` of leg `leg` of character n, read from the posed buffers."""
    return _leg_reach(
        (pos_ws[n, hip, 0], pos_ws[n, hip, 1], pos_ws[n, hip, 2]),
        (pos_ws[n, knee, 0], pos_ws[n, knee, 1], pos_ws[n, knee, 2]),
        (pos_ws[n, ankle, 0], pos_ws[n, ankle, 1], pos_ws[n, ankle, 2]),
        (rot_ws[n, knee, 0], rot_ws[n, knee, 1], rot_ws[n, knee, 2], rot_ws[n, knee, 3]),
        (target[n, leg, 0], target[n, leg, 1], target[n, leg, 2]),
        (knee_axis[leg, 0], knee_axis[leg, 1], knee_axis[leg, 2]))


@njit(cache=True, inline="always")
def _leg_pole(pole, n, leg):
    return pole[n, leg, 0], pole[n, leg, 1], pole[n, leg, 2]


@njit(cache=True, inline="always")
def _leg_foot(rot_ws, foot_goal, foot_weight, n, leg, ankle, hip_q, knee_q):
    """`_foot_delta` of leg `leg` of character n."""
    return _foot_delta(
        hip_q, knee_q,
        (rot_ws[n, ankle, 0], rot_ws[n, ankle, 1], rot_ws[n, ankle, 2], rot_ws[n, ankle, 3]),
        (foot_goal[n, leg, 0], foot_goal[n, leg, 1], foot_goal[n, leg, 2], foot_goal[n, leg, 3]),
        foot_weight[n, leg])


@njit(cache=True, inline="always")
def _leg_apply(rot_ls, rot_ws, n, hip, knee, ankle, axis, hip_q, kn, fd):
    """The solve's local corrections, post-multiplied onto the leg's local rotations."""
    hr = (rot_ws[n, hip, 0], rot_ws[n, hip, 1], rot_ws[n, hip, 2], rot_ws[n, hip, 3])
    s_half = kn[3]
    _post_mul(rot_ls, n, hip, _qm(_qc(hr), _qm(hip_q, hr)))
    _post_mul(rot_ls, n, knee, (kn[2], axis[0] * s_half, axis[1] * s_half, axis[2] * s_half))
    _post_mul(rot_ls, n, ankle, fd)


@njit(cache=True, error_model="numpy")
def leg_pair_ik_rows(rot_ls, rot_ws, pos_ws, out_reached, pos_ls, parents, target, pole,
                     foot_goal, foot_weight, legs, knee_axis, soften, min_rest, start, stop):
    """`legs_ik_rows` for two legs whose subtrees [hip, stop) are disjoint (the foot lock's):
    the same results, the two solves run interleaved stage by stage. Each is a long chain of
    square roots and divisions; interleaved, the CPU works on one leg while the other
    waits (~1.3x the speed of one after the other, 10k characters, this 2-core machine;
    two characters at a time, four chains, spilled registers and was slower)."""
    h0, k0, a0, e0 = legs[0, 0], legs[0, 1], legs[0, 2], legs[0, 3]
    h1, k1, a1, e1 = legs[1, 0], legs[1, 1], legs[1, 2], legs[1, 3]
    x0 = (knee_axis[0, 0], knee_axis[0, 1], knee_axis[0, 2])
    x1 = (knee_axis[1, 0], knee_axis[1, 1], knee_axis[1, 2])
    for n in range(start, stop):
        re0 = _leg_reach_at(rot_ws, pos_ws, target, knee_axis, n, 0, h0, k0, a0)
        re1 = _leg_reach_at(rot_ws, pos_ws, target, knee_axis, n, 1, h1, k1, a1)
        sp0 = _leg_span(re0, soften, min_rest)
        sp1 = _leg_span(re1, soften, min_rest)
        kn0 = _leg_knee(sp0)
        kn1 = _leg_knee(sp1)
        am0 = _leg_aim(sp0, kn0)
        am1 = _leg_aim(sp1, kn1)
        pw0 = _leg_pole_weight(sp0, am0, _leg_pole(pole, n, 0))
        pw1 = _leg_pole_weight(sp1, am1, _leg_pole(pole, n, 1))
        hq0 = _leg_twist(pw0)
        hq1 = _leg_twist(pw1)
        fd0 = _leg_foot(rot_ws, foot_goal, foot_weight, n, 0, a0, hq0, kn0[1])
        fd1 = _leg_foot(rot_ws, foot_goal, foot_weight, n, 1, a1, hq1, kn1[1])
        _leg_apply(rot_ls, rot_ws, n, h0, k0, a0, x0, hq0, kn0, fd0)
        _leg_apply(rot_ls, rot_ws, n, h1, k1, a1, x1, hq1, kn1, fd1)
        for k in range(max(e0 - h0, e1 - h1)):    # the legs' subtrees, joint by joint
            if h0 + k < e0:
                fk_joint(rot_ws, pos_ws, rot_ls, pos_ls, parents, n, h0 + k)
            if h1 + k < e1:
                fk_joint(rot_ws, pos_ws, rot_ls, pos_ls, parents, n, h1 + k)
        out_reached[n, 0], out_reached[n, 1] = sp0[9], sp1[9]


@njit(cache=True)
def legs_ik_into(rot_ls, rot_ws, pos_ws, out_reached, pos_ls, parents,
                 target, pole, foot_goal, foot_weight, legs, knee_axis, soften, min_rest):
    """Two-bone IK on L legs of N posed characters, applied in place (the foot-lock path).

    rot_ws/pos_ws (N, J, 4/3) must be the FK of rot_ls/pos_ls on entry and are again on exit
    (each leg's joint range [hip, stop) is recomputed). legs (L, 4) int32 rows
    (hip, knee, ankle, stop), the range covering the leg's subtree; knee_axis (L, 3).
    target/pole (N, L, 3), foot_goal (N, L, 4), foot_weight (N, L); out_reached (N, L).
    The soft zone starts at soften x full reach or the leg's extension, but no farther than
    (1 - min_rest) x full reach (0: a target at the ankle is always exact)."""
    legs_ik_rows(rot_ls, rot_ws, pos_ws, out_reached, pos_ls, parents, target, pole, foot_goal,
                 foot_weight, legs, knee_axis, soften, min_rest, *all_rows(rot_ls.shape[0]))


@njit(cache=True)
def knee_pole_into(out_pole, pos_ws, legs):
    """Each leg's knee direction in the current pose, (N, L, 3): 2 knee - hip - ankle, the
    knee's offset from the midpoint of hip and ankle (zero for a straight leg, which the
    solver reads as "keep the plane"). Used as the pole, IK keeps the animated knee plane."""
    for n in range(out_pole.shape[0]):
        for leg in range(legs.shape[0]):
            hip, knee, ankle = legs[leg, 0], legs[leg, 1], legs[leg, 2]
            for c in range(3):
                out_pole[n, leg, c] = 2.0 * pos_ws[n, knee, c] - pos_ws[n, hip, c] - pos_ws[n, ankle, c]


# ---------------------------------------------------------------- ground
@njit(cache=True)
def ground_lift_into(out_lift, ankle_pos, toe_pos, ankle_height, toe_height, ground):
    """Upward lift (N, L) >= 0 that keeps each foot's ankle and toe at least their resting
    heights (L,) above the ground plane y = ground; ankle_pos/toe_pos (N, L, 3)."""
    for n in range(out_lift.shape[0]):
        for leg in range(out_lift.shape[1]):
            out_lift[n, leg] = max(0.0, ground + ankle_height[leg] - ankle_pos[n, leg, 1],
                                   ground + toe_height[leg] - toe_pos[n, leg, 1])


@njit(cache=True)
def pelvis_drop_into(out_drop, out_need, hip_pos, target, reach, active, max_drop):
    """Smallest downward pelvis move (N,) that brings every active leg's target within reach.

    out_need (N, L): the drop each leg alone would need (0 if already within reach; with the
    target too far sideways to reach at any height, the drop that puts the hip level with it).
    hip_pos/target (N, L, 3) world, reach (N, L), active (N, L) bool; out_drop is capped."""
    for n in range(out_drop.shape[0]):
        drop = 0.0
        for leg in range(out_need.shape[1]):
            dx = hip_pos[n, leg, 0] - target[n, leg, 0]
            dz = hip_pos[n, leg, 2] - target[n, leg, 2]
            dy = hip_pos[n, leg, 1] - target[n, leg, 1]
            room = reach[n, leg] * reach[n, leg] - dx * dx - dz * dz
            need = max(0.0, dy - math.sqrt(max(room, 0.0)))
            out_need[n, leg] = need
            if active[n, leg]:
                drop = max(drop, need)
        out_drop[n] = min(drop, max_drop)

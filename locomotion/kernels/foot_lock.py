"""Foot-lock kernels (numba): per-foot lock/unlock state machine, pelvis drop, ground, leg IK.

`foot_lock_into` corrects N posed characters in place, after FK, in one call per step. Per
foot it keeps a correction `corr`, a world offset added to the whole animated foot (which
keeps its animated rotation, so only the hip and knee bend to carry it). Phases:
- LOCKED (a contact is on): the foot's *pin point* holds still. The pin point is whichever of
  ankle and toe is nearer the floor (the heel after a strike, the ball through the roll, and
  under a body turning on the spot the foot turns about it, pivoting instead of sliding);
  it passes from one to the other without a jump, since the held point is where it was;
- LIFTING (the contact ended, for LIFT_S): the foot rises as animated, but its horizontal
  motion fades in from rest (a smoothstep of the time since lift-off), so a lifting foot
  does not scrape along the floor;
- SWING: the correction decays to zero on a critically damped spring that starts with the
  correction's own velocity (inertialization: no jump in position or velocity);
- landing (SWING within LEAD_S of a contact start, which the contact labels of the clips
  playing tell in advance): the horizontal motion fades out, so the foot arrives at rest and
  is pinned where it stops; it comes down as animated.
A lock starts at a contact start (or later in the same contact, once an earlier release has
decayed); it breaks when the contact ends, when the correction passes `radius`, or when the
leg, with the pelvis dropped as far as it may, cannot reach the pinned foot. The pelvis (the
body root) moves down, on a spring, as far as the planted legs need to stay within their
animated extension (or the IK's exact zone); feet never go below their resting heights.
"""
import math

from numba import njit

from .ik import legs_ik_into
from .pipeline import spring_decay
from .quat import q_rotate

SWING, LOCKED, LIFTING = 0, 1, 2
ANKLE, TOE = 0, 1
LIFT_S = 0.08         # after lift-off the horizontal motion fades in over this time
LEAD_S = 0.05         # before touch-down the horizontal motion fades out over this time
RELOCK_M = 0.005      # a released correction this small is back on the animation: may re-lock
PIN_SWITCH_M = 0.005  # the pin passes to the other point once that one is this much lower
REACH_SLACK = 0.02    # unlock a leg whose target lies this x its length beyond full reach


@njit(cache=True, inline="always")
def _smooth(x):
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * (3.0 - 2.0 * x)


# ---------------------------------------------------------------- the labels' known future
@njit(cache=True, inline="always")
def _label(contacts, clip_start, clip_frames, clip_dt, clip_wrap, clip, t, leg):
    """The clip's contact label for `leg` at clip time t (seamless cycles wrap, else clamp)."""
    b, e = clip_wrap[clip, 0], clip_wrap[clip, 1]
    if e > b and t >= e:
        t = b + (t - e) % (e - b)
    duration = (clip_frames[clip] - 1) * clip_dt[clip]
    f = int(round(min(max(t, 0.0), duration) / clip_dt[clip]))
    return contacts[clip_start[clip] + f, leg]


@njit(cache=True)
def time_to_contact_into(out, slot_clip, slot_time, slot_rate, weight, prev_weight, contacts,
                         clip_start, clip_frames, clip_dt, clip_wrap, lead, dt):
    """Seconds (N, L) until each foot's label (of the clip shown most, its weight extrapolated
    from the last step) turns on, probed every dt up to `lead`; inf if not within it."""
    for n in range(out.shape[0]):
        rate_w = (weight[n] - prev_weight[n]) / dt
        for leg in range(out.shape[1]):
            out[n, leg] = math.inf
        k = 1
        while k * dt <= lead + 1e-9:
            tau = k * dt
            s = 0
            if slot_clip[n, 1] != -1 and min(1.0, max(0.0, weight[n] + rate_w * tau)) >= 0.5:
                s = 1
            c = slot_clip[n, s]
            if c >= 0:
                t = slot_time[n, s] + slot_rate[n, s] * tau
                for leg in range(out.shape[1]):
                    if out[n, leg] == math.inf and _label(contacts, clip_start, clip_frames,
                                                          clip_dt, clip_wrap, c, t, leg):
                        out[n, leg] = tau
            k += 1


# ---------------------------------------------------------------- one foot
@njit(cache=True, inline="always")
def _pin_choice(pin_point, pos_ws, rest, n, leg, ankle, toe):
    """ANKLE or TOE: the point nearer the floor (over its resting height); the current one
    is kept unless the other is lower by PIN_SWITCH_M, so a flat foot does not flicker."""
    ha = pos_ws[n, ankle, 1] - rest[leg, 0]
    ht = pos_ws[n, toe, 1] - rest[leg, 1]
    if pin_point[n, leg] == ANKLE:
        return TOE if ht < ha - PIN_SWITCH_M else ANKLE
    return ANKLE if ha < ht - PIN_SWITCH_M else TOE


@njit(cache=True, inline="always")
def _hold(corr, corr_vel, lag, prev_anim, pos_ws, n, leg, k, j, keep, count, budget, dt):
    """Take the share `keep` of the pin point's animated motion this step away, in the first
    `count` of the components x, z, y (3: all, 2: horizontal only). The length taken is added
    to lag[n, leg] and capped so the sum stays within `budget` (metres)."""
    size = 0.0
    for c in range(count):
        comp = (0, 2, 1)[c]
        d = keep * (pos_ws[n, j, comp] - prev_anim[n, leg, k, comp])
        size += d * d
    size = math.sqrt(size)
    scale = 1.0
    if lag[n, leg] + size > budget and size > 0.0:
        scale = max(0.0, budget - lag[n, leg]) / size
    lag[n, leg] += scale * size
    for c in range(count):
        comp = (0, 2, 1)[c]
        d = scale * keep * (pos_ws[n, j, comp] - prev_anim[n, leg, k, comp])
        corr_vel[n, leg, comp] = -d / dt
        corr[n, leg, comp] -= d


@njit(cache=True, inline="always")
def _settle(corr, corr_vel, prev_anim, pos_ws, n, leg, k, j, cap, dt):
    """Vertically, a pinned foot does not sink on with the animation (a heel labelled down
    while it still lands), up to `cap` metres over the animated height, but rises with it
    (a toe pushing off stays where the straight leg can reach)."""
    d = pos_ws[n, j, 1] - prev_anim[n, leg, k, 1]
    held = 0.0
    if d < 0.0 and corr[n, leg, 1] < cap:
        held = max(d, corr[n, leg, 1] - cap)
    corr[n, leg, 1] -= held
    corr_vel[n, leg, 1] = -held / dt


@njit(cache=True, inline="always")
def _spring(corr, corr_vel, n, leg, first, last, halflife, dt):
    """Decay components [first, last) of (x, z, y) of the correction on the spring."""
    for c in range(first, last):
        comp = (0, 2, 1)[c]
        corr[n, leg, comp], corr_vel[n, leg, comp] = spring_decay(
            corr[n, leg, comp], corr_vel[n, leg, comp], halflife, dt)


@njit(cache=True, inline="always")
def _lock_foot(phase, phase_time, lag, pin_point, corr, corr_vel, prev_anim, was_contact,
               pos_ws, rest, n, leg, ankle, toe, contact, to_contact, radius, max_lag,
               halflife, dt):
    """Advance one foot's phase and correction by one step (before any IK)."""
    if phase[n, leg] == LOCKED and not contact:
        phase[n, leg], phase_time[n, leg], lag[n, leg] = LIFTING, 0.0, 0.0
    k = _pin_choice(pin_point, pos_ws, rest, n, leg, ankle, toe)
    j = ankle if k == ANKLE else toe
    pin_point[n, leg] = k
    if phase[n, leg] == LOCKED:
        cx, cz = corr[n, leg, 0], corr[n, leg, 2]
        _hold(corr, corr_vel, lag, prev_anim, pos_ws, n, leg, k, j, 1.0, 2, math.inf, dt)
        _settle(corr, corr_vel, prev_anim, pos_ws, n, leg, k, j, max_lag, dt)
        if corr[n, leg, 0] ** 2 + corr[n, leg, 2] ** 2 > radius * radius:
            phase[n, leg] = SWING   # drifted too far: released from the radius, moving on
            corr[n, leg, 0], corr[n, leg, 2] = cx, cz
    elif phase[n, leg] == LIFTING:
        phase_time[n, leg] += dt
        _hold(corr, corr_vel, lag, prev_anim, pos_ws, n, leg, k, j,
              1.0 - _smooth(phase_time[n, leg] / LIFT_S), 2, max_lag, dt)
        _spring(corr, corr_vel, n, leg, 2, 3, halflife, dt)
        if phase_time[n, leg] >= LIFT_S:
            phase[n, leg] = SWING
    elif to_contact < math.inf and not contact:   # landing: come to rest horizontally
        _hold(corr, corr_vel, lag, prev_anim, pos_ws, n, leg, k, j,
              1.0 - _smooth(to_contact / LEAD_S), 2, max_lag, dt)
        _spring(corr, corr_vel, n, leg, 2, 3, halflife, dt)
    else:
        _spring(corr, corr_vel, n, leg, 0, 3, halflife, dt)
        lag[n, leg] = 0.0
    if phase[n, leg] != LOCKED and contact:
        size2 = corr[n, leg, 0] ** 2 + corr[n, leg, 1] ** 2 + corr[n, leg, 2] ** 2
        if not was_contact[n, leg] or size2 < RELOCK_M * RELOCK_M:
            phase[n, leg] = LOCKED
    was_contact[n, leg] = contact
    for c in range(3):
        prev_anim[n, leg, 0, c] = pos_ws[n, ankle, c]
        prev_anim[n, leg, 1, c] = pos_ws[n, toe, c]


# ---------------------------------------------------------------- legs and pelvis
@njit(cache=True, inline="always")
def _dist(pos_ws, n, a, b):
    return math.sqrt((pos_ws[n, a, 0] - pos_ws[n, b, 0]) ** 2 + (pos_ws[n, a, 1] - pos_ws[n, b, 1]) ** 2
                     + (pos_ws[n, a, 2] - pos_ws[n, b, 2]) ** 2)


@njit(cache=True, inline="always")
def _length(pos_ls, n, knee, ankle):
    """Full reach of a leg, thigh + shin, from its joints' local translations."""
    a = pos_ls[n, knee, 0] ** 2 + pos_ls[n, knee, 1] ** 2 + pos_ls[n, knee, 2] ** 2
    b = pos_ls[n, ankle, 0] ** 2 + pos_ls[n, ankle, 1] ** 2 + pos_ls[n, ankle, 2] ** 2
    return math.sqrt(a) + math.sqrt(b)


@njit(cache=True, inline="always")
def _leg_need(pos_ws, target, n, leg, hip, reach):
    """How far the hip must come down for the target to lie within `reach` of it."""
    dx = pos_ws[n, hip, 0] - target[n, leg, 0]
    dz = pos_ws[n, hip, 2] - target[n, leg, 2]
    dy = pos_ws[n, hip, 1] - target[n, leg, 1]
    return max(0.0, dy - math.sqrt(max(reach * reach - dx * dx - dz * dz, 0.0)))


@njit(cache=True, inline="always")
def _drop_pelvis(rot_ws, pos_ls, pos_ws, n, body, stop, parents, drop):
    """Move the body root (and with it joints [body, stop)) down by `drop` metres."""
    for j in range(body, stop):
        pos_ws[n, j, 1] -= drop
    p = parents[body]
    if p < 0:
        pos_ls[n, body, 1] -= drop
        return
    d = q_rotate(rot_ws[n, p, 0], -rot_ws[n, p, 1], -rot_ws[n, p, 2], -rot_ws[n, p, 3],
                 0.0, -drop, 0.0)
    for c in range(3):
        pos_ls[n, body, c] += d[c]


@njit(cache=True, inline="always")
def _targets(phase, corr, target, foot_goal, foot_weight, rot_ws, pos_ws, pos_ls, n, legs,
             rest, soften):
    """Ankle targets and foot rotation goals of one character; the pelvis drop its locked
    legs ask for (each may reach as far as its animated extension or the exact zone)."""
    goal = 0.0
    for leg in range(legs.shape[0]):
        hip, knee, ankle = legs[leg, 0], legs[leg, 1], legs[leg, 2]
        for c in range(3):
            target[n, leg, c] = pos_ws[n, ankle, c] + corr[n, leg, c]
        for c in range(4):
            foot_goal[n, leg, c] = rot_ws[n, ankle, c]
        foot_weight[n, leg] = 1.0
        if phase[n, leg] == LOCKED:
            reach = max(soften * _length(pos_ls, n, knee, ankle), _dist(pos_ws, n, hip, ankle))
            goal = max(goal, _leg_need(pos_ws, target, n, leg, hip, reach))
    return goal


@njit(cache=True, inline="always")
def _ground(phase, corr, target, pos_ws, n, legs, toes, rest, drop):
    """Feet that are not pinned go down with the pelvis (as animated relative to it); then
    every foot, moved as a whole, keeps its ankle and toe above their resting heights. Runs
    after the drop, so pos_ws holds the dropped pose."""
    for leg in range(legs.shape[0]):
        if phase[n, leg] != LOCKED:
            target[n, leg, 1] -= drop
        toe_y = target[n, leg, 1] + pos_ws[n, toes[leg], 1] - pos_ws[n, legs[leg, 2], 1]
        target[n, leg, 1] += max(0.0, rest[leg, 0] - target[n, leg, 1], rest[leg, 1] - toe_y)


@njit(cache=True)
def foot_lock_into(rot_ls, pos_ls, rot_ws, pos_ws, phase, phase_time, lag, pin_point, corr,
                   corr_vel, prev_anim, was_contact, drop, drop_vel, primed, out_reached,
                   target, pole, foot_goal, foot_weight, contact, to_contact, parents, legs,
                   toes, knee_axis, rest, body, body_stop, radius, max_lag, max_drop, soften,
                   halflife, drop_halflife, dt):
    """Foot locking for N characters, in place on the posed buffers (N, J, 4/3).

    State (N, L, ...): phase (SWING/LOCKED/LIFTING), phase_time, lag (metres held back while
    lifting / landing, at most max_lag), pin_point (ANKLE/TOE),
    corr/corr_vel (3), prev_anim (2, 3) last animated ankle/toe, was_contact; per character
    drop/drop_vel (N,), primed (N,) (0: first step, no motion yet). Scratch (the IK job's
    inputs): out_reached, target, pole, foot_goal, foot_weight. Inputs: contact (N, L) bool
    this step, to_contact (N, L) s until a contact starts (inf: not soon); legs (L, 4) int32
    (hip, knee, ankle, stop), toes (L,), knee_axis (L, 3), rest (L, 2) lowest ankle / toe
    heights; body the body root joint, [body, body_stop) its subtree. radius, max_lag, max_drop in
    metres; halflife (released correction) and drop_halflife in seconds."""
    for n in range(rot_ls.shape[0]):
        for leg in range(legs.shape[0]):
            if not primed[n]:
                for c in range(3):
                    prev_anim[n, leg, 0, c] = pos_ws[n, legs[leg, 2], c]
                    prev_anim[n, leg, 1, c] = pos_ws[n, toes[leg], c]
            _lock_foot(phase, phase_time, lag, pin_point, corr, corr_vel, prev_anim, was_contact,
                       pos_ws, rest, n, leg, legs[leg, 2], toes[leg], contact[n, leg],
                       to_contact[n, leg], radius, max_lag, halflife, dt)
        primed[n] = 1
        goal = min(_targets(phase, corr, target, foot_goal, foot_weight, rot_ws, pos_ws, pos_ls,
                            n, legs, rest, soften), max_drop)
        x, drop_vel[n] = spring_decay(drop[n] - goal, drop_vel[n], drop_halflife, dt)
        drop[n] = max(0.0, goal + x)
        if drop[n] > 0.0:
            _drop_pelvis(rot_ws, pos_ls, pos_ws, n, body, body_stop, parents, drop[n])
        _ground(phase, corr, target, pos_ws, n, legs, toes, rest, drop[n])
        for leg in range(legs.shape[0]):
            hip, knee, ankle = legs[leg, 0], legs[leg, 1], legs[leg, 2]
            if phase[n, leg] == LOCKED and _leg_need(pos_ws, target, n, leg, hip, (
                    1.0 + REACH_SLACK) * _length(pos_ls, n, knee, ankle)) > 0.0:
                phase[n, leg] = SWING   # beyond reach even with the pelvis down: let it go
            for c in range(3):
                pole[n, leg, c] = 2.0 * pos_ws[n, knee, c] - pos_ws[n, hip, c] - pos_ws[n, ankle, c]
    legs_ik_into(rot_ls, rot_ws, pos_ws, out_reached, pos_ls, parents, target, pole,
                 foot_goal, foot_weight, legs, knee_axis, soften)

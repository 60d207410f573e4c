"""Foot-lock kernels (numba): per-foot lock/unlock state machine, pelvis drop, ground, leg IK,
and the body's pivot about its planted feet.

`foot_lock_into` corrects N posed characters in place, after FK, in one call per step. Per
foot it keeps a correction `corr`, a world offset added to the whole animated foot (which
keeps its animated rotation, so only the hip and knee bend to carry it), and a *hold share*
`keep` in [0, 1]: each step the share `keep` of the pin point's animated horizontal motion is
taken away (held), and the correction itself decays on a critically damped spring for the
rest of the step (inertialization: no jump in position or velocity). Vertically a foot is
held only while locked; otherwise it lands and lifts as animated (its vertical correction
decays) and the floor keeps it up. The *pin point* is the ankle or the toe: the toe once it
is down with the heel (flat or rolling onto the ball), the ankle while the heel alone is
down (a heel strike); the held point passes from one to the other without a jump, since
the point taken over is held where it is. Phases and their `keep`:
- SWING (0): the correction decays to zero;
- LANDING (3): a contact label is on while the foot is near the floor: `keep` rises to 1
  along a smoothstep over LAND_S, so the foot comes to rest, then LOCKED;
- LOCKED (1): the pin point holds still (all three axes): the controller's contact;
- LIFTING (2): the contact ended or the lock broke: `keep` falls to 0 as the foot rises off
  the floor, within LIFT_S at the latest, so it leaves from rest and catches up in the air;
  then SWING. A foot with far to catch up is lifted on the way (`_step_rise`): it steps.
A lock breaks when its contact ends, when the animated foot is off the floor (its lower
point more than `near_m` over its rest: the label lags a lift-off), when the held pin
point is more than that above its floor (nor does a landing lock then), when the correction passes `radius`, when a
landing held back more than `max_lag`, or when the leg cannot reach the pinned foot within
the IK's exact zone with the pelvis dropped as far as it may. After
a break a lock restarts only at a new contact, or once the released correction has decayed.
The pelvis (the body root) moves down, on a rate-capped spring, as far as the holding legs
need to stay within their exact zone; feet never go below their resting heights and settle
onto the floor smoothly.

On uneven ground (`foot_lock_ground_into`; kernels/ground.py follows the levels) the floor
under each foot's ankle and toe is the ground there: before the lock reads them, the
animated feet go up by their ground level over the root's and their soles turn to the
normal (at most max_tilt), so the lock holds the foot as placed; the pelvis may go down
further by the lowest foot's level under the root's; a foot lands only close to the ground;
an ankle target far beyond the leg's reach is lifted until the IK, falling short toward the
hip, would not take the ankle back over ground it was not kept above (into a stair it left).
`foot_lock_into` runs the flat code as it did, bit for bit (at pace 1: full-rate clips).

A slowed stride (kernels/stride.py `stride_feet_into`) arrives as animated feet moved by
their shifts (stride_off): the lock reads the moved feet as the animation, and the legs
solve from the ankles where FK put them, so one IK solve per leg carries both.

`pivot_body_into` runs first in the controller: the steering's root-yaw correction turns the
body about the held feet, as a decaying ground offset of the pose.
"""
import math

import numpy as np
from numba import njit, prange

from .chunks import all_rows, chunk_rows, num_chunks
from .ik import leg_pair_ik_rows
from .spring import damping, h_rotate, smoothstep, snap, snap_h, spring_decay_by
from .quat import q_mul, q_rotate
from .refs import last_use

SWING, LOCKED, LIFTING, LANDING = 0, 1, 2, 3
ANKLE, TOE = 0, 1
LAND_S = 0.1          # a landing foot's horizontal motion fades out over this time
LIFT_S = 0.15         # a lifting foot's horizontal motion fades in within this time
NEAR = 0.04           # a foot lands only with a point within this x the height of its rest
RELOCK_M = 0.005      # a released correction this small is back on the animation: may re-lock
TOE_DOWN_M = 0.005    # the toe takes the pin once it is at most this much higher than the heel
HEEL_DOWN_M = 0.015   # the heel takes it back once it is this much lower than the toe
GROUND_EPS_M = 0.002  # the lower of ankle and toe is a smooth minimum over this width
POLE_HINGE = 0.05     # the hinge's bending direction adds this x the thigh to the pole
STEP_RISE = 0.25      # a foot catching up rises this x the distance left (a step) ...
STEP_FREE_M = 0.02    # ... beyond about this much (a smooth dead zone)
DROP_SPEED = 0.3      # m/s: the pelvis drop changes at most this fast
MIN_REST = 0.015      # the legs' IK keeps a soft zone this x their length wide, at least
REACH_SLACK = 0.01    # unlock a leg whose target lies this x its length beyond the soft start
GROUND_NEAR_M = 0.01  # on uneven ground a foot lands only with a point this close to it
HEEL_BACK_M = 0.01    # ... and its ankle's ground is also looked at this far back along it


# ---------------------------------------------------------------- one foot
@njit(cache=True, inline="always")
def _pin_choice(pin_point, pos_ws, rest, n, leg, ankle, toe):
    """ANKLE or TOE by the heights over their rests: the toe once it is down with the heel,
    the heel while it alone is down (hysteresis, so a flat foot does not flicker)."""
    ha = pos_ws[n, ankle, 1] - rest[leg, 0]
    ht = pos_ws[n, toe, 1] - rest[leg, 1]
    at_ankle = pin_point[n, leg] == ANKLE
    last_use(pin_point, pos_ws, rest)
    if at_ankle:
        return TOE if ht < ha + TOE_DOWN_M else ANKLE
    return ANKLE if ha < ht - HEEL_DOWN_M else TOE


@njit(cache=True, inline="always")
def _keep(phase, phase_time, keep_from, keep_prev, height, lift_m):
    """The hold share of a phase at its time. A lifting foot is let go as it rises off the
    floor (its lower point `height` over its rest reaching lift_m), within LIFT_S at the
    latest, and never taken back: the foot leaves the floor before it catches up."""
    if phase == LOCKED:
        return 1.0
    if phase == LANDING:
        return keep_from + (1.0 - keep_from) * smoothstep(phase_time / LAND_S)
    if phase == LIFTING:
        # the height lets go no faster than over a third of LIFT_S (no jump)
        gone = max(smoothstep(phase_time / LIFT_S),
                   min(smoothstep(height / lift_m), smoothstep(3.0 * phase_time / LIFT_S)))
        return min(keep_prev, keep_from * (1.0 - gone))
    return 0.0


@njit(cache=True, inline="always")
def _enter(phase, phase_time, keep_from, keep, n, leg, new):
    phase[n, leg], phase_time[n, leg], keep_from[n, leg] = new, 0.0, keep[n, leg]


@njit(cache=True, inline="always")
def _advance(phase, phase_time, keep_from, keep, lag, corr, n, leg, contact, fresh, near,
             radius, max_lag):
    """The phase changes of one foot at the start of a step."""
    p = phase[n, leg]
    h2 = corr[n, leg, 0] ** 2 + corr[n, leg, 2] ** 2
    if p == LOCKED and (not contact or not near or h2 > radius * radius):
        _enter(phase, phase_time, keep_from, keep, n, leg, LIFTING)
    elif p == LANDING and (not contact or lag[n, leg] > max_lag):
        _enter(phase, phase_time, keep_from, keep, n, leg, LIFTING)
    elif p == LANDING and phase_time[n, leg] >= LAND_S - 1e-9 and contact and near:
        _enter(phase, phase_time, keep_from, keep, n, leg, LOCKED)
    elif (p == SWING or p == LIFTING) and contact and near:
        size2 = h2 + corr[n, leg, 1] ** 2
        if fresh or size2 < RELOCK_M * RELOCK_M:
            _enter(phase, phase_time, keep_from, keep, n, leg, LANDING)
            lag[n, leg] = 0.0
    elif p == LIFTING and (phase_time[n, leg] >= LIFT_S - 1e-9 or keep[n, leg] <= 0.0):
        _enter(phase, phase_time, keep_from, keep, n, leg, SWING)
    last_use(phase, phase_time, keep_from, keep, lag, corr)


@njit(cache=True, inline="always")
def _hold(corr, corr_vel, prev_anim, pos_ws, n, leg, comp, j, k, share, x, v, dt):
    """Component comp of a foot's correction after its decay to (x, v): the share held of
    the pin point's animated move taken away; the squared part taken."""
    d = share * (pos_ws[n, j, comp] - prev_anim[n, leg, k, comp])
    corr[n, leg, comp] = x - d
    corr_vel[n, leg, comp] = (1.0 - share) * v - d / dt   # the rate: decay and hold
    return d * d


@njit(cache=True, inline="always")
def _lock_foot(phase, phase_time, keep_from, keep, lag, pin_point, corr, corr_vel, prev_anim,
               fresh, pos_ws, rest, n, leg, ankle, toe, contact, radius, max_lag, near_m,
               first, y, e, dt, land_m, pace):
    """Advance one foot's phase and correction by one step (before any IK). On the first
    step (`first`: nothing moved before) a foot in contact starts locked. The phases' times
    run at `pace` (the clip's rate): a slowed clip lands and lifts its feet as it does at
    full rate."""
    k = _pin_choice(pin_point, pos_ws, rest, n, leg, ankle, toe)
    j = ankle if k == ANKLE else toe
    pin_point[n, leg] = k
    height = min(pos_ws[n, ankle, 1] - rest[leg, 0], pos_ws[n, toe, 1] - rest[leg, 1])
    near = height <= land_m
    if phase[n, leg] == LOCKED or phase[n, leg] == LANDING:
        # a pin point held high above its floor does not lock (or lets go): on uneven
        # ground the ground under it can drop away (a foot rolling off a stair's edge)
        near = near and pos_ws[n, j, 1] + corr[n, leg, 1] - rest[leg, k] <= land_m
    _advance(phase, phase_time, keep_from, keep, lag, corr, n, leg, contact, fresh[n, leg],
             near, radius, max_lag)
    if first and contact and near:
        phase[n, leg], phase_time[n, leg], keep_from[n, leg] = LOCKED, 0.0, 1.0
    if phase[n, leg] == LANDING or phase[n, leg] == LOCKED:
        fresh[n, leg] = False   # this contact has had its lock
    phase_time[n, leg] += dt * pace
    s = _keep(phase[n, leg], phase_time[n, leg], keep_from[n, leg], keep[n, leg], height, near_m)
    keep[n, leg] = s
    # the released part decays over the share of the step not held (horizontally as one
    # ground vector: the same in any yaw frame); vertically a foot is held only while
    # locked: it lands and lifts as animated
    # (exp(-y dt) is e over a whole step, 1 over none: computed only in between)
    t = (1.0 - s) * dt
    eh = e if s == 0.0 else 1.0 if s == 1.0 else math.exp(-y * t)
    x, vx = spring_decay_by(corr[n, leg, 0], corr_vel[n, leg, 0], y, eh, t)
    z, vz = spring_decay_by(corr[n, leg, 2], corr_vel[n, leg, 2], y, eh, t)
    x, z, vx, vz = snap_h(x, z, vx, vz)
    up = 1.0 if phase[n, leg] == LOCKED else 0.0
    hy, vy = spring_decay_by(corr[n, leg, 1], corr_vel[n, leg, 1], y, 1.0 if up == 1.0 else e,
                             (1.0 - up) * dt)
    hy, vy = snap(hy, vy)
    held = (_hold(corr, corr_vel, prev_anim, pos_ws, n, leg, 0, j, k, s, x, vx, dt)
            + _hold(corr, corr_vel, prev_anim, pos_ws, n, leg, 2, j, k, s, z, vz, dt))
    _hold(corr, corr_vel, prev_anim, pos_ws, n, leg, 1, j, k, up, hy, vy, dt)
    if phase[n, leg] == LANDING:
        lag[n, leg] += math.sqrt(held)
    for c in range(3):
        prev_anim[n, leg, 0, c] = pos_ws[n, ankle, c]
        prev_anim[n, leg, 1, c] = pos_ws[n, toe, c]
    last_use(phase, phase_time, keep_from, keep, lag, pin_point, corr, corr_vel, prev_anim,
             fresh, pos_ws, rest)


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
    else:
        d = q_rotate(rot_ws[n, p, 0], -rot_ws[n, p, 1], -rot_ws[n, p, 2], -rot_ws[n, p, 3],
                     0.0, -drop, 0.0)
        for c in range(3):
            pos_ls[n, body, c] += d[c]
    last_use(rot_ws, pos_ls, pos_ws, parents)


@njit(cache=True, inline="always")
def _reach(pos_ls, pos_ws, n, hip, knee, ankle, soften):
    """How far a holding leg may reach: the IK's exact zone (its animated extension, or
    soften x its length if more, but at most 1 - MIN_REST x its length)."""
    length = _length(pos_ls, n, knee, ankle)
    return min((1.0 - MIN_REST) * length, max(soften * length, _dist(pos_ws, n, hip, ankle)))


@njit(cache=True, inline="always")
def _step_rise(corr, keep, n, leg, step_max):
    """How far a released foot that is catching up with the animation is lifted: a step,
    STEP_RISE of the horizontal distance left (beyond a few cm, smoothly), at most step_max,
    fading in as the hold lets go; it comes down where the animation has it."""
    c = math.sqrt(corr[n, leg, 0] ** 2 + corr[n, leg, 2] ** 2 + STEP_FREE_M * STEP_FREE_M)
    return (1.0 - keep[n, leg]) * min(STEP_RISE * (c - STEP_FREE_M), step_max)


@njit(cache=True, inline="always")
def _targets(keep, corr, target, foot_goal, foot_weight, rot_ws, pos_ws, pos_ls, n, legs,
             soften, step_max, stride_off):
    """Ankle targets and foot rotation goals of one character; the pelvis drop its holding
    legs ask for (each by its hold share)."""
    goal = 0.0
    for leg in range(legs.shape[0]):
        hip, knee, ankle = legs[leg, 0], legs[leg, 1], legs[leg, 2]
        for c in range(3):
            target[n, leg, c] = pos_ws[n, ankle, c] + corr[n, leg, c]
        if stride_off.shape[0] > 0:
            target[n, leg, 0] += stride_off[n, leg, 0]
            target[n, leg, 2] += stride_off[n, leg, 1]
        target[n, leg, 1] += _step_rise(corr, keep, n, leg, step_max)
        for c in range(4):
            foot_goal[n, leg, c] = rot_ws[n, ankle, c]
        foot_weight[n, leg] = 1.0
        if keep[n, leg] > 0.0:
            reach = _reach(pos_ls, pos_ws, n, hip, knee, ankle, soften)
            goal = max(goal, keep[n, leg] * _leg_need(pos_ws, target, n, leg, hip, reach))
    last_use(keep, corr, target, foot_goal, foot_weight, rot_ws, pos_ws, pos_ls, legs,
             stride_off)
    return goal


@njit(cache=True, inline="always")
def _settled(h, down):
    """Height over its rest of a foot point at animated height h over it, taken `down` metres
    lower (with the pelvis) but not below its rest: h - down far above the floor, easing onto
    it smoothly (h^2 / (h + down)), so a straight leg coming down onto the floor bends
    gradually instead of at once."""
    if h <= 0.0:
        return 0.0
    return h * h / (h + down) if down > 0.0 else h


@njit(cache=True, inline="always")
def _ground(keep, target, pos_ws, n, legs, toes, rest, drop):
    """Feet go down with the pelvis (as animated relative to it) by the share not held (a
    held foot stays on the floor) and, moved as a whole, never below their rests: the lower
    of ankle and toe (a smooth minimum) settles onto the floor (`_settled`). Runs after the
    drop, so pos_ws holds the dropped pose; target y holds the animated height."""
    for leg in range(legs.shape[0]):
        ha = target[n, leg, 1] - rest[leg, 0]
        ht = ha + pos_ws[n, toes[leg], 1] - pos_ws[n, legs[leg, 2], 1] + rest[leg, 0] - rest[leg, 1]
        h = 0.5 * (ha + ht - math.sqrt((ha - ht) ** 2 + GROUND_EPS_M * GROUND_EPS_M))
        target[n, leg, 1] += _settled(h, (1.0 - keep[n, leg]) * drop) - h


@njit(cache=True, inline="always")
def _release_unreachable(phase, phase_time, keep_from, keep, target, pos_ls, pos_ws, n, leg,
                         hip, knee, ankle, soften):
    """A locked leg that, with the pelvis down, cannot reach its pin within the IK's exact
    zone lets go (smoothly: it starts lifting). One leg: a loop over the legs in here kept
    its reference counts in the caller's loop (refs.py)."""
    if phase[n, leg] == LOCKED:
        reach = (1.0 + REACH_SLACK) * _reach(pos_ls, pos_ws, n, hip, knee, ankle, soften)
        if _leg_need(pos_ws, target, n, leg, hip, reach) > 0.0:
            _enter(phase, phase_time, keep_from, keep, n, leg, LIFTING)
    last_use(phase, phase_time, keep_from, keep, target, pos_ls, pos_ws)


@njit(cache=True, inline="always")
def _pole(pole, pos_ws, rot_ws, knee_axis, n, leg, hip, knee, ankle):
    """Where the knee should point: its animated offset from the hip-ankle line, its part
    along the way the hinge bends the knee (hip->ankle x hinge axis) kept >= 0, plus a little
    of that way: a straight or hyper-extended animated leg, whose offset is tiny or points
    backwards, bends its knee forward, and no knee is ever turned to point backwards."""
    h = q_rotate(rot_ws[n, knee, 0], rot_ws[n, knee, 1], rot_ws[n, knee, 2], rot_ws[n, knee, 3],
                 knee_axis[leg, 0], knee_axis[leg, 1], knee_axis[leg, 2])
    ax = pos_ws[n, ankle, 0] - pos_ws[n, hip, 0]
    ay = pos_ws[n, ankle, 1] - pos_ws[n, hip, 1]
    az = pos_ws[n, ankle, 2] - pos_ws[n, hip, 2]
    fx, fy, fz = ay * h[2] - az * h[1], az * h[0] - ax * h[2], ax * h[1] - ay * h[0]
    f = math.sqrt(fx * fx + fy * fy + fz * fz)
    if f > 1e-12:
        fx, fy, fz = fx / f, fy / f, fz / f
    ox = 2.0 * pos_ws[n, knee, 0] - pos_ws[n, hip, 0] - pos_ws[n, ankle, 0]
    oy = 2.0 * pos_ws[n, knee, 1] - pos_ws[n, hip, 1] - pos_ws[n, ankle, 1]
    oz = 2.0 * pos_ws[n, knee, 2] - pos_ws[n, hip, 2] - pos_ws[n, ankle, 2]
    ahead = ox * fx + oy * fy + oz * fz
    s = max(ahead, 0.0) - ahead + POLE_HINGE * _dist(pos_ws, n, hip, knee)
    pole[n, leg, 0] = ox + s * fx
    pole[n, leg, 1] = oy + s * fy
    pole[n, leg, 2] = oz + s * fz


# ---------------------------------------------------------------- uneven ground
@njit(cache=True, inline="always")
def _tilt_to(normal, n, leg, max_tilt):
    """The rotation turning +Y towards the ground normal under a foot, by at most max_tilt
    radians (about the horizontal axis up x normal)."""
    nx, ny, nz = normal[n, leg, 0], normal[n, leg, 1], normal[n, leg, 2]
    last_use(normal)
    s = math.sqrt(nx * nx + nz * nz)
    if s < 1e-9:
        return 1.0, 0.0, 0.0, 0.0
    h = 0.5 * min(math.atan2(s, ny), max_tilt)
    k = math.sin(h) / s
    return math.cos(h), nz * k, 0.0, -nx * k


@njit(cache=True, inline="always")
def _ground_foot(floor, tilt, ground, normal, pos_ws, rest, n, leg, ankle, toe, max_tilt, up):
    """Uneven ground, one foot of one character. With up = 1, before the lock reads the
    animated feet: the foot goes up by its ground level over the root's and its toe turns
    with the sole's tilt to the normal about the ankle, so locks hold the foot as it will be
    placed and it lands on the ground; floor[n] (ground + rest under ankle and toe) is the
    floor the flat code reads `rest` as. With up = -1, before the IK solves from the
    animated leg: the ankle goes back down (the toe is posed again by the IK). One foot: a
    loop over the feet in here kept its reference counts in the caller's loop (refs.py)."""
    pos_ws[n, ankle, 1] += up * ground[n, leg, 2]
    if not up < 0.0:
        q = _tilt_to(normal, n, leg, max_tilt)
        for c in range(4):
            tilt[n, leg, c] = q[c]
        t = q_rotate(q[0], q[1], q[2], q[3], pos_ws[n, toe, 0] - pos_ws[n, ankle, 0],
                     pos_ws[n, toe, 1] + ground[n, leg, 2] - pos_ws[n, ankle, 1],
                     pos_ws[n, toe, 2] - pos_ws[n, ankle, 2])
        for c in range(3):
            pos_ws[n, toe, c] = pos_ws[n, ankle, c] + t[c]
        floor[n, leg, 0] = rest[leg, 0] + ground[n, leg, 0]
        floor[n, leg, 1] = rest[leg, 1] + ground[n, leg, 1]
    last_use(floor, tilt, ground, normal, pos_ws, rest)


@njit(cache=True, inline="always")
def _ground_land_m(phase, pin_point, corr, prev_anim, pos_ws, floor, ground, n, leg, ankle, toe,
                   near_m, near_ground):
    """How close to its floor a foot lands on uneven ground: near_ground, or near_m where its
    ground is level at its level (it lands as on the flat floor); -1 (it does not land, a
    lock lets go) when a held foot's pin point (the one it takes this step) is held higher
    than that over its floor: the hold keeps it where it was last step, over a floor that
    can have dropped away under it (a foot rolling over a stair's edge, a heel on the edge)."""
    land_m = near_ground if ground[n, leg, 3] == 0.0 else near_m
    if phase[n, leg] == LOCKED or phase[n, leg] == LANDING:
        k = _pin_choice(pin_point, pos_ws, floor, n, leg, ankle, toe)
        if prev_anim[n, leg, k, 1] + corr[n, leg, 1] - floor[leg, k] > land_m:
            land_m = -1.0
    last_use(phase, pin_point, corr, prev_anim, pos_ws, floor, ground)
    return land_m


@njit(cache=True, inline="always")
def _ground_drop(drop_band, n, was, drop, drop_vel):
    """The pelvis drop held back within drop_band[n] from `was`, never pushed onto it. Its
    rate stays what the spring asks: the root's level leaves room for that next step."""
    if drop_band.shape[0] == 0:
        return drop, drop_vel
    return min(max(drop, min(was, drop_band[n, 0])), max(was, drop_band[n, 1])), drop_vel


@njit(cache=True, inline="always")
def _lift_short(target, pos_ls, pos_ws, n, leg, hip, knee, ankle, soften):
    """Uneven ground: an ankle target so far below the leg's reach that the IK, falling
    short toward the hip, would take the ankle back by more than HEEL_BACK_M horizontally
    (farther than the ground under it was looked at) is lifted straight up until it would
    not. Else a foot stepping down just past a stair's edge with the pelvis still high
    comes back over the upper step, into it. (A held leg is released long before.) One
    leg, one exit: refs.py."""
    dx = pos_ws[n, hip, 0] - target[n, leg, 0]
    dz = pos_ws[n, hip, 2] - target[n, leg, 2]
    dy = pos_ws[n, hip, 1] - target[n, leg, 1]
    across = math.sqrt(dx * dx + dz * dz)
    if across > HEEL_BACK_M and dy > 0.0:
        # reached at least to the exact zone, the ankle comes back across x (1 - reach / d)
        far = _reach(pos_ls, pos_ws, n, hip, knee, ankle, soften) * across / (across - HEEL_BACK_M)
        if across < far and across * across + dy * dy > far * far:
            target[n, leg, 1] = pos_ws[n, hip, 1] - math.sqrt(far * far - across * across)
    last_use(target, pos_ls, pos_ws)


@njit(cache=True, inline="always")
def _ground_targets(foot_goal, tilt, ground, n, legs):
    """Soles turned to the ground; how much further than on flat ground the pelvis may go
    down (the lowest foot's ground level under the root's)."""
    low = 0.0
    for leg in range(legs.shape[0]):
        low = min(low, ground[n, leg, 2])
        q = q_mul(tilt[n, leg, 0], tilt[n, leg, 1], tilt[n, leg, 2], tilt[n, leg, 3],
                  foot_goal[n, leg, 0], foot_goal[n, leg, 1], foot_goal[n, leg, 2],
                  foot_goal[n, leg, 3])
        for c in range(4):
            foot_goal[n, leg, c] = q[c]
    return -low


@njit(cache=True, error_model="numpy")
def _foot_lock_rows(rot_ls, pos_ls, rot_ws, pos_ws, phase, phase_time, keep, keep_from, lag,
                    pin_point, corr, corr_vel, prev_anim, was_contact, fresh, drop, drop_vel,
                    primed, out_reached, target, pole, foot_goal, foot_weight, contact,
                    parents, legs, toes, knee_axis, rest, body, body_stop, radius,
                    max_lag, near_m, step_max, max_drop, soften, halflife, drop_halflife, dt,
                    ground, normal, floor, tilt, max_tilt, stride_off, pace, drop_band, flat,
                    start, stop):
    grounded = ground.shape[0] > 0
    fl = rest
    # a foot placed on uneven ground can be far from it where the animation has it down
    # (straddling a stair's edge): it lands only close to the ground; one whose ground is
    # level at its placed level (ground[..., 3]) stands as on the flat floor and lands so
    near_ground = min(near_m, GROUND_NEAR_M)
    y, e = damping(halflife), math.exp(-damping(halflife) * dt)     # the springs' per step
    yd, ed = damping(drop_halflife), math.exp(-damping(drop_halflife) * dt)
    for n in range(start, stop):
        first = not primed[n]
        if grounded:
            for leg in range(legs.shape[0]):
                _ground_foot(floor, tilt, ground, normal, pos_ws, rest, n, leg, legs[leg, 2],
                             toes[leg], max_tilt, 1.0)
            fl = floor[n]
        for leg in range(legs.shape[0]):
            ankle, toe = legs[leg, 2], toes[leg]
            if not primed[n]:
                for c in range(3):
                    prev_anim[n, leg, 0, c] = pos_ws[n, ankle, c]
                    prev_anim[n, leg, 1, c] = pos_ws[n, toe, c]
            if contact[n, leg] and not was_contact[n, leg]:
                fresh[n, leg] = True
            was_contact[n, leg] = contact[n, leg]
            land_m = near_m
            if grounded:
                land_m = _ground_land_m(phase, pin_point, corr, prev_anim, pos_ws, fl, ground,
                                        n, leg, ankle, toe, near_m, near_ground)
            _lock_foot(phase, phase_time, keep_from, keep, lag, pin_point, corr, corr_vel,
                       prev_anim, fresh, pos_ws, fl, n, leg, ankle, toe, contact[n, leg],
                       radius, max_lag, near_m, not primed[n], y, e, dt, land_m, pace[n])
        primed[n] = 1
        if stride_off.shape[0] > 0:
            # the stride warp moved the animated feet: the legs solve from the ankles where
            # FK has them (their reach too), the moved feet are the targets
            for leg in range(legs.shape[0]):
                pos_ws[n, legs[leg, 2], 0] -= stride_off[n, leg, 0]
                pos_ws[n, legs[leg, 2], 2] -= stride_off[n, leg, 1]
        goal = _targets(keep, corr, target, foot_goal, foot_weight, rot_ws, pos_ws, pos_ls,
                        n, legs, soften, step_max, stride_off)
        cap = max_drop
        if grounded:
            cap += _ground_targets(foot_goal, tilt, ground, n, legs)
        goal = min(goal, cap)
        if first:
            # nothing moved before: the pelvis starts as low as its legs need (on uneven
            # ground a standing character's root may lie above the ground under its feet)
            drop[n], drop_vel[n] = max(0.0, goal), 0.0
        else:
            x, v = spring_decay_by(drop[n] - goal, drop_vel[n], yd, ed, dt)
            x, v = snap(x, v)
            # the pelvis moves at most DROP_SPEED, so it never jumps down or up within a step
            step = min(max(goal + x - drop[n], -DROP_SPEED * dt), DROP_SPEED * dt)
            drop_vel[n] = min(max(v, -DROP_SPEED), DROP_SPEED)
            was = drop[n]
            drop[n] = max(0.0, drop[n] + step)
            if grounded:
                drop[n], drop_vel[n] = _ground_drop(drop_band, n, was, drop[n], drop_vel[n])
        if drop[n] > 0.0:
            _drop_pelvis(rot_ws, pos_ls, pos_ws, n, body, body_stop, parents, drop[n])
        _ground(keep, target, pos_ws, n, legs, toes, fl, drop[n])
        for leg in range(legs.shape[0]):
            _release_unreachable(phase, phase_time, keep_from, keep, target, pos_ls, pos_ws, n,
                                 leg, legs[leg, 0], legs[leg, 1], legs[leg, 2], soften)
        if grounded:
            for leg in range(legs.shape[0]):
                _ground_foot(floor, tilt, ground, normal, pos_ws, rest, n, leg, legs[leg, 2],
                             toes[leg], max_tilt, -1.0)
                if not flat[n]:     # flat ground's legs solve as on the flat floor
                    _lift_short(target, pos_ls, pos_ws, n, leg, legs[leg, 0], legs[leg, 1],
                                legs[leg, 2], soften)
        for leg in range(legs.shape[0]):
            _pole(pole, pos_ws, rot_ws, knee_axis, n, leg, legs[leg, 0], legs[leg, 1],
                  legs[leg, 2])
    leg_pair_ik_rows(rot_ls, rot_ws, pos_ws, out_reached, pos_ls, parents, target, pole,
                     foot_goal, foot_weight, legs, knee_axis, soften, MIN_REST, start, stop)


@njit(cache=True, error_model="numpy")
def foot_lock_into(rot_ls, pos_ls, rot_ws, pos_ws, phase, phase_time, keep, keep_from, lag,
                   pin_point, corr, corr_vel, prev_anim, was_contact, fresh, drop, drop_vel,
                   primed, out_reached, target, pole, foot_goal, foot_weight, contact,
                   parents, legs, toes, knee_axis, rest, body, body_stop, radius,
                   max_lag, near_m, step_max, max_drop, soften, halflife, drop_halflife, dt,
                   stride_off, pace):
    """Foot locking for N characters, in place on the posed buffers (N, J, 4/3).

    State (N, L, ...): phase (SWING/LANDING/LOCKED/LIFTING), phase_time, keep (the hold share
    this step), keep_from (at the phase's start), lag (metres held back by a landing),
    pin_point (ANKLE/TOE), corr/corr_vel (3), prev_anim (2, 3) last animated ankle/toe,
    was_contact (last step's label), fresh (a contact started and has had no lock yet); per
    character drop/drop_vel (N,), primed (N,) (0: first step, no motion yet, so feet in
    contact start locked). Scratch (the IK job's inputs, a row per character): out_reached,
    target, pole, foot_goal, foot_weight. Inputs: contact (N, L) bool labels this step;
    legs (L, 4) int32 (hip, knee, ankle, stop), toes (L,), knee_axis (L, 3), rest (L, 2)
    lowest ankle / toe heights; body the body root joint, [body, body_stop) its subtree. radius, max_lag, near_m,
    step_max, max_drop in metres; halflife (released correction) and drop_halflife in s.
    stride_off (N, L, 2): the ground shifts by which the stride warp moved the animated feet
    (kernels/stride.py `stride_feet_into`), or (0, L, 2): none. pace (N,): the rate the
    characters' clips play at (the phases' times run at it: a slowed clip lands and lifts its
    feet as at full rate). The floor is y = 0 (`foot_lock_ground_into`: uneven ground)."""
    n = rot_ls.shape[0]
    L = legs.shape[0]
    ground, normal = np.zeros((0, L, 3)), np.zeros((0, L, 3))
    floor, tilt = np.zeros((0, L, 2)), np.zeros((0, L, 4))
    no_band, no_flat = np.zeros((0, 2)), np.zeros(0, np.bool_)    # the flat floor: any drop
    # chunk by chunk as the _par twin: the legs' solve finds its rows still in the cache
    for c in range(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _foot_lock_rows(rot_ls, pos_ls, rot_ws, pos_ws, phase, phase_time, keep, keep_from, lag,
                        pin_point, corr, corr_vel, prev_anim, was_contact, fresh, drop, drop_vel,
                        primed, out_reached, target, pole, foot_goal, foot_weight, contact,
                        parents, legs, toes, knee_axis, rest, body, body_stop, radius,
                        max_lag, near_m, step_max, max_drop, soften, halflife, drop_halflife, dt,
                        ground, normal, floor, tilt, 0.0, stride_off, pace, no_band, no_flat,
                        start, stop)


@njit(cache=True, error_model="numpy", parallel=True)
def foot_lock_into_par(rot_ls, pos_ls, rot_ws, pos_ws, phase, phase_time, keep, keep_from, lag,
                       pin_point, corr, corr_vel, prev_anim, was_contact, fresh, drop, drop_vel,
                       primed, out_reached, target, pole, foot_goal, foot_weight, contact,
                       parents, legs, toes, knee_axis, rest, body, body_stop, radius,
                       max_lag, near_m, step_max, max_drop, soften, halflife, drop_halflife, dt,
                       stride_off, pace):
    """`foot_lock_into` with the characters spread over threads."""
    n = rot_ls.shape[0]
    L = legs.shape[0]
    ground, normal = np.zeros((0, L, 3)), np.zeros((0, L, 3))
    floor, tilt = np.zeros((0, L, 2)), np.zeros((0, L, 4))
    no_band, no_flat = np.zeros((0, 2)), np.zeros(0, np.bool_)
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _foot_lock_rows(rot_ls, pos_ls, rot_ws, pos_ws, phase, phase_time, keep, keep_from, lag,
                        pin_point, corr, corr_vel, prev_anim, was_contact, fresh, drop, drop_vel,
                        primed, out_reached, target, pole, foot_goal, foot_weight, contact,
                        parents, legs, toes, knee_axis, rest, body, body_stop, radius,
                        max_lag, near_m, step_max, max_drop, soften, halflife, drop_halflife, dt,
                        ground, normal, floor, tilt, 0.0, stride_off, pace, no_band, no_flat,
                        start, stop)


@njit(cache=True, error_model="numpy")
def foot_lock_ground_into(rot_ls, pos_ls, rot_ws, pos_ws, phase, phase_time, keep, keep_from,
                          lag, pin_point, corr, corr_vel, prev_anim, was_contact, fresh, drop,
                          drop_vel, primed, out_reached, target, pole, foot_goal, foot_weight,
                          contact, parents, legs, toes, knee_axis, rest, body, body_stop,
                          radius, max_lag, near_m, step_max, max_drop, soften, halflife,
                          drop_halflife, dt, ground, normal, floor, tilt, max_tilt, stride_off,
                          pace, drop_band, flat):
    """`foot_lock_into` on uneven ground: ground (N, L, 4) per foot the ground heights under
    its ankle and toe, its followed ground level over the root's (kernels/ground.py) and 1
    where the ground under ankle and toe is at that level (else 0),
    normal (N, L, 3) the ground's normal under it; floor (N, L, 2) and tilt (N, L, 4)
    scratch; max_tilt (rad) how far a sole turns to the normal; pace (N,) the rate the
    characters' clips play at (the phases' times run at it); drop_band (N, 2) the drops the
    pelvis's may move within this step (held back at the band's edge, never pushed onto
    it): the pelvis's height change a step stays bounded with the root's; flat (N,) bool the
    characters whose ground is flat (all its samples at one height): their legs solve as on
    the flat floor (elsewhere an ankle target below the leg's reach is lifted onto it)."""
    _foot_lock_rows(rot_ls, pos_ls, rot_ws, pos_ws, phase, phase_time, keep, keep_from, lag,
                    pin_point, corr, corr_vel, prev_anim, was_contact, fresh, drop, drop_vel,
                    primed, out_reached, target, pole, foot_goal, foot_weight, contact,
                    parents, legs, toes, knee_axis, rest, body, body_stop, radius,
                    max_lag, near_m, step_max, max_drop, soften, halflife, drop_halflife, dt,
                    ground, normal, floor, tilt, max_tilt, stride_off, pace, drop_band, flat,
                    *all_rows(rot_ls.shape[0]))


@njit(cache=True, error_model="numpy", parallel=True)
def foot_lock_ground_into_par(rot_ls, pos_ls, rot_ws, pos_ws, phase, phase_time, keep,
                              keep_from, lag, pin_point, corr, corr_vel, prev_anim, was_contact,
                              fresh, drop, drop_vel, primed, out_reached, target, pole,
                              foot_goal, foot_weight, contact, parents, legs, toes, knee_axis,
                              rest, body, body_stop, radius, max_lag, near_m, step_max,
                              max_drop, soften, halflife, drop_halflife, dt, ground, normal,
                              floor, tilt, max_tilt, stride_off, pace, drop_band, flat):
    """`foot_lock_ground_into` with the characters spread over threads."""
    n = rot_ls.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _foot_lock_rows(rot_ls, pos_ls, rot_ws, pos_ws, phase, phase_time, keep, keep_from, lag,
                        pin_point, corr, corr_vel, prev_anim, was_contact, fresh, drop, drop_vel,
                        primed, out_reached, target, pole, foot_goal, foot_weight, contact,
                        parents, legs, toes, knee_axis, rest, body, body_stop, radius,
                        max_lag, near_m, step_max, max_drop, soften, halflife, drop_halflife, dt,
                        ground, normal, floor, tilt, max_tilt, stride_off, pace, drop_band, flat,
                        start, stop)


@njit(cache=True, error_model="numpy")
def _pivot_body_rows(local_pos, world_pos, body_off, body_off_vel, root_pos, heading_step,
                     delta, prev_world_pos, keep, pin_point, legs, toes, share, halflife, dt,
                     start, stop):
    y, e = damping(halflife), math.exp(-damping(halflife) * dt)     # the spring's per step
    for n in range(start, stop):
        c = heading_step[n] - delta[n, 2]
        w, px, pz = 0.0, 0.0, 0.0
        for leg in range(legs.shape[0]):
            j = legs[leg, 2] if pin_point[n, leg] == ANKLE else toes[leg]
            w += keep[n, leg]
            px += keep[n, leg] * prev_world_pos[n, j, 0]
            pz += keep[n, leg] * prev_world_pos[n, j, 2]
        if w > 0.0 and abs(c) > 0.0:   # also skips a NaN correction
            # the correction turned the body about the root (plus the offset): turn it back
            # about the held point, so that point stays where it was
            dx = px / w - root_pos[n, 0] - body_off[n, 0]
            dz = pz / w - root_pos[n, 2] - body_off[n, 1]
            rx, rz = h_rotate(c, dx, dz)
            k = share * min(w, 1.0)
            body_off[n, 0] += k * (dx - rx)
            body_off[n, 1] += k * (dz - rz)
        ox, vx = spring_decay_by(body_off[n, 0], body_off_vel[n, 0], y, e, dt)
        oz, vz = spring_decay_by(body_off[n, 1], body_off_vel[n, 1], y, e, dt)
        ox, oz, vx, vz = snap_h(ox, oz, vx, vz)
        body_off[n, 0], body_off[n, 1], body_off_vel[n, 0], body_off_vel[n, 1] = ox, oz, vx, vz
        if ox == 0.0 and oz == 0.0:     # no offset (decayed, or never turned): nothing moves
            continue
        local_pos[n, 0, 0] += ox
        local_pos[n, 0, 2] += oz
        for j in range(world_pos.shape[1]):
            world_pos[n, j, 0] += ox
            world_pos[n, j, 2] += oz


@njit(cache=True, error_model="numpy")
def pivot_body_into(local_pos, world_pos, body_off, body_off_vel, root_pos, heading_step,
                    delta, prev_world_pos, keep, pin_point, legs, toes, share, halflife, dt):
    """Let the steering's root-yaw correction turn the body about the feet it holds rather
    than about the motion root, as a ground offset of the whole pose (N, 2: x, z) that then
    decays on a spring (`halflife` s): the motion root keeps its path, the body pivots on
    its planted feet while it turns and drifts back onto the root afterwards.

    The correction is heading_step - the clips' own yaw step (delta[:, 2]; NaN: none); the
    held feet are last step's (keep (N, L), pin_point) at their last world positions
    (prev_world_pos); share scales the pivot (0: off). local_pos joint 0 (the root joint) and
    world_pos (N, J, 3) of the connected pose after FK move by the offset in place."""
    _pivot_body_rows(local_pos, world_pos, body_off, body_off_vel, root_pos, heading_step,
                     delta, prev_world_pos, keep, pin_point, legs, toes, share, halflife, dt,
                     0, root_pos.shape[0])


@njit(cache=True, error_model="numpy", parallel=True)
def pivot_body_into_par(local_pos, world_pos, body_off, body_off_vel, root_pos, heading_step,
                        delta, prev_world_pos, keep, pin_point, legs, toes, share, halflife, dt):
    """`pivot_body_into` with the characters spread over threads."""
    n = root_pos.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _pivot_body_rows(local_pos, world_pos, body_off, body_off_vel, root_pos, heading_step,
                         delta, prev_world_pos, keep, pin_point, legs, toes, share, halflife, dt,
                         start, stop)

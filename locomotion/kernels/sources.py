"""A crowd's blend sources per step (control/crowd.py, control/blend_state.py): which rows play
each source, a direction blend's spring and weights, the source's phase and root step into
the slots, its posture into the slots and the orientation warp's target. Each replaces a
chain of small numpy calls over the rows playing a source (a step of one character paid ~2 us
for each); the arithmetic is numpy's, operation for operation, so the bits are the same:
spring.wrap_heading as control/placement.wrap_heading, `clip` as np.clip (NaN kept, ties to the
bound), searchsorted's count of the directions at or below."""
import math

import numpy as np
from numba import njit

from .blend import advance_into, pose_into
from .spring import spring_follow, wrap_heading

TAU = 2.0 * math.pi


@njit(cache=True, inline="always")
def clip(x, lo, hi):
    """np.clip of one value: NaN stays NaN, a value equal to a bound becomes the bound."""
    if not math.isnan(x):
        x = x if x > lo else lo
    if not math.isnan(x):
        x = x if x < hi else hi
    return x


@njit(cache=True, inline="always")
def share(held0, held1, single, weight):
    """A source's share of a row's crossfade (crowd._share of one row)."""
    w0 = 1.0 if single else 1.0 - weight
    w1 = 1.0 if single else weight
    return (w0 if held0 else 0.0) + (w1 if held1 else 0.0)


@njit(cache=True, inline="always")
def move_direction(mx, mz, facing, yaw, deadzone):
    """The move's direction relative to the held facing (else the heading); NaN inside the
    deadzone (crowd._move_direction of one row)."""
    d = wrap_heading(math.atan2(mx, mz) - (yaw if math.isnan(facing) else facing))
    return d if math.hypot(mx, mz) > deadzone else math.nan


@njit(cache=True)
def playing_into(rows, held, go, go_first, counts, slot_clip, slot_rate):
    """Per source k (code -2 - k): rows[k, :counts[k, 0]] the characters playing it and
    held[k, :counts[k, 0]] (2,) in which slots; go[k, :counts[k, 1]] those of them not held
    (their source's slot rate not 0: end-pose blending holds it) and go_first the slot it is
    first in. Returns how many characters play some source."""
    S = counts.shape[0]
    counts[:] = 0
    total = 0
    for n in range(slot_clip.shape[0]):
        c0, c1 = slot_clip[n, 0], slot_clip[n, 1]
        if c0 > -2 and c1 > -2:
            continue
        total += 1
        for k in range(S):
            code = -2 - k
            h0, h1 = c0 == code, c1 == code
            if not (h0 or h1):
                continue
            r = counts[k, 0]
            rows[k, r], held[k, r, 0], held[k, r, 1] = n, h0, h1
            counts[k, 0] = r + 1
            first = 0 if h0 else 1
            if slot_rate[n, first] != 0.0:
                g = counts[k, 1]
                go[k, g], go_first[k, g] = n, first
                counts[k, 1] = g + 1
    return total


@njit(cache=True, inline="always")
def _direction_weights(w, r, x, around, around_dir):
    """Row r of w (R, K): the two members either side of direction x around the circle,
    linearly by angle (blend_state's direction weights)."""
    K = around.shape[0]
    hi = K
    if not math.isnan(x):       # searchsorted(side="right"): the directions at or below x
        hi = 0
        while hi < K and around_dir[hi] <= x:
            hi += 1
    hi = hi % K
    lo = (hi - 1) % K
    gap = (around_dir[hi] - around_dir[lo]) % TAU
    f = clip(((x - around_dir[lo]) % TAU) / (gap if gap > 0.0 else 1.0), 0.0, 1.0)
    for j in range(w.shape[1]):
        w[r, j] = 0.0
    w[r, around[lo]] = 1.0 - f
    w[r, around[hi]] += f


@njit(cache=True)
def direction_weights_into(w, direction, around, around_dir):
    """Weights w (R, K) for directions (R,) (relative to the facing)."""
    for r in range(direction.shape[0]):
        _direction_weights(w, r, direction[r], around, around_dir)


@njit(cache=True)
def direction_drive_into(w, spring, spring_rate, rows, direction, halflife, dt, around,
                         around_dir):
    """A direction blend's rows follow their move directions (R,) (NaN: hold) over the step,
    the short way round, their springs (N,) kept in (-pi, pi]; w (R, K) this step's weights,
    at the springs' mid-step directions."""
    for r in range(rows.shape[0]):
        n = rows[r]
        d, dd, x = spring[n], spring_rate[n], direction[r]
        if math.isnan(x):
            target = d + 0.0
        else:   # np.nan_to_num of a number: infinities become the largest finite
            x = x if math.isfinite(x) else (1.7976931348623157e308 if x > 0
                                             else -1.7976931348623157e308)
            target = d + wrap_heading(x - d)
        mid = spring_follow(d, dd, target, halflife, 0.5 * dt)[0]
        d, dd = spring_follow(d, dd, target, halflife, dt)
        spring[n], spring_rate[n] = wrap_heading(d), dd
        _direction_weights(w, r, wrap_heading(mid), around, around_dir)


@njit(cache=True)
def source_slots_into(slot_time, delta, rows, held, slot_clip, weight_mid, phase, step):
    """The rows playing a source: its phase (N,) into the slots holding it, its root step
    (N, 3) added to theirs by its share of the crossfade at mid-step."""
    for r in range(rows.shape[0]):
        n = rows[r]
        h0, h1 = held[r, 0], held[r, 1]
        if h0:
            slot_time[n, 0] = phase[n]
        if h1:
            slot_time[n, 1] = phase[n]
        f = share(h0, h1, slot_clip[n, 1] == -1, weight_mid[n])
        for j in range(3):
            delta[n, j] += f * step[n, j]


@njit(cache=True)
def source_pose_into(slot_rot, slot_pos, src_contacts, k, rows, held, rot, pos, contacts):
    """The rows' source k posture (N, J, 4 / 3) and contact labels into the slots holding it."""
    for r in range(rows.shape[0]):
        n = rows[r]
        src_contacts[n, k, 0], src_contacts[n, k, 1] = contacts[n, 0], contacts[n, 1]
        for slot in range(2):
            if held[r, slot]:
                slot_rot[n, slot] = rot[n]
                slot_pos[n, slot] = pos[n]


@njit(cache=True)
def warp_target_into(target, rows, held, slot_clip, weight_mid, move, facing, root_yaw,
                     deadzone, spring, src_w, k, displacement, limit):
    """The warp's target (N,) gains, for the rows playing direction blend k with a facing
    held, the blend's share of what it misses of the input's direction (else its spring's),
    within +-limit. Where the blend travels: its members' cycle displacements (K, 2) (left,
    forward) weighted by src_w (N, S, K), summed from 0 in member order as numpy's sum over
    the members does."""
    for r in range(rows.shape[0]):
        n = rows[r]
        want = move_direction(move[n, 0], move[n, 1], facing[n], root_yaw[n], deadzone)
        if math.isnan(want):
            want = spring[n]
        left = forward = 0.0
        for j in range(displacement.shape[0]):
            left += src_w[n, k, j] * displacement[j, 0]
            forward += src_w[n, k, j] * displacement[j, 1]
        miss = wrap_heading(want - math.atan2(left, forward))
        f = share(held[r, 0], held[r, 1], slot_clip[n, 1] == -1, weight_mid[n])
        target[n] += 0.0 if math.isnan(facing[n]) else f * clip(miss, -limit, limit)


@njit(cache=True)
def step_delta_into(delta, rows, root_pos, root_yaw):
    """The rows' root steps (dx, dz, dyaw) into delta (N, 3) from a stepped BlendState's root
    (R, 3) and yaw (R,) (its row r is character rows[r])."""
    for r in range(rows.shape[0]):
        n = rows[r]
        delta[n, 0], delta[n, 1], delta[n, 2] = root_pos[r, 0], root_pos[r, 2], root_yaw[r]


@njit(cache=True)
def move_direction_into(out, rows, move, facing, root_yaw, deadzone):
    """(R,) the rows' move directions relative to their held facing (else heading), NaN
    inside the deadzone."""
    for r in range(rows.shape[0]):
        n = rows[r]
        out[r] = move_direction(move[n, 0], move[n, 1], facing[n], root_yaw[n], deadzone)


# ---------------------------------------------------------------- every row plays the source
@njit(cache=True)
def direction_step_into(direction, w, spring, spring_rate, halflife, around, around_dir, phase,
                        times, prev_times, wrap, root_pos, root_yaw, knot_u, knot_t, synced,
                        span_begin, span_end, traj, first, count, t0, frame_time, step, rows,
                        held, move, facing, heading, deadzone, slot_time, delta, slot_clip,
                        weight_mid, dt, step_dt):
    """A direction blend that every row plays (rows (N,) in order, none held, all at one
    rate) stepped in one call: the move directions (into `direction`), the spring over dt
    and the weights w (`direction_drive_into`), the BlendState's step of step_dt (dt at the
    rows' rate) from the origin (blend.advance_into), its root step (`step_delta_into`),
    then phase and step into the slots (`source_slots_into`): the calls the stages make one
    by one otherwise, in their order."""
    move_direction_into(direction, rows, move, facing, heading, deadzone)
    direction_drive_into(w, spring, spring_rate, rows, direction, halflife, dt, around,
                         around_dir)
    advance_into(phase, times, prev_times, wrap, root_pos, root_yaw, w, knot_u, knot_t, synced,
                 span_begin, span_end, traj, first, count, t0, frame_time, step_dt, True)
    step_delta_into(step, rows, root_pos, root_yaw)
    source_slots_into(slot_time, delta, rows, held, slot_clip, weight_mid, phase, step)


@njit(cache=True)
def posed_into(slot_rot, slot_pos, src_contacts, k, rows, held, rot, pos, clip_rot, clip_pos,
               contacts, root_pos, root_yaw, phase, times, w, frames_rot, frames_pos, first,
               count, t0, frame_time, body_root, knot_u, stance, labels):
    """A source that every row plays posed (blend.pose_into, motion-root relative) and put
    into the slots holding it (`source_pose_into`) in one call."""
    pose_into(rot, pos, clip_rot, clip_pos, contacts, root_pos, root_yaw, phase, times, w,
              frames_rot, frames_pos, first, count, t0, frame_time, body_root, knot_u, stance,
              labels, True)
    source_pose_into(slot_rot, slot_pos, src_contacts, k, rows, held, rot, pos, contacts)

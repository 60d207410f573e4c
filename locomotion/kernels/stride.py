"""Analog speed as kernels: the input's magnitude slows a gait down continuously, by playing
its clip slower (cadence) and shortening its stride (stride warping), so planted feet stay
planted at any speed.

`analog_into` (stage 1, before the root motion) turns each character's input magnitude into
a speed scale per slot, sigma = target speed / the clip's own speed, in [SIGMA_MIN, 1]:
    without run   sigma = magnitude                     (magnitude x the clip's speed)
    with run      sigma = max(magnitude, floor)         floor = walk speed / the clip's speed
                                                        (1 for the walk and slower gaits)
The magnitude and the run button follow critically damped springs (HALFLIFE, as the blend
space's speed), so a change of input changes the gait smoothly; they snap to the input while
no scaled clip plays (standing: the first step starts at the right speed) and hold while the
input is in the deadzone (stopping is the machine's: the gait fading out keeps its speed).
A slot's cadence is sqrt(sigma) (times the character's play rate): its clip time and root
motion together; its stride is sigma / cadence. Slots that play no looping locomotion clip
(idle, a one-shot) keep sigma = 1; a blend-space state, which blends its members from the
walk's speed up, is slowed below the walk as a clip is (its cadence rounded: see
`analog_into`). The character's stride factor k is the
slots' strides by weight (1 for the unscaled): the root's ground step is scaled by it, and
the stride warp (after FK) scales each ankle's offset from the motion root along the
travel direction by the same k: with foot locking `stride_feet_into` moves the animated
foot (ankle and toe) by that shift, so the foot lock reads the shortened stride as the
animation and its one IK solve per leg carries it; without, `stride_warp_into` re-solves
the leg with the two-bone IK (the foot keeps its world rotation). A planted foot then
moves k x cadence x v back relative to the root while the root moves sigma x v =
k x cadence x v forward: it stays put. The stride only
shortens, so the legs always reach; the foot lock after it lowers the pelvis where a held
leg would not.

sigma = 1 (magnitude 1, or a clip faster than the walk with run held at full magnitude) is
exactly cadence 1 and stride 1: `analog_into` reports whether any row differs, and the
crowd skips the scaling and the warp when none does (bit-identical to a crowd without it);
rows with k = 1 are left untouched by the warp.
"""
import math

import numpy as np
from numba import njit, prange

from .chunks import all_rows, chunk_rows, num_chunks
from .foot_lock import _pole
from .ik import legs_ik_rows
from .refs import last_use
from .spring import h_rotate, spring_follow

HALFLIFE = 0.2        # s: the magnitude and the run button's springs
SIGMA_MIN = 0.1       # the slowest scale (cadence and stride 0.32 each)
CADENCE_STEPS = 32    # a blend source's cadences: multiples of 1/32
MIN_STEP_M = 1e-6     # a ground step shorter than this has no travel direction to warp along
# columns of the per-character analog state (N, A_COLUMNS)
A_MAG, A_MAG_VEL, A_RUN, A_RUN_VEL, A_SHARE = range(5)
A_COLUMNS = 5


@njit(cache=True, inline="always")
def _scaled(c, loop, clip_floor, src_ratio):
    """Whether a slot playing c (a clip, or blend source -2 - c) is slowed by the magnitude."""
    if c < -1:
        slowed = src_ratio[-2 - c] > 0.0
    else:
        slowed = c >= 0 and loop != 0 and clip_floor[c] > 0.0
    last_use(clip_floor, src_ratio)      # (not per branch: refs.py)
    return slowed


@njit(cache=True)
def _analog_rows(cadence, stride, analog, move, run, slot_clip, slot_loop, weight, play_rate,
                 clip_floor, src_ratio, deadzone, halflife, dt, slot_rate, scaled_rate, start,
                 stop):
    scaled = False
    for n in range(start, stop):
        single = slot_clip[n, 1] == -1
        share = 0.0
        for s in range(2):
            if _scaled(slot_clip[n, s], slot_loop[n, s], clip_floor, src_ratio):
                share += 1.0 if single else (weight[n] if s == 1 else 1.0 - weight[n])
        mag = min(math.hypot(move[n, 0], move[n, 1]), 1.0)
        want_run = 1.0 if run[n] else 0.0
        if mag <= deadzone:
            analog[n, A_MAG_VEL], analog[n, A_RUN_VEL] = 0.0, 0.0
        elif share == 0.0 or analog[n, A_SHARE] == 0.0:
            analog[n, A_MAG], analog[n, A_MAG_VEL] = mag, 0.0
            analog[n, A_RUN], analog[n, A_RUN_VEL] = want_run, 0.0
        else:
            analog[n, A_MAG], analog[n, A_MAG_VEL] = spring_follow(
                analog[n, A_MAG], analog[n, A_MAG_VEL], mag, halflife, dt)
            analog[n, A_RUN], analog[n, A_RUN_VEL] = spring_follow(
                analog[n, A_RUN], analog[n, A_RUN_VEL], want_run, halflife, dt)
        analog[n, A_SHARE] = share
        m, r = analog[n, A_MAG], min(max(analog[n, A_RUN], 0.0), 1.0)
        short = 0.0     # 1 - k: the slots' stride shortening by weight (k = 1 exactly if none)
        for s in range(2):
            c = slot_clip[n, s]
            cadence[n, s] = play_rate[n]
            if not _scaled(c, slot_loop[n, s], clip_floor, src_ratio):
                continue
            if c < -1:      # a blend source blends from the walk up: slowed below it
                walked = min(m * src_ratio[-2 - c], 1.0)
                sigma = max(walked + r * (1.0 - walked), SIGMA_MIN)
            else:
                sigma = max(m + r * max(clip_floor[c] - m, 0.0), SIGMA_MIN)
            if sigma >= 1.0:
                continue
            scaled = True
            pace = math.sqrt(sigma)
            if c < -1:
                pace = max(math.floor(pace * CADENCE_STEPS + 0.5), 1.0) / CADENCE_STEPS
            cadence[n, s] = play_rate[n] * pace
            w = 1.0 if single else (weight[n] if s == 1 else 1.0 - weight[n])
            short += w * (1.0 - sigma / pace)
        stride[n] = 1.0 - short
        for s in range(2):
            scaled_rate[n, s] = slot_rate[n, s] * cadence[n, s]
    return scaled


@njit(cache=True)
def analog_into(cadence, stride, analog, move, run, slot_clip, slot_loop, weight, play_rate,
                clip_floor, src_ratio, deadzone, halflife, dt, slot_rate, scaled_rate):
    """Per character the slots' rate factors cadence (N, 2) (cadence x play rate) and the
    stride factor (N,), the springs in analog (N, A_COLUMNS) advanced. clip_floor (C,) the
    sigma floor with run held of each clip, 0 for a clip that is not scaled; src_ratio (S,)
    per blend source the walk's speed over its slowest member's (0: not scaled), whose
    cadence is rounded to 1 / CADENCE_STEPS (a source steps its rows by groups of one
    rate) and its stride makes up the rest. weight (N,) slot 1's weight. Also the slots'
    rates (N, 2) times their cadences into scaled_rate (N, 2): the rates root motion plays
    at (for an unscaled row the play rate's product). Returns whether any character's sigma
    differs from 1."""
    return _analog_rows(cadence, stride, analog, move, run, slot_clip, slot_loop, weight,
                        play_rate, clip_floor, src_ratio, deadzone, halflife, dt, slot_rate,
                        scaled_rate, *all_rows(cadence.shape[0]))


@njit(cache=True, parallel=True)
def analog_into_par(cadence, stride, analog, move, run, slot_clip, slot_loop, weight, play_rate,
                    clip_floor, src_ratio, deadzone, halflife, dt, slot_rate, scaled_rate):
    """`analog_into` with the characters spread over threads."""
    n = cadence.shape[0]
    chunk_scaled = np.zeros(num_chunks(n), np.bool_)
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        chunk_scaled[c] = _analog_rows(cadence, stride, analog, move, run, slot_clip, slot_loop,
                                       weight, play_rate, clip_floor, src_ratio, deadzone,
                                       halflife, dt, slot_rate, scaled_rate, start, stop)
    return chunk_scaled.any()


@njit(cache=True)
def clip_pace_into(pace, cadence, weight, slot_clip):
    """Into pace (N,): the rate each character's clips play at this step, its slots'
    cadences (N, 2) by slot 1's weight (N,), slot 0's alone while slot 1 is empty (what the
    foot lock's landing and lifting times follow); numpy's arithmetic, operation for
    operation: c0 + w (c1 - c0)."""
    for n in range(pace.shape[0]):
        c0 = cadence[n, 0]
        pace[n] = c0 if slot_clip[n, 1] == -1 else c0 + weight[n] * (cadence[n, 1] - c0)


@njit(cache=True, inline="always")
def _travel(stride, delta, root_yaw, n):
    """Whether a row's stride is shortened, and its world travel direction (ux, uz)."""
    step = math.hypot(delta[n, 0], delta[n, 1])
    if stride[n] == 1.0 or step < MIN_STEP_M:
        return False, 0.0, 0.0
    ux, uz = h_rotate(root_yaw[n], delta[n, 0] / step, delta[n, 1] / step)
    return True, ux, uz


@njit(cache=True, inline="always")
def _shift(pos_ws, root_pos, n, ankle, k, ux, uz):
    """The ground shift (x, z) of a foot whose ankle's offset from the root along (ux, uz)
    is scaled by k."""
    along = ((pos_ws[n, ankle, 0] - root_pos[n, 0]) * ux
             + (pos_ws[n, ankle, 2] - root_pos[n, 2]) * uz)
    return (k - 1.0) * along * ux, (k - 1.0) * along * uz


@njit(cache=True)
def _warp_rows(rot_ls, pos_ls, rot_ws, pos_ws, stride, delta, root_pos, root_yaw, target,
               pole, foot_goal, foot_weight, reached, parents, legs, knee_axis, soften,
               min_rest, start, stop):
    for n in range(start, stop):
        warped, ux, uz = _travel(stride, delta, root_yaw, n)
        if not warped:
            continue
        for leg in range(legs.shape[0]):
            hip, knee, ankle = legs[leg, 0], legs[leg, 1], legs[leg, 2]
            sx, sz = _shift(pos_ws, root_pos, n, ankle, stride[n], ux, uz)
            target[n, leg, 0] = pos_ws[n, ankle, 0] + sx
            target[n, leg, 1] = pos_ws[n, ankle, 1]
            target[n, leg, 2] = pos_ws[n, ankle, 2] + sz
            for c in range(4):
                foot_goal[n, leg, c] = rot_ws[n, ankle, c]
            foot_weight[n, leg] = 1.0
            _pole(pole, pos_ws, rot_ws, knee_axis, n, leg, hip, knee, ankle)
        legs_ik_rows(rot_ls, rot_ws, pos_ws, reached, pos_ls, parents, target, pole,
                     foot_goal, foot_weight, legs, knee_axis, soften, min_rest, n, n + 1)


@njit(cache=True)
def stride_warp_into(rot_ls, pos_ls, rot_ws, pos_ws, stride, delta, root_pos, root_yaw,
                     target, pole, foot_goal, foot_weight, reached, parents, legs, knee_axis,
                     soften, min_rest):
    """Shorten the strides of N posed characters in place (local and world pose, after FK):
    each ankle's offset from the motion root (root_pos (N, 3)) along the travel direction
    (the ground step delta (N, 3) in the root's frame, turned by root_yaw) scaled by
    stride (N,), the legs re-solved by two-bone IK. target, pole, foot_goal, foot_weight,
    reached: the IK's scratch rows (N, L, ...); legs (L, 4) int32 (hip, knee, ankle, stop).
    Without foot locking only: with it `stride_feet_into` moves the feet and the foot lock's
    IK carries them."""
    _warp_rows(rot_ls, pos_ls, rot_ws, pos_ws, stride, delta, root_pos, root_yaw, target,
               pole, foot_goal, foot_weight, reached, parents, legs, knee_axis, soften,
               min_rest, *all_rows(rot_ls.shape[0]))


@njit(cache=True, parallel=True)
def stride_warp_into_par(rot_ls, pos_ls, rot_ws, pos_ws, stride, delta, root_pos, root_yaw,
                         target, pole, foot_goal, foot_weight, reached, parents, legs,
                         knee_axis, soften, min_rest):
    """`stride_warp_into` with the characters spread over threads."""
    n = rot_ls.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _warp_rows(rot_ls, pos_ls, rot_ws, pos_ws, stride, delta, root_pos, root_yaw, target,
                   pole, foot_goal, foot_weight, reached, parents, legs, knee_axis, soften,
                   min_rest, start, stop)


@njit(cache=True)
def _feet_rows(pos_ws, shift, stride, delta, root_pos, root_yaw, legs, toes, start, stop):
    for n in range(start, stop):
        for leg in range(legs.shape[0]):
            shift[n, leg, 0], shift[n, leg, 1] = 0.0, 0.0
        warped, ux, uz = _travel(stride, delta, root_yaw, n)
        if not warped:
            continue
        for leg in range(legs.shape[0]):
            sx, sz = _shift(pos_ws, root_pos, n, legs[leg, 2], stride[n], ux, uz)
            ankle, toe = legs[leg, 2], toes[leg]
            pos_ws[n, ankle, 0] += sx
            pos_ws[n, ankle, 2] += sz
            pos_ws[n, toe, 0] += sx
            pos_ws[n, toe, 2] += sz
            shift[n, leg, 0], shift[n, leg, 1] = sx, sz


@njit(cache=True)
def stride_feet_into(pos_ws, shift, stride, delta, root_pos, root_yaw, legs, toes):
    """The stride warp with foot locking: only the animated feet move (each ankle and toe
    world point (N, J, 3) by its shift, as `stride_warp_into` moves the ankle), so the foot
    lock reads them as the animation and its one IK solve per leg carries them (from the
    ankles back where FK has them: `foot_lock_into`'s stride_off). shift (N, L, 2): out, the
    feet's ground shifts (x, z), 0 where the stride is not shortened; toes (L,)."""
    _feet_rows(pos_ws, shift, stride, delta, root_pos, root_yaw, legs, toes,
               *all_rows(pos_ws.shape[0]))


@njit(cache=True, parallel=True)
def stride_feet_into_par(pos_ws, shift, stride, delta, root_pos, root_yaw, legs, toes):
    """`stride_feet_into` with the characters spread over threads."""
    n = pos_ws.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _feet_rows(pos_ws, shift, stride, delta, root_pos, root_yaw, legs, toes, start, stop)

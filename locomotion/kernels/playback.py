"""Playback as kernels: the per-character bookkeeping of the controller (steering, the compiled
state machine, pending switches and their sync points, crossfades, loops) over columns of N
characters, so a step is a fixed, short list of kernel calls whatever N is.

The helpers are ordinary njit functions, which LLVM inlines: numba's own inlining
(inline="always") of this many helpers into decide's rows took about 40 % of its compile
time and changed neither its speed nor its bits.

Tables (shared, frozen; built by control/store.py and control/machine.py):
  ct (C, C_COLUMNS)    per clip: frame time, duration, cycle, seamless, locomotion, blend
                       windows (MARKS), gait phase keys (R lift, L lift, next R lift),
                       travel direction, and where its foot plants lie in `downs`
  downs (D,)           every clip's foot-plant times
  st (X, S_COLUMNS)    transition settings: mode, duration (WINDOW: the clips' blend
                       windows), curve, sync, halflife; rows 0..T-1 the machine's
                       transitions, then the loop's, the queue's and the seam's (the loop
                       inertialized: a clip without a full stride loops by a jump whose
                       difference decays, since no crossfade can hide it)
  tr (T, TR_COLUMNS)   per transition: target state, required and forbidden condition bits,
                       settings row, from "*" (which waits for a one-shot's blend window);
                       tr_from (T, states) the source-state mask; tr_min (T,)
  param (P, PT_COLUMNS) per user parameter (a column of the characters' `params`): its
                       condition bit (-1: unused), trigger flag, default; cmp (Q,
                       CMP_COLUMNS) per comparison: parameter column, op, threshold, bit
  state_clip (states,) what plays a state (clip index, blend-source code, or EMPTY when the
                       library cannot play it); state_steer (states,) STEER_MOVE / _FACING;
                       state_loop (states,) 0 for a one-shot
  steering (STEERING_COLUMNS,) deadzone, turn enter / exit angles, max rate, halflife
A blend-space source s (slot code -2 - s) is read through src_f (S, Kmax, F_COLUMNS) per
member (travel direction, lift phases, blend-window marks in phase, synchronised flag, stance
starts, bank clip of the member), src_seg (S, Kmax, M) segment durations, src_period (S,)
and the character's weights src_w (N, S, Kmax).

The queue pseudo-state is id `len(state_clip)`.
"""
import math

import numpy as np
from numba import njit, prange

from .chunks import all_rows, chunk_rows, num_chunks
from .refs import last_use
from .spring import smoothstep, spring_follow, wrap_angle

EMPTY = -1
OVERLAP, ENDPOSE, INERTIALIZE = 0, 1, 2
LINEAR, SMOOTH = 0, 1
SYNC_NONE, SYNC_PHASE, SYNC_FOOT, SYNC_WINDOW = 0, 1, 2, 3
WINDOW = -1.0                       # duration "window"
PLAY_FADE = -2.0                    # duration of `play`: the character's play_fade
STEER_MOVE, STEER_FACING, STEER_CLIP = 0, 1, 2
MARKS = ("begin", "blend_end", "blend_begin", "end")

# clip table columns
(C_FRAME_TIME, C_DURATION, C_CYCLE_BEGIN, C_CYCLE_END, C_SEAMLESS, C_LOCOMOTION, C_BEGIN,
 C_BLEND_END, C_BLEND_BEGIN, C_END, C_HAS_PHASE, C_R0, C_L0, C_R1, C_DIRECTION, C_DOWNS_AT,
 C_DOWNS_N, C_LOOPABLE) = range(18)
C_COLUMNS = 18
# settings columns
S_MODE, S_DURATION, S_CURVE, S_SYNC, S_HALFLIFE = range(5)
S_COLUMNS = 5
# transition columns
TR_TARGET, TR_REQUIRE, TR_FORBID, TR_SETTINGS, TR_WILD = range(5)
TR_COLUMNS = 5
# parameter and comparison columns; comparison ops in machine.COMPARISONS order
PT_BIT, PT_TRIGGER, PT_DEFAULT = range(3)
PT_COLUMNS = 3
CMP_PARAM, CMP_OP, CMP_VALUE, CMP_BIT = range(4)
CMP_COLUMNS = 4
OP_LT, OP_LE, OP_GT, OP_GE, OP_EQ, OP_NE = range(6)
# steering columns
ST_DEADZONE, ST_TURN_ENTER, ST_TURN_EXIT, ST_MAX_RATE, ST_HALFLIFE = range(5)
STEERING_COLUMNS = 5
# blend-source member columns
(F_DIRECTION, F_LIFT_R, F_LIFT_L, F_HAS_LIFTS, F_BEGIN, F_BLEND_END, F_BLEND_BEGIN, F_END,
 F_SYNCED, F_STANCE_L, F_KNOWN_L, F_STANCE_R, F_KNOWN_R, F_CLIP) = range(14)
F_COLUMNS = 14
# switch decisions (go)
GO_NONE, GO_PENDING, GO_LOOP = 0, 1, 2

# condition bits, in machine.CONDITIONS order
(B_MOVING, B_RUN, B_FACING_LOCKED, B_TURN_LEFT, B_TURN_RIGHT, B_ALIGNED, B_MOVE_FORWARD,
 B_MOVE_LEFT, B_MOVE_RIGHT, B_MOVE_BACK, B_CLIP_DONE, B_TURN_LEFT_90, B_TURN_RIGHT_90,
 B_TURN_LEFT_180, B_TURN_RIGHT_180) = range(15)
TURN_90 = math.radians(60.0)      # heading errors beyond this turn on the spot from standing
# beyond this a 180 turn (standing, or a pivot moving): a degree past 135, so a diagonal
# input (keys or a pad's, exactly 135 off) steers, the same at every step rate
TURN_180 = math.radians(136.0)
REVERSE_TIE = math.radians(10.0)  # this close to straight back, the side is not the error's
TURNING_RATE = 0.2                # rad/s: a heading turning faster keeps its side
TURN_SCALE = (0.5, 1.4)           # a clip-steered turn is scaled to the input within these
MIN_CLIP_TURN = 0.5               # rad: a clip turning less is not scaled


# ---------------------------------------------------------------- what a slot plays
@njit(cache=True, error_model="numpy")
def _window_clip(c, n, src_f, src_w):
    """The clip whose blend windows time a "window" transition: a source's heaviest member."""
    clip = c
    if c < 0:
        s = -2 - c
        best, k_best = -1.0, 0
        for k in range(src_w.shape[2]):
            if src_w[n, s, k] > best:
                best, k_best = src_w[n, s, k], k
        clip = int(src_f[s, k_best, F_CLIP])
    last_use(src_f, src_w)
    return clip


@njit(cache=True, error_model="numpy")
def _mark(c, k, n, ct, src_f, src_w):
    """Blend-window mark k (MARKS order) of what a slot plays: a source's is that of its
    heaviest synchronised member, in phase."""
    if c >= 0:
        mark = ct[c, C_BEGIN + k]
    else:
        s = -2 - c
        best, k_best = -1.0, 0
        for j in range(src_w.shape[2]):
            w = src_w[n, s, j] * src_f[s, j, F_SYNCED]
            if w > best:
                best, k_best = w, j
        mark = src_f[s, k_best, F_BEGIN + k]
    last_use(ct, src_f, src_w)
    return mark


@njit(cache=True, error_model="numpy")
def _cycle(c, ct, src_period):
    if c >= 0:
        b, e = ct[c, C_CYCLE_BEGIN], ct[c, C_CYCLE_END]
    else:
        b, e = 0.0, src_period[-2 - c]
    last_use(ct, src_period)
    return b, e


@njit(cache=True, error_model="numpy")
def _seamless(c, ct):
    seamless = c < 0 or ct[c, C_SEAMLESS] != 0.0
    last_use(ct)
    return seamless


@njit(cache=True, error_model="numpy")
def _locomotion(c, ct):
    locomotion = c < 0 or ct[c, C_LOCOMOTION] != 0.0
    last_use(ct)
    return locomotion


@njit(cache=True, error_model="numpy")
def _direction(c, n, ct, src_f, src_w):
    if c >= 0:
        d = ct[c, C_DIRECTION]
    else:
        s, d = -2 - c, 0.0
        for k in range(src_w.shape[2]):
            d += src_w[n, s, k] * src_f[s, k, F_DIRECTION]
    last_use(ct, src_f, src_w)
    return d


@njit(cache=True, error_model="numpy")
def _phase_keys(c, n, ct, src_f, src_w, src_period):
    """(ok, R lift, L lift, next R lift) of the stride: a source's blended one."""
    if c >= 0:
        ok, r0, l0, r1 = ct[c, C_HAS_PHASE] != 0.0, ct[c, C_R0], ct[c, C_L0], ct[c, C_R1]
    else:
        s = -2 - c
        total, r, left = 0.0, 0.0, 0.0
        for k in range(src_w.shape[2]):
            w = src_w[n, s, k] * src_f[s, k, F_HAS_LIFTS]
            total += w
            r += w * src_f[s, k, F_LIFT_R]
            left += w * src_f[s, k, F_LIFT_L]
        # no branch on total: callers branch on ok, and a branch here kept the reference
        # counts (refs.py); no lifts (total 0) gives NaN keys, not ok
        ok = not total <= 0.0
        r, left, period = r / total, left / total, src_period[s]
        r0, l0, r1 = r, r + (left - r) % period, r + period
    last_use(ct, src_f, src_w, src_period)
    return ok, r0, l0, r1


@njit(cache=True, error_model="numpy")
def _seconds_per_unit(c, n, phase, src_f, src_w, src_seg):
    """Seconds one unit of slot time lasts: 1 for a clip, the blended duration of the
    current segment for a source (whose slot time is its phase)."""
    spu = 1.0
    if c < 0:
        s = -2 - c
        seg = min(max(int(phase), 0), src_seg.shape[2] - 1)
        total, acc = 0.0, 0.0
        for k in range(src_w.shape[2]):
            w = src_w[n, s, k] * src_f[s, k, F_SYNCED]
            total += w
            acc += w * src_seg[s, k, seg]
        if total > 0.0:
            spu = acc / total
    last_use(src_f, src_w, src_seg)
    return spu


@njit(cache=True, error_model="numpy")
def _source_down(s, n, foot, src_f, src_w, src_period):
    """(ok, phase) of a source's blended foot plant (foot 0 left, 1 right)."""
    total, acc = 0.0, 0.0
    for k in range(src_w.shape[2]):
        w = src_w[n, s, k] * src_f[s, k, F_KNOWN_L + 2 * foot]
        total += w
        acc += w * src_f[s, k, F_STANCE_L + 2 * foot]
    ok, phase = False, 0.0
    if not total <= 0.0:
        ok, phase = True, (acc / total) % src_period[s]
    last_use(src_f, src_w, src_period)
    return ok, phase


# ---------------------------------------------------------------- transition timing
@njit(cache=True, error_model="numpy")
def fade_weight(duration, curve, w_start, elapsed):
    """Monotone w_start -> 1 over the duration, linear or smoothstep."""
    if duration <= 0.0:
        return 1.0
    u = min(1.0, max(0.0, elapsed / duration))
    return w_start + (1.0 - w_start) * (u if curve == LINEAR else smoothstep(u))


@njit(cache=True, error_model="numpy")
def window_duration(prev, nxt, ct):
    """Overlap window from the blend windows: the previous clip's [blend_begin, end], no
    longer than the next clip's [begin, blend_end]."""
    a = ct[prev, C_END] - ct[prev, C_BLEND_BEGIN]
    b = ct[nxt, C_BLEND_END] - ct[nxt, C_BEGIN]
    return max(0.0, min(a, b) if b > 0.0 else a)


@njit(cache=True, error_model="numpy")
def gait_phase(r0, l0, r1, t):
    """Phase in [0, 1) of time t: 0 at a right-foot lift, 0.5 at the left lift."""
    u = (t - r0) % (r1 - r0) + r0
    return 0.5 * (u - r0) / (l0 - r0) if u < l0 else 0.5 + 0.5 * (u - l0) / (r1 - l0)


@njit(cache=True, error_model="numpy")
def time_at_phase(r0, l0, r1, phase):
    return r0 + 2.0 * phase * (l0 - r0) if phase < 0.5 else l0 + 2.0 * (phase - 0.5) * (r1 - l0)


@njit(cache=True, error_model="numpy")
def crossed(t0, t1, mark, wrap, begin, end):
    """(ok, how long ago): whether time moving t0 -> t1 in one step passed `mark`; with
    `wrap` the step may have wrapped from the cycle's end to its begin."""
    if t1 >= t0 or not wrap:
        return t0 < mark <= t1, t1 - mark
    if t0 < mark <= end:
        return True, (end - mark) + (t1 - begin)
    if begin <= mark <= t1:
        return True, t1 - mark
    return False, 0.0


@njit(cache=True, error_model="numpy")
def loop_mark(begin, end, duration, window):
    """(leave_at, enter_at) for a clip connected to itself with a crossfade of `window` s:
    both instances play the same gait phase during the blend, centred as the frames allow."""
    a = max(0.0, min(max(0.5 * window, window - (duration - end)), begin))
    return end - a, begin - a


@njit(cache=True, error_model="numpy")
def _loop_settings(c, ct, loop_set):
    """The loop's settings row for clip c: the seam's (inertialized) for a clip that cannot
    loop by crossfade."""
    loopable = ct[c, C_LOOPABLE] != 0.0
    return loop_set if loopable else loop_set + 2


@njit(cache=True, error_model="numpy")
def _loop_window(c, ct, st, loop_set):
    window = 0.0
    if st[loop_set, S_MODE] != INERTIALIZE:
        window = st[loop_set, S_DURATION]
        if window == WINDOW:
            window = window_duration(c, c, ct)
    last_use(ct, st)
    return window


# ---------------------------------------------------------------- steering and conditions
@njit(cache=True, error_model="numpy")
def _sector(mx, mz, reference):
    """0 forward, 1 left, 2 right, 3 back: where a move points relative to a heading."""
    rel = wrap_angle(math.atan2(mx, mz) - reference)
    if abs(rel) <= 0.25 * math.pi:
        return 0
    if abs(rel) >= 0.75 * math.pi:
        return 3
    return 1 if rel > 0.0 else 2


@njit(cache=True, error_model="numpy")
def turn_side(rate, left_down, right_down):
    """+1 (left) or -1: the way to turn for an input straight back. A heading already turning
    keeps turning its way; else the foot in contact decides (the free foot opens the turn:
    the right foot alone down turns left, the left alone right); both or neither: left."""
    if abs(rate) > TURNING_RATE:
        return 1.0 if rate > 0.0 else -1.0
    if left_down and not right_down:
        return -1.0
    return 1.0


@njit(cache=True, error_model="numpy")
def sided(err, side):
    """A heading error, its sign `side`'s within REVERSE_TIE of straight back."""
    if abs(err) > math.pi - REVERSE_TIE:
        return side * abs(err)
    return err


@njit(cache=True, error_model="numpy")
def turn_error(mx, mz, heading, travel, side):
    """How far the input turns from the travel direction (the heading plus the clip's
    `travel`), as the steering turns, `side`'s way for an input straight back."""
    return sided(wrap_angle(math.atan2(mx, mz) - heading - travel), side)


@njit(cache=True, error_model="numpy")
def turn_share(err, clip_turn):
    """The share of its clip's turn a clip-steered state turns the heading by: the turn asked
    for over the clip's, within TURN_SCALE (1: a clip that barely turns, or the other way)."""
    if abs(clip_turn) < MIN_CLIP_TURN or err * clip_turn <= 0.0:
        return 1.0
    return min(max(err / clip_turn, TURN_SCALE[0]), TURN_SCALE[1])


@njit(cache=True, error_model="numpy")
def conditions(mx, mz, run, facing, heading, steering, clip_done, travel=0.0, side=1.0,
               rate=0.0):
    """The machine's condition bits from the input and heading (facing NaN: not locked).
    The turns compare the input with the travel direction (`turn_error`); a turn is never the
    side opposite to the heading's `rate` of turn."""
    moving = math.hypot(mx, mz) > steering[ST_DEADZONE]
    locked = not math.isnan(facing)
    err = turn_error(mx, mz, heading, travel, side) if moving else 0.0
    sector = _sector(mx, mz, facing if locked else heading) if moving else 0
    bits = 0
    if moving:
        bits |= 1 << B_MOVING
        if err > steering[ST_TURN_ENTER] and rate > -TURNING_RATE:
            bits |= 1 << B_TURN_LEFT
        if err < -steering[ST_TURN_ENTER] and rate < TURNING_RATE:
            bits |= 1 << B_TURN_RIGHT
        if abs(err) > TURN_180:
            bits |= 1 << (B_TURN_LEFT_180 if err > 0.0 else B_TURN_RIGHT_180)
        elif abs(err) > TURN_90:
            bits |= 1 << (B_TURN_LEFT_90 if err > 0.0 else B_TURN_RIGHT_90)
        bits |= 1 << (B_MOVE_FORWARD + sector)
    if run:
        bits |= 1 << B_RUN
    if locked:
        bits |= 1 << B_FACING_LOCKED
    if abs(err) < steering[ST_TURN_EXIT]:
        bits |= 1 << B_ALIGNED
    if clip_done:
        bits |= 1 << B_CLIP_DONE
    return bits


@njit(cache=True, error_model="numpy")
def _compare(x, op, value):
    if op == OP_LT:
        return x < value
    if op == OP_LE:
        return x <= value
    if op == OP_GT:
        return x > value
    if op == OP_GE:
        return x >= value
    if op == OP_EQ:
        return x == value
    return x != value


@njit(cache=True, error_model="numpy")
def parameter_bits(n, params, param, cmp):
    """The condition bits of character n's parameters (set when non-zero) and comparisons."""
    bits = 0
    for p in range(param.shape[0]):
        b = int(param[p, PT_BIT])
        if b >= 0 and params[n, p] != 0.0:
            bits |= 1 << b
    for q in range(cmp.shape[0]):
        if _compare(params[n, int(cmp[q, CMP_PARAM])], int(cmp[q, CMP_OP]), cmp[q, CMP_VALUE]):
            bits |= 1 << int(cmp[q, CMP_BIT])
    return bits


@njit(cache=True, error_model="numpy")
def heading_step(error, rate, halflife, max_rate, dt):
    """(heading change, new turn rate) over dt: a critically damped spring pulls the heading
    onto the target `error` rad ahead, its rate capped at max_rate."""
    delta, rate = spring_follow(0.0, rate, error, halflife, dt)
    limit = max_rate * dt
    return max(-limit, min(limit, delta)), max(-max_rate, min(max_rate, rate))


@njit(cache=True, error_model="numpy")
def desired_heading(mx, mz, facing, steer, heading, travel, steering):
    """The held facing (a "facing" state with one given), the move direction less the clip's
    travel direction, or with no input the current heading (the turn winds down)."""
    deadzone = steering[ST_DEADZONE]
    last_use(steering)
    if steer == STEER_FACING and not math.isnan(facing):
        return facing
    if math.hypot(mx, mz) > deadzone:
        return math.atan2(mx, mz) - travel
    return heading


# ---------------------------------------------------------------- slots
@njit(cache=True, error_model="numpy")
def dominant(n, slot_clip, weight):
    # no branch: a caller branching on a branchy helper's result keeps its reference counts
    return int((slot_clip[n, 1] != EMPTY) & (weight[n] >= 0.5))


@njit(cache=True, error_model="numpy")
def _set_slot(n, s, c, t, loop, rate, slot_clip, slot_time, slot_loop, slot_rate, last_times):
    slot_clip[n, s], slot_time[n, s], slot_loop[n, s], slot_rate[n, s] = c, t, loop, rate
    last_times[n, s, 0], last_times[n, s, 1] = t, t


@njit(cache=True, error_model="numpy")
def _clear_slot1(n, slot_clip, weight, fade):
    slot_clip[n, 1] = EMPTY
    weight[n] = 0.0
    fade[n, 0] = 0.0


@njit(cache=True, error_model="numpy")
def _promote_slot1(n, slot_clip, slot_time, slot_loop, slot_rate, last_times, weight, fade):
    """Slot 1's clip, time, loop and rate move into slot 0; slot 1 empties."""
    slot_clip[n, 0], slot_time[n, 0] = slot_clip[n, 1], slot_time[n, 1]
    slot_loop[n, 0], slot_rate[n, 0] = slot_loop[n, 1], slot_rate[n, 1]
    last_times[n, 0, 0], last_times[n, 0, 1] = last_times[n, 1, 0], last_times[n, 1, 1]
    _clear_slot1(n, slot_clip, weight, fade)


@njit(cache=True, error_model="numpy")
def _swap_slots(n, slot_clip, slot_time, slot_loop, slot_rate, last_times):
    slot_clip[n, 0], slot_clip[n, 1] = slot_clip[n, 1], slot_clip[n, 0]
    slot_time[n, 0], slot_time[n, 1] = slot_time[n, 1], slot_time[n, 0]
    slot_loop[n, 0], slot_loop[n, 1] = slot_loop[n, 1], slot_loop[n, 0]
    slot_rate[n, 0], slot_rate[n, 1] = slot_rate[n, 1], slot_rate[n, 0]
    for k in range(2):
        last_times[n, 0, k], last_times[n, 1, k] = last_times[n, 1, k], last_times[n, 0, k]


# ---------------------------------------------------------------- stage 2-4a: decide
@njit(cache=True, error_model="numpy")
def _decide_rows(go, go_late, go_entry, prep, state, time_in_state, resume, pend, pend_armed,
                queue, queue_head, queue_len, conds_out, heading_step_out, heading_rate, fade,
                slot_clip, slot_time, slot_loop, weight, last_times, root_yaw, move, run, facing,
                ct, downs, st, tr, tr_from, tr_min, state_clip, state_steer, steering,
                src_f, src_w, src_seg, src_period, params, param, cmp, state_loop, latch, cut,
                cancel, contacts, last_delta, clip_turn, turn_scale, dt, start, stop):
    """Characters [start, stop) of `decide_into`; how many of them prepare a blend source."""
    queue_state = state_clip.shape[0]
    preps = 0
    for n in range(start, stop):
        go[n], prep[n] = GO_NONE, -1
        c0 = slot_clip[n, 0]
        s_now = state[n]
        done = (slot_loop[n, 0] == 0
                and slot_time[n, 0] >= _mark(c0, 2, n, ct, src_f, src_w))   # blend_begin
        if cancel[n] and s_now < queue_state and state_loop[s_now] == 0:
            done = True     # a cancelled one-shot state ends now
        travel = _direction(c0, n, ct, src_f, src_w)
        if slot_clip[n, 1] != EMPTY:
            d1 = _direction(slot_clip[n, 1], n, ct, src_f, src_w)
            travel += weight[n] * wrap_angle(d1 - travel)
        side = turn_side(heading_rate[n], contacts[n, 0], contacts[n, 1])
        bits = conditions(move[n, 0], move[n, 1], run[n], facing[n], root_yaw[n], steering, done,
                          travel, side, heading_rate[n])
        bits |= parameter_bits(n, params, param, cmp)
        conds_out[n] = bits
        if s_now == queue_state:
            heading_step_out[n], heading_rate[n] = math.nan, 0.0  # a queued clip turns as recorded
        elif state_steer[s_now] == STEER_CLIP:
            # the clip turns the heading; the steering takes over at the clip's rate of turn
            heading_step_out[n], heading_rate[n] = math.nan, last_delta[n, 2] / dt
        else:
            target = desired_heading(move[n, 0], move[n, 1], facing[n], state_steer[s_now],
                                     root_yaw[n], travel, steering)
            heading_step_out[n], heading_rate[n] = heading_step(
                sided(wrap_angle(target - root_yaw[n]), side), heading_rate[n],
                steering[ST_HALFLIFE], steering[ST_MAX_RATE], dt)
        _machine(n, bits, state, time_in_state, resume, pend, pend_armed, queue, queue_head,
                 queue_len, st, tr, tr_from, tr_min, state_clip, state_loop, params, param,
                 latch, cut, cancel)
        if (pend[n, 0] and pend[n, 1] != s_now and pend[n, 1] < queue_state
                and state_steer[pend[n, 1]] == STEER_CLIP and pend[n, 2] >= 0):
            turn_scale[n] = turn_share(turn_error(move[n, 0], move[n, 1], root_yaw[n], travel,
                                                  side), clip_turn[pend[n, 2]])
        if pend[n, 0]:
            ok, excess = _sync_excess(n, pend, pend_armed, slot_clip, slot_time, slot_loop,
                                      weight, last_times, ct, downs, st, src_f, src_w, src_seg,
                                      src_period)
            pend_armed[n] = 1
            if ok:
                go[n], go_late[n], latch[n] = GO_PENDING, excess, 0
                c = pend[n, 2]
                if c <= -2 and slot_clip[n, 0] != c and slot_clip[n, 1] != c:
                    prep[n] = -2 - c
                    preps += 1
                continue
        _loop_due(n, go, go_late, go_entry, fade, slot_clip, slot_time, slot_loop, last_times,
                  ct, st, tr.shape[0])
    return preps


@njit(cache=True)
def decide_into(go, go_late, go_entry, prep, state, time_in_state, resume, pend, pend_armed,
                queue, queue_head, queue_len, conds_out, heading_step_out, heading_rate, fade,
                slot_clip, slot_time, slot_loop, weight, last_times, root_yaw, move, run, facing,
                ct, downs, st, tr, tr_from, tr_min, state_clip, state_steer, steering,
                src_f, src_w, src_seg, src_period, params, param, cmp, state_loop, latch, cut,
                cancel, contacts, last_delta, clip_turn, turn_scale, dt):
    """Per character: steer (heading step and rate), the condition bits, the state machine's
    request (or the queue's), and whether a switch starts this step: go (GO_PENDING: the
    pending request's sync point passed go_late s ago; GO_LOOP: the clip is connected to
    itself, entering at go_entry) and prep (blend source to prepare, else -1).
    pend (N, 5) int: active, state, clip, settings row, loop; pend_armed (N,): clip time has
    passed since the request. params (N, P) the user parameters (triggers consumed here by
    the transition they fire); latch (N,) a trigger's request stays pending until it
    starts; cut (N,) `play`: the queued clip starts now; cancel (N,) `cancel`: the queue
    and one-shots end, the machine's state returns; contacts (N, 2) the feet down (left,
    right) last step, which pick the side of a turn for an input straight back; last_delta
    (N, 3) the last root step, whose turn a state steered by its clip hands to the steering;
    clip_turn (C,) each clip's whole turn; turn_scale (N,) set when a state steered by its
    clip is asked for: the share of its clip's turn that makes the turn the input's.
    Returns how many characters prepare a blend source (prep >= 0)."""
    return _decide_rows(go, go_late, go_entry, prep, state, time_in_state, resume, pend, pend_armed,
                        queue, queue_head, queue_len, conds_out, heading_step_out, heading_rate,
                        fade, slot_clip, slot_time, slot_loop, weight, last_times, root_yaw, move,
                        run, facing, ct, downs, st, tr, tr_from, tr_min, state_clip, state_steer,
                        steering, src_f, src_w, src_seg, src_period, params, param, cmp, state_loop,
                        latch, cut, cancel, contacts, last_delta, clip_turn, turn_scale, dt,
                        *all_rows(go.shape[0]))


@njit(cache=True, parallel=True)
def decide_into_par(go, go_late, go_entry, prep, state, time_in_state, resume, pend, pend_armed,
                queue, queue_head, queue_len, conds_out, heading_step_out, heading_rate, fade,
                slot_clip, slot_time, slot_loop, weight, last_times, root_yaw, move, run, facing,
                ct, downs, st, tr, tr_from, tr_min, state_clip, state_steer, steering,
                src_f, src_w, src_seg, src_period, params, param, cmp, state_loop, latch, cut,
                cancel, contacts, last_delta, clip_turn, turn_scale, dt):
    """`decide_into` over characters in parallel (rows are independent)."""
    n = go.shape[0]
    preps = 0
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        preps += _decide_rows(go, go_late, go_entry, prep, state, time_in_state, resume, pend,
                              pend_armed, queue, queue_head, queue_len, conds_out, heading_step_out,
                              heading_rate, fade, slot_clip, slot_time, slot_loop, weight,
                              last_times, root_yaw, move, run, facing, ct, downs, st, tr, tr_from,
                              tr_min, state_clip, state_steer, steering, src_f, src_w, src_seg,
                              src_period, params, param, cmp, state_loop, latch, cut, cancel,
                              contacts, last_delta, clip_turn, turn_scale, dt, start, stop)
    return preps


@njit(cache=True)
def decide_switch_into(go, go_late, go_entry, prep, state, time_in_state, resume, pend,
                       pend_armed, queue, queue_head, queue_len, conds_out, heading_step_out,
                       heading_rate, fade, slot_clip, slot_time, slot_loop, weight, last_times,
                       root_yaw, move, run, facing, ct, downs, st, tr, tr_from, tr_min,
                       state_clip, state_steer, steering, src_f, src_w, src_seg, src_period,
                       params, param, cmp, state_loop, latch, cut, cancel, contacts, last_delta,
                       clip_turn, turn_scale, dt, triggers, rec, enter_src, changed, prev_state,
                       fade_curve, slot_rate, loop_set, play_fade):
    """`decide_into`, then the trigger columns (triggers (G,)) no transition took dropped,
    then `switch_into` unless some character prepares a blend source first (the crowd
    prepares it, then switches): how many characters switch, or -1 for that. For a crowd
    stepped serially (a Controller): numba checks and unboxes each array once, not twice."""
    n = go.shape[0]
    start, stop = all_rows(n)
    preps = _decide_rows(go, go_late, go_entry, prep, state, time_in_state, resume, pend,
                         pend_armed, queue, queue_head, queue_len, conds_out, heading_step_out,
                         heading_rate, fade, slot_clip, slot_time, slot_loop, weight,
                         last_times, root_yaw, move, run, facing, ct, downs, st, tr, tr_from,
                         tr_min, state_clip, state_steer, steering, src_f, src_w, src_seg,
                         src_period, params, param, cmp, state_loop, latch, cut, cancel,
                         contacts, last_delta, clip_turn, turn_scale, dt, start, stop)
    for r in range(n):
        for c in triggers:
            params[r, c] = 0.0
    if preps:
        return -1
    return _switch_rows(rec, enter_src, changed, prev_state, go, go_late, go_entry, state,
                        time_in_state, pend, fade, fade_curve, slot_clip, slot_time, slot_loop,
                        slot_rate, weight, last_times, ct, st, src_f, src_w, src_seg,
                        src_period, loop_set, play_fade, start, stop)


@njit(cache=True, error_model="numpy")
def _request(n, pend, pend_armed, state, clip, settings, loop):
    """Ask for a switch (replacing a different pending one); armed once time has passed."""
    if not (pend[n, 0] and pend[n, 1] == state and pend[n, 2] == clip):
        pend[n, 0], pend[n, 1], pend[n, 2], pend[n, 3], pend[n, 4] = 1, state, clip, settings, loop
        pend_armed[n] = 0
    last_use(pend, pend_armed)


@njit(cache=True, error_model="numpy")
def _pop(n, queue, queue_head, queue_len):
    c = queue[n, queue_head[n]]
    queue_head[n] = (queue_head[n] + 1) % queue.shape[1]
    queue_len[n] -= 1
    return c


@njit(cache=True, error_model="numpy")
def choose(s_now, bits, time_in_state, tr, tr_from, tr_min, state_clip, state_loop):
    """The first transition from s_now whose target the library can play and whose
    conditions hold, or -1 (none, or it leads to s_now: stay). A one-shot state leaves by
    a "*" transition only once its clip is done."""
    waiting = state_loop[s_now] == 0 and (bits >> B_CLIP_DONE) & 1 == 0
    chosen = -1
    for t in range(tr.shape[0]):
        target = tr[t, TR_TARGET]
        if not tr_from[t, s_now] or state_clip[target] == EMPTY or (waiting and tr[t, TR_WILD]):
            continue
        if (time_in_state >= tr_min[t] and (bits & tr[t, TR_REQUIRE]) == tr[t, TR_REQUIRE]
                and (bits & tr[t, TR_FORBID]) == 0):
            if target != s_now:
                chosen = t
            break
    last_use(tr, tr_from, tr_min, state_clip, state_loop)
    return chosen


@njit(cache=True, error_model="numpy")
def _machine(n, bits, state, time_in_state, resume, pend, pend_armed, queue, queue_head,
             queue_len, st, tr, tr_from, tr_min, state_clip, state_loop, params, param, latch,
             cut, cancel):
    """Stage 3: `cancel` and `play` first, then queued clips (input is ignored meanwhile),
    else the machine's rules."""
    queue_state, queue_set = state_clip.shape[0], tr.shape[0] + 1
    play_set, cancel_set = tr.shape[0] + 3, tr.shape[0] + 4
    s_now = state[n]
    cancelled = False
    if cancel[n]:
        cancel[n] = 0
        cancelled = s_now == queue_state or (pend[n, 0] and pend[n, 1] == queue_state)
        queue_len[n] = 0
        if cancelled:
            r = resume[n]
            pend[n, 0], pend[n, 1], pend[n, 2], pend[n, 3], pend[n, 4] = (
                1, r, state_clip[r], cancel_set, state_loop[r])
            pend_armed[n], latch[n] = 0, 0
    # one exit, an if/elif chain: the arrays' references end in one place (refs.py)
    if cancelled:
        pass
    elif cut[n]:
        cut[n] = 0
        if s_now != queue_state and state_loop[s_now] != 0:   # a one-shot is not resumed
            resume[n] = s_now
        pend[n, 0], pend[n, 1], pend[n, 2], pend[n, 3], pend[n, 4] = (
            1, queue_state, _pop(n, queue, queue_head, queue_len), play_set, 0)
        pend_armed[n], latch[n] = 0, 0
    elif pend[n, 0] and latch[n]:
        pass        # a trigger's transition waits for its sync point
    elif s_now == queue_state or (pend[n, 0] and pend[n, 1] == queue_state):
        if not pend[n, 0]:
            if queue_len[n] > 0:
                _request(n, pend, pend_armed, queue_state, _pop(n, queue, queue_head, queue_len),
                         queue_set, 0)
            else:
                r = resume[n]
                _request(n, pend, pend_armed, r, state_clip[r], queue_set, state_loop[r])
    elif queue_len[n] > 0:
        if state_loop[s_now] != 0:
            resume[n] = s_now
        _request(n, pend, pend_armed, queue_state, _pop(n, queue, queue_head, queue_len),
                 queue_set, 0)
    else:
        t = choose(s_now, bits, time_in_state[n], tr, tr_from, tr_min, state_clip, state_loop)
        if t < 0:
            pend[n, 0] = 0
        else:
            target = tr[t, TR_TARGET]
            _request(n, pend, pend_armed, target, state_clip[target], tr[t, TR_SETTINGS],
                     state_loop[target])
            for p in range(param.shape[0]):     # the triggers it needs are consumed
                b = int(param[p, PT_BIT])
                if param[p, PT_TRIGGER] != 0.0 and b >= 0 and (tr[t, TR_REQUIRE] >> b) & 1:
                    params[n, p] = 0.0
                    latch[n] = 1
    last_use(state, time_in_state, resume, pend, pend_armed, queue, queue_head, queue_len, st,
             tr, tr_from, tr_min, state_clip, state_loop, params, param, latch, cut, cancel)


@njit(cache=True, error_model="numpy")
def _sync_excess(n, pend, pend_armed, slot_clip, slot_time, slot_loop, weight, last_times, ct,
                 downs, st, src_f, src_w, src_seg, src_period):
    """(ok, seconds): whether the pending request's sync point passed in the clip shown most
    during the last step, and how long ago. Only time after the request counts (armed)."""
    settings = pend[n, 3]
    sync = st[settings, S_SYNC]
    mode = st[settings, S_MODE]
    passed, late = True, 0.0
    if sync == SYNC_NONE or sync == SYNC_PHASE:
        pass
    elif not pend_armed[n]:
        passed = False
    else:
        s = dominant(n, slot_clip, weight)
        c = slot_clip[n, s]
        t0, t1 = last_times[n, s, 0], last_times[n, s, 1]
        wrap = _seamless(c, ct) and slot_loop[n, s] != 0
        b, e = _cycle(c, ct, src_period)
        spu = _seconds_per_unit(c, n, slot_time[n, s], src_f, src_w, src_seg)
        if sync == SYNC_FOOT:
            found, best, any_down = False, 0.0, False
            if c >= 0:
                at, count = int(ct[c, C_DOWNS_AT]), int(ct[c, C_DOWNS_N])
                any_down = count > 0
                for k in range(at, at + count):
                    ok, x = crossed(t0, t1, downs[k], wrap, b, e)
                    if ok and (not found or x > best):
                        found, best = True, x
            else:
                for foot in range(2):
                    ok, m = _source_down(-2 - c, n, foot, src_f, src_w, src_period)
                    if ok:
                        any_down = True
                        ok, x = crossed(t0, t1, m, wrap, b, e)
                        if ok and (not found or x > best):
                            found, best = True, x
            if any_down:      # none: no foot plant to wait for
                passed, late = found, best * spu
        else:
            ok, x = crossed(t0, t1, _mark(c, 3 if mode == ENDPOSE else 2, n, ct, src_f, src_w),
                            wrap, b, e)
            passed, late = ok, x * spu
    last_use(pend, pend_armed, slot_clip, slot_time, slot_loop, weight, last_times, ct, downs, st,
             src_f, src_w, src_seg, src_period)
    return passed, late


@njit(cache=True, error_model="numpy")
def _loop_due(n, go, go_late, go_entry, fade, slot_clip, slot_time, slot_loop, last_times, ct,
              st, loop_set):
    """A looping clip that does not wrap by itself is connected to itself near its cycle end:
    the new instance enters at the same gait phase one cycle earlier."""
    c = slot_clip[n, 0]
    if fade[n, 0] == 0.0 and slot_loop[n, 0] != 0 and not _seamless(c, ct):
        b, e = ct[c, C_CYCLE_BEGIN], ct[c, C_CYCLE_END]
        leave, enter = loop_mark(b, e, ct[c, C_DURATION],
                                 _loop_window(c, ct, st, _loop_settings(c, ct, loop_set)))
        t0, t = last_times[n, 0, 0], slot_time[n, 0]
        if t >= leave:
            go[n] = GO_LOOP
            go_late[n] = t - max(leave, t0) if t0 < t else 0.0
            go_entry[n] = enter + (t - leave)
    last_use(go, go_late, go_entry, fade, slot_clip, slot_time, slot_loop, last_times, ct, st)


# ---------------------------------------------------------------- stage 4b: switch
@njit(cache=True, error_model="numpy")
def _switch_rows(rec, enter_src, changed, prev_state, go, go_late, go_entry, state,
                 time_in_state, pend, fade, fade_curve, slot_clip, slot_time, slot_loop,
                 slot_rate, weight, last_times, ct, st, src_f, src_w, src_seg, src_period,
                 loop_set, play_fade, start, stop):
    """Characters [start, stop) of `switch_into`; how many of them switch."""
    switched = 0
    for n in range(start, stop):
        rec[n], enter_src[n], changed[n] = 0, -1, 0
        if go[n] == GO_PENDING:
            new_state = pend[n, 1]
            pend[n, 0] = 0
            _begin(n, pend[n, 2], pend[n, 3], go_late[n], pend[n, 4], False, 0.0, False, rec,
                   enter_src, fade, fade_curve, slot_clip, slot_time, slot_loop, slot_rate,
                   weight, last_times, ct, st, src_f, src_w, src_seg, src_period, loop_set,
                   play_fade[n])
            if new_state != state[n]:
                changed[n], prev_state[n] = 1, state[n]
            state[n], time_in_state[n] = new_state, 0.0
        elif go[n] == GO_LOOP:
            c = slot_clip[n, 0]
            _begin(n, c, _loop_settings(c, ct, loop_set), go_late[n], 1, True, go_entry[n],
                   True, rec, enter_src, fade, fade_curve, slot_clip, slot_time, slot_loop,
                   slot_rate, weight, last_times, ct, st, src_f, src_w, src_seg, src_period,
                   loop_set, play_fade[n])
        if rec[n] != 0:
            switched += 1
    return switched


@njit(cache=True)
def switch_into(rec, enter_src, changed, prev_state, go, go_late, go_entry, state,
                time_in_state, pend, fade, fade_curve, slot_clip, slot_time, slot_loop,
                slot_rate, weight, last_times, ct, st, src_f, src_w, src_seg, src_period,
                loop_set, play_fade):
    """Start the switches `decide_into` found due (GO_PENDING / GO_LOOP): slots, crossfade or
    inertialized jump. rec[n] = settings row + 1 when the switch is to be inertialized
    (offsets recorded; every switch is, to absorb what it changed at once); enter_src[n] the
    blend source that enters (at slot time), else -1; changed / prev_state the state events.
    fade (N, 5): active, duration, elapsed, start weight, loop; fade_curve (N,);
    play_fade (N,) the duration of a `play` fade. Returns how many characters switch."""
    return _switch_rows(rec, enter_src, changed, prev_state, go, go_late, go_entry, state,
                        time_in_state, pend, fade, fade_curve, slot_clip, slot_time, slot_loop,
                        slot_rate, weight, last_times, ct, st, src_f, src_w, src_seg,
                        src_period, loop_set, play_fade, *all_rows(go.shape[0]))


@njit(cache=True, parallel=True)
def switch_into_par(rec, enter_src, changed, prev_state, go, go_late, go_entry, state,
                    time_in_state, pend, fade, fade_curve, slot_clip, slot_time, slot_loop,
                    slot_rate, weight, last_times, ct, st, src_f, src_w, src_seg, src_period,
                    loop_set, play_fade):
    """`switch_into` with the characters spread over threads."""
    n = go.shape[0]
    switched = 0
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        switched += _switch_rows(rec, enter_src, changed, prev_state, go, go_late, go_entry,
                                 state, time_in_state, pend, fade, fade_curve, slot_clip,
                                 slot_time, slot_loop, slot_rate, weight, last_times, ct, st,
                                 src_f, src_w, src_seg, src_period, loop_set, play_fade, start,
                                 stop)
    return switched


@njit(cache=True, error_model="numpy")
def _entry(n, c, settings, late, slot_clip, slot_time, weight, ct, st, src_f, src_w, src_seg,
           src_period, loop_set):
    """Time at which clip c enters now, `late` s after its sync point: its begin or the shown
    clip's gait phase, kept before the clip's loop point (a source: in its cycle)."""
    s = dominant(n, slot_clip, weight)
    pc = slot_clip[n, s]
    t_prev = slot_time[n, s] - late / _seconds_per_unit(pc, n, slot_time[n, s], src_f, src_w,
                                                          src_seg)
    sync = st[settings, S_SYNC]
    t = _mark(c, 0, n, ct, src_f, src_w) if _locomotion(c, ct) else ct[c, C_CYCLE_BEGIN]
    if (sync == SYNC_PHASE or sync == SYNC_FOOT) and pc != EMPTY:
        ok, r0, l0, r1 = _phase_keys(pc, n, ct, src_f, src_w, src_period)
        ok2, q0, m0, q1 = _phase_keys(c, n, ct, src_f, src_w, src_period)
        if ok and ok2:
            t = time_at_phase(q0, m0, q1, gait_phase(r0, l0, r1, t_prev))
    t += late / _seconds_per_unit(c, n, t, src_f, src_w, src_seg)
    b, e = _cycle(c, ct, src_period)
    if not _seamless(c, ct):
        leave, _ = loop_mark(b, e, ct[c, C_DURATION],
                             _loop_window(c, ct, st, _loop_settings(c, ct, loop_set)))
        period = e - b
        if t >= leave and t - period >= 0.0 and period > 0.0:
            t -= period
    elif e > b:
        t = b + (t - b) % (e - b)
    last_use(slot_clip, slot_time, weight, ct, st, src_f, src_w, src_seg, src_period)
    return t


@njit(cache=True, error_model="numpy")
def _begin(n, c, settings, late, loop, has_entry, entry, loop_fade, rec, enter_src, fade,
           fade_curve, slot_clip, slot_time, slot_loop, slot_rate, weight, last_times, ct, st,
           src_f, src_w, src_seg, src_period, loop_set, play_fade):
    """Switch to clip c with a transition's settings, its sync point `late` s ago
    (play_fade: the duration when the settings say PLAY_FADE)."""
    prev = _window_clip(slot_clip[n, dominant(n, slot_clip, weight)], n, src_f, src_w)
    if not has_entry:
        entry = _entry(n, c, settings, late, slot_clip, slot_time, weight, ct, st, src_f,
                       src_w, src_seg, src_period, loop_set)
    mode = st[settings, S_MODE]
    duration = st[settings, S_DURATION]
    if duration == PLAY_FADE:
        duration = play_fade
    rec[n] = settings + 1
    # a new switch while a fade runs: back to the clip being left, the fade reverses
    # (no branch in the test: `_reverse_fade`)
    fading = fade[n, 0] != 0.0
    reverse = (fading & (not loop_fade) & (fade[n, 4] == 0.0) & (c == slot_clip[n, 0])
               & (mode == OVERLAP) & (slot_rate[n, 0] != 0.0))
    # one exit, an if/elif chain: the arrays' references end in one place (refs.py)
    if mode == INERTIALIZE:
        _set_slot(n, 0, c, entry, loop, 1.0, slot_clip, slot_time, slot_loop, slot_rate,
                  last_times)
        _clear_slot1(n, slot_clip, weight, fade)
        if c < 0:
            enter_src[n] = -2 - c
    elif reverse:
        _reverse_fade(n, settings, duration, fade, fade_curve, slot_clip, slot_time, slot_loop,
                      slot_rate, weight, last_times, st)
    else:
        if fading:
            _keep_dominant(n, fade, slot_clip, slot_time, slot_loop, slot_rate, weight,
                           last_times)
        if c < 0 and slot_clip[n, 0] == c:
            slot_rate[n, 0] = 1.0   # one blend state per character: the kept one resumes
        else:
            if duration == WINDOW:
                duration = window_duration(prev, _window_clip(c, n, src_f, src_w), ct)
            _set_slot(n, 1, c, entry, loop, 1.0, slot_clip, slot_time, slot_loop, slot_rate,
                      last_times)
            if c < 0:
                enter_src[n] = -2 - c
            if mode == ENDPOSE:
                slot_rate[n, 0] = 0.0
            fade[n, 0], fade[n, 1], fade[n, 2] = 1.0, duration, late
            fade[n, 3], fade[n, 4] = 0.0, loop_fade
            fade_curve[n] = int(st[settings, S_CURVE])
            weight[n] = fade_weight(duration, fade_curve[n], 0.0, late)
    last_use(rec, enter_src, fade, fade_curve, slot_clip, slot_time, slot_loop, slot_rate, weight,
             last_times, ct, st, src_f, src_w, src_seg, src_period)


@njit(cache=True, error_model="numpy")
def _reverse_fade(n, settings, duration, fade, fade_curve, slot_clip, slot_time, slot_loop,
                  slot_rate, weight, last_times, st):
    """A switch back to the clip a running fade leaves: the fade reverses from 1 - w."""
    w = weight[n]
    _swap_slots(n, slot_clip, slot_time, slot_loop, slot_rate, last_times)
    duration = fade[n, 1] if duration == WINDOW else duration
    fade[n, 0], fade[n, 1], fade[n, 2] = 1.0, duration, 0.0
    fade[n, 3], fade[n, 4] = 1.0 - w, 0.0
    fade_curve[n] = int(st[settings, S_CURVE])
    weight[n] = fade_weight(duration, fade_curve[n], 1.0 - w, 0.0)


@njit(cache=True, error_model="numpy")
def _keep_dominant(n, fade, slot_clip, slot_time, slot_loop, slot_rate, weight, last_times):
    """Another switch while a fade runs: the dominant slot stays alone (the recorded offset
    absorbs the dropped part) and the caller starts a fresh fade."""
    if dominant(n, slot_clip, weight) == 1:
        _promote_slot1(n, slot_clip, slot_time, slot_loop, slot_rate, last_times, weight, fade)
    else:
        _clear_slot1(n, slot_clip, weight, fade)
    last_use(fade, slot_clip, slot_time, slot_loop, slot_rate, weight, last_times)


# ---------------------------------------------------------------- stage 5 and 12
@njit(cache=True)
def advance_fade_into(weight_mid, weight, fade, fade_curve, last_times, slot_time, dt):
    """Move running fades on by one step (weight_mid: the mid-step weight the root motion
    uses) and remember where the slots' times start the step."""
    _advance_fade_rows(weight_mid, weight, fade, fade_curve, last_times, slot_time, dt,
                       *all_rows(weight.shape[0]))


@njit(cache=True, parallel=True)
def advance_fade_into_par(weight_mid, weight, fade, fade_curve, last_times, slot_time, dt):
    """`advance_fade_into` with the characters spread over threads."""
    n = weight.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _advance_fade_rows(weight_mid, weight, fade, fade_curve, last_times, slot_time, dt,
                           start, stop)


@njit(cache=True)
def _advance_fade_rows(weight_mid, weight, fade, fade_curve, last_times, slot_time, dt, start,
                       stop):
    for n in range(start, stop):
        last_times[n, 0, 0], last_times[n, 1, 0] = slot_time[n, 0], slot_time[n, 1]
        if fade[n, 0] == 0.0:
            weight_mid[n] = 0.0
            continue
        weight_mid[n] = fade_weight(fade[n, 1], fade_curve[n], fade[n, 3], fade[n, 2] + 0.5 * dt)
        fade[n, 2] += dt
        weight[n] = fade_weight(fade[n, 1], fade_curve[n], fade[n, 3], fade[n, 2])


@njit(cache=True)
def scale_turn_into(delta, turn_scale, state, state_steer):
    """A state steered by its clip turns by its share of the clip's turn (the root step's
    yaw scaled, so the heading ends where the input points)."""
    for n in range(delta.shape[0]):
        if state[n] < state_steer.shape[0] and state_steer[state[n]] == STEER_CLIP:
            delta[n, 2] *= turn_scale[n]


@njit(cache=True)
def contacts_into(out, slot_clip, slot_time, weight, ct, contact_rows, clip_start, src_contacts):
    """Contact labels (N, 2) (left, right) of the clip each character shows most, at its
    nearest frame (a blend source: its blended labels)."""
    _contacts_rows(out, slot_clip, slot_time, weight, ct, contact_rows, clip_start,
                   src_contacts, *all_rows(out.shape[0]))


@njit(cache=True, parallel=True)
def contacts_into_par(out, slot_clip, slot_time, weight, ct, contact_rows, clip_start,
                      src_contacts):
    """`contacts_into` with the characters spread over threads."""
    n = out.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _contacts_rows(out, slot_clip, slot_time, weight, ct, contact_rows, clip_start,
                       src_contacts, start, stop)


@njit(cache=True)
def _contacts_rows(out, slot_clip, slot_time, weight, ct, contact_rows, clip_start,
                   src_contacts, start, stop):
    for n in range(start, stop):
        s = dominant(n, slot_clip, weight)
        c = slot_clip[n, s]
        if c < 0:
            out[n, 0], out[n, 1] = src_contacts[n, -2 - c, 0], src_contacts[n, -2 - c, 1]
            continue
        t = min(max(slot_time[n, s], 0.0), ct[c, C_DURATION])
        row = clip_start[c] + int(np.rint(t / ct[c, C_FRAME_TIME]))
        out[n, 0], out[n, 1] = contact_rows[row, 0] != 0, contact_rows[row, 1] != 0


@njit(cache=True)
def inputs_into(out_move, out_run, out_facing, move, run, facing):
    """Copy one step's input in, move clamped to unit length; False if a move is not finite
    or a facing infinite (NaN facing is "none")."""
    return _inputs_rows(out_move, out_run, out_facing, move, run, facing,
                        *all_rows(out_move.shape[0])) == 0


@njit(cache=True, parallel=True)
def inputs_into_par(out_move, out_run, out_facing, move, run, facing):
    """`inputs_into` with the characters spread over threads."""
    n = out_move.shape[0]
    bad = 0
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        bad += _inputs_rows(out_move, out_run, out_facing, move, run, facing, start, stop)
    return bad == 0


@njit(cache=True)
def _inputs_rows(out_move, out_run, out_facing, move, run, facing, start, stop):
    """How many of characters [start, stop) have a move not finite or a facing infinite."""
    bad = 0
    for n in range(start, stop):
        x, z = move[n, 0], move[n, 1]
        if not (math.isfinite(x) and math.isfinite(z)) or math.isinf(facing[n]):
            bad += 1
        m = math.hypot(x, z)
        if m > 1.0:
            x, z = x / m, z / m
        out_move[n, 0], out_move[n, 1] = x, z
        out_run[n], out_facing[n] = run[n], facing[n]
    return bad


@njit(cache=True)
def publish_into(contacts, planted, time_in_state, last_delta, delta, fade, slot_clip,
                 slot_time, slot_loop, slot_rate, weight, last_times, reported, dt):
    """End of the step: where the slots' times ended, a completed fade leaves slot 1 alone in
    slot 0, the state's clock and the last root step; the reported contacts (N, 2) and
    whether any foot was planted this step (planted (N, 2): newly in contact)."""
    return _publish_rows(contacts, planted, time_in_state, last_delta, delta, fade, slot_clip,
                         slot_time, slot_loop, slot_rate, weight, last_times, reported, dt,
                         *all_rows(weight.shape[0])) > 0


@njit(cache=True, parallel=True)
def publish_into_par(contacts, planted, time_in_state, last_delta, delta, fade, slot_clip,
                     slot_time, slot_loop, slot_rate, weight, last_times, reported, dt):
    """`publish_into` with the characters spread over threads."""
    n = weight.shape[0]
    feet = 0
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        feet += _publish_rows(contacts, planted, time_in_state, last_delta, delta, fade,
                              slot_clip, slot_time, slot_loop, slot_rate, weight, last_times,
                              reported, dt, start, stop)
    return feet > 0


@njit(cache=True)
def _publish_rows(contacts, planted, time_in_state, last_delta, delta, fade, slot_clip,
                  slot_time, slot_loop, slot_rate, weight, last_times, reported, dt, start,
                  stop):
    """Characters [start, stop) of `publish_into`; how many feet they planted."""
    feet = 0
    for n in range(start, stop):
        for f in range(2):
            now = reported[n, f]
            planted[n, f] = now and not contacts[n, f]
            if planted[n, f]:
                feet += 1
            contacts[n, f] = now
        last_times[n, 0, 1], last_times[n, 1, 1] = slot_time[n, 0], slot_time[n, 1]
        if fade[n, 0] != 0.0 and fade[n, 2] >= fade[n, 1] - 1e-9:
            _promote_slot1(n, slot_clip, slot_time, slot_loop, slot_rate, last_times, weight,
                           fade)
        time_in_state[n] += dt
        last_delta[n, 0], last_delta[n, 1], last_delta[n, 2] = delta[n, 0], delta[n, 1], delta[n, 2]
    return feet


@njit(cache=True)
def root_step_into(delta, stride, strided, prev_root_pos, root_pos, prev_root_yaw, root_yaw,
                   hidden_step, hidden):
    """Before the root moves: its step shortened by the stride factor (N,) when `strided`
    (analog speed: the root travels less per cycle), where it starts kept (prev_root_pos,
    prev_root_yaw) and, when `hidden`, a teleport's hidden step (N, 2) spent."""
    _root_step_rows(delta, stride, strided, prev_root_pos, root_pos, prev_root_yaw, root_yaw,
                    hidden_step, hidden, *all_rows(delta.shape[0]))


@njit(cache=True, parallel=True)
def root_step_into_par(delta, stride, strided, prev_root_pos, root_pos, prev_root_yaw,
                       root_yaw, hidden_step, hidden):
    """`root_step_into` with the characters spread over threads."""
    n = delta.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _root_step_rows(delta, stride, strided, prev_root_pos, root_pos, prev_root_yaw,
                        root_yaw, hidden_step, hidden, start, stop)


@njit(cache=True)
def _root_step_rows(delta, stride, strided, prev_root_pos, root_pos, prev_root_yaw, root_yaw,
                    hidden_step, hidden, start, stop):
    for n in range(start, stop):
        if strided:
            delta[n, 0] *= stride[n]
            delta[n, 1] *= stride[n]
        prev_root_pos[n, 0], prev_root_pos[n, 1], prev_root_pos[n, 2] = (
            root_pos[n, 0], root_pos[n, 1], root_pos[n, 2])
        prev_root_yaw[n] = root_yaw[n]
        if hidden:
            hidden_step[n, 0], hidden_step[n, 1] = 0.0, 0.0


@njit(cache=True)
def follow_into(x, v, target, halflife, dt):
    """Critically damped springs (x, v) (R,) pulled onto targets (R,) over dt, in place."""
    for r in range(x.shape[0]):
        x[r], v[r] = spring_follow(x[r], v[r], target[r], halflife, dt)

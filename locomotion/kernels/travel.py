"""Distance matching: a start or stop clip plays by the distance its character travels, not
by the clock, so its root moves as the clip's does and its planted feet hold.

Per clip `matched` (C,) says whether it plays so (1: a start, 2: a stop), and `travel`
(frames,) is its motion root's path length from its first frame (packed like the root
trajectory, metres). Per character and slot, `slot_travel` is how far along the clip's path
the character has come, `travel_clip` the clip it counts for (-1: none) and `travel_time` the
slot's time it was last left at (so a slot the machine re-set is seen as entered afresh).

Each step, on the slot shown most: the character's last ground step (a stop: its motion
root's, a game's correction included) is added to its travel, and the slot's time is kept
among the times whose clip travel equals it within SLACK_M (moving parts: about the one time;
standing parts: the clock runs on); then the root-motion stage advances it and moves the root
by the clip's own step. A stop entered this step while the character is slower than the clip
there starts where the clip is as slow. So a stop comes to rest its clip's remaining travel
ahead of where it was entered (its predicted rest point), reached as the clip's travel runs
out.
"""
import math

from numba import njit, prange

from .chunks import all_rows, chunk_rows, num_chunks

SLOWER = 0.75      # a stop is entered further on when the character's speed is under this
                   # share of the clip's at the entry time
SLACK_M = 1e-3     # the clock runs on while the clip's travel is this close to the character's
                   # (where the clip barely moves, a micron would otherwise pin its time)


@njit(cache=True, inline="always")
def travel_at(travel, first, count, frame_time, t):
    """The clip's path length at time t (linear between frames)."""
    x = min(max(t / frame_time, 0.0), count - 1.0)
    k = min(int(x), count - 2) if count > 1 else 0
    if count < 2:
        return travel[first]
    a = x - k
    return (1.0 - a) * travel[first + k] + a * travel[first + k + 1]


@njit(cache=True, inline="always")
def _time_at(travel, first, count, frame_time, m, last):
    """The first (last=False) or last (True) time at which the clip's travel is within
    SLACK_M of m, clamped to the clip."""
    tol = SLACK_M
    if last:
        lo, hi = 0, count - 1
        if travel[first + count - 1] <= m + tol:
            return (count - 1) * frame_time
        while hi - lo > 1:              # travel[lo] <= m + tol < travel[hi]
            mid = (lo + hi) // 2
            if travel[first + mid] <= m + tol:
                lo = mid
            else:
                hi = mid
        if travel[first + lo] > m + tol:
            return 0.0
    else:
        lo, hi = 0, count - 1
        if travel[first] >= m - tol:
            return 0.0
        if travel[first + count - 1] < m - tol:
            return (count - 1) * frame_time
        while hi - lo > 1:              # travel[lo] < m - tol <= travel[hi]
            mid = (lo + hi) // 2
            if travel[first + mid] < m - tol:
                lo = mid
            else:
                hi = mid
    a, b = travel[first + lo], travel[first + lo + 1]
    goal = m + tol if last else m - tol
    u = (goal - a) / (b - a) if b > a else (1.0 if not last else 0.0)
    return (lo + min(max(u, 0.0), 1.0)) * frame_time


@njit(cache=True)
def match_travel_into(slot_time, slot_travel, travel_clip, travel_time, slot_clip, slot_rate,
                      weight, last_delta, root_off, root_pos, prev_root_pos, rec, matched,
                      travel, clip_start, clip_frames, clip_dt, dt):
    """Set the matched slots' times from the distance travelled (see the module's notes).
    A start counts the motion the last step made (last_delta (N, 3) and the root offset
    root_off (N, 2)); a stop the root's own step (root_pos, prev_root_pos (N, 3), a game's
    correction included: pressed to a wall, a stop holds its pose instead of sliding its feet,
    where a start runs on rather than freeze at once); rec (N,) the rows that switched."""
    _match_travel_rows(slot_time, slot_travel, travel_clip, travel_time, slot_clip, slot_rate,
                       weight, last_delta, root_off, root_pos, prev_root_pos, rec, matched,
                       travel, clip_start, clip_frames, clip_dt, dt, *all_rows(slot_time.shape[0]))


@njit(cache=True, parallel=True)
def match_travel_into_par(slot_time, slot_travel, travel_clip, travel_time, slot_clip,
                          slot_rate, weight, last_delta, root_off, root_pos, prev_root_pos, rec,
                          matched, travel, clip_start, clip_frames, clip_dt, dt):
    """`match_travel_into` with the characters spread over threads."""
    n = slot_time.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _match_travel_rows(slot_time, slot_travel, travel_clip, travel_time, slot_clip,
                           slot_rate, weight, last_delta, root_off, root_pos, prev_root_pos,
                           rec, matched, travel, clip_start, clip_frames, clip_dt, dt, start,
                           stop)


@njit(cache=True)
def _match_travel_rows(slot_time, slot_travel, travel_clip, travel_time, slot_clip, slot_rate,
                       weight, last_delta, root_off, root_pos, prev_root_pos, rec, matched,
                       travel, clip_start, clip_frames, clip_dt, dt, start, stop):
    for n in range(start, stop):
        made = math.hypot(last_delta[n, 0] + root_off[n, 0] * dt,
                          last_delta[n, 1] + root_off[n, 1] * dt)
        moved = math.hypot(root_pos[n, 0] - prev_root_pos[n, 0],
                           root_pos[n, 2] - prev_root_pos[n, 2])
        was_clip0, was_clip1 = travel_clip[n, 0], travel_clip[n, 1]
        was_time0, was_time1 = travel_time[n, 0], travel_time[n, 1]
        was_travel0, was_travel1 = slot_travel[n, 0], slot_travel[n, 1]
        shown = 1 if slot_clip[n, 1] != -1 and weight[n] >= 0.5 else 0
        for s in range(2):
            c = slot_clip[n, s]
            travel_clip[n, s] = -1
            if c < 0 or matched[c] == 0 or s != shown or slot_rate[n, s] == 0.0:
                continue
            first, count, ft = clip_start[c], clip_frames[c], clip_dt[c]
            t = slot_time[n, s]
            step = moved if matched[c] == 2 else made
            if was_clip0 == c and was_time0 == t:        # played on (maybe moved slots)
                m = was_travel0 + step
            elif was_clip1 == c and was_time1 == t:
                m = was_travel1 + step
            else:                                         # entered
                if rec[n] != 0 and matched[c] == 2:
                    speed = step / dt
                    clip_speed = (travel_at(travel, first, count, ft, t + ft)
                                  - travel_at(travel, first, count, ft, t)) / ft
                    if speed < SLOWER * clip_speed:
                        k = int(t / ft)
                        while (k < count - 1
                               and travel[first + k + 1] - travel[first + k] > speed * ft):
                            k += 1
                        t = max(t, k * ft)
                m = travel_at(travel, first, count, ft, t)
            lo = _time_at(travel, first, count, ft, m, False)
            hi = _time_at(travel, first, count, ft, m, True)
            slot_time[n, s] = min(max(t, lo), hi)
            slot_travel[n, s] = m
            travel_clip[n, s] = c

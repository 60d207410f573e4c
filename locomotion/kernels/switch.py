"""A step's switches inertialized (Crowd._record) in two kernel calls over the switching rows:
`switch_motion_into` samples the new motion now and one step on, `switch_record_into` blends
both, records the offsets and the root's ground-velocity offset. Between the two the caller
writes the blend sources' postures into the slots that hold one (their kernels live apart).

The rows functions are the pipeline's own (pipeline.py), over buffers of the R switching rows
(buffer row r belongs to character rows[r]): the same arithmetic, in the same order per row,
as the stage-by-stage calls, so the same bits. `_par` twins spread the rows over threads (a
spike of switches in a big crowd)."""
from numba import njit, prange

from .chunks import all_rows, chunk_rows, num_chunks
from .pipeline import (_blend_slots_rows, _inertialize_record_rows, _root_motion_rows,
                       _sample_slots_rows)

RATE_AS_IS, RATE_CADENCE, RATE_PLAY = 0, 1, 2   # what scales the slots' rates of the root step


@njit(cache=True)
def _switch_motion_rows(now_rot, now_pos, next_rot, next_pos, dst_rot, dst_pos, next_dst_rot,
                        next_dst_pos, clip, times, rate, scaled, loop, w, ahead_delta,
                        ahead_time, rows, slot_clip, slot_time, slot_rate, slot_loop, weight,
                        cadence, play_rate, scale, rel_rot, rel_pos, rel_arc, traj, clip_start,
                        clip_frames, clip_dt, clip_wrap, dt, start, stop):
    for r in range(start, stop):
        n = rows[r]
        for s in range(2):
            clip[r, s], times[r, s] = slot_clip[n, s], slot_time[n, s]
            rate[r, s], loop[r, s] = slot_rate[n, s], slot_loop[n, s]
            if scale == RATE_CADENCE:
                scaled[r, s] = slot_rate[n, s] * cadence[n, s]
            elif scale == RATE_PLAY:
                scaled[r, s] = slot_rate[n, s] * play_rate[n]
            else:
                scaled[r, s] = slot_rate[n, s]
        w[r] = weight[n]
        # empty slots stay identity and zero (a blend reads them)
        now_rot[r] = 0.0
        now_pos[r] = 0.0
        next_rot[r] = 0.0
        next_pos[r] = 0.0
        now_rot[r, :, :, 0] = 1.0
        next_rot[r, :, :, 0] = 1.0
    _sample_slots_rows(now_rot, now_pos, dst_rot, dst_pos, rel_rot, rel_pos, rel_arc,
                       clip_start, clip_frames, clip_dt, clip, times, start, stop)
    _root_motion_rows(ahead_delta, ahead_time, times, clip, scaled, loop, w, traj, clip_start,
                      clip_frames, clip_dt, clip_wrap, dt, start, stop)
    _sample_slots_rows(next_rot, next_pos, next_dst_rot, next_dst_pos, rel_rot, rel_pos,
                       rel_arc, clip_start, clip_frames, clip_dt, clip, ahead_time, start, stop)


@njit(cache=True)
def switch_motion_into(now_rot, now_pos, next_rot, next_pos, dst_rot, dst_pos, next_dst_rot,
                       next_dst_pos, clip, times, rate, scaled, loop, w, ahead_delta, ahead_time,
                       rows, slot_clip, slot_time, slot_rate, slot_loop, weight, cadence,
                       play_rate, scale, rel_rot, rel_pos, rel_arc, traj, clip_start,
                       clip_frames, clip_dt, clip_wrap, dt):
    """For the switching characters rows (R,): their slots gathered (clip, times, rate, loop,
    w; scaled: the rates times cadence (N, 2) or play_rate (N,) as `scale` says), the slots'
    clip postures now (now_*, (R, 2, J, ...); a lone slot 0 into dst_*) and one step on
    (next_*, next_dst_*), the root step to it (ahead_delta (R, 3), ahead_time (R, 2))."""
    _switch_motion_rows(now_rot, now_pos, next_rot, next_pos, dst_rot, dst_pos, next_dst_rot,
                        next_dst_pos, clip, times, rate, scaled, loop, w, ahead_delta,
                        ahead_time, rows, slot_clip, slot_time, slot_rate, slot_loop, weight,
                        cadence, play_rate, scale, rel_rot, rel_pos, rel_arc, traj, clip_start,
                        clip_frames, clip_dt, clip_wrap, dt, *all_rows(rows.shape[0]))


@njit(cache=True, parallel=True)
def switch_motion_into_par(now_rot, now_pos, next_rot, next_pos, dst_rot, dst_pos, next_dst_rot,
                           next_dst_pos, clip, times, rate, scaled, loop, w, ahead_delta,
                           ahead_time, rows, slot_clip, slot_time, slot_rate, slot_loop, weight,
                           cadence, play_rate, scale, rel_rot, rel_pos, rel_arc, traj,
                           clip_start, clip_frames, clip_dt, clip_wrap, dt):
    n = rows.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _switch_motion_rows(now_rot, now_pos, next_rot, next_pos, dst_rot, dst_pos,
                            next_dst_rot, next_dst_pos, clip, times, rate, scaled, loop, w,
                            ahead_delta, ahead_time, rows, slot_clip, slot_time, slot_rate,
                            slot_loop, weight, cadence, play_rate, scale, rel_rot, rel_pos,
                            rel_arc, traj, clip_start, clip_frames, clip_dt, clip_wrap, dt,
                            start, stop)


@njit(cache=True)
def _switch_record_rows(off_rot, off_rot_vel, off_pos, off_pos_vel, rel_rot, rel_pos,
                        prev_rel_rot, prev_rel_pos, now_rot, now_pos, next_rot, next_pos,
                        dst_rot, dst_pos, next_dst_rot, next_dst_pos, clip, w, ahead_delta,
                        rows, stride, strided, last_delta, root_off, root_off_vel, halflife,
                        settings, halflife_col, rec, dt, start, stop):
    _blend_slots_rows(dst_rot, dst_pos, now_rot, now_pos, clip, w, start, stop)
    _blend_slots_rows(next_dst_rot, next_dst_pos, next_rot, next_pos, clip, w, start, stop)
    _inertialize_record_rows(off_rot, off_rot_vel, off_pos, off_pos_vel, rel_rot, rel_pos,
                             prev_rel_rot, prev_rel_pos, dst_rot, dst_pos, next_dst_rot,
                             next_dst_pos, rows, dt, start, stop)
    for r in range(start, stop):
        n = rows[r]
        for i in range(2):
            if strided:
                ahead_delta[r, i] *= stride[n]
            # shown ground velocity (clips + the offset still decaying) minus the new motion's
            root_off[n, i] = (last_delta[n, i] - ahead_delta[r, i]) / dt + root_off[n, i]
            root_off_vel[n, i] = 0.0
        halflife[n] = settings[rec[n] - 1, halflife_col]


@njit(cache=True)
def switch_record_into(off_rot, off_rot_vel, off_pos, off_pos_vel, rel_rot, rel_pos,
                       prev_rel_rot, prev_rel_pos, now_rot, now_pos, next_rot, next_pos,
                       dst_rot, dst_pos, next_dst_rot, next_dst_pos, clip, w, ahead_delta, rows,
                       stride, strided, last_delta, root_off, root_off_vel, halflife, settings,
                       halflife_col, rec, dt):
    """The switching rows' new motion crossfaded now and one step on (dst_*, next_dst_*), the
    inertialization offsets recorded (pipeline.inertialize_record_into), the root's
    ground-velocity offset (the step's root step shortened by `stride` when `strided`) and
    the switch's halflife (settings[rec - 1, halflife_col])."""
    _switch_record_rows(off_rot, off_rot_vel, off_pos, off_pos_vel, rel_rot, rel_pos,
                        prev_rel_rot, prev_rel_pos, now_rot, now_pos, next_rot, next_pos,
                        dst_rot, dst_pos, next_dst_rot, next_dst_pos, clip, w, ahead_delta,
                        rows, stride, strided, last_delta, root_off, root_off_vel, halflife,
                        settings, halflife_col, rec, dt, *all_rows(rows.shape[0]))


@njit(cache=True, parallel=True)
def switch_record_into_par(off_rot, off_rot_vel, off_pos, off_pos_vel, rel_rot, rel_pos,
                           prev_rel_rot, prev_rel_pos, now_rot, now_pos, next_rot, next_pos,
                           dst_rot, dst_pos, next_dst_rot, next_dst_pos, clip, w, ahead_delta,
                           rows, stride, strided, last_delta, root_off, root_off_vel, halflife,
                           settings, halflife_col, rec, dt):
    n = rows.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _switch_record_rows(off_rot, off_rot_vel, off_pos, off_pos_vel, rel_rot, rel_pos,
                            prev_rel_rot, prev_rel_pos, now_rot, now_pos, next_rot, next_pos,
                            dst_rot, dst_pos, next_dst_rot, next_dst_pos, clip, w, ahead_delta,
                            rows, stride, strided, last_delta, root_off, root_off_vel, halflife,
                            settings, halflife_col, rec, dt, start, stop)

"""The controller's per-step pose pipeline as batch kernels over a leading character axis N.

Stages (each one kernel, called in this order by `Controller.step`):
  root_motion_into       advance every playing slot's clip time and return the blended
                         root-motion step (dx, dz, dyaw) in the character's own frame
  integrate_root_into    move the character's motion root (the world ground point and heading)
  sample_slots_into      sample both slots' clips, motion-root relative postures
  blend_slots_into       crossfade the two slots (slerp per joint, root in the aligned frame)
  inertialize_apply_into decay the inertialization offsets and add them to the posture
  connect_into           place the motion-root relative posture in the world (yaw + ground xz)
then `fk.fk_into` and the foot-lock stage.

Data layouts
- A *bank* packs every clip of a library into shared arrays: clip c owns rows
  clip_start[c] .. clip_start[c] + clip_frames[c] - 1 of rel_rot (P, J, 4) / rel_pos (P, J, 3)
  (local postures whose joint 0 is expressed relative to the clip's motion root) and of
  traj (P, 3) = (x, z, yaw), the motion root in clip space (a smoothed ground projection of the
  hips). clip_dt (C,) frame times; clip_wrap (C, 2) the seamless cycle [begin, end) in seconds
  (end <= begin: the clip does not wrap by itself).
- Two *slots* per character: slot_clip (N, 2) int64 (-1 empty; <= -2 a blend-space source,
  control/blend_state.py, which these kernels skip but weigh: its posture and root step are
  written into the slot by the caller), slot_time (N, 2) seconds,
  slot_rate (N, 2) (0 holds the posture: end-pose blending), slot_loop (N, 2) uint8.
  The slot-1 weight is `weight` (N,); slot 0 gets 1 - weight.
- A *horizontal transform* is (x, z, yaw), see kernels/spring.py.

Each stage's per-character work is written once, in a rows function over the characters
[start, stop), and driven twice with the same signature: `<stage>` runs all characters in
order (what one character uses: a thread dispatch costs more than it saves) and
`<stage>_par` runs chunks of them over threads (kernels/chunks.py). A row reads shared data
and writes only its own character, so both give the same bits for any thread count.
"""
import math

import numpy as np
from numba import njit, prange

from .chunks import all_rows, chunk_rows, num_chunks
from .quat import HALF_PI2, q_log, q_mul, q_rotate, q_slerp, q_slerp_arc, sinc_cos2
from .sample import frame_and_alpha, traj_segment
from .spring import SNAP, damping, h_compose, h_rotate, spring_decay_by, spring_decay_snap


# ---------------------------------------------------------------- stage: root motion
@njit(cache=True, inline="always")
def _slot_step(traj, first, count, frame_time, wrap_begin, wrap_end, loop, rate, t0, dt):
    """One slot's root-motion step and new time. A wrap past a seamless cycle's end is the
    motion connection of the clip to itself: M = M_end . M_begin^-1 composes the two pieces."""
    if rate == 0.0:  # held posture: keep the last velocity so the path does not stall
        dx, dz, dy = traj_segment(traj, first, count, frame_time, max(t0 - dt, 0.0), t0)
        return dx, dz, dy, t0
    t1 = t0 + rate * dt
    length = wrap_end - wrap_begin
    if loop and length > 0.0 and t1 >= wrap_end:
        t1 = wrap_begin + (t1 - wrap_end) % length
        ax, az, ay = traj_segment(traj, first, count, frame_time, t0, wrap_end)
        bx, bz, by = traj_segment(traj, first, count, frame_time, wrap_begin, t1)
        dx, dz, dy = h_compose(ax, az, ay, bx, bz, by)
        return dx, dz, dy, t1
    duration = (count - 1) * frame_time
    t1 = min(t1, duration)
    dx, dz, dy = traj_segment(traj, first, count, frame_time, min(t0, duration), t1)
    return dx, dz, dy, t1


@njit(cache=True)
def _root_motion_rows(out_delta, out_time, slot_time, slot_clip, slot_rate, slot_loop, weight,
                      traj, clip_start, clip_frames, clip_dt, clip_wrap, dt, start, stop):
    for n in range(start, stop):
        acc_x, acc_z, acc_y = 0.0, 0.0, 0.0
        for s in range(2):
            c = slot_clip[n, s]
            if c < 0:
                out_time[n, s] = slot_time[n, s]
                continue
            dx, dz, dy, t1 = _slot_step(traj, clip_start[c], clip_frames[c], clip_dt[c],
                                        clip_wrap[c, 0], clip_wrap[c, 1], slot_loop[n, s] != 0,
                                        slot_rate[n, s], slot_time[n, s], dt)
            out_time[n, s] = t1
            w = 1.0 if slot_clip[n, 1] == -1 else (weight[n] if s == 1 else 1.0 - weight[n])
            acc_x, acc_z, acc_y = acc_x + w * dx, acc_z + w * dz, acc_y + w * dy
        out_delta[n, 0], out_delta[n, 1], out_delta[n, 2] = acc_x, acc_z, acc_y


@njit(cache=True)
def root_motion_into(out_delta, out_time, slot_time, slot_clip, slot_rate, slot_loop, weight,
                     traj, clip_start, clip_frames, clip_dt, clip_wrap, dt):
    """out_delta (N, 3) blended (dx, dz, dyaw) per character in its motion-root frame;
    out_time (N, 2) the slots' new times (may be slot_time itself)."""
    _root_motion_rows(out_delta, out_time, slot_time, slot_clip, slot_rate, slot_loop, weight,
                      traj, clip_start, clip_frames, clip_dt, clip_wrap, dt,
                      *all_rows(slot_clip.shape[0]))


@njit(cache=True, parallel=True)
def root_motion_into_par(out_delta, out_time, slot_time, slot_clip, slot_rate, slot_loop,
                         weight, traj, clip_start, clip_frames, clip_dt, clip_wrap, dt):
    """`root_motion_into` with the characters spread over threads."""
    n = slot_clip.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _root_motion_rows(out_delta, out_time, slot_time, slot_clip, slot_rate, slot_loop, weight,
                          traj, clip_start, clip_frames, clip_dt, clip_wrap, dt, start, stop)


# ---------------------------------------------------------------- stage: integrate the root
@njit(cache=True)
def _integrate_root_rows(root_pos, root_yaw, root_off, root_off_vel, delta, heading_step,
                         halflife, dt, start, stop):
    for n in range(start, stop):
        ox, vx = spring_decay_snap(root_off[n, 0], root_off_vel[n, 0], halflife[n], dt)
        oz, vz = spring_decay_snap(root_off[n, 1], root_off_vel[n, 1], halflife[n], dt)
        root_off[n, 0], root_off_vel[n, 0], root_off[n, 1], root_off_vel[n, 1] = ox, vx, oz, vz
        dyaw = delta[n, 2] if math.isnan(heading_step[n]) else heading_step[n]
        frame = root_yaw[n] + 0.5 * (dyaw - delta[n, 2])
        wx, wz = h_rotate(frame, delta[n, 0] + ox * dt, delta[n, 1] + oz * dt)
        root_pos[n, 0] += wx
        root_pos[n, 1] = 0.0
        root_pos[n, 2] += wz
        root_yaw[n] += dyaw


@njit(cache=True)
def integrate_root_into(root_pos, root_yaw, root_off, root_off_vel, delta, heading_step,
                        halflife, dt):
    """Move each motion root by its step. heading_step (N,) is the steered heading change for
    the step (NaN: follow the clips' own yaw). The difference to the clips' yaw is a yaw
    correction split half before and half after the translation (second order in dt, so the
    path barely depends on the step rate). root_off (N, 2) is an inertialized ground-velocity
    offset in the character frame (m/s) that decays to zero (exactly, below SNAP)."""
    _integrate_root_rows(root_pos, root_yaw, root_off, root_off_vel, delta, heading_step,
                         halflife, dt, *all_rows(root_pos.shape[0]))


@njit(cache=True, parallel=True)
def integrate_root_into_par(root_pos, root_yaw, root_off, root_off_vel, delta, heading_step,
                            halflife, dt):
    """`integrate_root_into` with the characters spread over threads."""
    n = root_pos.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _integrate_root_rows(root_pos, root_yaw, root_off, root_off_vel, delta, heading_step,
                             halflife, dt, start, stop)


# ---------------------------------------------------------------- stage: sample and blend
@njit(cache=True)
def _sample_slots_rows(out_rot, out_pos, blend_rot, blend_pos, rel_rot, rel_pos, rel_arc,
                       clip_start, clip_frames, clip_dt, slot_clip, slot_time, start, stop):
    J = rel_rot.shape[1]
    for n in range(start, stop):
        for s in range(2):
            c = slot_clip[n, s]
            if c < 0:
                continue
            # slot 0 alone is the blend: written there, not copied there later
            rot, pos = ((blend_rot[n], blend_pos[n]) if slot_clip[n, 1] == -1
                        else (out_rot[n, s], out_pos[n, s]))
            k, a = frame_and_alpha(slot_time[n, s], clip_dt[c], clip_frames[c], False)
            r0 = clip_start[c] + k
            r1 = clip_start[c] + min(k + 1, clip_frames[c] - 1)
            for j in range(J):
                rot[j, 0], rot[j, 1], rot[j, 2], rot[j, 3] = q_slerp_arc(
                    rel_rot[r0, j, 0], rel_rot[r0, j, 1], rel_rot[r0, j, 2], rel_rot[r0, j, 3],
                    rel_rot[r1, j, 0], rel_rot[r1, j, 1], rel_rot[r1, j, 2], rel_rot[r1, j, 3],
                    rel_arc[r0, j, 0], rel_arc[r0, j, 1], rel_arc[r0, j, 2], rel_arc[r0, j, 3], a)
                for i in range(3):
                    pos[j, i] = (1.0 - a) * rel_pos[r0, j, i] + a * rel_pos[r1, j, i]


@njit(cache=True)
def sample_slots_into(out_rot, out_pos, blend_rot, blend_pos, rel_rot, rel_pos, rel_arc,
                      clip_start, clip_frames, clip_dt, slot_clip, slot_time):
    """out (N, 2, J, 4/3): each slot's clip posture at its time (empty slots are left as is);
    a character that plays slot 0 alone (slot 1 empty) gets it in blend (N, J, 4/3) instead,
    which is then its blend (`blend_slots_into` leaves it). rel_arc (P, J, 4) holds the
    bank's frame-to-next-frame slerp terms (sample.frame_arcs_into of rel_rot): the slerp
    between frames k and k+1 gives q_slerp's bits without its acos."""
    _sample_slots_rows(out_rot, out_pos, blend_rot, blend_pos, rel_rot, rel_pos, rel_arc,
                       clip_start, clip_frames, clip_dt, slot_clip, slot_time,
                       *all_rows(slot_clip.shape[0]))


@njit(cache=True, parallel=True)
def sample_slots_into_par(out_rot, out_pos, blend_rot, blend_pos, rel_rot, rel_pos, rel_arc,
                          clip_start, clip_frames, clip_dt, slot_clip, slot_time):
    """`sample_slots_into` with the characters spread over threads."""
    n = slot_clip.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _sample_slots_rows(out_rot, out_pos, blend_rot, blend_pos, rel_rot, rel_pos, rel_arc,
                           clip_start, clip_frames, clip_dt, slot_clip, slot_time, start, stop)


@njit(cache=True)
def _blend_slots_rows(out_rot, out_pos, slot_rot, slot_pos, slot_clip, weight, start, stop):
    for n in range(start, stop):
        if slot_clip[n, 1] == -1:
            if slot_clip[n, 0] >= 0:    # sampled straight into out
                continue
            # a blend source alone: its posture as it is (a slerp at weight 0 would
            # renormalise it, and read whatever an empty slot 1 still holds)
            for j in range(out_rot.shape[1]):
                for i in range(4):
                    out_rot[n, j, i] = slot_rot[n, 0, j, i]
                for i in range(3):
                    out_pos[n, j, i] = slot_pos[n, 0, j, i]
            continue
        w = weight[n]
        for j in range(out_rot.shape[1]):
            out_rot[n, j, 0], out_rot[n, j, 1], out_rot[n, j, 2], out_rot[n, j, 3] = q_slerp(
                slot_rot[n, 0, j, 0], slot_rot[n, 0, j, 1], slot_rot[n, 0, j, 2], slot_rot[n, 0, j, 3],
                slot_rot[n, 1, j, 0], slot_rot[n, 1, j, 1], slot_rot[n, 1, j, 2], slot_rot[n, 1, j, 3], w)
            for i in range(3):
                out_pos[n, j, i] = (1.0 - w) * slot_pos[n, 0, j, i] + w * slot_pos[n, 1, j, i]


@njit(cache=True)
def blend_slots_into(out_rot, out_pos, slot_rot, slot_pos, slot_clip, weight):
    """Crossfade slot 0 -> slot 1 by weight (N,): shortest-arc slerp per joint, translations
    (the motion-root relative root too) lerp. A character whose slot 1 is empty has its
    blend already (`sample_slots_into` put slot 0's clip there), or copies slot 0 (a blend
    source's posture, control/blend_state.py)."""
    _blend_slots_rows(out_rot, out_pos, slot_rot, slot_pos, slot_clip, weight,
                      *all_rows(slot_clip.shape[0]))


@njit(cache=True, parallel=True)
def blend_slots_into_par(out_rot, out_pos, slot_rot, slot_pos, slot_clip, weight):
    """`blend_slots_into` with the characters spread over threads."""
    n = slot_clip.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _blend_slots_rows(out_rot, out_pos, slot_rot, slot_pos, slot_clip, weight, start, stop)


# ---------------------------------------------------------------- stage: inertialization
@njit(cache=True, inline="always")
def _log_between(aw, ax, ay, az, bw, bx, by, bz):
    """log(a . b^-1): the half rotation vector taking b to a (shorter arc)."""
    w, x, y, z = q_mul(aw, ax, ay, az, bw, -bx, -by, -bz)
    return q_log(w, x, y, z)


@njit(cache=True)
def _inertialize_record_rows(off_rot, off_rot_vel, off_pos, off_pos_vel, src_rot, src_pos,
                             src_prev_rot, src_prev_pos, dst_rot, dst_pos, dst_next_rot,
                             dst_next_pos, rows, dt, start, stop):
    for r in range(start, stop):
        n = rows[r]
        for j in range(src_rot.shape[1]):
            sw, sx, sy, sz = src_rot[n, j, 0], src_rot[n, j, 1], src_rot[n, j, 2], src_rot[n, j, 3]
            dw, dx, dy, dz = dst_rot[r, j, 0], dst_rot[r, j, 1], dst_rot[r, j, 2], dst_rot[r, j, 3]
            ox, oy, oz = _log_between(sw, sx, sy, sz, dw, dx, dy, dz)
            svx, svy, svz = _log_between(sw, sx, sy, sz, src_prev_rot[n, j, 0], src_prev_rot[n, j, 1],
                                         src_prev_rot[n, j, 2], src_prev_rot[n, j, 3])
            dvx, dvy, dvz = _log_between(dst_next_rot[r, j, 0], dst_next_rot[r, j, 1],
                                         dst_next_rot[r, j, 2], dst_next_rot[r, j, 3], dw, dx, dy, dz)
            off_rot[n, j, 0], off_rot[n, j, 1], off_rot[n, j, 2] = ox, oy, oz
            off_rot_vel[n, j, 0] = (svx - dvx) / dt
            off_rot_vel[n, j, 1] = (svy - dvy) / dt
            off_rot_vel[n, j, 2] = (svz - dvz) / dt
            for i in range(3):
                off_pos[n, j, i] = src_pos[n, j, i] - dst_pos[r, j, i]
                off_pos_vel[n, j, i] = ((src_pos[n, j, i] - src_prev_pos[n, j, i])
                                        - (dst_next_pos[r, j, i] - dst_pos[r, j, i])) / dt


@njit(cache=True)
def inertialize_record_into(off_rot, off_rot_vel, off_pos, off_pos_vel, src_rot, src_pos,
                            src_prev_rot, src_prev_pos, dst_rot, dst_pos, dst_next_rot,
                            dst_next_pos, rows, dt):
    """At a switch of the characters `rows` (R,): offset = what was shown (src (N, J, ...),
    one step after src_prev) minus what the new motion gives now (dst (R, J, ...), one step
    before dst_next), for the posture and its velocity, so the shown motion continues without
    a pop or a kink. The new motion is given for the switching rows only (dst row r belongs to
    character rows[r]): a step switches a few characters, and only they are touched. src
    already holds any earlier offset, so an interrupted switch starts from the current
    posture. Rotation offsets are half rotation vectors, left-multiplied."""
    _inertialize_record_rows(off_rot, off_rot_vel, off_pos, off_pos_vel, src_rot, src_pos,
                             src_prev_rot, src_prev_pos, dst_rot, dst_pos, dst_next_rot,
                             dst_next_pos, rows, dt, *all_rows(rows.shape[0]))


@njit(cache=True, parallel=True)
def inertialize_record_into_par(off_rot, off_rot_vel, off_pos, off_pos_vel, src_rot, src_pos,
                                src_prev_rot, src_prev_pos, dst_rot, dst_pos, dst_next_rot,
                                dst_next_pos, rows, dt):
    """`inertialize_record_into` with the switching rows spread over threads."""
    n = rows.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _inertialize_record_rows(off_rot, off_rot_vel, off_pos, off_pos_vel, src_rot, src_pos,
                                 src_prev_rot, src_prev_pos, dst_rot, dst_pos, dst_next_rot,
                                 dst_next_pos, rows, dt, start, stop)


@njit(cache=True, inline="always")
def _decay_row(off, vel, n, y, e, dt):
    """Decay row n of the springs off / vel (N, M) in place (damping y, e = exp(-y dt)),
    snapped; whether any is left. Branch-free over the row, so it runs 4 springs a vector."""
    live = False
    for m in range(off.shape[1]):
        x, v = spring_decay_by(off[n, m], vel[n, m], y, e, dt)
        settled = (abs(x) < SNAP) & (abs(v) < SNAP)
        off[n, m] = 0.0 if settled else x
        vel[n, m] = 0.0 if settled else v
        live |= not settled
    return live


@njit(cache=True)
def _inertialize_apply_rows(out_rot, out_pos, off_rot, off_rot_vel, off_pos, off_pos_vel,
                            pose_rot, pose_pos, halflife, dt, start, stop):
    N, J = out_rot.shape[0], out_rot.shape[1]
    # a character's springs and joints as one flat row each: contiguous, constant strides,
    # so the loops vectorise (a (N, J, 3) index strides by the runtime shape)
    rot, rot_vel = off_rot.reshape(N, J * 3), off_rot_vel.reshape(N, J * 3)
    pos, pos_vel = off_pos.reshape(N, J * 3), off_pos_vel.reshape(N, J * 3)
    pose_flat, out_flat = pose_pos.reshape(N, J * 3), out_pos.reshape(N, J * 3)
    pose_q, out_q = pose_rot.reshape(N, J * 4), out_rot.reshape(N, J * 4)
    a2, k, c = np.empty(J), np.empty(J), np.empty(J)
    for n in range(start, stop):
        y = damping(halflife[n])
        e = math.exp(-y * dt)
        turning = _decay_row(rot, rot_vel, n, y, e, dt)
        _decay_row(pos, pos_vel, n, y, e, dt)
        for m in range(J * 3):
            out_flat[n, m] = pose_flat[n, m] + pos[n, m]
        if not turning:     # every exp would be the identity
            for j in range(J):
                (out_q[n, 4 * j], out_q[n, 4 * j + 1], out_q[n, 4 * j + 2],
                 out_q[n, 4 * j + 3]) = q_mul(
                    1.0, 0.0, 0.0, 0.0, pose_q[n, 4 * j], pose_q[n, 4 * j + 1],
                    pose_q[n, 4 * j + 2], pose_q[n, 4 * j + 3])
            continue
        # q_exp of every joint, its series in a loop of its own (vectorised over the joints)
        # and the rare angle past its range redone as q_exp does
        big = False
        for j in range(J):
            x, y_, z = rot[n, 3 * j], rot[n, 3 * j + 1], rot[n, 3 * j + 2]
            a2[j] = x * x + y_ * y_ + z * z
            big |= a2[j] > HALF_PI2
        for j in range(J):
            k[j], c[j] = sinc_cos2(a2[j])
        if big:
            for j in range(J):
                if a2[j] > HALF_PI2:
                    a = math.sqrt(a2[j])
                    k[j], c[j] = math.sin(a) / a, math.cos(a)
        for j in range(J):
            (out_q[n, 4 * j], out_q[n, 4 * j + 1], out_q[n, 4 * j + 2],
             out_q[n, 4 * j + 3]) = q_mul(
                c[j], rot[n, 3 * j] * k[j], rot[n, 3 * j + 1] * k[j], rot[n, 3 * j + 2] * k[j],
                pose_q[n, 4 * j], pose_q[n, 4 * j + 1], pose_q[n, 4 * j + 2],
                pose_q[n, 4 * j + 3])


@njit(cache=True)
def inertialize_apply_into(out_rot, out_pos, off_rot, off_rot_vel, off_pos, off_pos_vel,
                           pose_rot, pose_pos, halflife, dt):
    """Decay the offsets by dt (critically damped, exact; below SNAP they become exactly 0)
    and add them to the posture. A character whose rotation offsets are all 0 after the
    decay skips the exp: exp(0) is the identity, so it gets identity . pose, the same bits."""
    _inertialize_apply_rows(out_rot, out_pos, off_rot, off_rot_vel, off_pos, off_pos_vel,
                            pose_rot, pose_pos, halflife, dt, *all_rows(out_rot.shape[0]))


@njit(cache=True, parallel=True)
def inertialize_apply_into_par(out_rot, out_pos, off_rot, off_rot_vel, off_pos, off_pos_vel,
                               pose_rot, pose_pos, halflife, dt):
    """`inertialize_apply_into` with the characters spread over threads."""
    n = out_rot.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _inertialize_apply_rows(out_rot, out_pos, off_rot, off_rot_vel, off_pos, off_pos_vel,
                                pose_rot, pose_pos, halflife, dt, start, stop)


# ---------------------------------------------------------------- stage: connect to the world
@njit(cache=True)
def _connect_rows(out_rot, out_pos, rel_rot, rel_pos, root_pos, root_yaw, start, stop):
    for n in range(start, stop):
        h = 0.5 * root_yaw[n]
        cw, cy = math.cos(h), math.sin(h)
        out_rot[n, 0, 0], out_rot[n, 0, 1], out_rot[n, 0, 2], out_rot[n, 0, 3] = q_mul(
            cw, 0.0, cy, 0.0, rel_rot[n, 0, 0], rel_rot[n, 0, 1], rel_rot[n, 0, 2], rel_rot[n, 0, 3])
        x, y, z = q_rotate(cw, 0.0, cy, 0.0, rel_pos[n, 0, 0], rel_pos[n, 0, 1], rel_pos[n, 0, 2])
        out_pos[n, 0, 0], out_pos[n, 0, 1], out_pos[n, 0, 2] = root_pos[n, 0] + x, y, root_pos[n, 2] + z
        for j in range(1, out_rot.shape[1]):
            for i in range(4):
                out_rot[n, j, i] = rel_rot[n, j, i]
            for i in range(3):
                out_pos[n, j, i] = rel_pos[n, j, i]


@njit(cache=True)
def connect_into(out_rot, out_pos, rel_rot, rel_pos, root_pos, root_yaw):
    """World-placed local posture: joint 0 (relative to the motion root) is mapped through the
    character's horizontal transform; only yaw and ground translation are applied, so the body
    keeps the clip's height and tilt. Other joints are copied."""
    _connect_rows(out_rot, out_pos, rel_rot, rel_pos, root_pos, root_yaw,
                  *all_rows(out_rot.shape[0]))


@njit(cache=True, parallel=True)
def connect_into_par(out_rot, out_pos, rel_rot, rel_pos, root_pos, root_yaw):
    """`connect_into` with the characters spread over threads."""
    n = out_rot.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _connect_rows(out_rot, out_pos, rel_rot, rel_pos, root_pos, root_yaw, start, stop)

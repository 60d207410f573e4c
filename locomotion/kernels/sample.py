"""Clip sampling (postures and root trajectories) and posture blending over a leading
character axis."""
import math

from numba import njit

from .quat import q_arc, q_slerp
from .spring import h_compose, h_inverse, wrap_heading


@njit(cache=True, inline="always")
def frame_and_alpha(t, frame_time, n_frames, loop):
    """Frame index k and fraction a in [0, 1) with t between frames k and k+1.

    A clip's duration is (F - 1) * frame_time. Looping treats the last frame as the first
    again (cycles are cut so frame F-1 repeats frame 0), clamping holds the end frames."""
    if n_frames < 2:
        return 0, 0.0
    duration = (n_frames - 1) * frame_time
    if loop:
        t = t - math.floor(t / duration) * duration
    elif t <= 0.0:
        return 0, 0.0
    elif t >= duration:
        return n_frames - 2, 1.0
    u = t / frame_time
    k = int(math.floor(u))
    if k >= n_frames - 1:
        k = n_frames - 2
    return k, min(1.0, max(0.0, u - k))


@njit(cache=True, inline="always")
def traj_at(traj, first, count, frame_time, t):
    """The motion root (x, z, yaw) of one clip at time t (clamped to the clip)."""
    k, a = frame_and_alpha(t, frame_time, count, False)
    r0, r1 = first + k, first + min(k + 1, count - 1)
    return ((1.0 - a) * traj[r0, 0] + a * traj[r1, 0], (1.0 - a) * traj[r0, 1] + a * traj[r1, 1],
            (1.0 - a) * traj[r0, 2] + a * traj[r1, 2])


@njit(cache=True, inline="always")
def traj_segment(traj, first, count, frame_time, ta, tb):
    """Root motion from ta to tb as a horizontal transform in the frame at ta:
    traj(ta)^-1 . traj(tb)."""
    ax, az, ay = traj_at(traj, first, count, frame_time, ta)
    bx, bz, by = traj_at(traj, first, count, frame_time, tb)
    ix, iz, iy = h_inverse(ax, az, ay)
    return h_compose(ix, iz, iy, bx, bz, by)


@njit(cache=True)
def sample_into(out_rot, out_pos, clip_rot, clip_pos, times, frame_time, loop):
    """Sample one clip at per-character times: out (N, J, 4/3), clip (F, J, 4/3), times (N,).

    Rotations slerp on the shorter arc between neighbouring frames, translations lerp."""
    F, J = clip_rot.shape[0], clip_rot.shape[1]
    for n in range(out_rot.shape[0]):
        k, a = frame_and_alpha(times[n], frame_time, F, loop)
        k1 = min(k + 1, F - 1)
        for j in range(J):
            out_rot[n, j, 0], out_rot[n, j, 1], out_rot[n, j, 2], out_rot[n, j, 3] = q_slerp(
                clip_rot[k, j, 0], clip_rot[k, j, 1], clip_rot[k, j, 2], clip_rot[k, j, 3],
                clip_rot[k1, j, 0], clip_rot[k1, j, 1], clip_rot[k1, j, 2], clip_rot[k1, j, 3], a)
            for c in range(3):
                out_pos[n, j, c] = (1.0 - a) * clip_pos[k, j, c] + a * clip_pos[k1, j, c]


@njit(cache=True)
def blend_into(out_rot, out_pos, a_rot, a_pos, b_rot, b_pos, weights):
    """Two-way posture blend per character: slerp rotations, lerp translations, weight of b."""
    for n in range(out_rot.shape[0]):
        w = weights[n]
        for j in range(out_rot.shape[1]):
            out_rot[n, j, 0], out_rot[n, j, 1], out_rot[n, j, 2], out_rot[n, j, 3] = q_slerp(
                a_rot[n, j, 0], a_rot[n, j, 1], a_rot[n, j, 2], a_rot[n, j, 3],
                b_rot[n, j, 0], b_rot[n, j, 1], b_rot[n, j, 2], b_rot[n, j, 3], w)
            for c in range(3):
                out_pos[n, j, c] = (1.0 - w) * a_pos[n, j, c] + w * b_pos[n, j, c]


@njit(cache=True)
def render_into(rot, pos, root, heading, prev_rot, prev_pos, now_rot, now_pos, prev_root,
                now_root, prev_yaw, now_yaw, a):
    """The render pose a of the way (0..1) from the previous step's world pose (N, J, 4 / 3)
    to this one's (slerp, lerp: sample.blend_into at weight a) and its motion root: root
    (N, 3) lerped, heading (N,) the short way round, wrapped to (-pi, pi]."""
    b = 1.0 - a
    for n in range(rot.shape[0]):
        for j in range(rot.shape[1]):
            rot[n, j, 0], rot[n, j, 1], rot[n, j, 2], rot[n, j, 3] = q_slerp(
                prev_rot[n, j, 0], prev_rot[n, j, 1], prev_rot[n, j, 2], prev_rot[n, j, 3],
                now_rot[n, j, 0], now_rot[n, j, 1], now_rot[n, j, 2], now_rot[n, j, 3], a)
            for c in range(3):
                pos[n, j, c] = b * prev_pos[n, j, c] + a * now_pos[n, j, c]
        for c in range(3):
            root[n, c] = b * prev_root[n, c] + a * now_root[n, c]
        heading[n] = wrap_heading(prev_yaw[n] + a * wrap_heading(now_yaw[n] - prev_yaw[n]))


@njit(cache=True)
def frame_arcs_into(out, rot, clip_start, clip_frames):
    """out (P, J, 4): q_arc of every bank row (a clip's frame k) to its next frame, per joint;
    a clip's last frame to itself. Sampling between frames k and k+1 (q_slerp_arc) then
    needs no dot product, acos or square root."""
    for c in range(clip_start.shape[0]):
        first, count = clip_start[c], clip_frames[c]
        for p in range(first, first + count):
            q = min(p + 1, first + count - 1)
            for j in range(rot.shape[1]):
                out[p, j, 0], out[p, j, 1], out[p, j, 2], out[p, j, 3] = q_arc(
                    rot[p, j, 0], rot[p, j, 1], rot[p, j, 2], rot[p, j, 3],
                    rot[q, j, 0], rot[q, j, 1], rot[q, j, 2], rot[q, j, 3])

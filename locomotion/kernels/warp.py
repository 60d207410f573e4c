"""Orientation warping (strafing in any direction) as batched kernels.

A character whose facing is locked plays a blend of the recorded directions nearest its move
direction; what the blend's travel still misses of the input is the warp angle (rad, per
character, eased by a critically damped spring): the motion root's step turns by it, the
pelvis (and the legs hanging from it) turns by it about the vertical through the motion
root, and the spine turns back by it in equal shares, so the chest keeps the facing. Applied
to the placed posture before FK and foot locking: planted feet travel with the root.
"""
from numba import njit, prange

from .chunks import all_rows, chunk_rows, num_chunks
from .quat import q_axis_angle, q_mul, q_rotate
from .spring import h_rotate, spring_follow


@njit(cache=True)
def _warp_root_rows(out_delta, warp, warp_vel, target, delta, halflife, dt, start, stop):
    for n in range(start, stop):
        if warp[n] != 0.0 or warp_vel[n] != 0.0 or target[n] != 0.0:
            a, v = spring_follow(warp[n], warp_vel[n], target[n], halflife, dt)
            if target[n] == 0.0 and abs(a) < 1e-6 and abs(v) < 1e-6:
                a, v = 0.0, 0.0      # settled back: the row costs nothing again
            warp[n], warp_vel[n] = a, v
        if warp[n] == 0.0:
            out_delta[n, 0], out_delta[n, 1] = delta[n, 0], delta[n, 1]
        else:
            out_delta[n, 0], out_delta[n, 1] = h_rotate(warp[n], delta[n, 0], delta[n, 1])
        out_delta[n, 2] = delta[n, 2]


@njit(cache=True)
def warp_root_into(out_delta, warp, warp_vel, target, delta, halflife, dt):
    """Ease warp (N,) (rate warp_vel) toward target (N,) over dt; out_delta (N, 3) = the
    root steps delta (N, 3) (dx, dz in the character frame, dyaw) with (dx, dz) turned by
    the warp."""
    _warp_root_rows(out_delta, warp, warp_vel, target, delta, halflife, dt,
                    *all_rows(warp.shape[0]))


@njit(cache=True, parallel=True)
def warp_root_into_par(out_delta, warp, warp_vel, target, delta, halflife, dt):
    n = warp.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _warp_root_rows(out_delta, warp, warp_vel, target, delta, halflife, dt, start, stop)


@njit(cache=True)
def _warp_pose_rows(local_rot, local_pos, root_pos, warp, chain, start, stop):
    share = 1.0 / (chain.shape[0] - 1)
    for n in range(start, stop):
        a = warp[n]
        if a == 0.0:
            continue
        # the pelvis (joint 0, placed in the world) turns about the root's vertical
        w, x, y, z = local_rot[n, 0, 0], local_rot[n, 0, 1], local_rot[n, 0, 2], local_rot[n, 0, 3]
        qw, qx, qy, qz = q_axis_angle(0.0, 1.0, 0.0, a)
        local_rot[n, 0, 0], local_rot[n, 0, 1], local_rot[n, 0, 2], local_rot[n, 0, 3] = q_mul(
            qw, qx, qy, qz, w, x, y, z)
        px, pz = h_rotate(a, local_pos[n, 0, 0] - root_pos[n, 0], local_pos[n, 0, 2] - root_pos[n, 2])
        local_pos[n, 0, 0], local_pos[n, 0, 2] = root_pos[n, 0] + px, root_pos[n, 2] + pz
        # each spine joint turns back a share about the world vertical, seen in its parent's
        # unwarped frame W: local' = (W^-1 Ry W) local
        for i in range(1, chain.shape[0]):
            ux, uy, uz = q_rotate(w, -x, -y, -z, 0.0, 1.0, 0.0)
            j = chain[i]
            lw, lx, ly, lz = local_rot[n, j, 0], local_rot[n, j, 1], local_rot[n, j, 2], local_rot[n, j, 3]
            qw, qx, qy, qz = q_axis_angle(ux, uy, uz, -a * share)
            local_rot[n, j, 0], local_rot[n, j, 1], local_rot[n, j, 2], local_rot[n, j, 3] = q_mul(
                qw, qx, qy, qz, lw, lx, ly, lz)
            w, x, y, z = q_mul(w, x, y, z, lw, lx, ly, lz)


@njit(cache=True)
def warp_pose_into(local_rot, local_pos, root_pos, warp, chain):
    """Warp the placed local postures (N, J, 4 / 3) of the rows with a warp (N,) != 0:
    chain (P,) the pelvis (joint 0) then the spine joints up to the chest."""
    _warp_pose_rows(local_rot, local_pos, root_pos, warp, chain, *all_rows(warp.shape[0]))


@njit(cache=True, parallel=True)
def warp_pose_into_par(local_rot, local_pos, root_pos, warp, chain):
    n = warp.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _warp_pose_rows(local_rot, local_pos, root_pos, warp, chain, start, stop)

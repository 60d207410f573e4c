"""Lean into turns: a batch kernel over characters, run on the world-placed local posture
after the layers, before look-at, FK and foot locking (control/crowd.py), so the foot lock
re-plants the feet under the leaning body.

Per character n: the motion root's ground speed v and yaw rate omega over the step (from
root_pos / prev_root_pos, root_yaw / prev_root_yaw) give the target roll
    gain * atan(v * omega / G), clamped to +-max_roll,
which lean (N,) follows on a critically damped spring (lean_vel (N,) its rate; `halflife`
as kernels/spring.py). A target under MIN_ROLL is 0: the root's yaw settling after a start,
or a clip's root wobbling, leans nobody. Positive is a roll to the character's left: into a left turn
(omega > 0, counter-clockwise seen from above).

The roll is about the heading's forward axis (sin yaw, 0, cos yaw), on `chain` (P,): the
joints from the root up to the chest, each the parent of the next. `shares` (P,) splits
the roll between them (0 for the pelvis's ancestors): the pelvis (chain[pelvis_at]) turns
its share about the ground point under it, so the legs tilt with the body instead of
swinging out, and each spine joint turns its share about itself; the chest and everything
above lean by the whole roll. A row whose lean is 0 (never turned, or settled back below
SNAP) is not touched: a straight line keeps the pose bit for bit.
"""
import math

from numba import njit, prange

from .chunks import all_rows, chunk_rows, num_chunks
from .quat import q_mul, q_rotate
from .spring import SNAP, spring_follow

G = 9.81     # m/s^2
MIN_ROLL = math.radians(0.5)


@njit(cache=True)
def _lean_rows(local_rot, local_pos, lean, lean_vel, root_pos, prev_root_pos, root_yaw,
               prev_root_yaw, chain, pelvis_at, shares, gain, max_roll, halflife, dt, start,
               stop):
    for n in range(start, stop):
        dx = root_pos[n, 0] - prev_root_pos[n, 0]
        dz = root_pos[n, 2] - prev_root_pos[n, 2]
        omega = (root_yaw[n] - prev_root_yaw[n]) / dt
        target = 0.0
        if omega != 0.0:
            v = math.sqrt(dx * dx + dz * dz) / dt
            target = min(max(gain * math.atan(v * omega / G), -max_roll), max_roll)
            if abs(target) < MIN_ROLL:
                target = 0.0
        x, xv = lean[n], lean_vel[n]
        if target == 0.0 and x == 0.0 and xv == 0.0:
            continue
        x, xv = spring_follow(x, xv, target, halflife, dt)
        if target == 0.0 and abs(x) < SNAP and abs(xv) < SNAP:
            x, xv = 0.0, 0.0
        x = min(max(x, -max_roll), max_roll)
        lean[n], lean_vel[n] = x, xv
        if x == 0.0:
            continue
        fx, fz = math.sin(root_yaw[n]), math.cos(root_yaw[n])
        # the parent's world rotation, as animated (the roll of joint k about the world
        # axis is p^-1 D p in its parent's frame: the rolls below commute with it), and
        # the world height up to the pelvis
        pw, px, py, pz = 1.0, 0.0, 0.0, 0.0
        oy = 0.0
        last, c, s = 0.0, 1.0, 0.0
        for k in range(chain.shape[0]):
            j = chain[k]
            lw, lx, ly, lz = local_rot[n, j, 0], local_rot[n, j, 1], local_rot[n, j, 2], local_rot[n, j, 3]
            if k <= pelvis_at:      # only the pelvis's height is needed
                oy += q_rotate(pw, px, py, pz, local_pos[n, j, 0], local_pos[n, j, 1], local_pos[n, j, 2])[1]
            share = shares[k]
            if share != 0.0:
                if share != last:     # the spine's joints share alike: one sin and cos
                    h = 0.5 * share * x
                    c, s, last = math.cos(h), math.sin(h), share
                # about -forward: the body's up turns toward its left
                dx_, dz_ = -s * fx, -s * fz
                if k == 0:          # the root: its parent is the world
                    aw, ax, ay, az = c, dx_, 0.0, dz_
                else:
                    aw, ax, ay, az = q_mul(pw, -px, -py, -pz, c, dx_, 0.0, dz_)
                    aw, ax, ay, az = q_mul(aw, ax, ay, az, pw, px, py, pz)
                if k == pelvis_at:
                    # about the ground under the pelvis: its height H turns toward the left
                    # (cos yaw, 0, -sin yaw) by the angle 2h
                    H = oy - root_pos[n, 1]
                    sa, ca1 = 2.0 * s * c, -2.0 * s * s
                    ex, ey, ez = q_rotate(pw, -px, -py, -pz, H * sa * fz, H * ca1, -H * sa * fx)
                    local_pos[n, j, 0] += ex
                    local_pos[n, j, 1] += ey
                    local_pos[n, j, 2] += ez
                local_rot[n, j, 0], local_rot[n, j, 1], local_rot[n, j, 2], local_rot[n, j, 3] = q_mul(
                    aw, ax, ay, az, lw, lx, ly, lz)
            pw, px, py, pz = q_mul(pw, px, py, pz, lw, lx, ly, lz)


@njit(cache=True)
def lean_into(local_rot, local_pos, lean, lean_vel, root_pos, prev_root_pos, root_yaw,
              prev_root_yaw, chain, pelvis_at, shares, gain, max_roll, halflife, dt):
    """Step every character's lean by dt and roll its chain in local_rot / local_pos
    (N, J, 4 / 3) in place."""
    _lean_rows(local_rot, local_pos, lean, lean_vel, root_pos, prev_root_pos, root_yaw,
               prev_root_yaw, chain, pelvis_at, shares, gain, max_roll, halflife, dt,
               *all_rows(local_rot.shape[0]))


@njit(cache=True, parallel=True)
def lean_into_par(local_rot, local_pos, lean, lean_vel, root_pos, prev_root_pos, root_yaw,
                  prev_root_yaw, chain, pelvis_at, shares, gain, max_roll, halflife, dt):
    """`lean_into` with the characters spread over threads."""
    n = local_rot.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _lean_rows(local_rot, local_pos, lean, lean_vel, root_pos, prev_root_pos, root_yaw,
                   prev_root_yaw, chain, pelvis_at, shares, gain, max_roll, halflife, dt,
                   start, stop)

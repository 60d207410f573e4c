"""Ground-following kernel (numba): the motion root's height and each foot's ground level,
from the ground's heights and normals sampled once per step.

A followed level is the sampled height plus an offset that decays on a critically damped
spring (`spring_decay_snap`): a change the surface's slope explains (gradient x the point's
horizontal move) passes straight through, so a slope is followed without lag; the rest (a
stair's riser, a jump of the sample point) goes into the offset, so the level stays
continuous in position and velocity and eases onto the new height.
"""
import math

from numba import njit

from .spring import spring_decay_snap

STAIR_GRADE = 0.6   # rise per run: 1.2 x common stairs' (15 cm risers, 30 cm treads)


@njit(cache=True, inline="always")
def _follow(off, off_vel, prev_h, prev_xz, primed, n, k, h, x, z, nx, ny, nz, halflife,
            max_speed, dt):
    """The followed level of point k of character n sampled at (x, z): height h, normal;
    beyond what the slope explains it moves at most max_speed (m/s)."""
    if primed[n]:
        # the part of the height change the local slope explains is followed exactly
        explained = -(nx * (x - prev_xz[n, k, 0]) + nz * (z - prev_xz[n, k, 1])) / max(ny, 1e-6)
        was = prev_h[n, k] + off[n, k]
        off[n, k] -= (h - prev_h[n, k]) - explained
        off[n, k], off_vel[n, k] = spring_decay_snap(off[n, k], off_vel[n, k], halflife, dt)
        # the level's own easing (beyond the slope's part) is rate-capped: no jump in a step;
        # a point moving fast keeps up with stairs as steep as STAIR_GRADE (a run up them)
        moved = math.hypot(x - prev_xz[n, k, 0], z - prev_xz[n, k, 1])
        cap = max(max_speed * dt, STAIR_GRADE * moved, abs(explained))
        rise = h + off[n, k] - was
        if rise > cap or rise < -cap:
            off[n, k] += min(max(rise, -cap), cap) - rise
            off_vel[n, k] = min(max(off_vel[n, k], -max_speed), max_speed)
    else:
        off[n, k], off_vel[n, k] = 0.0, 0.0
    prev_h[n, k], prev_xz[n, k, 0], prev_xz[n, k, 1] = h, x, z
    return h + off[n, k]


@njit(cache=True)
def ground_follow_into(root_pos, local_pos, world_pos, lift, off, off_vel, prev_h, prev_xz,
                       primed, height, normal, xz, columns, root_halflife, foot_halflife,
                       root_speed, dt, band):
    """Raise N connected poses (placed at y = 0) onto the ground, in place.

    State (N, 1 + L, ...): off/off_vel the followed levels' offsets, prev_h/prev_xz (2) last
    sample; primed (N,) (0: start at the ground, no easing); the root's level changes by at
    most root_speed (m/s) per step or what the slope explains. Inputs: height (N, P), normal
    (N, P, 3) and xz (N, P, 2) of the step's samples; columns (1 + L,) which sample the root
    and each foot follow; band (N, 2) (or (0, 2): none) the levels the root's may move
    within this step: it is held back at the band's edge (moving off it, never pushed
    onto it), so the pelvis riding on it moves at most so far in a step. Out: root_pos y =
    the root's level; local_pos joint 0 and every world_pos joint go up by it; lift (N, L)
    each foot's level over the root's."""
    prev_level = prev_h[:, 0] + off[:, 0]
    for n in range(root_pos.shape[0]):
        y = 0.0
        for k in range(columns.shape[0]):
            c = columns[k]
            level = _follow(off, off_vel, prev_h, prev_xz, primed, n, k, height[n, c],
                            xz[n, c, 0], xz[n, c, 1], normal[n, c, 0], normal[n, c, 1],
                            normal[n, c, 2], root_halflife if k == 0 else foot_halflife,
                            root_speed if k == 0 else math.inf, dt)
            if k == 0:
                if band.shape[0] and primed[n]:
                    was = prev_level[n]
                    held = min(max(level, min(was, band[n, 0])), max(was, band[n, 1]))
                    if held != level:
                        # the root is held back: its offset takes what it could not move
                        off[n, 0] += held - level
                        off_vel[n, 0] = 0.0
                        level = held
                y = level
            else:
                lift[n, k - 1] = level - y
        primed[n] = 1
        root_pos[n, 1] = y
        local_pos[n, 0, 1] += y
        for j in range(world_pos.shape[1]):
            world_pos[n, j, 1] += y

"""Layers and look-at: batch kernels over characters, run on the world-placed local posture
after the base blend and before FK and foot locking (control/crowd.py).

Layers. Per character n and layer l: layer_clip (N, L) int64 (-1: off), layer_time (N, L)
seconds into it, layer_fade (N, L) 0..1 and layer_fade_rate (N, L) per second (< 0 fading
out), layer_weight (N, L), layer_loop (N, L) uint8. The layer table masks (L, J) uint8 and
modes (L,) (OVERRIDE, ADDITIVE) is shared. A layer's clip is read from the store's bank
(kernels/pipeline.py), joints >= 1 (the root joint carries the placement and is never
layered). Its share is weight x smoothstep(fade):
  override  q = slerp(q_base, q_layer, share)
  additive  q = q_base . exp(share . log(q_ref^-1 . q_layer)), q_ref the clip's frame
            clip_ref[c] (its first, or its sidecar's additive_reference)
A one-shot (loop 0) starts fading out one fade before its end and turns off at fade 0.

Look-at. Per character: look_target (N, 3) world point, look_goal (N,) wanted weight (0:
released), look_w / look_w_vel (N,) the eased weight, look_ang / look_ang_vel (N, 2) the
eased (yaw relative to the heading, pitch) of the gaze, look_raw (N,) the target's yaw
unwrapped since the last time it was in front (so a target passing behind keeps its side:
clamped, never flipped). The chain (upper spine, neck, head: `chain` indices into `path`,
the joints from the root to the head) turns by shares of one rotation that brings the
head's forward (`forward` at rest, rotated by the head's world rotation) onto the gaze.
A row with no layer on and no look-at costs a test of its columns.
"""
import math

from numba import njit, prange

from .chunks import all_rows, chunk_rows, num_chunks
from .quat import q_exp, q_log, q_mul, q_rotate, q_slerp
from .sample import frame_and_alpha
from .spring import SNAP, smoothstep, spring_follow, wrap_angle

OVERRIDE, ADDITIVE = 0, 1
MODES = ("override", "additive")


@njit(cache=True, inline="always")
def _layer_share(layer_clip, layer_time, layer_fade, layer_fade_rate, layer_weight, layer_loop,
                 clip_frames, clip_dt, n, l, dt):
    """Advance layer l of character n by dt; its share of the posture now (0: none)."""
    c = layer_clip[n, l]
    if c < 0:
        return 0.0
    rate = layer_fade_rate[n, l]
    duration = (clip_frames[c] - 1) * clip_dt[c]
    t = layer_time[n, l] + dt
    if layer_loop[n, l] != 0:
        if duration > 0.0 and t >= duration:
            t = t % duration
    else:
        t = min(t, duration)
        if rate > 0.0 and duration - t <= 1.0 / rate:
            rate = -rate
    fade = min(max(layer_fade[n, l] + rate * dt, 0.0), 1.0)
    layer_time[n, l], layer_fade[n, l], layer_fade_rate[n, l] = t, fade, rate
    if fade <= 0.0 and rate < 0.0:
        layer_clip[n, l] = -1
        return 0.0
    return layer_weight[n, l] * smoothstep(fade)


@njit(cache=True)
def _layers_rows(local_rot, layer_clip, layer_time, layer_fade, layer_fade_rate, layer_weight,
                 layer_loop, masks, modes, rel_rot, clip_start, clip_frames, clip_dt, clip_ref,
                 dt, start, stop):
    for n in range(start, stop):
        for l in range(masks.shape[0]):
            w = _layer_share(layer_clip, layer_time, layer_fade, layer_fade_rate, layer_weight,
                             layer_loop, clip_frames, clip_dt, n, l, dt)
            if w == 0.0:
                continue
            c = layer_clip[n, l]
            k, a = frame_and_alpha(layer_time[n, l], clip_dt[c], clip_frames[c], False)
            r0 = clip_start[c] + k
            r1 = clip_start[c] + min(k + 1, clip_frames[c] - 1)
            rr = clip_start[c] + clip_ref[c]
            for j in range(1, local_rot.shape[1]):
                if masks[l, j] == 0:
                    continue
                if a == 0.0:    # on a frame (a clip at the step rate): no interpolation
                    tw, tx, ty, tz = rel_rot[r0, j, 0], rel_rot[r0, j, 1], rel_rot[r0, j, 2], rel_rot[r0, j, 3]
                else:
                    tw, tx, ty, tz = q_slerp(
                        rel_rot[r0, j, 0], rel_rot[r0, j, 1], rel_rot[r0, j, 2], rel_rot[r0, j, 3],
                        rel_rot[r1, j, 0], rel_rot[r1, j, 1], rel_rot[r1, j, 2], rel_rot[r1, j, 3], a)
                bw, bx, by, bz = local_rot[n, j, 0], local_rot[n, j, 1], local_rot[n, j, 2], local_rot[n, j, 3]
                if modes[l] == OVERRIDE:
                    if w >= 1.0:    # slerp at 1 is the layer's rotation: skip the trigonometry
                        qw, qx, qy, qz = tw, tx, ty, tz
                    else:
                        qw, qx, qy, qz = q_slerp(bw, bx, by, bz, tw, tx, ty, tz, w)
                else:
                    dw, dx, dy, dz = q_mul(rel_rot[rr, j, 0], -rel_rot[rr, j, 1],
                                           -rel_rot[rr, j, 2], -rel_rot[rr, j, 3], tw, tx, ty, tz)
                    vx, vy, vz = q_log(dw, dx, dy, dz)
                    ew, ex, ey, ez = q_exp(w * vx, w * vy, w * vz)
                    qw, qx, qy, qz = q_mul(bw, bx, by, bz, ew, ex, ey, ez)
                local_rot[n, j, 0], local_rot[n, j, 1], local_rot[n, j, 2], local_rot[n, j, 3] = qw, qx, qy, qz


@njit(cache=True)
def layers_into(local_rot, layer_clip, layer_time, layer_fade, layer_fade_rate, layer_weight,
                layer_loop, masks, modes, rel_rot, clip_start, clip_frames, clip_dt, clip_ref, dt):
    """Advance every character's layers by dt and apply them to local_rot (N, J, 4) in place."""
    _layers_rows(local_rot, layer_clip, layer_time, layer_fade, layer_fade_rate, layer_weight,
                 layer_loop, masks, modes, rel_rot, clip_start, clip_frames, clip_dt, clip_ref,
                 dt, *all_rows(local_rot.shape[0]))


@njit(cache=True, parallel=True)
def layers_into_par(local_rot, layer_clip, layer_time, layer_fade, layer_fade_rate,
                    layer_weight, layer_loop, masks, modes, rel_rot, clip_start, clip_frames,
                    clip_dt, clip_ref, dt):
    """`layers_into` with the characters spread over threads."""
    n = local_rot.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _layers_rows(local_rot, layer_clip, layer_time, layer_fade, layer_fade_rate,
                     layer_weight, layer_loop, masks, modes, rel_rot, clip_start, clip_frames,
                     clip_dt, clip_ref, dt, start, stop)


# ---------------------------------------------------------------- look-at
@njit(cache=True, inline="always")
def _angles(yaw0, x, y, z):
    """(yaw relative to heading yaw0, pitch) of a world direction."""
    return wrap_angle(math.atan2(x, z) - yaw0), math.atan2(y, math.sqrt(x * x + z * z))


@njit(cache=True)
def _look_rows(local_rot, local_pos, path, chain_from, unit, forward, look_target, look_goal,
               look_w, look_w_vel, look_ang, look_ang_vel, look_raw, root_yaw, limits, halflife,
               wrot, wpos, dt, start, stop):
    P = path.shape[0]
    for n in range(start, stop):
        if look_goal[n] == 0.0 and look_w[n] == 0.0:
            continue
        # world transforms along the path (the root joint's local is its world)
        for k in range(P):
            j = path[k]
            if k == 0:
                for i in range(4):
                    wrot[n, k, i] = local_rot[n, j, i]
                for i in range(3):
                    wpos[n, k, i] = local_pos[n, j, i]
                continue
            pw, px, py, pz = wrot[n, k - 1, 0], wrot[n, k - 1, 1], wrot[n, k - 1, 2], wrot[n, k - 1, 3]
            ox, oy, oz = q_rotate(pw, px, py, pz, local_pos[n, j, 0], local_pos[n, j, 1], local_pos[n, j, 2])
            wpos[n, k, 0], wpos[n, k, 1], wpos[n, k, 2] = wpos[n, k - 1, 0] + ox, wpos[n, k - 1, 1] + oy, wpos[n, k - 1, 2] + oz
            wrot[n, k, 0], wrot[n, k, 1], wrot[n, k, 2], wrot[n, k, 3] = q_mul(
                pw, px, py, pz, local_rot[n, j, 0], local_rot[n, j, 1], local_rot[n, j, 2], local_rot[n, j, 3])
        h = P - 1
        hw, hx, hy, hz = wrot[n, h, 0], wrot[n, h, 1], wrot[n, h, 2], wrot[n, h, 3]
        fx, fy, fz = q_rotate(hw, hx, hy, hz, forward[0], forward[1], forward[2])
        yaw0 = root_yaw[n]
        if look_goal[n] > 0.0:
            dx = look_target[n, 0] - wpos[n, h, 0]
            dy = look_target[n, 1] - wpos[n, h, 1]
            dz = look_target[n, 2] - wpos[n, h, 2]
            raw, pitch = _angles(yaw0, dx, dy, dz)
            if look_w[n] == 0.0:     # easing in from the animation's own gaze
                look_ang[n, 0], look_ang[n, 1] = _angles(yaw0, fx, fy, fz)
                look_ang_vel[n, 0], look_ang_vel[n, 1] = 0.0, 0.0
                look_raw[n] = raw
            if abs(raw) > limits[0]:   # keep the side it went behind on
                raw = look_raw[n] + wrap_angle(raw - look_raw[n])
            look_raw[n] = raw
            gy = min(max(raw, -limits[0]), limits[0])
            gp = min(max(pitch, -limits[1]), limits[1])
            look_ang[n, 0], look_ang_vel[n, 0] = spring_follow(look_ang[n, 0], look_ang_vel[n, 0], gy, halflife, dt)
            look_ang[n, 1], look_ang_vel[n, 1] = spring_follow(look_ang[n, 1], look_ang_vel[n, 1], gp, halflife, dt)
        w, wv = spring_follow(look_w[n], look_w_vel[n], look_goal[n], halflife, dt)
        if look_goal[n] == 0.0 and abs(w) < SNAP and abs(wv) < SNAP:
            w, wv = 0.0, 0.0
        look_w[n], look_w_vel[n] = w, wv
        if w == 0.0:
            continue
        # the rotation taking the head's forward onto the gaze (shortest arc)
        ya, pa = look_ang[n, 0] + yaw0, look_ang[n, 1]
        gx, gy_, gz = math.cos(pa) * math.sin(ya), math.sin(pa), math.cos(pa) * math.cos(ya)
        cx, cy, cz = fy * gz - fz * gy_, fz * gx - fx * gz, fx * gy_ - fy * gx
        d = fx * gx + fy * gy_ + fz * gz
        qw, qx, qy, qz = 1.0 + d, cx, cy, cz
        norm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        if norm < 1e-9:
            continue
        vx, vy, vz = q_log(qw / norm, qx / norm, qy / norm, qz / norm)
        # joint m of the chain (1, 2, ...) turns by D = B^m, B = Q^(w unit), about its own
        # pivot: local' = Wp^-1 D Wp local (powers of one rotation commute, so the head,
        # with unit = 1 / (1 + 2 + ... + chain), gets Q^w); B^m by products, no more exps
        t = w * unit
        bw, bx, by, bz = q_exp(t * vx, t * vy, t * vz)
        dw, dx, dy, dz = 1.0, 0.0, 0.0, 0.0
        for k in range(chain_from, P):
            j = path[k]
            dw, dx, dy, dz = q_mul(dw, dx, dy, dz, bw, bx, by, bz)
            pw, px, py, pz = wrot[n, k - 1, 0], wrot[n, k - 1, 1], wrot[n, k - 1, 2], wrot[n, k - 1, 3]
            aw, ax, ay, az = q_mul(pw, -px, -py, -pz, dw, dx, dy, dz)
            aw, ax, ay, az = q_mul(aw, ax, ay, az, pw, px, py, pz)
            local_rot[n, j, 0], local_rot[n, j, 1], local_rot[n, j, 2], local_rot[n, j, 3] = q_mul(
                aw, ax, ay, az, local_rot[n, j, 0], local_rot[n, j, 1], local_rot[n, j, 2], local_rot[n, j, 3])


@njit(cache=True)
def look_into(local_rot, local_pos, path, chain_from, unit, forward, look_target, look_goal,
              look_w, look_w_vel, look_ang, look_ang_vel, look_raw, root_yaw, limits, halflife,
              wrot, wpos, dt):
    """Turn each looking character's chain toward its target in local_rot (N, J, 4), in
    place. path (P,) joints root .. head, chain_from the first that turns (each joint up
    the chain turns one `unit` of the rotation more than the one below), forward (3,) the
    body's at rest, limits (yaw, pitch)
    radians, wrot / wpos (N, P, 4 / 3) scratch."""
    _look_rows(local_rot, local_pos, path, chain_from, unit, forward, look_target, look_goal,
               look_w, look_w_vel, look_ang, look_ang_vel, look_raw, root_yaw, limits, halflife,
               wrot, wpos, dt, *all_rows(local_rot.shape[0]))


@njit(cache=True, parallel=True)
def look_into_par(local_rot, local_pos, path, chain_from, unit, forward, look_target,
                  look_goal, look_w, look_w_vel, look_ang, look_ang_vel, look_raw, root_yaw,
                  limits, halflife, wrot, wpos, dt):
    """`look_into` with the characters spread over threads."""
    n = local_rot.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _look_rows(local_rot, local_pos, path, chain_from, unit, forward, look_target,
                   look_goal, look_w, look_w_vel, look_ang, look_ang_vel, look_raw, root_yaw,
                   limits, halflife, wrot, wpos, dt, start, stop)

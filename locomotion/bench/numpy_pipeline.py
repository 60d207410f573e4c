"""The crowd's pose pipeline in vectorised plain numpy: the baseline the numba kernels are
measured against (`python -m locomotion profile` prints numpy_ratio, `bench fk` the FK one).

Same math as the kernels (kernels/pipeline.py, kernels/fk.py), each stage one set of
whole-array expressions over the crowd's own arrays (leading character axis N, J joints):
  sample       both slots' clips at their times, from the shared store (empty slots kept)
  blend        the slots' crossfade: shortest-arc slerp per joint, translations lerp
  inertialize  offsets decayed (critically damped, exact; snapped to 0 below SNAP) and added
  connect      joint 0 placed in the world by the motion root's yaw and ground position
  fk           world joint transforms, one whole-batch expression per joint
Foot locking is left out (its per-foot state machine does not vectorise into a few array
expressions); the profiler compares these five stages only.

    inputs = inputs_of(crowd)                  # copies of what the stages read
    out, seconds = run(inputs, crowd.store, crowd.skeleton.parents, crowd.dt)
"""
import time

import numpy as np

from ..kernels.spring import LN2, SNAP

STAGES = ("sample", "blend", "inertialize", "connect", "fk")
INPUTS = ("slot_clip", "slot_time", "weight", "slot_rot", "slot_pos", "off_rot", "off_rot_vel",
          "off_pos", "off_pos_vel", "halflife", "root_pos", "root_yaw")
EPS = 1e-12          # kernels/quat.py: a quaternion shorter than this normalises to identity


def inputs_of(crowd):
    """Copies of the crowd's arrays the pipeline reads ({name: array}, crowd.s's names)."""
    return {name: getattr(crowd.s, name).copy() for name in INPUTS}


# ---------------------------------------------------------------- quaternion helpers
def _normalize(q):
    n = np.sqrt((q * q).sum(-1, keepdims=True))
    small = n < EPS
    out = q / np.where(small, 1.0, n)
    return np.where(small, np.array([1.0, 0.0, 0.0, 0.0]), out)


def _mul(a, b):
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack((aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw), -1)


def _rotate(q, v):
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    vx, vy, vz = np.moveaxis(v, -1, 0)
    tx, ty, tz = 2.0 * (qy * vz - qz * vy), 2.0 * (qz * vx - qx * vz), 2.0 * (qx * vy - qy * vx)
    return np.stack((vx + qw * tx + (qy * tz - qz * ty), vy + qw * ty + (qz * tx - qx * tz),
                     vz + qw * tz + (qx * ty - qy * tx)), -1)


def _slerp(a, b, t):
    """Shortest-arc slerp of (..., 4) quaternions by t (...,); nlerp where nearly parallel."""
    d = (a * b).sum(-1)
    flip = d < 0.0
    b = np.where(flip[..., None], -b, b)
    d = np.where(flip, -d, d)
    near = d > 0.9995
    t4 = t[..., None]
    lerp = _normalize(a + t4 * (b - a))
    th = np.arccos(np.minimum(d, 0.9995))
    s = np.sin(th)
    ka, kb = np.sin((1.0 - t) * th) / s, np.sin(t * th) / s
    return np.where(near[..., None], lerp, ka[..., None] * a + kb[..., None] * b)


def _exp(v):
    """exp of half rotation vectors (..., 3) -> unit quaternions (..., 4)."""
    a = np.sqrt((v * v).sum(-1))
    small = a < 1e-9
    k = np.sin(a) / np.where(small, 1.0, a)
    big = np.concatenate((np.cos(a)[..., None], v * k[..., None]), -1)
    tiny = _normalize(np.concatenate((np.ones(v.shape[:-1] + (1,)), v), -1))
    return np.where(small[..., None], tiny, big)


# ---------------------------------------------------------------- stages
def sample(out_rot, out_pos, store, slot_clip, slot_time):
    """out (N, 2, J, 4/3): each playing slot's clip posture at its time (empty slots kept)."""
    n, s = np.nonzero(slot_clip >= 0)
    c, t = slot_clip[n, s], slot_time[n, s]
    ft, F = store.clip_dt[c], store.clip_frames[c]
    u = t / ft
    k = np.minimum(np.floor(u), F - 2)
    a = np.clip(u - k, 0.0, 1.0)
    at_start, at_end = t <= 0.0, t >= (F - 1) * ft
    k = np.where(at_start, 0, np.where(at_end, F - 2, k))
    a = np.where(at_start, 0.0, np.where(at_end, 1.0, a))
    one = F < 2
    k, a = np.where(one, 0, k).astype(np.int64), np.where(one, 0.0, a)
    r0 = store.clip_start[c] + k
    r1 = store.clip_start[c] + np.minimum(k + 1, F - 1)
    a3 = a[:, None]
    out_rot[n, s] = _slerp(store.rel_rot[r0], store.rel_rot[r1], np.repeat(a3, out_rot.shape[2], 1))
    out_pos[n, s] = (1.0 - a3[..., None]) * store.rel_pos[r0] + a3[..., None] * store.rel_pos[r1]


def blend(slot_rot, slot_pos, slot_clip, weight):
    """(N, J, 4), (N, J, 3): slot 0 -> slot 1 by weight; one playing slot is copied."""
    single = slot_clip[:, 1] == -1
    w = np.where(single, 0.0, weight)[:, None]
    rot = _slerp(slot_rot[:, 0], slot_rot[:, 1], np.repeat(w, slot_rot.shape[2], 1))
    rot = np.where(single[:, None, None], slot_rot[:, 0], rot)
    pos = (1.0 - w[..., None]) * slot_pos[:, 0] + w[..., None] * slot_pos[:, 1]
    return rot, np.where(single[:, None, None], slot_pos[:, 0], pos)


def _decay(x, v, y, dt):
    """x, v in place after dt of a critically damped spring to 0 (damping y), snapped."""
    j1 = v + x * y
    e = np.exp(-y * dt)
    nx, nv = e * (x + j1 * dt), e * (v - j1 * y * dt)
    settled = (np.abs(nx) < SNAP) & (np.abs(nv) < SNAP)
    x[:] = np.where(settled, 0.0, nx)
    v[:] = np.where(settled, 0.0, nv)


def inertialize(off_rot, off_rot_vel, off_pos, off_pos_vel, pose_rot, pose_pos, halflife, dt):
    """Decay the offsets (in place) and add them to the posture: (N, J, 4), (N, J, 3)."""
    y = (2.0 * LN2 / np.maximum(halflife, 1e-5))[:, None, None]
    _decay(off_rot, off_rot_vel, y, dt)
    _decay(off_pos, off_pos_vel, y, dt)
    return _mul(_exp(off_rot), pose_rot), pose_pos + off_pos


def connect(rel_rot, rel_pos, root_pos, root_yaw):
    """World-placed local posture: joint 0 through the motion root's yaw and ground position."""
    h = 0.5 * root_yaw
    z = np.zeros_like(h)
    yaw = np.stack((np.cos(h), z, np.sin(h), z), -1)
    rot, pos = rel_rot.copy(), rel_pos.copy()
    rot[:, 0] = _mul(yaw, rel_rot[:, 0])
    p = _rotate(yaw, rel_pos[:, 0])
    pos[:, 0] = np.stack((root_pos[:, 0] + p[:, 0], p[:, 1], root_pos[:, 2] + p[:, 2]), -1)
    return rot, pos


def fk_numpy(rot_ls, pos_ls, parents):
    """Vectorised plain-numpy FK: one pass over the joints, each a whole-batch array
    expression on joint-major (SoA) copies so every component slice is contiguous."""
    rl = np.ascontiguousarray(rot_ls.transpose(1, 2, 0))  # (J, 4, N)
    tl = np.ascontiguousarray(pos_ls.transpose(1, 2, 0))  # (J, 3, N)
    rw, tw = np.empty_like(rl), np.empty_like(tl)
    for j, p in enumerate(parents):
        if p < 0:
            rw[j], tw[j] = rl[j], tl[j]
            continue
        pw, px, py, pz = rw[p]
        lw, lx, ly, lz = rl[j]
        rw[j] = (pw * lw - px * lx - py * ly - pz * lz, pw * lx + px * lw + py * lz - pz * ly,
                 pw * ly - px * lz + py * lw + pz * lx, pw * lz + px * ly - py * lx + pz * lw)
        vx, vy, vz = tl[j]
        cx, cy, cz = 2.0 * (py * vz - pz * vy), 2.0 * (pz * vx - px * vz), 2.0 * (px * vy - py * vx)
        tw[j] = (tw[p, 0] + vx + pw * cx + (py * cz - pz * cy),
                 tw[p, 1] + vy + pw * cy + (pz * cx - px * cz),
                 tw[p, 2] + vz + pw * cz + (px * cy - py * cx))
    return rw.transpose(2, 0, 1), tw.transpose(2, 0, 1)


# ---------------------------------------------------------------- the chain
def run(inputs, store, parents, dt):
    """The five stages on `inputs` (from `inputs_of`; its slot and offset arrays are updated
    in place, as the kernels update the crowd's). Returns ({stage output name: array},
    {stage: seconds})."""
    clock = time.perf_counter
    x = inputs
    t0 = clock()
    sample(x["slot_rot"], x["slot_pos"], store, x["slot_clip"], x["slot_time"])
    t1 = clock()
    blend_rot, blend_pos = blend(x["slot_rot"], x["slot_pos"], x["slot_clip"], x["weight"])
    t2 = clock()
    rel_rot, rel_pos = inertialize(x["off_rot"], x["off_rot_vel"], x["off_pos"], x["off_pos_vel"],
                                   blend_rot, blend_pos, x["halflife"], dt)
    t3 = clock()
    local_rot, local_pos = connect(rel_rot, rel_pos, x["root_pos"], x["root_yaw"])
    t4 = clock()
    world_rot, world_pos = fk_numpy(local_rot, local_pos, parents)
    t5 = clock()
    out = {"slot_rot": x["slot_rot"], "slot_pos": x["slot_pos"], "blend_rot": blend_rot,
           "blend_pos": blend_pos, "rel_rot": rel_rot, "rel_pos": rel_pos,
           "local_rot": local_rot, "local_pos": local_pos, "world_rot": world_rot,
           "world_pos": world_pos}
    return out, dict(zip(STAGES, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4)))

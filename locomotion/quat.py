"""Quaternion math for arrays of any leading shape (w x y z, float64).

Thin wrappers over `locomotion.kernels.quat`: they broadcast, flatten to contiguous (N, 4),
call the jitted kernel and restore the shape. Use the kernels directly in hot loops.
"""
import numpy as np

from .kernels import quat as K

AXES = {"X": 0, "Y": 1, "Z": 2}
IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def _flat(a, width):
    a = np.ascontiguousarray(a, dtype=np.float64)
    return a.reshape(-1, width)


def _unary(kernel, a, width, out_tail, *params):
    """kernel(out, a, *params) over a (..., width) seen as contiguous (n, width) rows; out is
    (n,) + out_tail, returned as (...,) + out_tail."""
    a = np.asarray(a, dtype=np.float64)
    lead = a.shape[:-1]
    out = np.empty((int(np.prod(lead)),) + out_tail)
    kernel(out, _flat(a, width), *params)
    return out.reshape(lead + out_tail)


def _pair(a, b, wa, wb):
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    lead = np.broadcast_shapes(a.shape[:-1], b.shape[:-1])
    a = np.broadcast_to(a, lead + (wa,))
    b = np.broadcast_to(b, lead + (wb,))
    return lead, _flat(a, wa), _flat(b, wb)


def mul(a, b):
    lead, a, b = _pair(a, b, 4, 4)
    out = np.empty((a.shape[0], 4))
    K.mul_into(out, a, b)
    return out.reshape(lead + (4,))


def inv(q):
    return _unary(K.inv_into, q, 4, (4,))


def rotate(q, v):
    lead, q, v = _pair(q, v, 4, 3)
    out = np.empty((q.shape[0], 3))
    K.rotate_into(out, q, v)
    return out.reshape(lead + (3,))


def normalize(q):
    return _unary(K.normalize_into, q, 4, (4,))


def axes_code(order):
    """'ZXY' -> int64 array [2, 0, 1]."""
    return np.array([AXES[c] for c in order.upper()], dtype=np.int64)


def from_euler(angles, order):
    """Rotation R_order[0](a0) R_order[1](a1) ... (radians), BVH's channel convention."""
    return _unary(K.from_euler_into, angles, np.shape(angles)[-1], (4,), axes_code(order))


def to_euler(q, order):
    """Angles (radians) for three distinct axes in `order`, inverse of `from_euler`."""
    if len(order) != 3 or len(set(order.upper())) != 3:
        raise ValueError(f"to_euler needs three distinct axes, got {order!r}")
    return _unary(K.to_euler_into, q, 4, (3,), axes_code(order))


def to_matrix(q):
    return _unary(K.to_matrix_into, q, 4, (3, 3))


def from_matrix(m):
    m = np.ascontiguousarray(m, dtype=np.float64)
    out = np.empty((int(np.prod(m.shape[:-2])), 4))
    K.from_matrix_into(out, m.reshape(-1, 3, 3))
    return out.reshape(m.shape[:-2] + (4,))


def _interpolate(kernel, a, b, t):
    lead, a, b = _pair(a, b, 4, 4)
    t = _flat(np.broadcast_to(np.asarray(t, dtype=np.float64), lead)[..., None], 1)[:, 0]
    out = np.empty((a.shape[0], 4))
    kernel(out, a, b, np.ascontiguousarray(t))
    return out.reshape(lead + (4,))


def slerp(a, b, t):
    """Shortest-arc spherical interpolation; t broadcasts against the leading shape."""
    return _interpolate(K.slerp_into, a, b, t)


def nlerp(a, b, t):
    """Shortest-arc normalised linear interpolation; t broadcasts as for slerp."""
    return _interpolate(K.nlerp_into, a, b, t)


def log(q):
    """Half rotation vector (axis * angle / 2) on the shorter arc."""
    return _unary(K.log_into, q, 4, (3,))


def exp(v):
    return _unary(K.exp_into, v, 3, (4,))


def swing_twist(q, axis):
    """Split q = swing * twist with twist about the unit `axis`. Returns (swing, twist)."""
    q = np.asarray(q, dtype=np.float64)
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    n = int(np.prod(q.shape[:-1]))
    sw, tw = np.empty((n, 4)), np.empty((n, 4))
    K.swing_twist_into(sw, tw, _flat(q, 4), axis)
    return sw.reshape(q.shape), tw.reshape(q.shape)


def yaw(q, forward=(0.0, 0.0, 1.0)):
    """Heading about +Y of the rotated local `forward` axis (the course's ComputeOrientation)."""
    return _unary(K.yaw_into, q, 4, (), np.asarray(forward, dtype=np.float64))


def from_yaw(angle):
    a = np.asarray(angle, dtype=np.float64)
    out = np.empty((a.size, 4))
    K.from_yaw_into(out, np.ascontiguousarray(a.reshape(-1)))
    return out.reshape(a.shape + (4,))


def from_axis_angle(axis, angle):
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    h = 0.5 * np.asarray(angle, dtype=np.float64)[..., None]
    return np.concatenate([np.cos(h), axis * np.sin(h)], axis=-1)

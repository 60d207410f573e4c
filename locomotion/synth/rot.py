"""3x3 rotation matrices for the generator (right-handed, column vectors, radians)."""
import numpy as np


def rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def ry(a):
    """Yaw: ry(a) turns +Z towards +X (counter-clockwise seen from above for a > 0)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def frame_from_axes(y_axis, forward):
    """Rotation whose local +Y is `y_axis` and whose local +Z is `forward` made orthogonal to it."""
    y = y_axis / np.linalg.norm(y_axis)
    z = forward - np.dot(forward, y) * y
    z /= np.linalg.norm(z)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=1)


def smoothstep(u):
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def hermite(p0, m0, p1, m1, s):
    """Cubic Hermite on s in [0, 1] with end values p0, p1 and end slopes m0, m1 (per unit s)."""
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0
            + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1)

"""Motion math shared by every stage: critically damped springs, smoothstep, angle wrapping and
horizontal transforms (as Holden's spring.h). One implementation each; Python callers use
the same code through `.py_func`.

Springs are solved exactly for a step of any length (so 30, 60 and 120 Hz follow the same
curve). Their damping is y = 2 ln2 / halflife: the distance to the goal halves every
`halflife` seconds once the spring is under way.

A horizontal transform is (x, z, yaw): a rotation about +Y followed by a ground translation.
Heading convention: facing = (sin yaw, 0, cos yaw), positive yaw turns counter-clockwise seen
from above.
"""
import math

from numba import njit

LN2 = 0.6931471805599453
SNAP = 1e-5   # a decaying value (and its rate) below this is exactly 0: no subnormal tails


@njit(cache=True, inline="always")
def damping(halflife):
    return 2.0 * LN2 / max(halflife, 1e-5)


@njit(cache=True, inline="always")
def spring_decay(x, v, halflife, dt):
    """(x, v) after dt of a critically damped spring pulling x to 0 (Holden's
    decay_spring_damper_exact)."""
    y = damping(halflife)
    return spring_decay_by(x, v, y, math.exp(-y * dt), dt)


@njit(cache=True, inline="always")
def spring_decay_by(x, v, y, e, dt):
    """`spring_decay` given the damping y and e = exp(-y dt): many springs of one halflife
    (a character's joint offsets) pay for one division and one exp."""
    j1 = v + x * y
    return e * (x + j1 * dt), e * (v - j1 * y * dt)


@njit(cache=True, inline="always")
def snap(x, v):
    """(x, v), or exactly (0, 0) once both are below SNAP."""
    if abs(x) < SNAP and abs(v) < SNAP:
        return 0.0, 0.0
    return x, v


@njit(cache=True, inline="always")
def snap_h(x, z, vx, vz):
    """(x, z, vx, vz), or exactly 0 once the ground vector and its rate are both shorter than
    SNAP."""
    if x * x + z * z < SNAP * SNAP and vx * vx + vz * vz < SNAP * SNAP:
        return 0.0, 0.0, 0.0, 0.0
    return x, z, vx, vz


@njit(cache=True, inline="always")
def spring_decay_snap(x, v, halflife, dt):
    """`spring_decay`, with a value and rate that have both decayed below SNAP set to exactly
    0: decaying offsets otherwise end in subnormal numbers, which cost ~25x per operation."""
    x, v = spring_decay(x, v, halflife, dt)
    return snap(x, v)


@njit(cache=True, inline="always")
def spring_decay_snap_h(x, z, vx, vz, halflife, dt):
    """`spring_decay_snap` of a ground vector (x, z) with its rate (vx, vz): snapped by their
    lengths, not component by component, so the same in any yaw frame (a world offset snapped
    per axis ends a step earlier or later in a turned world)."""
    x, vx = spring_decay(x, vx, halflife, dt)
    z, vz = spring_decay(z, vz, halflife, dt)
    return snap_h(x, z, vx, vz)


@njit(cache=True, inline="always")
def spring_follow(x, v, target, halflife, dt):
    """(x, v) after dt of a critically damped spring pulling x onto a fixed target."""
    d, v = spring_decay(x - target, v, halflife, dt)
    return target + d, v


@njit(cache=True, inline="always")
def smoothstep(u):
    """0 at u <= 0 (and for NaN), 1 at u >= 1, C1 smoothstep between."""
    if not u > 0.0:
        return 0.0
    if u >= 1.0:
        return 1.0
    return u * u * (3.0 - 2.0 * u)


@njit(cache=True, inline="always")
def wrap_angle(a):
    """a wrapped into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True, inline="always")
def wrap_heading(yaw):
    """A yaw wrapped into (-pi, pi], bit for bit as control/placement.wrap_heading (the
    heading's range; wrap_angle's [-pi, pi) is the kernels' own)."""
    return -((math.pi - yaw) % (2.0 * math.pi) - math.pi)


@njit(cache=True, inline="always")
def h_rotate(yaw, x, z):
    """Rotate a ground vector by yaw about +Y (yaw 0 maps +Z to +Z, yaw pi/2 maps +Z to +X)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return c * x + s * z, -s * x + c * z


@njit(cache=True, inline="always")
def h_compose(ax, az, ayaw, bx, bz, byaw):
    """a . b: apply b in a's frame."""
    rx, rz = h_rotate(ayaw, bx, bz)
    return ax + rx, az + rz, ayaw + byaw


@njit(cache=True, inline="always")
def h_inverse(x, z, yaw):
    rx, rz = h_rotate(-yaw, x, z)
    return -rx, -rz, -yaw

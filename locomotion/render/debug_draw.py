"""Debug overlays as capsule/sphere/cone instances (drawn mostly unlit by the same instanced
code as the bones, so they have depth and need no wide-line support):
segments, polylines, arrows (a shaft and a tapered head), spheres, floor rings, and the
overlay vocabulary of the demo: root trail, foot contacts, IK targets, velocity and
heading arrows. Pure numpy: fill one per frame, hand it to Renderer.render(overlay=...).
"""
import numpy as np

from .figure import INSTANCE_FLOATS

TRAIL = (0.95, 0.85, 0.25)
CONTACT = (0.95, 0.25, 0.20)
IK_TARGET = (0.20, 0.90, 0.95)
VELOCITY = (0.30, 0.90, 0.35)
HEADING = (0.30, 0.50, 1.00)
LIFT = 0.01  # metres above the floor for things drawn on it (avoids z-fighting)


def _instances(a, ra, b, rb, colour, unlit):
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    out = np.empty((len(a), INSTANCE_FLOATS), np.float32)
    out[:, 0:3], out[:, 3], out[:, 4:7], out[:, 7] = a, ra, b, rb
    out[:, 8:11], out[:, 11] = colour, unlit
    return out


class DebugDraw:
    def __init__(self, unlit=0.6):
        self.unlit = unlit
        self._capsules, self._spheres, self._cones = [], [], []

    def clear(self):
        self._capsules, self._spheres, self._cones = [], [], []

    # primitives -----------------------------------------------------------------------
    def segments(self, a, b, colour, radius=0.008):
        """Capsules from a (K, 3) to b (K, 3)."""
        a, b = np.asarray(a, np.float64).reshape(-1, 3), np.asarray(b, np.float64).reshape(-1, 3)
        if len(a):
            self._capsules.append(_instances(a, radius, b, radius, colour, self.unlit))

    def polyline(self, points, colour, radius=0.008):
        p = np.asarray(points, np.float64).reshape(-1, 3)
        if len(p) >= 2:
            self.segments(p[:-1], p[1:], colour, radius)

    def spheres(self, centres, colour, radius=0.03):
        c = np.asarray(centres, np.float64).reshape(-1, 3)
        if len(c):
            self._spheres.append(_instances(c, radius, c, radius, colour, self.unlit))

    def arrows(self, origins, vectors, colour, radius=0.012):
        """Arrows from origins (K, 3) along vectors (K, 3); the head is 20% (at most 0.25 m)."""
        o = np.asarray(origins, np.float64).reshape(-1, 3)
        v = np.asarray(vectors, np.float64).reshape(-1, 3)
        length = np.linalg.norm(v, axis=1)
        keep = length > 1e-6
        o, v, length = o[keep], v[keep], length[keep]
        if not len(o):
            return
        head = np.minimum(0.2 * length, 0.25)[:, None] * v / length[:, None]
        neck = o + v - head
        self.segments(o, neck, colour, radius)
        self._cones.append(_instances(neck, 2.6 * radius, o + v, 0.0, colour, self.unlit))

    def rings(self, centres, radius, colour, thickness=0.006, segments=16):
        """Horizontal circles of `radius` around centres (K, 3), drawn at their own height."""
        c = np.asarray(centres, np.float64).reshape(-1, 3)
        if not len(c):
            return
        ang = np.linspace(0.0, 2 * np.pi, segments + 1)
        circle = np.stack([np.sin(ang), np.zeros_like(ang), np.cos(ang)], 1) * radius
        pts = c[:, None, :] + circle[None]
        self.segments(pts[:, :-1].reshape(-1, 3), pts[:, 1:].reshape(-1, 3), colour, thickness)

    # the demo's overlays --------------------------------------------------------------
    def root_trail(self, points, colour=TRAIL):
        """The root's path on the floor, points (M, 3) oldest first."""
        p = np.array(points, np.float64).reshape(-1, 3)
        p[:, 1] = LIFT
        self.polyline(p, colour, 0.01)

    def contacts(self, feet, colour=CONTACT):
        """Locked feet (K, 3): a ring on the floor under each and a dot at the foot."""
        f = np.asarray(feet, np.float64).reshape(-1, 3)
        ground = f.copy()
        ground[:, 1] = LIFT
        self.rings(ground, 0.09, colour)
        self.spheres(f, colour, 0.025)

    def ik_targets(self, targets, colour=IK_TARGET):
        """IK goals (K, 3): a sphere with a small axis cross."""
        t = np.asarray(targets, np.float64).reshape(-1, 3)
        self.spheres(t, colour, 0.035)
        for axis in np.eye(3) * 0.08:
            self.segments(t - axis, t + axis, colour, 0.005)

    def velocity(self, origins, velocities, colour=VELOCITY, seconds=0.5):
        """Ground velocity arrows (where the character gets to in `seconds`), at knee height."""
        o = np.asarray(origins, np.float64).reshape(-1, 3) * (1, 0, 1) + (0, 0.3, 0)
        v = np.asarray(velocities, np.float64).reshape(-1, 3) * (1, 0, 1) * seconds
        self.arrows(o, v, colour)

    def heading(self, origins, yaws, colour=HEADING, length=0.6):
        """Facing arrows (sin yaw, 0, cos yaw) on the floor under each character."""
        o = np.asarray(origins, np.float64).reshape(-1, 3) * (1, 0, 1) + (0, 2 * LIFT, 0)
        y = np.atleast_1d(np.asarray(yaws, np.float64))
        d = np.stack([np.sin(y), np.zeros_like(y), np.cos(y)], 1) * length
        self.arrows(o, d, colour, 0.014)

    # output ---------------------------------------------------------------------------
    def capsule_instances(self):
        return _stack(self._capsules)

    def sphere_instances(self):
        return _stack(self._spheres)

    def cone_instances(self):
        """Tapered capsules (radius at a != at b): the arrow heads."""
        return _stack(self._cones)


def _stack(parts):
    if not parts:
        return np.zeros((0, INSTANCE_FLOATS), np.float32)
    return np.concatenate(parts, axis=0)

"""Ground surfaces for `Controller(..., ground=fn)` and `Crowd(..., ground=fn)`.

A ground is a callable `fn(x, z)` over a single point or arrays of any shape (numpy
broadcasting) that returns the height y there, or `(height, normal)` with the unit surface
normal (..., 3) pointing up. The helpers here return the `(height, normal)` form, vectorised:

    from locomotion import ground
    ground.flat(0.5)                    # y = 0.5 everywhere
    ground.slope(10.0, yaw=0.0)         # rises 10 degrees toward (sin yaw, 0, cos yaw)
    ground.stairs(0.15, 0.3, yaw=0.0)   # first riser at the origin, rising toward yaw
    ground.heightfield(h, 0.5, origin=(x0, z0))   # h[ix, iz] at (x0 + ix cell, z0 + iz cell)

`parse(spec)` reads the CLI form (`flat:H`, `slope:DEG[,YAW]`, `stairs:H,D[,YAW]`).
`Sampler(fn)` checks a user's function once and then samples it with one call per use,
heights (S,) and unit normals (S, 3) (by central differences when it gives heights only).
"""
import math

import numpy as np

from .errors import LocomotionError

__all__ = ["flat", "slope", "stairs", "heightfield", "parse", "Sampler"]

NORMAL_STEP_M = 0.01   # central differences over this step give the normals fn does not


def _up(shape):
    n = np.zeros(shape + (3,))
    n[..., 1] = 1.0
    return n


def _finite(name, *values):
    for v in values:
        if not (isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool)
                and math.isfinite(v)):
            raise LocomotionError(name, f"must be a finite number, got {v!r}")


def flat(h=0.0):
    """A level floor at height h."""
    _finite("ground.flat", h)
    h = float(h)

    def ground(x, z):
        shape = np.broadcast_shapes(np.shape(x), np.shape(z))
        return np.full(shape, h), _up(shape)
    return ground


def slope(degrees, yaw=0.0):
    """A plane through the origin rising `degrees` (-89..89) toward (sin yaw, 0, cos yaw)."""
    _finite("ground.slope", degrees, yaw)
    if not -89.0 <= degrees <= 89.0:
        raise LocomotionError("ground.slope", f"degrees must be in [-89, 89], got {degrees!r}")
    g = math.tan(math.radians(degrees))
    gx, gz = g * math.sin(yaw), g * math.cos(yaw)
    k = 1.0 / math.sqrt(1.0 + g * g)
    normal = np.array([-gx * k, k, -gz * k])

    def ground(x, z):
        h = gx * np.asarray(x, np.float64) + gz * np.asarray(z, np.float64)
        return h, np.broadcast_to(normal, h.shape + (3,)).copy()
    return ground


def stairs(step_height, step_depth, yaw=0.0):
    """Flat at 0 behind the origin, then a step of `step_height` every `step_depth` metres
    toward (sin yaw, 0, cos yaw): the first riser stands at the origin. Treads are level."""
    _finite("ground.stairs", step_height, step_depth, yaw)
    if not step_depth > 0.0:
        raise LocomotionError("ground.stairs", f"step_depth must be > 0, got {step_depth!r}")
    sx, sz = math.sin(yaw), math.cos(yaw)
    rise, depth = float(step_height), float(step_depth)

    def ground(x, z):
        d = sx * np.asarray(x, np.float64) + sz * np.asarray(z, np.float64)
        h = rise * np.maximum(np.floor(d / depth) + 1.0, 0.0)
        return h, _up(h.shape)
    return ground


def heightfield(heights, cell, origin=(0.0, 0.0)):
    """Bilinear heights over a grid: `heights[ix, iz]` at (origin x + ix cell, origin z + iz
    cell); outside the grid the edge values extend."""
    h = np.array(heights, np.float64)
    if h.ndim != 2 or min(h.shape) < 2 or not np.isfinite(h).all():
        raise LocomotionError("ground.heightfield", f"heights must be a finite (X, Z) array with "
                              f"X, Z >= 2, got shape {h.shape}")
    _finite("ground.heightfield", cell, *origin)
    if not cell > 0.0:
        raise LocomotionError("ground.heightfield", f"cell must be > 0, got {cell!r}")
    cell, ox, oz = float(cell), float(origin[0]), float(origin[1])
    h.flags.writeable = False
    nx, nz = h.shape

    def ground(x, z):
        u = (np.asarray(x, np.float64) - ox) / cell
        v = (np.asarray(z, np.float64) - oz) / cell
        u, v = np.broadcast_arrays(u, v)
        # edge values extend: clamp the point, and the slope is 0 where it was clamped
        inside_u = (u > 0.0) & (u < nx - 1)
        inside_v = (v > 0.0) & (v < nz - 1)
        u, v = np.clip(u, 0.0, nx - 1), np.clip(v, 0.0, nz - 1)
        i = np.minimum(np.floor(u).astype(np.int64), nx - 2)
        k = np.minimum(np.floor(v).astype(np.int64), nz - 2)
        a, b = u - i, v - k
        h00, h10, h01, h11 = h[i, k], h[i + 1, k], h[i, k + 1], h[i + 1, k + 1]
        y = (h00 * (1 - a) + h10 * a) * (1 - b) + (h01 * (1 - a) + h11 * a) * b
        dx = np.where(inside_u, ((h10 - h00) * (1 - b) + (h11 - h01) * b) / cell, 0.0)
        dz = np.where(inside_v, ((h01 - h00) * (1 - a) + (h11 - h10) * a) / cell, 0.0)
        n = np.stack([-dx, np.ones_like(dx), -dz], axis=-1)
        return y, n / np.linalg.norm(n, axis=-1, keepdims=True)
    return ground


def parse(spec, field="--ground"):
    """A ground from its CLI form: `flat:H`, `slope:DEG[,YAW]` or `stairs:H,D[,YAW]` (yaw
    in radians); LocomotionError naming `field` otherwise."""
    kinds = {"flat": (flat, 1, 1), "slope": (slope, 1, 2), "stairs": (stairs, 2, 3)}
    kind, _, args = str(spec).partition(":")
    if kind not in kinds:
        raise LocomotionError(field, f"unknown ground {kind!r} (use flat:H, slope:DEG, "
                              f"stairs:HEIGHT,DEPTH)")
    make, least, most = kinds[kind]
    try:
        values = [float(v) for v in args.split(",")] if args else []
    except ValueError:
        raise LocomotionError(field, f"{spec!r}: the values must be numbers") from None
    if not least <= len(values) <= most:
        raise LocomotionError(field, f"{spec!r}: {kind} takes {least}"
                              f"{'' if least == most else f' to {most}'} values")
    try:
        return make(*values)
    except LocomotionError as e:
        raise LocomotionError(field, f"{spec!r}: {e.what}") from None


class Sampler:
    """A checked ground function: `sampler(x, z)` -> (height, normal) as C-contiguous
    float64 arrays of x's shape (+ (3,)), from one call of `fn` (over the points and their
    neighbours when it returns heights only). LocomotionError naming `field` when fn is not
    callable, raises, or returns heights or normals of the wrong shape or not finite."""

    def __init__(self, fn, field="ground"):
        if not callable(fn):
            raise LocomotionError(field, f"must be a function fn(x, z) -> height or "
                                  f"(height, normal), got {fn!r}")
        self.fn, self.field = fn, field
        probe = np.array([[0.0, 1.0, -2.5]])
        self.with_normals = isinstance(self._call(probe, probe), tuple)
        self(probe, -probe)

    def _call(self, x, z):
        try:
            return self.fn(x, z)
        except LocomotionError:
            raise
        except Exception as e:   # the game's function: say where it failed, not a traceback
            raise LocomotionError(self.field, f"fn(x, z) raised {type(e).__name__}: {e}") from None

    def __call__(self, x, z):
        x, z = np.asarray(x, np.float64), np.asarray(z, np.float64)
        if not self.with_normals:
            e = NORMAL_STEP_M
            xs = np.stack([x, x + e, x - e, x, x], -1)
            zs = np.stack([z, z, z, z + e, z - e], -1)
            h = self._heights(self._call(xs, zs), xs.shape)
            gx = (h[..., 1] - h[..., 2]) / (2 * e)
            gz = (h[..., 3] - h[..., 4]) / (2 * e)
            n = np.stack([-gx, np.ones_like(gx), -gz], -1)
            return np.ascontiguousarray(h[..., 0]), n / np.linalg.norm(n, axis=-1, keepdims=True)
        out = self._call(x, z)
        if not (isinstance(out, tuple) and len(out) == 2):
            raise LocomotionError(self.field, "fn(x, z) must keep returning (height, normal)")
        h = self._heights(out[0], x.shape)
        n = np.asarray(out[1], np.float64)
        if n.shape != x.shape + (3,) or not np.isfinite(n).all():
            raise LocomotionError(self.field, f"fn(x, z) must return finite normals of shape "
                                  f"{x.shape + (3,)} for x of shape {x.shape}, got "
                                  f"{'non-finite values' if n.shape == x.shape + (3,) else n.shape}")
        length = np.linalg.norm(n, axis=-1, keepdims=True)
        if not (n[..., 1] > 0).all():
            raise LocomotionError(self.field, "fn(x, z) must return normals pointing up (y > 0)")
        return h, np.ascontiguousarray(n / length)

    def _heights(self, h, shape):
        h = np.asarray(h, np.float64)
        if h.shape != shape:
            raise LocomotionError(self.field, f"fn(x, z) must return heights of x's shape "
                                  f"{shape}, got {h.shape} (use numpy on x and z)")
        if not np.isfinite(h).all():
            raise LocomotionError(self.field, "fn(x, z) returned a height that is not finite")
        return np.ascontiguousarray(h)

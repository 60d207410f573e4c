"""Feature-driven blend weights (Rose, Cohen & Bodenheimer 1998, "Verbs and Adverbs") and
blend spaces over them.

Each of K sample clips sits at a feature vector x_k (speed, turn rate, velocity...). The weight
of sample i at a query x is a linear function of x, fitted by least squares (pseudo-inverse) to
the indicator targets (1 at x_i, 0 at the others), plus Gaussian radial basis functions that
take up the linear fit's residual, so that every sample is reproduced exactly at its own
features. Features are normalised by their range over the samples so that metres per second
and radians per second weigh alike.

Why the weights sum to 1: the targets of all samples add up to the constant 1, which the linear
part (it has a constant term) fits exactly, so the linear weights sum to 1 everywhere and the
RBF part, fitted to residuals that sum to 0, sums to 0 everywhere. Outside the samples some
weights go negative (extrapolation); we clamp those to 0 and divide by the new sum (>= 1), so
weights lie in [0, 1] and sum to 1. At a sample no clamping happens: its weights are exact.

A `BlendSpace` maps a *target* (e.g. a desired speed) to weights. Blending does not produce the
feature average (a blend of timings: speed = blended stride / blended duration), so the space
solves for the query whose predicted result hits the target (a few damped Newton steps, jitted
per target in `kernels.blend_space.blend_space_into`).
"""
import math

import numpy as np

from ..errors import LocomotionError
from ..kernels.blend_space import blend_space_into

AXES = ("speed", "turn_rate", "direction", "velocity")  # velocity = (left, forward) m/s, 2 dims


class RBFWeights:
    """Scattered-data interpolation of clip weights over a k-dim feature space."""

    def __init__(self, features, names=None):
        x = np.asarray(features, dtype=np.float64)
        x = x[:, None] if x.ndim == 1 else x
        if x.ndim != 2 or x.shape[0] < 1 or not np.isfinite(x).all():
            raise LocomotionError("features", f"want a finite (K, k) array, got shape {x.shape}")
        K = x.shape[0]
        self.names = tuple(names) if names is not None else tuple(str(k) for k in range(K))
        span = x.max(0) - x.min(0)
        self.centre = x.mean(0)
        self.scale = np.where(span > 1e-12, span, 1.0)
        z = (x - self.centre) / self.scale
        self.samples = x
        self._z = np.ascontiguousarray(z)
        d = _distances(z, z)
        np.fill_diagonal(d, np.inf)
        if K > 1 and d.min() < 1e-9:
            i, j = np.unravel_index(np.argmin(d), d.shape)
            raise LocomotionError("features", f"clips {self.names[i]} and {self.names[j]} have the "
                                              "same features; a blend space needs distinct samples")
        # one shared width, the mean nearest-neighbour spacing: keeps the Gaussian matrix
        # symmetric positive definite (always solvable) and well conditioned
        self.width = float(d.min(1).mean()) if K > 1 else 1.0
        p = _affine(z)
        self.linear = np.ascontiguousarray(np.linalg.pinv(p))  # (k+1, K) least squares to I
        residual = np.eye(K) - p @ self.linear
        self.radial = np.ascontiguousarray(np.linalg.solve(self._kernel(z), residual))  # (K, K)

    def _kernel(self, z):
        return np.exp(-(_distances(z, self._z) / self.width) ** 2)

    def raw(self, x):
        """Unclamped weights (..., K) at features x (..., k): sum to 1, may be negative."""
        x = np.asarray(x, dtype=np.float64)
        x2 = x.reshape(-1, self.samples.shape[1])
        z = (x2 - self.centre) / self.scale
        w = _affine(z) @ self.linear + self._kernel(z) @ self.radial
        return w.reshape(x.shape[:-1] + (-1,)) if x.ndim > 1 else w.reshape(-1)

    def __call__(self, x):
        """Weights (..., K) in [0, 1] summing to 1: negatives clamped to 0, then renormalised."""
        return clamp_weights(self.raw(x))


def clamp_weights(w):
    w = np.maximum(np.asarray(w, dtype=np.float64), 0.0)
    total = w.sum(-1, keepdims=True)
    return np.where(total > 0.0, w / np.where(total > 0.0, total, 1.0), 1.0 / w.shape[-1])


def _affine(z):
    return np.concatenate([np.ones((z.shape[0], 1)), z], axis=1)


def _distances(a, b):
    return np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1))


def blend_features(weights, durations, displacements, turns, synced):
    """What a blend of cycles produces: (N, 5) columns speed, turn_rate, direction, and the
    velocity's (left, forward) components, for weights (N, K).

    Each clip k contributes its cycle: duration (K,) s, displacement (K, 2) (left, forward) m in
    its start facing frame, turn (K,) rad. Synchronised clips share the blended cycle, whose
    duration is their weighted mean duration; the others (idle) add their mean rates over it."""
    w = np.atleast_2d(np.asarray(weights, dtype=np.float64))
    w = w / np.maximum(w.sum(1, keepdims=True), 1e-300)
    ws = np.where(synced, w, 0.0)
    wsum = ws.sum(1)
    period = np.where(wsum > 0, (ws @ durations) / np.where(wsum > 0, wsum, 1.0), 1.0)
    rate = np.where(synced, 0.0, 1.0 / durations)  # free-running clips: per-second rates
    travel = ws @ displacements + (w * rate) @ displacements * period[:, None]
    turn = ws @ turns + (w * rate) @ turns * period
    vel = travel / period[:, None]
    speed = np.hypot(vel[:, 0], vel[:, 1])
    return np.column_stack([speed, turn / period, np.arctan2(vel[:, 0], vel[:, 1]), vel])


def feature_columns(axes):
    """Columns of `blend_features` for a tuple of axis names."""
    cols = []
    for a in axes:
        if a not in AXES:
            raise LocomotionError("axes", f"unknown blend-space axis {a!r} (have {', '.join(AXES)})")
        cols += [3, 4] if a == "velocity" else [AXES.index(a)]
    return cols


class BlendSpace:
    """Weights for K cycles from a target in feature space (1D: speed; 2D: speed x turn rate,
    or velocity for strafes), such that the *blend* hits the target.

    Built from the cycles' summaries (as `BlendSet.cycle_summary()` gives them); the samples'
    features are what each cycle alone produces, so weight 1 reproduces a clip exactly."""

    def __init__(self, names, durations, displacements, turns, synced, axes=("speed",),
                 iterations=20):
        self.axes = tuple(axes)
        self.columns = feature_columns(self.axes)
        # synced a writeable copy whatever the caller's: one kernel signature
        self.cycles = (np.asarray(durations, float), np.asarray(displacements, float).reshape(-1, 2),
                       np.asarray(turns, float), np.array(synced, bool))
        K = len(names)
        if any(len(c) != K for c in self.cycles):
            raise LocomotionError("blend space", "one duration, displacement, turn and flag per clip")
        self.samples = self.produced(np.eye(K))
        directions = blend_features(np.eye(K), *self.cycles)[:, AXES.index("direction")]
        if "direction" in self.axes and np.ptp(directions) > math.pi:
            raise LocomotionError("axes", "directions wrap around +-pi here; use 'velocity'")
        self.rbf = RBFWeights(self.samples, names)
        self.low, self.high = self.samples.min(0), self.samples.max(0)
        self.iterations = iterations
        self._columns = np.array(self.columns, dtype=np.int64)
        self.query = None  # the RBF query of the last `weights` call (a guess for the next)

    @property
    def names(self):
        return self.rbf.names

    def produced(self, weights):
        """Features (N, k) on this space's axes that the blend with these weights produces."""
        return blend_features(weights, *self.cycles)[:, self.columns]

    def weights(self, target, guess=None):
        """Weights (K,) — or (N, K) for targets (N, k) — whose blend produces the target, for
        targets inside the samples' range (outside it, the nearest reachable blend). `guess`
        (same shape as target), e.g. last step's `query`, starts the search nearer."""
        t = np.asarray(target, dtype=np.float64)
        single = t.ndim < 2
        t = np.ascontiguousarray(t.reshape(-1, len(self.low)))
        x = np.clip(t if guess is None else np.asarray(guess, np.float64).reshape(t.shape),
                    self.low, self.high)
        w = np.empty((t.shape[0], len(self.names)))
        self.solve_into(w, x, t)
        self.query = x[0] if single else x
        return w[0] if single else w

    def solve_into(self, out_w, x, targets):
        """The kernel behind `weights`, with no state kept: out_w (N, K) for targets (N, k),
        x (N, k) the starting queries (inside [low, high]), overwritten with the solutions."""
        r = self.rbf
        blend_space_into(out_w, x, targets, self.low, self.high, r.centre, r.scale, r._z,
                         r.linear, r.radial, r.width, *self.cycles, self._columns,
                         self.iterations)

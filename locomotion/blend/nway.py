"""N-way posture blending by the quaternion log map (Park, Shin & Shin 2002).

For each joint, the blended rotation is the weighted geodesic mean of the K input rotations:
iterate m <- m exp(sum_k w_k log(m^-1 q_k)) until the weighted log differences cancel, i.e. blend
the log differences around the current mean and map back. Unlike chained slerps it does not
depend on the order of the inputs; with two inputs it *is* slerp; identical inputs give that
rotation; the result lies in the convex cone of the (sign-aligned) inputs. Translations blend
linearly. The work is done by `locomotion.kernels.blend.nway_into` over (N chars, K clips, J).
"""
import numpy as np

from ..errors import LocomotionError
from ..kernels.blend import nway_into


MAX_WEIGHT = 1e6   # larger weights overflow their sum, or hide the others to 0


def check_weights(weights, count, where="weights"):
    """Weights as float64 (K,): finite, >= 0, `count` of them, summing to a positive number.
    Returns them normalised to sum 1."""
    w = np.asarray(weights, dtype=np.float64).reshape(-1)
    if w.shape[0] != count:
        raise LocomotionError(where, f"{w.shape[0]} weights for {count} clips")
    if not np.isfinite(w).all() or (w < 0).any() or (w > MAX_WEIGHT).any():
        raise LocomotionError(where, f"weights must be finite, >= 0 and <= {MAX_WEIGHT:g}")
    total = float(w.sum())
    if not total > 0.0:
        raise LocomotionError(where, "weights must sum to a positive number")
    return w / total


def blend_postures(rots, poss, weights, out_rot=None, out_pos=None):
    """Blend K postures per character.

    rots (N, K, J, 4) local rotations, poss (N, K, J, 3) local translations, weights (N, K)
    (>= 0, normalised per character; an all-zero row gives clip 0). Returns (N, J, 4), (N, J, 3),
    written into out_rot / out_pos when given. Validates once; hot loops call `nway_into`."""
    rots = np.ascontiguousarray(rots, dtype=np.float64)
    poss = np.ascontiguousarray(poss, dtype=np.float64)
    weights = np.array(weights, dtype=np.float64, order="C")   # writeable: one kernel signature
    if rots.ndim != 4 or rots.shape[-1] != 4 or poss.shape != rots.shape[:3] + (3,):
        raise LocomotionError("postures", f"rotations {rots.shape} / translations {poss.shape}, "
                                          "want (N, K, J, 4) / (N, K, J, 3)")
    N, K, J = rots.shape[:3]
    if weights.shape != (N, K):
        raise LocomotionError("weights", f"shape {weights.shape}, want {(N, K)}")
    if not np.isfinite(weights).all() or (weights < 0).any():
        raise LocomotionError("weights", "weights must be finite and >= 0")
    out_rot = np.empty((N, J, 4)) if out_rot is None else out_rot
    out_pos = np.empty((N, J, 3)) if out_pos is None else out_pos
    for name, a, shape in (("out_rot", out_rot, (N, J, 4)), ("out_pos", out_pos, (N, J, 3))):
        if a.shape != shape or a.dtype != np.float64 or not a.flags.c_contiguous:
            raise LocomotionError(name, f"want a contiguous float64 array of shape {shape}")
    nway_into(out_rot, out_pos, rots, poss, weights)
    return out_rot, out_pos


def blend_rotations(quats, weights):
    """Weighted log-map mean of quats (..., K, 4) with weights (..., K) (broadcast); (..., 4)."""
    q = np.asarray(quats, dtype=np.float64)
    if q.ndim < 2 or q.shape[-1] != 4:
        raise LocomotionError("quats", f"shape {q.shape}, want (..., K, 4)")
    lead, K = q.shape[:-2], q.shape[-2]
    w = np.broadcast_to(np.asarray(weights, dtype=np.float64), lead + (K,))
    n = int(np.prod(lead))
    rots = np.ascontiguousarray(q.reshape(n, K, 1, 4))
    rot, _ = blend_postures(rots, np.zeros((n, K, 1, 3)), w.reshape(n, K))
    return rot.reshape(lead + (4,))

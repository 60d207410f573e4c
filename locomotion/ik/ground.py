"""Ground contact helpers for leg IK: keep feet above the plane y = ground, lower the pelvis
when the legs cannot reach their targets.

Both are small batch kernels (`kernels.ik.ground_lift_into`, `pelvis_drop_into`); these
wrappers validate and allocate. Per-frame callers with fixed buffers can call the kernels.
"""
import numpy as np

from ..kernels import ik as K

__all__ = ["lift_feet", "pelvis_drop", "rest_heights"]


def _arr(a, tail, name, lead=None):
    """float64 contiguous array ending in `tail` (and starting with `lead` if given)."""
    a = np.asarray(a, dtype=np.float64)
    k = a.ndim - len(tail)
    if k < 0 or a.shape[k:] != tail or (lead is not None and a.shape[:k] != lead):
        raise ValueError(f"{name} must have shape {lead or '...'} + {tail}, got {a.shape}")
    return np.ascontiguousarray(a)


def rest_heights(pos_ws, ankle, toe, ground=0.0):
    """Ankle and toe heights above the ground with the foot flat: their lowest heights over
    world poses (F, J, 3) in which the foot rests on the ground at some point (e.g. a walk)."""
    pos_ws = np.asarray(pos_ws, dtype=np.float64)
    return float(pos_ws[:, ankle, 1].min() - ground), float(pos_ws[:, toe, 1].min() - ground)


def lift_feet(ankle_target, toe_pos, ankle_height, toe_height, ground=0.0):
    """Raise foot targets that would put the foot below the ground.

    ankle_target, toe_pos (N, L, 3): where each ankle is asked to go and where its toe would
    then be; ankle_height, toe_height (L,): their heights above the ground with the foot flat.
    Returns (lifted targets (N, L, 3), lift (N, L) >= 0): the whole foot rises by the larger
    of the ankle's and the toe's shortfall, so its shape (the sole's tilt) is kept."""
    t = _arr(ankle_target, (3,), "ankle_target")
    if t.ndim != 3:
        raise ValueError(f"ankle_target must be (N, L, 3), got {t.shape}")
    toe = _arr(toe_pos, (3,), "toe_pos", t.shape[:2])
    L = t.shape[1]
    ah = _arr(np.broadcast_to(np.asarray(ankle_height, np.float64), (L,)), (L,), "ankle_height")
    th = _arr(np.broadcast_to(np.asarray(toe_height, np.float64), (L,)), (L,), "toe_height")
    lift = np.empty(t.shape[:2])
    K.ground_lift_into(lift, t, toe, ah, th, float(ground))
    out = t.copy()
    out[..., 1] += lift
    return out, lift


def pelvis_drop(hip_pos, target, reach, active=None, max_drop=np.inf):
    """How far (N,) to lower the pelvis (every hip joint moves down alike) so each active
    leg's target is within `reach` (N, L) of its hip (N, L, 3). Returns (drop, need) where
    need (N, L) is each leg's own requirement; drop = the largest active need, capped at
    max_drop. Pass active = both legs planted to drop only when both would over-stretch."""
    hip = _arr(hip_pos, (3,), "hip_pos")
    if hip.ndim != 3:
        raise ValueError(f"hip_pos must be (N, L, 3), got {hip.shape}")
    lead = hip.shape[:2]
    t = _arr(target, (3,), "target", lead)
    r = np.ascontiguousarray(np.broadcast_to(np.asarray(reach, np.float64), lead))
    act = np.ones(lead, np.bool_) if active is None else np.ascontiguousarray(
        np.broadcast_to(np.asarray(active, np.bool_), lead))
    if not max_drop >= 0.0:
        raise ValueError(f"max_drop must be >= 0, got {max_drop}")
    drop, need = np.empty(lead[0]), np.empty(lead)
    K.pelvis_drop_into(drop, need, hip, t, r, act, float(max_drop))
    return drop, need

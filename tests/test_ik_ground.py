"""Ground helpers: feet kept above y = 0, pelvis lowered when legs over-stretch."""
import numpy as np
import pytest

from locomotion.ik.ground import lift_feet, pelvis_drop, rest_heights
from locomotion.ik.two_bone import Leg, LegIK
from locomotion.io import bvh
from locomotion.kernels.fk import fk_into
from locomotion.model import Skeleton


def test_lift_keeps_ankle_and_toe_above_ground():
    rng = np.random.default_rng(1)
    ankle = rng.uniform(-0.2, 0.3, (200, 2, 3))
    toe = ankle + rng.uniform(-0.1, 0.1, (200, 2, 3))
    heights = (np.array([0.08, 0.09]), np.array([0.02, 0.03]))
    lifted, lift = lift_feet(ankle, toe, *heights, ground=0.05)
    assert (lift >= 0).all()
    assert (lifted[..., 1] >= 0.05 + heights[0] - 1e-12).all()
    assert (toe[..., 1] + lift >= 0.05 + heights[1] - 1e-12).all()
    # minimal: a lifted foot touches its limit with the ankle or the toe
    touching = np.minimum(lifted[..., 1] - 0.05 - heights[0], toe[..., 1] + lift - 0.05 - heights[1])
    np.testing.assert_allclose(touching[lift > 0], 0.0, atol=1e-12)
    np.testing.assert_array_equal(lifted[lift == 0], ankle[lift == 0])
    np.testing.assert_array_equal(lifted[..., [0, 2]], ankle[..., [0, 2]])  # only y changes


def random_legs(rng, n):
    hip = rng.uniform(-0.3, 0.3, (n, 2, 3)) + [0.0, 0.95, 0.0]
    target = hip + rng.normal(0.0, 0.5, (n, 2, 3)) - [0.0, 0.6, 0.0]
    return hip, target


def test_pelvis_drop_is_the_least_that_brings_targets_within_reach():
    rng = np.random.default_rng(2)
    hip, target = random_legs(rng, 500)
    reach = np.full((500, 2), 0.8)
    drop, need = pelvis_drop(hip, target, reach)
    down = np.array([0.0, 1.0, 0.0])
    dist = lambda d: np.linalg.norm(hip - d[:, None, None] * down - target, axis=-1)  # noqa: E731
    horizontal = np.linalg.norm((hip - target)[..., [0, 2]], axis=-1)
    sideways = horizontal > reach
    # the drops that work for one leg: |dy - drop| <= room; cases where some drop >= 0
    # works for both legs (none does when a target is too far sideways, or one far below and
    # the other above the hips)
    room = np.sqrt(np.maximum(reach ** 2 - horizontal ** 2, 0))
    dy = (hip - target)[..., 1]
    ok = ~sideways.any(axis=1) & (np.maximum(dy - room, 0).max(axis=1) <= (dy + room).min(axis=1))
    assert (dist(drop)[ok] <= 0.8 + 1e-9).all()
    lowered = drop > 0
    assert lowered[ok].sum() > 50 and (~lowered).sum() > 50
    # tight: one leg ends exactly at reach, and any less drop leaves it over-stretched
    np.testing.assert_allclose(dist(drop)[ok & lowered].max(axis=1), 0.8, atol=1e-9)
    assert (dist(drop - 1e-6)[ok & lowered].max(axis=1) > 0.8).all()
    # a target beyond reach sideways: the hip comes level with it (closest it can get)
    s = sideways[:, 0] & (hip[:, 0, 1] > target[:, 0, 1])
    np.testing.assert_allclose(need[s, 0], (hip - target)[s, 0, 1], atol=1e-12)


def test_pelvis_drop_respects_active_legs_and_cap():
    rng = np.random.default_rng(3)
    hip, target = random_legs(rng, 300)
    reach = np.full((300, 2), 0.8)
    _, need = pelvis_drop(hip, target, reach)
    only_left, _ = pelvis_drop(hip, target, reach, active=[True, False])
    np.testing.assert_array_equal(only_left, need[:, 0])
    none, _ = pelvis_drop(hip, target, reach, active=False)
    assert (none == 0).all()
    capped, _ = pelvis_drop(hip, target, reach, max_drop=0.05)
    np.testing.assert_array_equal(capped, np.minimum(need.max(axis=1), 0.05))
    with pytest.raises(ValueError):
        pelvis_drop(hip, target, reach, max_drop=-1.0)
    with pytest.raises(ValueError):
        pelvis_drop(hip[:, :, :2], target, reach)
    with pytest.raises(ValueError):
        pelvis_drop(hip, target[:5], reach)
    with pytest.raises(ValueError):
        lift_feet(target, target[:, :1], 0.08, 0.02)


def test_dropping_the_pelvis_lets_both_planted_legs_reach():
    """Feet planted, pelvis raised 6 cm above where the legs can reach: the two-bone solver
    alone falls short (soft zone), after the computed drop both ankles land exactly."""
    sk = Skeleton(["pelvis", "hip_L", "knee_L", "ankle_L", "hip_R", "knee_R", "ankle_R"],
                  [-1, 0, 1, 2, 0, 4, 5],
                  [(0, 1.0, 0), (0.1, -0.05, 0), (0, -0.42, 0), (0, -0.42, 0),
                   (-0.1, -0.05, 0), (0, -0.42, 0), (0, -0.42, 0)])
    rot = np.zeros((1, 7, 4))
    rot[..., 0] = 1.0
    pos = sk.offsets[None].copy()
    pos[0, 0, 1] = 0.95 + 0.06
    R, X = np.empty_like(rot), np.empty_like(pos)
    fk_into(R, X, rot, pos, sk.parents)
    targets = np.array([[[0.12, 0.08, 0.15], [-0.12, 0.08, -0.1]]])
    job = LegIK(sk, [Leg.from_ankle(sk, a, (1.0, 0.0, 0.0)) for a in (3, 6)])
    job.target[:] = targets
    job.pole[:] = (0.0, 0.0, 1.0)
    reach = job.reach(pos)
    drop, _ = pelvis_drop(X[:, [1, 4]], targets, reach, active=[True, True])
    assert drop[0] > 0.05
    short = job.run(rot.copy(), pos, R.copy(), X.copy()).copy()
    assert not short.any()
    pos[0, 0, 1] -= drop[0]
    fk_into(R, X, rot, pos, sk.parents)
    assert job.run(rot, pos, R, X).all()
    np.testing.assert_allclose(X[0, [3, 6]], targets[0], atol=1e-9)


def test_rest_heights_from_mocap(walk_file):
    clip = bvh.load(walk_file).to_metres_y_up()
    sk = clip.skeleton
    X = clip.global_positions()
    ah, th = rest_heights(X, sk.index("Foot_L"), sk.index("Toes_L"))
    assert 0.04 < ah < 0.15 and 0.0 <= th < ah  # an ankle sits above its toe joint
    lifted, lift = lift_feet(X[:, None, sk.index("Foot_L")] - [0, 0.05, 0],
                             X[:, None, sk.index("Toes_L")] - [0, 0.05, 0], ah, th)
    assert (lifted[:, 0, 1] >= ah - 1e-12).all() and lift.max() == pytest.approx(0.05, abs=1e-9)

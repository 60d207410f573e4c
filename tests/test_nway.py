"""N-way log-map blending: slerp agreement, identity, unit norm, convex cone, order, validity."""
import numpy as np
import pytest

from locomotion import quat
from locomotion.blend.nway import blend_postures, blend_rotations, check_weights
from locomotion.errors import LocomotionError


def random_quats(rng, shape, max_angle=np.pi * 0.9):
    axis = rng.normal(size=shape + (3,))
    angle = rng.uniform(0.0, max_angle, size=shape)
    q = quat.from_axis_angle(axis, angle)
    return q * rng.choice([-1.0, 1.0], size=shape)[..., None]  # either sign of each rotation


def clustered_quats(rng, k, spread=1.4):
    """k rotations within `spread` rad of a random centre: the weighted mean is unique while
    every input is closer than 90 deg to the centre (a ball of radius pi/4 on the unit
    quaternions), which postures of one joint in blended clips always are."""
    centre = random_quats(rng, (1,), max_angle=np.pi)
    return quat.mul(centre, random_quats(rng, (k,), max_angle=spread))


def same_rotation(a, b):
    """Distance between rotations that ignores the q / -q double cover."""
    return np.minimum(np.abs(a - b).max(-1), np.abs(a + b).max(-1))


def test_two_way_equals_slerp():
    rng = np.random.default_rng(1)
    a, b = random_quats(rng, (200,)), random_quats(rng, (200,))
    t = rng.uniform(0.0, 1.0, 200)
    t[:3] = 0.0, 1.0, 0.5
    got = blend_rotations(np.stack([a, b], axis=1), np.stack([1 - t, t], axis=1))
    want = quat.slerp(a, b, t)
    assert same_rotation(got, want).max() < 1e-6
    # slerp(a, b, t) stays in a's hemisphere, so does the blend: equal as 4-vectors too
    assert np.abs(got - want).max() < 1e-6


def test_identical_inputs_give_that_rotation():
    rng = np.random.default_rng(2)
    q = random_quats(rng, (50,))
    signs = np.array([1.0, -1.0, 1.0, -1.0])
    stack = q[:, None, :] * signs[None, :, None]
    got = blend_rotations(stack, rng.uniform(0.1, 1.0, size=(50, 4)))
    assert same_rotation(got, q).max() < 1e-12


def test_unit_and_inside_convex_cone():
    rng = np.random.default_rng(3)
    for K in (3, 4):
        for _ in range(100):
            q = clustered_quats(rng, K)
            w = rng.uniform(0.0, 1.0, K)
            m = blend_rotations(q, w)
            assert abs(np.linalg.norm(m) - 1.0) < 1e-12
            aligned = q * np.sign(q @ q[0])[:, None]  # the inputs as one hemisphere's points
            if m @ aligned[0] < 0:
                m = -m
            coef, *_ = np.linalg.lstsq(aligned.T, m, rcond=None)
            assert np.abs(aligned.T @ coef - m).max() < 1e-9  # in their span...
            assert coef.min() > -1e-9  # ...with non-negative coefficients: inside the cone


def test_result_is_the_weighted_mean():
    """At the mean the weighted log differences cancel (the defining property)."""
    rng = np.random.default_rng(4)
    q = clustered_quats(rng, 5)
    w = rng.uniform(0.0, 1.0, 5)
    m = blend_rotations(q, w)
    residual = (w[:, None] * quat.log(quat.mul(quat.inv(m), q))).sum(0)
    assert np.abs(residual).max() < 1e-10


def test_order_independent_and_weight_scale_free():
    rng = np.random.default_rng(5)
    q = clustered_quats(rng, 4)
    w = rng.uniform(0.1, 1.0, 4)
    perm = np.array([2, 0, 3, 1])
    a = blend_rotations(q, w)
    b = blend_rotations(q[perm], 7.0 * w[perm])
    assert same_rotation(a, b) < 1e-12


def test_weight_one_and_zero_weights():
    rng = np.random.default_rng(6)
    q = random_quats(rng, (3,))
    for k in range(3):
        w = np.zeros(3)
        w[k] = 1.0
        assert same_rotation(blend_rotations(q, w), q[k]) < 1e-14


def test_postures_blend_translations_linearly():
    rng = np.random.default_rng(7)
    rots = random_quats(rng, (2, 3, 5))
    poss = rng.normal(size=(2, 3, 5, 3))
    w = np.array([[0.2, 0.3, 0.5], [0.0, 0.0, 2.0]])
    rot, pos = blend_postures(rots, poss, w)
    assert np.allclose(pos[0], 0.2 * poss[0, 0] + 0.3 * poss[0, 1] + 0.5 * poss[0, 2], atol=1e-14)
    assert np.allclose(pos[1], poss[1, 2], atol=1e-14)
    assert same_rotation(rot[1], rots[1, 2]).max() < 1e-14
    rot0, _ = blend_postures(rots, poss, np.zeros((2, 3)))  # all-zero row: clip 0
    assert np.array_equal(rot0[0], rots[0, 0])


def test_deterministic():
    rng = np.random.default_rng(8)
    rots, poss = random_quats(rng, (4, 3, 6)), rng.normal(size=(4, 3, 6, 3))
    w = rng.uniform(size=(4, 3))
    a = blend_postures(rots, poss, w)
    b = blend_postures(rots.copy(), poss.copy(), w.copy())
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


@pytest.mark.parametrize("bad", [
    dict(rots=np.zeros((2, 3, 5, 3))),                # not quaternions
    dict(poss=np.zeros((2, 3, 4, 3))),                # joint count differs
    dict(weights=np.ones((2, 2))),                    # wrong clip count
    dict(weights=-np.ones((2, 3))),                   # negative
    dict(weights=np.full((2, 3), np.nan)),            # not finite
    dict(out_rot=np.zeros((2, 5, 4), np.float32)),    # wrong dtype
    dict(out_pos=np.zeros((2, 4, 3))),                # wrong shape
])
def test_validation(bad):
    args = dict(rots=np.tile([1.0, 0, 0, 0], (2, 3, 5, 1)), poss=np.zeros((2, 3, 5, 3)),
                weights=np.ones((2, 3)), out_rot=None, out_pos=None)
    args.update(bad)
    with pytest.raises(LocomotionError):
        blend_postures(**args)


def test_check_weights():
    assert np.allclose(check_weights([1, 3], 2), [0.25, 0.75])
    for bad, count in (([0, 0], 2), ([1, -1, 1], 3), ([1, 1], 3), ([np.inf, 1], 2)):
        with pytest.raises(LocomotionError):
            check_weights(bad, count)

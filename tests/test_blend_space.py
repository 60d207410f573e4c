"""Feature-driven weights (pseudo-inverse + RBF) and blend spaces on cycle summaries."""
import numpy as np
import pytest

from locomotion.blend.blend_space import BlendSpace, RBFWeights, blend_features, clamp_weights
from locomotion.errors import LocomotionError


@pytest.mark.parametrize("K,k,seed", [(2, 1, 0), (3, 1, 1), (5, 2, 2), (8, 3, 3), (4, 4, 4)])
def test_rbf_reproduces_each_sample_exactly(K, k, seed):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(K, k)) * np.array([1.0, 5.0, 0.1, 2.0])[:k]  # unlike scales
    rbf = RBFWeights(x)
    assert np.abs(rbf(x) - np.eye(K)).max() < 1e-6
    assert np.abs(rbf.raw(x) - np.eye(K)).max() < 1e-6


def test_rbf_weights_sum_to_one_and_stay_in_unit_interval():
    rng = np.random.default_rng(5)
    rbf = RBFWeights(rng.normal(size=(6, 2)))
    q = rng.normal(size=(500, 2)) * 3.0  # far outside the samples too
    raw = rbf.raw(q)
    assert np.abs(raw.sum(1) - 1.0).max() < 1e-9  # before clamping (linear part has a constant)
    assert raw.min() < 0.0  # extrapolation does go negative, so clamping matters
    w = rbf(q)
    assert w.min() >= 0.0 and w.max() <= 1.0
    assert np.abs(w.sum(1) - 1.0).max() < 1e-12


def test_two_samples_in_one_dimension_interpolate_linearly():
    rbf = RBFWeights([[1.4], [3.5]])
    for v in np.linspace(1.4, 3.5, 11):
        s = (v - 1.4) / 2.1
        assert np.allclose(rbf([v]), [1 - s, s], atol=1e-9)
    assert np.allclose(rbf([5.0]), [0.0, 1.0])  # beyond the run: clamped, all run


def test_rbf_is_scale_free_per_feature():
    rng = np.random.default_rng(6)
    x = rng.normal(size=(5, 2))
    q = rng.normal(size=(20, 2))
    s = np.array([100.0, 0.01])
    assert np.allclose(RBFWeights(x)(q), RBFWeights(x * s)(q * s), atol=1e-9)


def test_rbf_rejects_duplicate_or_bad_samples():
    with pytest.raises(LocomotionError, match="walk and walk2"):
        RBFWeights([[1.0, 0.0], [2.0, 0.5], [1.0, 0.0]], names=["walk", "run", "walk2"])
    with pytest.raises(LocomotionError):
        RBFWeights([[np.nan]])


def test_clamp_weights():
    assert np.allclose(clamp_weights([-0.5, 0.5, 1.0]), [0.0, 1 / 3, 2 / 3])


# cycle summaries shaped like the mocap's: walk 1.4 m/s, run 3.5 m/s, idle in place
IDLE = (3.0, (0.01, 0.0), 0.0, False)
WALK = (1.10, (0.0, 1.54), 0.05, True)
RUN = (0.70, (0.0, 2.45), -0.02, True)
TURN = (1.20, (0.1, 1.40), 0.9, True)


def space(cycles, axes=("speed",)):
    names = [f"c{i}" for i in range(len(cycles))]
    d, disp, turn, synced = zip(*cycles)
    return BlendSpace(names, d, disp, turn, synced, axes=axes)


def test_blend_features_match_timing_blend():
    """Speed of a synchronised blend = blended stride / blended duration (not mean speed)."""
    w = np.array([[0.5, 0.5, 0.0]])
    f = blend_features(w, *[np.array(c) for c in zip(WALK, RUN, IDLE)])
    assert f[0, 0] == pytest.approx((1.54 + 2.45) / (1.10 + 0.70))
    assert f[0, 1] == pytest.approx((0.05 - 0.02) / (1.10 + 0.70))
    f = blend_features(np.array([[0.0, 0.0, 1.0]]), *[np.array(c) for c in zip(WALK, RUN, IDLE)])
    assert f[0, 0] == pytest.approx(0.01 / 3.0) and f[0, 2] == pytest.approx(np.pi / 2)


def test_speed_space_hits_target_speeds():
    bs = space([IDLE, WALK, RUN])
    lo, hi = 0.01 / 3.0, 2.45 / 0.70
    for v in np.linspace(lo, hi, 41):
        w = bs.weights(v)
        assert w.min() >= 0 and abs(w.sum() - 1) < 1e-12
        ws = w * np.array([0, 1, 1])
        period = (ws @ [3.0, 1.10, 0.70]) / ws.sum() if ws.sum() > 0 else 1.0
        produced = (ws @ [0.0, 1.54, 2.45] + w[0] * 0.01 / 3.0 * period) / period
        assert produced == pytest.approx(v, rel=0.05, abs=1e-3)
    assert np.allclose(bs.weights(1.4), [0, 1, 0], atol=1e-6)  # each clip at its own speed
    assert np.allclose(bs.weights(3.5), [0, 0, 1], atol=1e-6)


def test_two_dimensional_space_reproduces_samples_and_hits_targets():
    bs = space([WALK, RUN, TURN, (1.2, (-0.1, 1.4), -0.9, True)], axes=("speed", "turn_rate"))
    for k in range(4):
        assert np.allclose(bs.weights(bs.samples[k]), np.eye(4)[k], atol=1e-6)
    targets = np.array([[1.6, 0.3], [2.0, 0.0], [1.3, -0.5]])
    got = bs.produced(bs.weights(targets))
    assert np.abs(got - targets).max() < 0.05 * np.abs(targets).max()


def test_velocity_space_for_strafes():
    left = (1.0, (1.2, 0.0), 0.0, True)
    right = (1.0, (-1.2, 0.0), 0.0, True)
    back = (1.0, (0.0, -1.1), 0.0, True)
    bs = space([WALK, left, right, back], axes=("velocity",))
    assert bs.samples.shape == (4, 2)
    w = bs.weights([0.6, 0.7])  # forward-left diagonal
    assert w[1] > w[2] and w[0] > w[3]
    with pytest.raises(LocomotionError, match="velocity"):
        space([WALK, left, right, back], axes=("direction",))
    with pytest.raises(LocomotionError, match="unknown"):
        space([WALK, RUN], axes=("height",))


def test_batch_weights_equal_single():
    bs = space([IDLE, WALK, RUN])
    v = np.linspace(0.2, 3.2, 7)[:, None]
    batch = bs.weights(v)
    assert batch.shape == (7, 3)
    for i in range(7):
        assert np.array_equal(batch[i], bs.weights(v[i, 0]))


def test_jitted_solver_agrees_with_numpy_rbf_and_accepts_a_guess():
    bs = space([IDLE, WALK, RUN, TURN], axes=("speed", "turn_rate"))
    t = np.array([[1.0, 0.1], [2.5, 0.05], [1.3, 0.5]])
    w = bs.weights(t)
    assert np.abs(w - bs.rbf(bs.query)).max() < 1e-12  # kernel RBF == RBFWeights at the query
    again = bs.weights(t, guess=bs.query)  # warm start from the answer: stays there
    assert np.abs(again - w).max() < 1e-9

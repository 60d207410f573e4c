"""Keyframe playback: keys hit exactly, linear = slerp/lerp, smooth = C1 (checked with finite
differences), loop seams, validation errors."""
import math

import numpy as np
import pytest

from locomotion import quat
from locomotion.errors import LocomotionError
from locomotion.model import Pose
from locomotion.model.keyframes import Keyframes

EPS = 1e-6


def axis_angle(axis, angle):
    n = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * n])


def random_keys(seed, K=5, J=4, flip_signs=True):
    rng = np.random.default_rng(seed)
    times = np.cumsum(rng.uniform(0.2, 0.8, K)) - 0.3
    rot = quat.normalize(rng.normal(size=(K, J, 4)))
    if flip_signs:  # antipodal storage of some keys must not change the playback
        rot[rng.random((K, J)) < 0.4] *= -1
    pos = rng.normal(size=(K, J, 3))
    return [(t, Pose(r, p)) for t, r, p in zip(times, rot, pos)]


def play(keys, times):
    J = keys.num_joints
    rot, pos = np.empty((len(times), J, 4)), np.empty((len(times), J, 3))
    keys.sample_into(rot, pos, np.asarray(times, float))
    return rot, pos


def aligned(q, ref):
    """q with each quaternion's sign chosen to agree with ref (same rotations)."""
    s = np.sign(np.sum(q * ref, axis=-1, keepdims=True))
    return q * np.where(s == 0, 1, s)


def one_sided_derivatives(keys, t):
    """Left and right finite-difference derivatives at t of rotations (sign-aligned) and
    translations."""
    (r0, rm, rp), (p0, pm, pp) = play(keys, [t, t - EPS, t + EPS])
    rm, rp = aligned(rm, r0), aligned(rp, r0)
    return (r0 - rm) / EPS, (rp - r0) / EPS, (p0 - pm) / EPS, (pp - p0) / EPS


@pytest.mark.parametrize("smooth", [False, True])
@pytest.mark.parametrize("loop", [False, True])
def test_keys_are_hit_exactly(smooth, loop):
    keys = random_keys(1)
    if loop:  # last key repeats the first: the default period
        keys[-1] = (keys[-1][0], keys[0][1])
    kf = Keyframes.from_poses(keys, smooth=smooth, loop=loop)
    rot, pos = play(kf, [t for t, _ in keys])
    for (t, pose), r, p in zip(keys, rot, pos):
        want = pose.rotations / np.linalg.norm(pose.rotations, axis=-1, keepdims=True)
        assert np.array_equal(r, want) and np.array_equal(p, pose.translations)
        single = kf.sample(t)
        assert np.array_equal(single.rotations, r) and np.array_equal(single.translations, p)
    if loop:  # and again whole periods later or earlier
        for shift in (-1, 3):
            r2, p2 = play(kf, [t + shift * kf.period for t, _ in keys])
            assert np.array_equal(r2, rot) and np.array_equal(p2, pos)


def test_linear_is_slerp_and_lerp_between_neighbours():
    rng = np.random.default_rng(2)
    a = quat.normalize(rng.normal(size=(3, 4)))
    axes, theta = rng.normal(size=(3, 3)), rng.uniform(0.1, 3.0, 3)
    b = quat.mul(a, np.array([axis_angle(n, th) for n, th in zip(axes, theta)]))
    pa, pb = rng.normal(size=(2, 3, 3))
    kf = Keyframes.from_poses([(1.0, Pose(a, pa)), (3.0, Pose(-b, pb))])  # -b: shorter arc anyway
    for t in (1.5, 2.0, 2.9):
        w = (t - 1.0) / 2.0
        got = kf.sample(t)
        want = quat.mul(a, np.array([axis_angle(n, w * th) for n, th in zip(axes, theta)]))
        assert np.abs(aligned(got.rotations, want) - want).max() < 1e-12
        assert np.abs(got.translations - ((1 - w) * pa + w * pb)).max() < 1e-12


def test_clamped_outside_the_keyed_range():
    keys = random_keys(3)
    kf = Keyframes.from_poses(keys, smooth=True)
    (r, p) = play(kf, [keys[0][0] - 5, keys[-1][0] + 5])
    assert np.array_equal(p[0], keys[0][1].translations) and np.array_equal(p[1], keys[-1][1].translations)
    assert kf.duration == pytest.approx(keys[-1][0] - keys[0][0])


def test_smooth_is_c1_at_every_key_and_linear_is_not():
    keys = random_keys(4, K=6)
    smooth = Keyframes.from_poses(keys, smooth=True)
    linear = Keyframes.from_poses(keys)
    worst_linear = 0.0
    for t, _ in keys[1:-1]:
        rl, rr, pl, pr = one_sided_derivatives(smooth, t)
        scale = 1 + np.abs(rr).max() + np.abs(pr).max()
        assert np.abs(rl - rr).max() < 1e-3 * scale
        assert np.abs(pl - pr).max() < 1e-3 * scale
        rl, rr, pl, pr = one_sided_derivatives(linear, t)
        worst_linear = max(worst_linear, np.abs(pl - pr).max(), np.abs(rl - rr).max())
    assert worst_linear > 0.1  # the finite differences do see a kink when there is one


def test_smooth_is_c0_and_c1_between_keys_too():
    keys = random_keys(5, K=5)
    kf = Keyframes.from_poses(keys, smooth=True)
    ts = np.linspace(keys[0][0], keys[-1][0], 400)
    rot, pos = play(kf, ts)
    rot = rot.copy()
    for i in range(1, len(rot)):  # sign-continuous
        rot[i] = aligned(rot[i], rot[i - 1])
    for curve in (rot, pos):
        d = np.diff(curve, axis=0) / np.diff(ts)[:, None, None]
        dd = np.abs(np.diff(d, axis=0)).max()
        assert dd < 0.05 * np.abs(d).max() + 1e-9  # no jumps in the first derivative


def test_smooth_reproduces_constant_velocity_and_stays_on_a_fixed_axis():
    times = np.array([0.0, 0.3, 1.0, 1.2, 2.0])
    axis, w = np.array([0.2, 1.0, -0.3]), 1.1
    n = axis / np.linalg.norm(axis)
    vel = np.array([0.4, 0.0, -1.0])
    keys = [(t, Pose([axis_angle(axis, w * t)], [vel * t])) for t in times]
    kf = Keyframes.from_poses(keys, smooth=True)
    for t in np.linspace(0, 2, 41):
        p = kf.sample(t)
        assert np.abs(p.translations[0] - vel * t).max() < 1e-12  # Hermite is exact on lines
        q = p.rotations[0]
        assert np.abs(np.cross(q[1:], n)).max() < 1e-12             # still about the same axis
        angle = 2 * math.atan2(np.dot(q[1:], n), q[0])
        assert abs(angle - w * t) < 0.02                              # close to the keyed rate


def test_loop_default_period_repeats_and_is_c1_across_the_seam():
    keys = random_keys(6, K=5)
    keys[-1] = (keys[-1][0], keys[0][1])
    kf = Keyframes.from_poses(keys, smooth=True, loop=True)
    t0, t1 = keys[0][0], keys[-1][0]
    assert kf.duration == pytest.approx(t1 - t0)
    ts = np.linspace(t0, t1, 17)
    r0, p0 = play(kf, ts)
    for shift in (-1, 2):
        r, p = play(kf, ts + shift * (t1 - t0))
        assert np.abs(aligned(r, r0) - r0).max() < 1e-9 and np.abs(p - p0).max() < 1e-9
    rl, rr, pl, pr = one_sided_derivatives(kf, t0)
    scale = 1 + np.abs(rr).max() + np.abs(pr).max()
    assert np.abs(rl - rr).max() < 1e-3 * scale and np.abs(pl - pr).max() < 1e-3 * scale


@pytest.mark.parametrize("smooth", [False, True])
def test_loop_with_a_longer_period_returns_to_the_first_key(smooth):
    keys = random_keys(7, K=4)
    t0, t1 = keys[0][0], keys[-1][0]
    period = (t1 - t0) + 0.5
    kf = Keyframes.from_poses(keys, smooth=smooth, loop=True, period=period)
    assert kf.duration == period
    first = kf.sample(t0)
    again = kf.sample(t0 + period)
    assert np.abs(aligned(again.rotations, first.rotations) - first.rotations).max() < 1e-12
    assert np.abs(again.translations - first.translations).max() < 1e-12
    # halfway through the extra segment: between the last and the first key
    mid = kf.sample(t1 + 0.25)
    if not smooth:
        want = (keys[-1][1].translations + keys[0][1].translations) / 2
        assert np.abs(mid.translations - want).max() < 1e-12
    rl, rr, pl, pr = one_sided_derivatives(kf, t1)
    if smooth:
        assert np.abs(pl - pr).max() < 1e-3 * (1 + np.abs(pr).max())


def test_single_key_is_a_constant_pose():
    pose = random_keys(8, K=1)[0][1]
    for loop in (False, True):
        kf = Keyframes.from_poses([(2.0, pose)], smooth=True, loop=loop)
        rot, pos = play(kf, [-10.0, 2.0, 7.5])
        assert np.isfinite(rot).all() and np.array_equal(pos, np.repeat(pose.translations[None], 3, 0))


@pytest.mark.parametrize("bad,where,what", [
    ([], "keys", "at least one"),
    ([(0.0, 0), (0.5, 0), (0.5, 0)], "keys[2].time", "must increase"),
    ([(0.0, 0), (1.0, 0), (0.5, 0)], "keys[2].time", "must increase"),
    ([(0.0, 0), (float("nan"), 0)], "keys[1].time", "not finite"),
    ([(0.0, 0), (1.0, 1)], "keys[1]", "joints"),
])
def test_invalid_keys_are_named(bad, where, what):
    poses = [random_keys(9, K=1, J=3)[0][1], random_keys(10, K=1, J=4)[0][1]]
    with pytest.raises(LocomotionError) as e:
        Keyframes.from_poses([(t, poses[i]) for t, i in bad])
    assert e.value.where == where and what in e.value.what


def test_invalid_rotations_period_and_output_buffers():
    keys = random_keys(11, K=3, J=2)
    rot = np.stack([p.rotations for _, p in keys])
    pos = np.stack([p.translations for _, p in keys])
    times = np.array([t for t, _ in keys])
    zero = rot.copy()
    zero[1, 1] = 0
    with pytest.raises(LocomotionError, match="not a rotation") as e:
        Keyframes(times, zero, pos)
    assert e.value.where == "keys[1].rotations[1]"
    with pytest.raises(LocomotionError) as e:
        Keyframes(times, rot, pos[:, :1])
    assert e.value.where == "translations"
    with pytest.raises(LocomotionError) as e:
        Keyframes(times, rot, pos, loop=True, period=0.5 * (times[-1] - times[0]))
    assert e.value.where == "period"
    with pytest.raises(LocomotionError) as e:
        Keyframes(times, rot, pos, period=3.0)
    assert e.value.where == "period"
    kf = Keyframes(times, rot, pos)
    with pytest.raises(LocomotionError) as e:
        kf.sample_into(np.empty((2, 2, 4), np.float32), np.empty((2, 2, 3)), [0.0, 1.0])
    assert e.value.where == "out_rot"
    assert kf.rotations.flags.writeable is False

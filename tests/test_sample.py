"""Clip sampling (loop / clamp, slerp between neighbouring frames) and two-pose blending.
Expected values come from rotations built here about a fixed axis, not from the kernels."""
import math

import numpy as np
import pytest

from locomotion import quat
from locomotion.kernels.sample import blend_into, frame_and_alpha, sample_into
from locomotion.model import Clip, Pose, Skeleton, blend

FT = 0.1
AXES = np.array([[0.0, 1.0, 0.0], [1.0, 2.0, -0.5], [0.3, -0.2, 0.9]])
SPEED = np.array([1.0, -2.0, 0.7])  # rad/s per joint
ROOT_VEL = np.array([0.5, 0.0, -1.5])


def axis_angle(axis, angle):
    n = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * n])


def motion_at(t):
    """The continuous motion the test clip is cut from: each joint turns at a constant rate
    about its own axis, the root moves at constant velocity."""
    rot = np.array([axis_angle(a, w * t) for a, w in zip(AXES, SPEED)])
    pos = np.array([ROOT_VEL * t + [0, 1, 0], [0, 0.5, 0], [0.2, 0, 0]])
    return rot, pos


def make_clip(frames=11, negate_odd=False):
    rot, pos = zip(*(motion_at(k * FT) for k in range(frames)))
    rot = np.array(rot)
    if negate_odd:  # the same rotations with flipped signs: sampling must not care
        rot[1::2] *= -1
    sk = Skeleton(("root", "a", "b"), [-1, 0, 1], pos[0])
    return Clip(sk, rot, np.array(pos), FT, "spin")


def same_rotation(q, r, tol):
    return min(np.abs(q - r).max(), np.abs(q + r).max()) < tol


def sample(clip, times, loop):
    times = np.asarray(times, dtype=np.float64)
    J = clip.skeleton.num_joints
    rot, pos = np.empty((len(times), J, 4)), np.empty((len(times), J, 3))
    sample_into(rot, pos, clip.rotations, clip.translations, times, clip.frame_time, loop)
    return rot, pos


def test_frame_and_alpha_clamp_and_loop():
    F = 11  # duration 1.0 s
    assert frame_and_alpha(0.25, FT, F, False) == (2, pytest.approx(0.5))
    assert frame_and_alpha(-3.0, FT, F, False) == (0, 0.0)
    assert frame_and_alpha(1.0, FT, F, False) == (9, 1.0)
    assert frame_and_alpha(7.5, FT, F, False) == (9, 1.0)
    k, a = frame_and_alpha(1.25, FT, F, True)
    assert k == 2 and a == pytest.approx(0.5)
    k, a = frame_and_alpha(-0.05, FT, F, True)
    assert k == 9 and a == pytest.approx(0.5)
    assert frame_and_alpha(3.0, FT, F, True) == (0, pytest.approx(0.0, abs=1e-9))
    assert frame_and_alpha(0.37, FT, 1, True) == (0, 0.0)  # single frame
    for t in np.linspace(-5, 5, 101):  # always a valid segment and fraction
        for loop in (False, True):
            k, a = frame_and_alpha(t, FT, F, loop)
            assert 0 <= k <= F - 2 and 0.0 <= a <= 1.0


@pytest.mark.parametrize("negate_odd", [False, True])
def test_sampling_between_frames_follows_the_motion(negate_odd):
    clip = make_clip(negate_odd=negate_odd)
    times = np.linspace(0, clip.duration, 37)
    rot, pos = sample(clip, times, loop=False)
    for t, r, p in zip(times, rot, pos):
        want_r, want_p = motion_at(t)
        assert all(same_rotation(r[j], want_r[j], 1e-12) for j in range(3))  # slerp: constant rate
        assert np.abs(p - want_p).max() < 1e-12                            # root linearly


def test_sampling_on_frames_returns_the_frames():
    clip = make_clip()
    rot, pos = sample(clip, np.arange(clip.num_frames) * FT, loop=False)
    assert np.abs(rot - clip.rotations).max() < 1e-15
    assert np.abs(pos - clip.translations).max() < 1e-15


def test_clamp_holds_the_end_frames():
    clip = make_clip()
    rot, pos = sample(clip, [-1.0, -1e-9, clip.duration, clip.duration + 3], loop=False)
    assert np.array_equal(rot[0], clip.rotations[0]) and np.array_equal(pos[1], clip.translations[0])
    assert np.abs(rot[2:] - clip.rotations[-1]).max() < 1e-15
    assert np.abs(pos[2:] - clip.translations[-1]).max() < 1e-15


def test_loop_wraps_with_the_period_of_the_duration():
    clip = make_clip()
    base = np.linspace(0, clip.duration, 23, endpoint=False)
    r0, p0 = sample(clip, base, loop=True)
    for shift in (-2, 1, 5):
        r, p = sample(clip, base + shift * clip.duration, loop=True)
        assert np.abs(r - r0).max() < 1e-9 and np.abs(p - p0).max() < 1e-9
    # just past the end it continues from the first frame (the last frame *is* the first)
    r, p = sample(clip, [clip.duration + 0.5 * FT], loop=True)
    want_r = quat.slerp(clip.rotations[0], clip.rotations[1], 0.5)
    assert np.abs(r[0] - want_r).max() < 1e-12


def test_single_frame_clip():
    clip = make_clip(frames=1)
    for loop in (False, True):
        rot, pos = sample(clip, [-1.0, 0.0, 0.3, 100.0], loop)
        assert np.isfinite(rot).all()
        assert np.array_equal(rot, np.repeat(clip.rotations, 4, 0))
        assert np.array_equal(pos, np.repeat(clip.translations, 4, 0))
    assert clip.duration == 0.0
    assert np.array_equal(Pose.from_clip(clip, 5.0, loop=True).rotations, clip.rotations[0])


def test_pose_from_clip_matches_the_batch_kernel():
    clip = make_clip()
    rot, pos = sample(clip, [0.33, 1.7], loop=True)
    for t, r, p in zip([0.33, 1.7], rot, pos):
        pose = Pose.from_clip(clip, t, loop=True)
        assert np.array_equal(pose.rotations, r) and np.array_equal(pose.translations, p)


def random_pose(rng, J=4):
    return Pose(quat.normalize(rng.normal(size=(J, 4))), rng.normal(size=(J, 3)))


def test_blend_weight_0_and_1_give_the_inputs():
    rng = np.random.default_rng(1)
    a, b = random_pose(rng), random_pose(rng)
    p0, p1 = blend(a, b, 0.0), blend(a, b, 1.0)
    assert np.array_equal(p0.translations, a.translations) and np.array_equal(p1.translations, b.translations)
    assert all(same_rotation(p0.rotations[j], a.rotations[j], 1e-15) for j in range(4))
    assert all(same_rotation(p1.rotations[j], b.rotations[j], 1e-15) for j in range(4))
    same = blend(a, a, 0.3)  # identical inputs stay put
    assert np.abs(same.rotations - a.rotations).max() < 1e-15


def test_blend_is_the_shortest_arc_at_constant_rate():
    rng = np.random.default_rng(2)
    for _ in range(20):
        a = random_pose(rng, 3)
        axes, theta = rng.normal(size=(3, 3)), rng.uniform(0.01, 3.1, 3)
        b_rot = quat.mul(a.rotations, np.array([axis_angle(n, th) for n, th in zip(axes, theta)]))
        for sign in (1.0, -1.0):  # antipodal representation of b: same result
            b = Pose(sign * b_rot, a.translations + 1.0)
            for w in (0.25, 0.5, 0.9):
                got = blend(a, b, w)
                want = quat.mul(a.rotations, np.array([axis_angle(n, w * th) for n, th in zip(axes, theta)]))
                assert all(same_rotation(got.rotations[j], want[j], 1e-9) for j in range(3))
                assert np.abs(got.translations - (a.translations + w)).max() < 1e-15


def test_blend_into_per_character_weights():
    rng = np.random.default_rng(3)
    N, J = 5, 4
    a_rot, b_rot = quat.normalize(rng.normal(size=(2, N, J, 4)))
    a_pos, b_pos = rng.normal(size=(2, N, J, 3))
    w = np.array([0.0, 0.2, 0.5, 0.8, 1.0])
    rot, pos = np.empty((N, J, 4)), np.empty((N, J, 3))
    blend_into(rot, pos, a_rot, a_pos, b_rot, b_pos, w)
    for n in range(N):
        one = blend(Pose(a_rot[n], a_pos[n]), Pose(b_rot[n], b_pos[n]), w[n])
        assert np.array_equal(one.rotations, rot[n]) and np.array_equal(one.translations, pos[n])
    assert np.abs(np.linalg.norm(rot, axis=-1) - 1).max() < 1e-15

"""Continuity metrics on hand-made trajectories with known answers, and the knees of the
built-in clips."""
import math

import numpy as np
import pytest

from locomotion import ClipLibrary
from locomotion.analysis import motion_quality as mq
from locomotion.errors import LocomotionError

DT = 1 / 60


def test_root_steps_and_the_largest_one():
    t = np.arange(61) * DT
    root = np.column_stack([np.zeros(61), np.zeros(61), 1.5 * t])     # 1.5 m/s along +Z
    assert np.allclose(mq.root_steps(root), 1.5 * DT)
    root[40:, 0] += 0.1                                              # a 10 cm sideways pop
    assert mq.max_root_step(root) == pytest.approx(math.hypot(0.1, 1.5 * DT))
    assert np.argmax(mq.root_steps(root)) == 39
    assert mq.max_root_step(root[:1]) == 0.0
    with pytest.raises(LocomotionError):
        mq.root_steps(root[:, :2])


def test_accelerations_of_a_parabola_and_a_pop():
    t = np.arange(50) * DT
    joints = np.zeros((50, 2, 3))
    joints[:, 0, 1] = -0.5 * 9.81 * t ** 2                   # joint 0 falls freely
    joints[:, 1, 0] = 2.0 * t                                # joint 1 glides (no acceleration)
    acc = mq.joint_accelerations(joints, DT)
    assert acc[0] == acc[-1] == 0.0
    assert np.allclose(acc[1:-1], 9.81)
    joints[30:, 1, 2] += 0.01                                # joint 1 pops 1 cm at frame 30
    acc = mq.joint_accelerations(joints, DT)
    assert acc[29] == pytest.approx(0.01 / DT ** 2) and acc[30] == pytest.approx(0.01 / DT ** 2)
    early = np.arange(50) < 20
    assert mq.max_acceleration(joints, DT, early) == pytest.approx(9.81)
    assert mq.max_acceleration(joints, DT) == pytest.approx(0.01 / DT ** 2)
    assert mq.max_acceleration(joints, DT, np.zeros(50, bool)) == 0.0
    with pytest.raises(LocomotionError) as e:
        mq.max_acceleration(joints, DT, np.ones(49, bool))
    assert e.value.where == "frames"


def test_nonfinite_frames():
    a = np.zeros((10, 3, 3))
    assert mq.all_finite(a, a[:, 0]) and len(mq.nonfinite_frames(a)) == 0
    a[4, 2, 1], a[7, 0, 0] = np.nan, np.inf
    assert list(mq.nonfinite_frames(a)) == [4, 7]
    assert not mq.all_finite(np.zeros(3), a)


def leg(flexion_deg, azimuth_deg, yaw=0.0, thigh=0.45, shin=0.45):
    """Hip, knee, ankle of a leg hanging down with the given knee bend, the knee pointing at
    azimuth (0 = the facing of yaw, +90 = the character's left)."""
    f = math.radians(flexion_deg) / 2        # thigh and shin each lean by half the bend
    hip = np.array([0.0, 1.0, 0.0])
    knee_dir = math.radians(azimuth_deg) + yaw
    out = np.array([math.sin(knee_dir), 0.0, math.cos(knee_dir)])
    knee = hip + thigh * (math.cos(f) * np.array([0, -1.0, 0]) + math.sin(f) * out)
    ankle = knee + shin * (math.cos(f) * np.array([0, -1.0, 0]) - math.sin(f) * out)
    return np.array([hip, knee, ankle])


def knees_of(rows, yaw=None):
    joints = np.array(rows)
    yaw = np.zeros(len(rows)) if yaw is None else np.asarray(yaw)
    return mq.knees(joints, ((0, 1, 2),), yaw)


def test_knee_flexion_and_direction_known_answers():
    k = knees_of([leg(0, 0), leg(30, 0), leg(60, 20), leg(45, -70)])
    assert np.allclose(k.flexion[:, 0], [0, 30, 60, 45], atol=1e-9)
    assert np.allclose(k.azimuth[1:, 0], [0, 20, -70], atol=1e-9)    # +left, -right
    r = k.report(max_swing=180)    # unrelated legs in a row: the 90 deg step is no motion
    assert r["ok"] and r["backward_frames"] == 0 and r["max_azimuth"] == pytest.approx(70)
    assert r["max_azimuth_step"] == pytest.approx(90) and not k.report()["ok"]
    # the same legs turned with the character (yaw pi/2 faces +X) read the same
    yaws = np.full(4, math.pi / 2)
    turned = knees_of([leg(0, 0, math.pi / 2), leg(30, 0, math.pi / 2),
                       leg(60, 20, math.pi / 2), leg(45, -70, math.pi / 2)], yaws)
    assert np.allclose(turned.flexion, k.flexion) and np.allclose(turned.azimuth[1:], k.azimuth[1:])


def test_knee_bent_backward_and_flips_fail():
    k = knees_of([leg(20, 0), leg(20, 180)])                # hyper-extended / flipped backward
    assert k.flexion[1, 0] == pytest.approx(-20)
    r = k.report()
    assert not r["ok"] and r["backward_frames"] == 1
    assert knees_of([leg(0.5, 180)]).report()["ok"]          # a straight leg's rounding passes
    over = knees_of([leg(170, 0)]).report()
    assert not over["ok"] and over["over_frames"] == 1
    # a pole flip: a bent knee swinging from 30 deg left to 40 deg right in one frame
    flip = knees_of([leg(40, 30), leg(40, -40)])
    assert flip.azimuth_steps()[1, 0] == pytest.approx(70)
    assert not flip.report()["ok"] and flip.report()["max_azimuth_step"] == pytest.approx(70)
    # the same swing while the leg is straight is no flip
    assert knees_of([leg(5, 30), leg(5, -40)]).report()["ok"]
    with pytest.raises(LocomotionError) as e:
        mq.knees(np.array([leg(10, 0)]), ((0, 1, 2),), np.zeros(2))
    assert e.value.where == "yaw"


def test_builtin_clips_knees_bend_forward():
    lib = ClipLibrary.builtin()
    for lc in lib:
        legs = mq.leg_chains(lib.skeleton, lc.ann.feet)
        names = [[lib.skeleton.names[j] for j in c] for c in legs]
        assert names[0] == ["LeftUpLeg", "LeftLeg", "LeftFoot"]
        r = mq.knees(lc.clip.global_positions(), legs, lc.traj_yaw).report()
        assert r["ok"] and r["min_flexion"] > 0 and r["max_azimuth"] < 45, (lc.name, r)


def test_lateral_drift_of_wobbling_and_misaimed_paths():
    z = np.linspace(0, 10, 201)
    wobble = np.column_stack([0.1 * np.sin(z * 2 * math.pi / 2.5), np.zeros_like(z), z])
    d = mq.lateral_drift(wobble)
    assert d.distance == pytest.approx(10) and d.max_lateral == pytest.approx(0.1, abs=1e-3)
    assert d.ratio == pytest.approx(0.01, abs=1e-4)
    off = math.radians(2)                                    # 2 deg off the +Z it was asked
    aimed = np.column_stack([z * math.sin(off), np.zeros_like(z), z * math.cos(off)])
    assert mq.lateral_drift(aimed).max_lateral == pytest.approx(0, abs=1e-12)
    d = mq.lateral_drift(aimed, direction=(0, 1))
    assert d.max_lateral == pytest.approx(10 * math.sin(off))
    assert d.ratio == pytest.approx(math.tan(off))
    with pytest.raises(LocomotionError) as e:
        mq.lateral_drift(np.zeros((5, 3)))
    assert e.value.where == "direction"

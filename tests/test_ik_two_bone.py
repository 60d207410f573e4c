"""Two-bone leg IK: exactness, knee direction, smooth reach limit, foot goal, batch job.

Corrections are applied here by hand (local * delta) and checked with fk_into; expected
values come from geometry (distances, hinge sign), never from the solver."""
import numpy as np
import pytest

from locomotion import quat
from locomotion.ik.two_bone import Leg, LegIK, legs_of, sole_flat_rotation, two_bone
from locomotion.io import bvh
from locomotion.kernels.fk import fk_into
from locomotion.model import Skeleton

THIGH, SHIN = 0.42, 0.40


def legs_skeleton():
    """Pelvis at 1 m, two legs hanging along -Y, toes towards +Z (the character's forward):
    the knee flexes about +X (the shin swings backwards, the knee comes forwards)."""
    names = ["pelvis"]
    parents, offsets = [-1], [(0.0, 1.0, 0.0)]
    for side, sx in (("L", 0.1), ("R", -0.1)):
        base = len(names)
        names += [f"hip_{side}", f"knee_{side}", f"ankle_{side}", f"toe_{side}"]
        parents += [0, base, base + 1, base + 2]
        offsets += [(sx, -0.05, 0.0), (0.0, -THIGH, 0.0), (0.0, -SHIN, 0.0), (0.0, -0.07, 0.13)]
    return Skeleton(names, parents, offsets)


def posed(rng, sk, n, axis=(1.0, 0.0, 0.0), flex=(0.1, 1.2)):
    J = sk.num_joints
    rot = np.zeros((n, J, 4))
    rot[..., 0] = 1.0
    rot[:, 0] = quat.exp(rng.normal(0.0, 0.2, (n, 3)))
    for hip in (1, 5):
        rot[:, hip] = quat.exp(rng.normal(0.0, 0.3, (n, 3)))
        rot[:, hip + 1] = quat.from_axis_angle(axis, rng.uniform(*flex, n))
        rot[:, hip + 2] = quat.exp(rng.normal(0.0, 0.2, (n, 3)))
    pos = np.ascontiguousarray(np.broadcast_to(sk.offsets, (n, J, 3))).copy()
    return rot, pos


def fk(sk, rot, pos):
    R, X = np.empty(rot.shape), np.empty(pos.shape)
    fk_into(R, X, rot, pos, sk.parents)
    return R, X


def targets_at(rng, hip_pos, lo, hi):
    """Targets at a distance in [lo, hi] from the hips, in the lower half-space."""
    d = rng.normal(size=hip_pos.shape)
    d[..., 1] = -np.abs(d[..., 1]) - 0.5
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    return hip_pos + d * rng.uniform(lo, hi, hip_pos.shape[:-1])[..., None]


def flexion_sign(R, X, hip, axis_ls):
    """dot(thigh x shin, hinge axis): > 0 when the knee bends the flexion way."""
    thigh, shin = X[:, hip + 1] - X[:, hip], X[:, hip + 2] - X[:, hip + 1]
    return np.sum(np.cross(thigh, shin) * quat.rotate(R[:, hip + 1], axis_ls), axis=-1)


def knee_offset(X, hip):
    """The knee's offset from the hip-ankle line."""
    a, k, c = X[:, hip], X[:, hip + 1], X[:, hip + 2]
    u = (c - a) / np.linalg.norm(c - a, axis=-1, keepdims=True)
    return (k - a) - u * np.sum((k - a) * u, axis=-1, keepdims=True)


def apply(rot, hip, res):
    out = rot.copy()
    for j, d in ((hip, res.hip_delta), (hip + 1, res.knee_delta), (hip + 2, res.foot_delta)):
        out[:, j] = quat.mul(out[:, j], d)
    return out


def solve_left(sk, rot, pos, target, axis=(1.0, 0.0, 0.0), **kw):
    R, X = fk(sk, rot, pos)
    res = two_bone(X[:, 1], X[:, 2], X[:, 3], R[:, 1], R[:, 2], R[:, 3], target, axis, **kw)
    return res, apply(rot, 1, res)


@pytest.mark.parametrize("axis", [(1.0, 0.0, 0.0), (1.0, 0.0, 0.3)])
def test_exact_for_reachable_targets_and_knee_forward(axis):
    """axis (1, 0, 0.3): a hinge tilted off the bones' plane, still solved exactly."""
    rng = np.random.default_rng(1)
    sk = legs_skeleton()
    axis = np.array(axis) / np.linalg.norm(axis)
    rot, pos = posed(rng, sk, 400, axis)
    R, X = fk(sk, rot, pos)
    reach = np.linalg.norm(X[:, 3] - X[:, 1], axis=-1).max()  # lower bound of full reach
    target = targets_at(rng, X[:, 1], 0.25, 0.97 * 0.97 * (THIGH + SHIN))
    pole = quat.rotate(R[:, 0], [0.0, 0.0, 1.0]) + rng.normal(0.0, 0.3, (400, 3))
    res, rot2 = solve_left(sk, rot, pos, target, axis, pole=pole)
    assert res.reached.all() and reach > 0.5
    R2, X2 = fk(sk, rot2, pos)
    assert np.linalg.norm(X2[:, 3] - target, axis=-1).max() < 1e-5
    assert (flexion_sign(R2, X2, 1, axis) > 0).all()
    assert (np.sum(knee_offset(X2, 1) * pole, axis=-1) > 0).all()
    # the knee moved only about its hinge: its correction is a rotation about the axis
    np.testing.assert_allclose(np.abs(np.cross(res.knee_delta[:, 1:], axis)).max(), 0.0, atol=1e-12)
    # the other leg and the root are untouched by construction (corrections are per joint)
    np.testing.assert_allclose(np.linalg.norm(X2[:, 2] - X2[:, 1], axis=-1), THIGH, atol=1e-12)


def test_straight_or_hyperextended_start_bends_forward():
    rng = np.random.default_rng(2)
    sk = legs_skeleton()
    rot, pos = posed(rng, sk, 200, flex=(-0.4, 0.0))  # knees bent backwards or straight
    R, X = fk(sk, rot, pos)
    target = targets_at(rng, X[:, 1], 0.3, 0.75)
    res, rot2 = solve_left(sk, rot, pos, target)
    R2, X2 = fk(sk, rot2, pos)
    assert res.reached.all()
    assert np.linalg.norm(X2[:, 3] - target, axis=-1).max() < 1e-5
    assert (flexion_sign(R2, X2, 1, [1.0, 0.0, 0.0]) > 0).all()


def sweep(soften, steps=800):
    """Target straight below the hip, from 0.6 m to 1.0 m in 0.5 mm steps."""
    sk = legs_skeleton()
    rot, pos = posed(np.random.default_rng(3), sk, 1)
    rot = np.repeat(rot, steps, axis=0)
    pos = np.repeat(pos, steps, axis=0)
    R, X = fk(sk, rot, pos)
    d = 0.6 + 0.0005 * np.arange(steps)
    target = X[:, 1] - d[:, None] * [0.0, 1.0, 0.0]
    res, rot2 = solve_left(sk, rot, pos, target, pole=[0.0, 0.0, 1.0], soften=soften)
    R2, X2 = fk(sk, rot2, pos)
    thigh, shin = X2[:, 2] - X2[:, 1], X2[:, 3] - X2[:, 2]
    bend = np.arctan2(np.linalg.norm(np.cross(thigh, shin), axis=-1), np.sum(thigh * shin, axis=-1))
    return d, res.reached, X2[:, 3], bend, flexion_sign(R2, X2, 1, [1.0, 0.0, 0.0])


def test_reach_limit_is_crossed_smoothly():
    full = THIGH + SHIN
    d, reached, ankle, bend, sign = sweep(0.97)
    # exact up to the soft zone, then never again; the knee stays bent the forward way
    assert reached[d < 0.97 * full - 1e-9].all() and not reached[d > 0.97 * full + 1e-9].any()
    assert (sign > 0).all() and bend.min() > 0.0
    step = np.linalg.norm(np.diff(ankle, axis=0), axis=-1)
    assert step.max() <= 0.0005 * (1 + 1e-9)  # the ankle never jumps (1-Lipschitz)
    assert (np.diff(bend) < 1e-12).all()         # straightens monotonically
    # no snap: the bend changes per step at most what the soft start allows ...
    knee_rate = np.abs(np.diff(bend)).max() / 0.0005
    assert knee_rate < 1.05 / (0.5 * full * np.sqrt(1 - 0.97 ** 2)) + 1e-9
    # ... and far less than a hard clamp at full extension does
    _, _, _, hard_bend, _ = sweep(1.0)
    assert np.abs(np.diff(bend)).max() < 0.25 * np.abs(np.diff(hard_bend)).max()
    # slope continuity: the ankle's speed per target step never drops abruptly
    assert np.abs(np.diff(step)).max() < 0.02 * 0.0005


def test_target_at_the_ankle_changes_nothing_even_for_a_straight_leg():
    """The soft zone starts no nearer than the leg's current extension, so IK aimed at where
    the ankle already is leaves the pose as it was (no pop when IK takes over an animation);
    beyond that a straight leg stays straight and the ankle follows the target's direction."""
    rng = np.random.default_rng(10)
    sk = legs_skeleton()
    rot, pos = posed(rng, sk, 100, flex=(0.0, 0.0))  # straight knees
    rot[50:, 2] = quat.from_axis_angle((1.0, 0.0, 0.0), rng.uniform(0.0, 0.2, 50))
    R, X = fk(sk, rot, pos)
    pole = 2 * X[:, 2] - X[:, 1] - X[:, 3]  # the knees' own direction (zero when straight)
    res, rot2 = solve_left(sk, rot, pos, X[:, 3], pole=pole, foot_goal=R[:, 3], foot_weight=1.0)
    R2, X2 = fk(sk, rot2, pos)
    assert res.reached.all()
    # 0.1 um: a straight knee's bend comes from acos near 1, where rounding is ~1e-8 rad
    np.testing.assert_allclose(X2, X, atol=1e-7)
    np.testing.assert_allclose(np.abs(np.sum(R2 * R, axis=-1)), 1.0, atol=1e-12)
    # 1 cm beyond a straight leg: still straight, ankle towards the target
    beyond = X[:50, 1] + (X[:50, 3] - X[:50, 1]) * (1 + 0.01 / (THIGH + SHIN))
    res, rot3 = solve_left(sk, rot[:50], pos[:50], beyond, pole=pole[:50])
    _, X3 = fk(sk, rot3, pos[:50])
    assert not res.reached.any()
    np.testing.assert_allclose(np.linalg.norm(X3[:, 3] - X3[:, 1], axis=-1), THIGH + SHIN, atol=1e-9)


def test_pole_twist_fades_in_continuously():
    """A pole of shrinking length (off the hip-ankle line) hands over smoothly to "keep the
    leg plane": the hip correction changes by small steps, no jump at any length."""
    rng = np.random.default_rng(11)
    sk = legs_skeleton()
    rot, pos = posed(rng, sk, 1, flex=(0.6, 0.6))
    rot, pos = np.repeat(rot, 400, axis=0), np.repeat(pos, 400, axis=0)
    R, X = fk(sk, rot, pos)
    side = np.cross(X[0, 3] - X[0, 1], [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)  # a pole sideways: a full twist would be ~90 degrees
    length = np.linspace(0.0, 0.02 * THIGH, 400)
    res, _ = solve_left(sk, rot, pos, X[:, 3], pole=side * length[:, None])
    step = 2 * np.arccos(np.clip(np.abs(np.sum(res.hip_delta[1:] * res.hip_delta[:-1], axis=-1)), 0, 1))
    total = 2 * np.arccos(np.clip(np.abs(res.hip_delta[-1, 0]), 0, 1))
    assert total > 1.0 and step.max() < 0.02


def test_unreachable_targets():
    rng = np.random.default_rng(4)
    sk = legs_skeleton()
    rot, pos = posed(rng, sk, 100)
    R, X = fk(sk, rot, pos)
    far = targets_at(rng, X[:, 1], 1.0, 3.0)
    res, rot2 = solve_left(sk, rot, pos, far, pole=[0.0, 0.0, 1.0])
    _, X2 = fk(sk, rot2, pos)
    assert not res.reached.any()
    u = (far - X[:, 1]) / np.linalg.norm(far - X[:, 1], axis=-1, keepdims=True)
    v = X2[:, 3] - X2[:, 1]
    assert np.abs(np.cross(u, v)).max() < 1e-9  # on the hip->target line
    assert (np.linalg.norm(v, axis=-1) <= THIGH + SHIN + 1e-12).all()
    assert (flexion_sign(*fk(sk, rot2, pos), 1, [1.0, 0.0, 0.0]) >= -1e-12).all()
    assert (np.linalg.norm(v, axis=-1) > 0.97 * (THIGH + SHIN)).all()
    # a target on the hip itself: folded as far as the bones allow, finite
    res, rot3 = solve_left(sk, rot, pos, X[:, 1], pole=[0.0, 0.0, 1.0])
    _, X3 = fk(sk, rot3, pos)
    assert not res.reached.any() and np.isfinite(rot3).all()
    np.testing.assert_allclose(np.linalg.norm(X3[:, 3] - X3[:, 1], axis=-1), THIGH - SHIN, atol=1e-6)


def test_foot_goal_weight():
    rng = np.random.default_rng(5)
    sk = legs_skeleton()
    rot, pos = posed(rng, sk, 50)
    R, X = fk(sk, rot, pos)
    target = targets_at(rng, X[:, 1], 0.4, 0.7)
    goal = quat.exp(rng.normal(0.0, 0.5, (50, 3)))
    _, full = solve_left(sk, rot, pos, target, foot_goal=goal, foot_weight=1.0)
    R1, _ = fk(sk, full, pos)
    assert (np.abs(np.abs(np.sum(R1[:, 3] * goal, axis=-1)) - 1) < 1e-12).all()
    res0, none = solve_left(sk, rot, pos, target, foot_goal=goal, foot_weight=0.0)
    np.testing.assert_array_equal(none[:, 3], rot[:, 3])
    np.testing.assert_array_equal(res0.foot_delta, np.tile([1.0, 0, 0, 0], (50, 1)))
    _, half = solve_left(sk, rot, pos, target, foot_goal=goal, foot_weight=0.5)
    Rh, _ = fk(sk, half, pos)
    R0, _ = fk(sk, none, pos)
    ang = lambda a, b: 2 * np.arccos(np.clip(np.abs(np.sum(a * b, axis=-1)), 0, 1))  # noqa: E731
    np.testing.assert_allclose(ang(Rh[:, 3], goal), 0.5 * ang(R0[:, 3], goal), atol=1e-9)


def test_sole_flat_rotation():
    rng = np.random.default_rng(6)
    q = quat.exp(rng.normal(0.0, 0.4, (100, 3)))
    sole_up = np.array([0.1, 1.0, 0.0]) / np.linalg.norm([0.1, 1.0, 0.0])
    normal = np.array([0.0, 1.0, 0.2]) / np.linalg.norm([0.0, 1.0, 0.2])
    flat = sole_flat_rotation(q, sole_up, normal)
    np.testing.assert_allclose(quat.rotate(flat, sole_up), np.broadcast_to(normal, (100, 3)), atol=1e-12)
    # the least turn: exactly the angle between the sole's up axis and the normal
    up = quat.rotate(q, sole_up)
    turn = 2 * np.arccos(np.clip(np.abs(np.sum(flat * q, axis=-1)), 0, 1))
    np.testing.assert_allclose(turn, np.arccos(np.clip(up @ normal, -1, 1)), atol=1e-7)


def test_leg_job_matches_corrections_and_refreshes_fk():
    rng = np.random.default_rng(7)
    sk = legs_skeleton()
    N = 64
    rot, pos = posed(rng, sk, N)
    R, X = fk(sk, rot, pos)
    legs = [Leg.from_ankle(sk, a, (1.0, 0.0, 0.0)) for a in (3, 7)]
    assert (legs[0].hip, legs[0].knee, legs[0].stop) == (1, 2, 5)
    job = LegIK(sk, legs, num_characters=N)
    job.target[:] = targets_at(rng, X[:, [1, 5]], 0.3, 0.9)
    job.pole[:] = [0.0, 0.0, 1.0]
    job.foot_goal[:] = R[:, [3, 7]]
    job.foot_weight[:] = 1.0
    rot_j, Rj, Xj = rot.copy(), R.copy(), X.copy()
    reached = job.run(rot_j, pos, Rj, Xj).copy()
    Rf, Xf = fk(sk, rot_j, pos)
    np.testing.assert_allclose(Xj, Xf, atol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(Rj * Rf, axis=-1)), 1.0, atol=1e-12)
    expect = rot.copy()
    for leg, hip in enumerate((1, 5)):
        res = two_bone(X[:, hip], X[:, hip + 1], X[:, hip + 2], R[:, hip], R[:, hip + 1],
                       R[:, hip + 2], job.target[:, leg], (1.0, 0.0, 0.0), pole=job.pole[:, leg],
                       foot_goal=job.foot_goal[:, leg], foot_weight=1.0)
        expect = apply(expect, hip, res)
        np.testing.assert_array_equal(reached[:, leg], res.reached)
    np.testing.assert_allclose(rot_j, expect, atol=1e-12)
    err = np.linalg.norm(Xf[:, [3, 7]] - job.target, axis=-1)
    assert err[reached].max() < 1e-5 and reached.mean() > 0.5
    # one character at a time gives bit-identical results (batch-first, deterministic)
    one = LegIK(sk, legs)
    for n in (0, 17, N - 1):
        r1, R1, X1 = rot[n:n + 1].copy(), R[n:n + 1].copy(), X[n:n + 1].copy()
        one.target[:], one.pole[:] = job.target[n], job.pole[n]
        one.foot_goal[:], one.foot_weight[:] = job.foot_goal[n], 1.0
        one.run(r1, pos[n:n + 1], R1, X1)
        np.testing.assert_array_equal(r1[0], rot_j[n])


def test_validation_rejects_each_bad_input():
    sk = legs_skeleton()
    legs = [Leg.from_ankle(sk, a, (1.0, 0.0, 0.0)) for a in (3, 7)]
    job = LegIK(sk, legs, num_characters=2)
    rot, pos = posed(np.random.default_rng(8), sk, 2)
    R, X = fk(sk, rot, pos)
    good = [rot, pos, R, X]
    for k in range(4):
        for bad in (good[k].astype(np.float32), good[k][:1].copy(), np.asfortranarray(good[k]),
                    good[k][:, :-1].copy()):
            args = list(good)
            args[k] = bad
            with pytest.raises(ValueError):
                job.run(*args)
    ro = rot.copy()
    ro.flags.writeable = False
    with pytest.raises(ValueError):
        job.run(ro, pos, R, X)
    with pytest.raises(ValueError):
        LegIK(sk, [legs[0], legs[0]])
    with pytest.raises(ValueError):
        LegIK(sk, legs, soften=0.0)
    with pytest.raises(ValueError):
        Leg.from_ankle(sk, 1, (1.0, 0.0, 0.0))  # no hip above a hip
    with pytest.raises(ValueError):
        Leg.from_ankle(sk, 3, (0.0, 0.0, 0.0))
    with pytest.raises(ValueError):
        two_bone(X[:, 1], X[:, 2], X[:, 3], R[:, 1], R[:, 2], R[:, 3], X[:, 3], (1, 0, 0), soften=1.5)
    with pytest.raises(ValueError):
        two_bone(X[:, 1], X[:, 2], X[:, 3], R[:, 1], R[:, 2, :3], R[:, 3], X[:, 3], (1, 0, 0))
    with pytest.raises(ValueError):
        two_bone(X[:, 1], X[:, 2], X[:, 3], R[:, 1], R[:, 2], R[:, 3], np.zeros((3, 3)), (1, 0, 0))
    # a hip whose subtree is not one contiguous joint range cannot be refreshed by range FK
    scrambled = Skeleton(["root", "hip", "other", "knee", "ankle"], [-1, 0, 0, 1, 3], np.zeros((5, 3)))
    with pytest.raises(ValueError, match="contiguous"):
        Leg.from_ankle(scrambled, 4, (1.0, 0.0, 0.0))


# ---------------------------------------------------------------- real mocap skeleton
@pytest.fixture(scope="module")
def walk(walk_file):
    return bvh.load(walk_file).to_metres_y_up()


def test_mocap_legs_reach_offset_targets(walk):
    sk = walk.skeleton
    R, X = walk.global_transforms()
    feet = [sk.index("Foot_L"), sk.index("Foot_R")]
    legs = legs_of(sk, feet, R, X)
    assert [g.knee for g in legs] == [sk.index("LowerLeg_L"), sk.index("LowerLeg_R")]
    assert legs[0].stop == sk.index("Toes_L") + 1
    # knee flexion in the clip is positive about the estimated axis in every bent frame
    for g in legs:
        c = np.cross(X[:, g.knee] - X[:, g.hip], X[:, g.ankle] - X[:, g.knee])
        s = np.sum(c * quat.rotate(R[:, g.knee], g.knee_axis), axis=-1)
        assert (s[np.linalg.norm(c, axis=-1) > 1e-3] > 0).all()
    rng = np.random.default_rng(9)
    frames = rng.integers(0, walk.num_frames, 100)
    rot, pos = walk.rotations[frames].copy(), walk.translations[frames].copy()
    Rw, Xw = R[frames].copy(), X[frames].copy()
    job = LegIK(sk, legs, num_characters=100)
    hips = Xw[:, [g.hip for g in legs]]
    reach = job.reach(pos)
    job.target[:] = targets_at(rng, hips, 0.3 * reach, 0.99 * reach)
    # pole: the character's forward = left-right hip axis crossed with up
    side = Xw[:, legs[0].hip] - Xw[:, legs[1].hip]
    fwd = np.cross(side, [0.0, 1.0, 0.0])
    job.pole[:] = fwd[:, None]
    reached = job.run(rot, pos, Rw, Xw)
    Rf, Xf = fk(sk, rot, pos)
    err = np.linalg.norm(Xf[:, [g.ankle for g in legs]] - job.target, axis=-1)
    assert reached.all() and err.max() < 1e-5
    for g in legs:
        assert (g.knee, g.ankle) == (g.hip + 1, g.hip + 2)  # the layout knee_offset reads
        assert (np.sum(knee_offset(Xf, g.hip) * fwd, axis=-1) > 0).all()
        c = np.cross(Xf[:, g.knee] - Xf[:, g.hip], Xf[:, g.ankle] - Xf[:, g.knee])
        assert (np.sum(c * quat.rotate(Rf[:, g.knee], g.knee_axis), axis=-1) > 0).all()


def test_mocap_animated_targets_reproduce_the_clip(walk):
    """Aimed at the clip's own ankles (knee poles from the pose, feet at their animated
    rotations), IK returns the clip: its legs go fully straight, yet nothing moves."""
    sk = walk.skeleton
    R, X = walk.global_transforms()
    feet = [sk.index("Foot_L"), sk.index("Foot_R")]
    job = LegIK(sk, legs_of(sk, feet, R, X), num_characters=walk.num_frames)
    rot, Rw, Xw = walk.rotations.copy(), R.copy(), X.copy()
    job.target[:] = X[:, feet]
    job.pole_from_pose(Xw)
    job.foot_goal[:] = R[:, feet]
    job.foot_weight[:] = 1.0
    assert job.run(rot, np.ascontiguousarray(walk.translations), Rw, Xw).all()
    np.testing.assert_allclose(Xw, X, atol=1e-6)
    assert np.abs(np.abs(np.sum(rot * walk.rotations, axis=-1)) - 1).max() < 1e-9


def test_leg_pair_rows_match_the_legs_one_after_the_other():
    """The foot lock's interleaved solve of two legs gives legs_ik_rows' bits."""
    from locomotion.kernels.ik import leg_pair_ik_rows, legs_ik_rows
    rng = np.random.default_rng(11)
    sk = legs_skeleton()
    N = 200
    rot, pos = posed(rng, sk, N)
    R, X = fk(sk, rot, pos)
    legs = np.array([(1, 2, 3, 5), (5, 6, 7, 9)], np.int32)
    target = targets_at(rng, X[:, [1, 5]], 0.3, 1.0)
    pole = rng.normal(0.0, 1.0, (N, 2, 3))
    goal = np.ascontiguousarray(R[:, [3, 7]])
    weight = rng.uniform(-0.5, 1.5, (N, 2))
    axes = np.array([(1.0, 0.0, 0.0), (1.0, 0.0, 0.0)])
    outs = []
    for rows in (legs_ik_rows, leg_pair_ik_rows):
        r, Rw, Xw, reached = rot.copy(), R.copy(), X.copy(), np.zeros((N, 2), np.bool_)
        rows(r, Rw, Xw, reached, pos, sk.parents.astype(np.int32), target, pole, goal, weight,
             legs, axes, 0.97, 0.015, np.int64(0), N)
        outs.append((r, Rw, Xw, reached))
    for a, b in zip(*outs):
        np.testing.assert_array_equal(a, b)

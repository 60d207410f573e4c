"""CCD IK: root base and pinned (any joint) base, limits, validation.

Every check is independent of the solver: FK of the returned pose (fk_into), distances,
quaternion algebra from numpy."""
import numpy as np
import pytest

from locomotion import quat
from locomotion.ik.ccd import CCDChain, JointLimits, ccd
from locomotion.io import bvh
from locomotion.kernels.fk import fk_into
from locomotion.model import Skeleton
from locomotion.model.pose import Pose


def fk(parents, rot, pos):
    R, X = np.empty(rot.shape), np.empty(pos.shape)
    fk_into(R, X, rot, pos, parents)
    return R, X


def y_shape():
    """Pelvis at (0, 1, 0) with two 4-bone limbs of 0.25 m, one each side (a 'Y' tree)."""
    names, parents, offsets = ["pelvis"], [-1], [(0.0, 1.0, 0.0)]
    for side, sx in (("a", 1.0), ("b", -1.0)):
        for k in range(4):
            names.append(f"{side}{k}")
            parents.append(0 if k == 0 else len(names) - 2)
            offsets.append((sx * 0.1, 0.0, 0.0) if k == 0 else (sx * 0.25, 0.0, 0.0))
    return Skeleton(names, parents, offsets)


def random_pose(rng, skeleton, n, spread):
    J = skeleton.num_joints
    rot = quat.exp(rng.normal(0.0, spread, (n, J, 3)))
    pos = np.ascontiguousarray(np.broadcast_to(skeleton.offsets, (n, J, 3)))
    return np.ascontiguousarray(rot), pos.copy()


def reachable_targets(rng, chain, parents, rot, pos, spread):
    """Effector positions of poses whose path joints are perturbed; for a pinned base the
    perturbed pose is moved rigidly so its base frame matches the original one."""
    r2 = rot.copy()
    for j in chain.joints:
        r2[:, j] = quat.mul(r2[:, j], quat.exp(rng.normal(0.0, spread, (len(rot), 3))))
    R0, X0 = fk(parents, rot, pos)
    R2, X2 = fk(parents, r2, pos)
    b, e = chain.base, chain.effector
    if not chain.pinned:
        return X2[:, e]
    m = quat.mul(R0[:, b], quat.inv(R2[:, b]))
    return X0[:, b] + quat.rotate(m, X2[:, e] - X2[:, b])


def bone_lengths(parents, X, skip=()):
    """Joint-to-parent distances, leaving out joints whose translation is root motion."""
    keep = [j for j in range(1, len(parents)) if j not in skip]
    return np.linalg.norm(X[:, keep] - X[:, parents[keep]], axis=-1)


def same_rotation(a, b):
    return np.abs(np.abs(np.sum(a * b, axis=-1)) - 1.0)


def check_solution(chain, parents, rot0, pos0, rot, pos, target, res, max_iter=20):
    R0, X0 = fk(parents, rot0, pos0)
    R, X = fk(parents, rot, pos)
    err = np.linalg.norm(X[:, chain.effector] - target, axis=-1)
    assert err.max() < 1e-3, f"worst error {err.max():.2e} m"
    assert res.reached.all() and (res.iterations <= max_iter).all()
    np.testing.assert_allclose(res.error, err, atol=1e-12)
    skip = chain.absorb_chain[:1]  # the re-posed joint carries root motion, not a bone
    np.testing.assert_allclose(bone_lengths(parents, X, skip), bone_lengths(parents, X0, skip), atol=1e-9)
    b = chain.base
    assert np.linalg.norm(X[:, b] - X0[:, b], axis=-1).max() < 1e-9
    if chain.pinned:
        assert same_rotation(R[:, b], R0[:, b]).max() < 1e-12
    return R0, X0, R, X


# ---------------------------------------------------------------- synthetic skeleton
def test_root_base_reaches_synthetic_targets():
    rng = np.random.default_rng(1)
    sk = y_shape()
    rot, pos = random_pose(rng, sk, 100, 0.3)
    chain = CCDChain(sk.parents, sk.index("a3"), base=0)
    target = reachable_targets(rng, chain, sk.parents, rot, pos, 0.3)
    rot0, pos0 = rot.copy(), pos.copy()
    res = chain.solve(rot, pos, target)
    check_solution(chain, sk.parents, rot0, pos0, rot, pos, target, res)
    # the other limb and every translation are untouched; the root only rotates
    np.testing.assert_array_equal(rot[:, 5:], rot0[:, 5:])
    np.testing.assert_array_equal(pos, pos0)
    assert same_rotation(rot[:, 0], rot0[:, 0]).max() > 1e-3


def test_pinned_base_across_the_root_synthetic():
    """Base = tip of limb a, effector = tip of limb b: the path climbs limb a, crosses the
    pelvis (root) and goes down limb b; the pelvis moves, the pinned tip does not."""
    rng = np.random.default_rng(2)
    sk = y_shape()
    rot, pos = random_pose(rng, sk, 100, 0.3)
    chain = CCDChain(sk.parents, sk.index("b3"), base=sk.index("a3"), pinned=True)
    assert chain.joints == [4, 3, 2, 1, 5, 6, 7]  # a3 a2 a1 a0 | pelvis (rigid) | b0 b1 b2
    target = reachable_targets(rng, chain, sk.parents, rot, pos, 0.3)
    rot0, pos0 = rot.copy(), pos.copy()
    res = chain.solve(rot, pos, target)
    _, X0, _, X = check_solution(chain, sk.parents, rot0, pos0, rot, pos, target, res)
    assert np.linalg.norm(X[:, 0] - X0[:, 0], axis=-1).max() > 1e-3  # the root did move


def test_already_reached_and_unreachable_targets():
    rng = np.random.default_rng(3)
    sk = y_shape()
    rot, pos = random_pose(rng, sk, 1, 0.3)
    chain = CCDChain(sk, sk.index("a3"), base=0)
    _, X = fk(sk.parents, rot, pos)
    before = rot.copy()
    res = chain.solve(rot, pos, X[:, chain.effector] + 1e-4)
    assert res.iterations[0] == 0 and res.reached[0]
    np.testing.assert_array_equal(rot, before)
    # 2 m away from a 0.85 m limb: stops at max_iter, stretched straight towards the target
    target = X[0, 0] + np.array([0.0, -2.0, 0.0])
    res = chain.solve(rot, pos, target, max_iter=20)
    assert not res.reached[0] and res.iterations[0] == 20
    assert res.error[0] == pytest.approx(2.0 - 0.85, abs=2e-3)


def test_hinge_limits_are_kept_and_targets_within_them_reached():
    """A planar arm of four hinges (about local Z, each within [0, 90 deg]) on a free root."""
    rng = np.random.default_rng(4)
    sk = Skeleton(["root", "j1", "j2", "j3", "tip"], [-1, 0, 1, 2, 3],
                  [(0, 0, 0), (0.3, 0, 0), (0.3, 0, 0), (0.3, 0, 0), (0.3, 0, 0)])
    lim = JointLimits(5)
    for j in range(4):
        lim.hinge(j, (0, 0, 1), 0.0, np.pi / 2)
    chain = CCDChain(sk.parents, 4, base=0, limits=lim)
    N = 100
    angles = rng.uniform(0.0, np.pi / 2, (N, 4))
    rot = np.zeros((N, 5, 4))
    rot[..., 0] = 1.0
    rot[:, :4] = quat.from_axis_angle((0, 0, 1), angles)
    pos = np.ascontiguousarray(np.broadcast_to(sk.offsets, (N, 5, 3)))
    _, X = fk(sk.parents, rot, pos)
    target = X[:, 4]
    start = rng.uniform(0.0, np.pi / 2, (N, 4))
    rot[:, :4] = quat.from_axis_angle((0, 0, 1), start)
    res = chain.solve(rot, pos, target, max_iter=20)
    assert res.reached.mean() >= 0.95, res.error[~res.reached]
    assert np.abs(rot[:, :4, 1:3]).max() < 1e-12  # only Z rotation remains
    theta = 2 * np.arctan2(rot[:, :4, 3], rot[:, :4, 0])
    assert theta.min() >= -1e-12 and theta.max() <= np.pi / 2 + 1e-12


def test_cone_limit_bounds_swing_and_twist():
    rng = np.random.default_rng(5)
    sk = y_shape()
    lim = JointLimits(sk.num_joints)
    for j in (1, 2, 3):
        lim.cone(j, (1, 0, 0), swing=0.4, twist=(-0.2, 0.2))
    chain = CCDChain(sk.parents, 4, base=0, limits=lim)
    rot, pos = random_pose(rng, sk, 50, 0.05)
    target = rng.uniform(-1.0, 1.0, (50, 3)) + [0, 1, 0]  # mostly outside the cone's reach
    chain.solve(rot, pos, target)
    for j in (1, 2, 3):
        swing, twist = quat.swing_twist(rot[:, j], (1, 0, 0))
        swing_angle = 2 * np.arccos(np.clip(np.abs(swing[:, 0]), 0, 1))
        twist_angle = 2 * np.arctan2(twist[:, 1] * np.sign(twist[:, 0] + 1e-300), np.abs(twist[:, 0]))
        assert swing_angle.max() <= 0.4 + 1e-9 and np.abs(twist_angle).max() <= 0.2 + 1e-9


def test_single_pose_convenience_and_determinism():
    rng = np.random.default_rng(6)
    sk = y_shape()
    rot, pos = random_pose(rng, sk, 1, 0.3)
    pose = Pose(rot[0], pos[0])
    target = np.array([0.3, 0.6, 0.4])
    a, ra = ccd(sk, pose, "b3", target, base="a3", pinned=True)
    b, rb = ccd(sk, pose, "b3", target, base="a3", pinned=True)
    assert ra.reached and isinstance(ra.iterations, int)
    np.testing.assert_array_equal(a.rotations, b.rotations)
    np.testing.assert_array_equal(a.translations, b.translations)
    np.testing.assert_array_equal(pose.rotations, rot[0])  # the input pose is not modified
    assert np.linalg.norm(a.world(sk)[1][sk.index("b3")] - target) < 1e-3


def test_validation_rejects_each_bad_input():
    sk = y_shape()
    J = sk.num_joints
    chain = CCDChain(sk.parents, 4, base=0)
    rot, pos = random_pose(np.random.default_rng(7), sk, 2, 0.1)
    t = np.zeros((2, 3))
    bad = [(rot.astype(np.float32), pos), (rot[:, :, :3].copy(), pos), (rot, pos[:1].copy()),
           (np.asfortranarray(rot), pos), (rot, pos[:, :J - 1].copy())]
    ro = rot.copy()
    ro.flags.writeable = False
    bad.append((ro, pos))
    for r, p in bad:
        with pytest.raises(ValueError):
            chain.solve(r, p, t)
    with pytest.raises(ValueError, match="not an ancestor"):
        CCDChain(sk.parents, sk.index("b3"), base=sk.index("a3"))
    with pytest.raises(ValueError):
        CCDChain(sk.parents, 3, base=3)
    with pytest.raises(ValueError):
        CCDChain(sk.parents, J, base=0)
    with pytest.raises(ValueError, match="absorb"):
        CCDChain(sk.parents, sk.index("b3"), base=sk.index("a3"), pinned=True, absorb=1)
    with pytest.raises(ValueError):
        CCDChain(sk.parents, 4, limits=JointLimits(J - 1))
    with pytest.raises(ValueError):
        JointLimits(J).hinge(1, (0, 0, 0), 0, 1)
    with pytest.raises(ValueError):
        JointLimits(J).hinge(1, (0, 0, 1), 1, 0)


# ---------------------------------------------------------------- real mocap skeleton
@pytest.fixture(scope="module")
def walk(walk_file):
    return bvh.load(walk_file).to_metres_y_up()


def mocap_case(walk, rng, effector, base, pinned, n=60, spread=0.15, absorb=None):
    sk = walk.skeleton
    frames = rng.integers(0, walk.num_frames, n)
    rot = np.ascontiguousarray(walk.rotations[frames])
    pos = np.ascontiguousarray(walk.translations[frames])
    chain = CCDChain(sk.parents, sk.index(effector), base=sk.index(base), pinned=pinned,
                     absorb=None if absorb is None else sk.index(absorb))
    target = reachable_targets(rng, chain, sk.parents, rot, pos, spread)
    return chain, rot, pos, target


@pytest.mark.parametrize("base", ["joint_Root", "Hips"])
def test_mocap_hand_reaches_with_root_base(walk, base):
    rng = np.random.default_rng(8)
    chain, rot, pos, target = mocap_case(walk, rng, "Hand_L", base, False)
    rot0, pos0 = rot.copy(), pos.copy()
    res = chain.solve(rot, pos, target, tol=1e-3, max_iter=20)
    check_solution(chain, walk.skeleton.parents, rot0, pos0, rot, pos, target, res)


@pytest.mark.parametrize("absorb", [None, "Hips"])
def test_mocap_planted_foot_holds_while_hand_reaches(walk, absorb):
    rng = np.random.default_rng(9)
    sk = walk.skeleton
    chain, rot, pos, target = mocap_case(walk, rng, "Hand_L", "Foot_L", True, absorb=absorb)
    rot0, pos0 = rot.copy(), pos.copy()
    res = chain.solve(rot, pos, target, tol=1e-3, max_iter=20)
    R0, X0, R, X = check_solution(chain, sk.parents, rot0, pos0, rot, pos, target, res)
    toe = sk.index("Toes_L")  # the whole foot holds, toes included
    assert np.linalg.norm(X[:, toe] - X0[:, toe], axis=-1).max() < 1e-3
    assert np.linalg.norm(X[:, 1] - X0[:, 1], axis=-1).max() > 1e-3  # the hips re-posed
    if absorb == "Hips":  # the dummy root stays at the origin, the hips carry the motion
        np.testing.assert_array_equal(rot[:, 0], rot0[:, 0])
        np.testing.assert_array_equal(pos[:, 0], pos0[:, 0])


def test_course_ccd_error_never_grows():
    """Without look-ahead each step is the course's aim step, the best rotation of one joint
    with the others held, so the error cannot grow from one sweep to the next."""
    rng = np.random.default_rng(10)
    sk = y_shape()
    rot, pos = random_pose(rng, sk, 40, 0.3)
    chain = CCDChain(sk.parents, sk.index("b3"), base=sk.index("a3"), pinned=True, lookahead=False)
    target = reachable_targets(rng, chain, sk.parents, rot, pos, 0.3)
    errors = [chain.solve(rot.copy(), pos.copy(), target, tol=0.0, max_iter=k).error for k in range(12)]
    assert (np.diff(errors, axis=0) <= 1e-12).all()
    assert np.median(errors[-1]) < 0.01 * np.median(errors[0])


@pytest.mark.parametrize("base,pinned", [("joint_Root", False), ("Foot_L", True)])
def test_mocap_course_ccd_converges(walk, base, pinned):
    rng = np.random.default_rng(11)
    chain, rot, pos, target = mocap_case(walk, rng, "Hand_L", base, pinned)
    chain = CCDChain(chain.parents, chain.effector, chain.base, pinned, lookahead=False)
    res = chain.solve(rot, pos, target, tol=1e-3, max_iter=20)
    assert res.reached.mean() >= 0.9 and np.median(res.iterations) <= 8

"""Quaternion kernels (through `locomotion.quat`) against independent formulas: rotation
matrices built here from Euler angles and Rodrigues' axis-angle formula, never through the
quaternion code under test."""
import itertools
import math

import numpy as np
import pytest

from locomotion import quat

ORDERS = ["".join(p) for p in itertools.permutations("XYZ")]
TOL = 1e-12


# ---------------------------------------------------------------- independent references
def rot_axis(axis, angle):
    """3x3 matrix of a right-handed rotation by `angle` about the X, Y or Z axis."""
    c, s = math.cos(angle), math.sin(angle)
    if axis == "X":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "Y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def euler_matrix(angles, order):
    """R = R_order[0](a0) @ R_order[1](a1) @ ... (BVH: channels compose in listed order)."""
    m = np.eye(3)
    for a, ax in zip(angles, order):
        m = m @ rot_axis(ax, a)
    return m


def rodrigues(axis, angle):
    n = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -n[2], n[1]], [n[2], 0, -n[0]], [-n[1], n[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def axis_angle_q(axis, angle):
    """The textbook unit quaternion (cos a/2, sin a/2 n), written out here."""
    n = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * n])


def rotation_angle(ma, mb):
    """Angle in [0, pi] of the relative rotation ma^T mb."""
    c = (np.trace(ma.T @ mb) - 1) / 2
    return math.acos(min(1.0, max(-1.0, c)))


def same_rotation(q, r, tol=1e-9):
    """q and r are the same rotation (q == r or q == -r)."""
    q, r = np.asarray(q), np.asarray(r)
    return min(np.abs(q - r).max(), np.abs(q + r).max()) < tol


# ---------------------------------------------------------------- random cases
def cases(seed, n=200):
    """(axis, angle) pairs: random, plus identity, 180 deg turns and near-zero angles."""
    rng = np.random.default_rng(seed)
    axes = rng.normal(size=(n, 3))
    angles = rng.uniform(-math.pi, math.pi, n)
    special = [(np.array([1.0, 0, 0]), 0.0), (np.array([0, 1.0, 0]), math.pi),
               (np.array([1.0, 0, 0]), math.pi), (np.array([0, 0, 1.0]), -math.pi),
               (np.array([1.0, 2.0, 3.0]), math.pi), (np.array([0, 1.0, 0]), 1e-9),
               (np.array([1.0, -1.0, 0.5]), 1e-7), (np.array([0.3, 0.1, -0.2]), -1e-12)]
    return special + list(zip(axes, angles))


def quats(seed, n=200):
    return np.array([axis_angle_q(a, t) for a, t in cases(seed, n)])


def mats(seed, n=200):
    return np.array([rodrigues(a, t) for a, t in cases(seed, n)])


# ---------------------------------------------------------------- tests
def test_to_matrix_matches_rodrigues_and_antipodal_is_the_same_rotation():
    q, m = quats(1), mats(1)
    assert np.abs(quat.to_matrix(q) - m).max() < TOL
    assert np.abs(quat.to_matrix(-q) - m).max() < TOL  # q and -q: same rotation


def test_rotate_matches_matrix_times_vector():
    q, m = quats(2), mats(2)
    v = np.random.default_rng(3).normal(size=(len(q), 3)) * 10
    want = np.einsum("nij,nj->ni", m, v)
    assert np.abs(quat.rotate(q, v) - want).max() < 1e-11
    assert np.abs(quat.rotate(-q, v) - want).max() < 1e-11


def test_mul_composes_like_matrix_product():
    qa, qb = quats(4), quats(5)
    ma, mb = mats(4), mats(5)
    assert np.abs(quat.to_matrix(quat.mul(qa, qb)) - ma @ mb).max() < 1e-12
    # broadcasting: one quaternion against many
    got = quat.mul(qa[3], qb)
    assert np.abs(quat.to_matrix(got) - ma[3] @ mb).max() < 1e-12


def test_mul_hamilton_basis():
    i, j, k = np.eye(4)[1], np.eye(4)[2], np.eye(4)[3]
    assert np.array_equal(quat.mul(i, j), k)
    assert np.array_equal(quat.mul(j, k), i)
    assert np.array_equal(quat.mul(k, i), j)
    assert np.array_equal(quat.mul(i, i), [-1, 0, 0, 0])


def test_inv_undoes_the_rotation_also_for_non_unit_input():
    q, m = quats(6), mats(6)
    assert np.abs(quat.to_matrix(quat.inv(q)) - np.transpose(m, (0, 2, 1))).max() < TOL
    s = 3.0 * q  # |q| = 3: the true inverse, not the conjugate
    prod = quat.mul(s, quat.inv(s))
    assert np.abs(prod - [1, 0, 0, 0]).max() < 1e-12


def test_normalize():
    rng = np.random.default_rng(7)
    q = rng.normal(size=(100, 4)) * rng.uniform(1e-3, 1e3, (100, 1))
    n = quat.normalize(q)
    assert np.abs(np.linalg.norm(n, axis=1) - 1).max() < 1e-15
    assert np.abs(n - q / np.linalg.norm(q, axis=1, keepdims=True)).max() < 1e-15
    assert np.array_equal(quat.normalize(np.zeros(4)), [1, 0, 0, 0])  # degenerate -> identity


@pytest.mark.parametrize("order", ORDERS)
def test_from_euler_all_tait_bryan_orders(order):
    rng = np.random.default_rng(sum(map(ord, order)))
    angles = rng.uniform(-math.pi, math.pi, (100, 3))
    angles[0] = 0.0
    angles[1] = [math.pi, 0, 0]
    angles[2] = [0, math.pi / 2, 1e-9]
    angles[3] = [1e-8, -1e-8, 1e-8]
    want = np.array([euler_matrix(a, order) for a in angles])
    q = quat.from_euler(angles, order)
    assert np.abs(np.linalg.norm(q, axis=-1) - 1).max() < 1e-15
    assert np.abs(quat.to_matrix(q) - want).max() < TOL


@pytest.mark.parametrize("order", ["X", "Y", "Z", "ZX", "XY", "YZ", "ZY"])
def test_from_euler_one_and_two_channel_subsets(order):
    rng = np.random.default_rng(len(order) * 10 + ord(order[0]))
    angles = rng.uniform(-math.pi, math.pi, (50, len(order)))
    want = np.array([euler_matrix(a, order) for a in angles])
    assert np.abs(quat.to_matrix(quat.from_euler(angles, order)) - want).max() < TOL


def test_from_euler_keeps_leading_shape():
    angles = np.random.default_rng(8).uniform(-3, 3, (2, 5, 3))
    q = quat.from_euler(angles, "ZXY")
    assert q.shape == (2, 5, 4)
    assert np.abs(quat.to_matrix(q[1, 4]) - euler_matrix(angles[1, 4], "ZXY")).max() < TOL


@pytest.mark.parametrize("order", ORDERS)
def test_to_euler_round_trip(order):
    rng = np.random.default_rng(100 + sum(map(ord, order)))
    angles = np.column_stack([rng.uniform(-math.pi, math.pi, 200),
                              rng.uniform(-math.pi / 2 + 1e-3, math.pi / 2 - 1e-3, 200),
                              rng.uniform(-math.pi, math.pi, 200)])
    back = quat.to_euler(quat.from_euler(angles, order), order)
    # inside the principal range the angles themselves come back
    assert np.abs(back - angles).max() < 1e-9
    # and from a matrix built independently
    q = quat.from_matrix(np.array([euler_matrix(a, order) for a in angles]))
    assert np.abs(quat.to_euler(q, order) - angles).max() < 1e-9


@pytest.mark.parametrize("order", ORDERS)
@pytest.mark.parametrize("middle", [math.pi / 2, -math.pi / 2, math.pi / 2 - 1e-7, -math.pi / 2 + 1e-10])
def test_to_euler_at_gimbal_lock_gives_the_same_rotation(order, middle):
    rng = np.random.default_rng(11)
    angles = np.column_stack([rng.uniform(-3, 3, 20), np.full(20, middle), rng.uniform(-3, 3, 20)])
    want = np.array([euler_matrix(a, order) for a in angles])
    back = quat.to_euler(quat.from_euler(angles, order), order)
    assert np.isfinite(back).all()
    got = np.array([euler_matrix(a, order) for a in back])
    assert np.abs(got - want).max() < 1e-6
    assert np.abs(np.abs(back[:, 1]) - math.pi / 2).max() < 1e-3


def test_to_euler_rejects_repeated_axes():
    with pytest.raises(ValueError):
        quat.to_euler(np.array([1.0, 0, 0, 0]), "ZXZ")


def test_from_matrix_round_trip_incl_180_degree_turns():
    q, m = quats(12), mats(12)
    back = quat.from_matrix(m)
    assert back[:, 0].min() >= 0  # canonical sign
    assert np.abs(np.linalg.norm(back, axis=1) - 1).max() < 1e-15
    for a, b in zip(back, q):
        assert same_rotation(a, b, 1e-12)
    for ax in np.eye(3):  # pure 180 deg turns: trace = -1, every Shepperd branch
        assert same_rotation(quat.from_matrix(rodrigues(ax, math.pi)), axis_angle_q(ax, math.pi), 1e-15)


def test_slerp_endpoints_and_constant_speed_on_the_shorter_arc():
    rng = np.random.default_rng(13)
    for axis, theta in cases(14, 60):
        theta = abs(theta) * 0.999  # < pi: the shorter arc is unique
        a = axis_angle_q(rng.normal(size=3), rng.uniform(-3, 3))
        step = axis_angle_q(axis, theta)
        b = quat.mul(a, step)
        for sign in (1.0, -1.0):  # -b is the same rotation: slerp must still take the short way
            assert same_rotation(quat.slerp(a, sign * b, 0.0), a, 1e-12)
            assert same_rotation(quat.slerp(a, sign * b, 1.0), b, 1e-9)
            for t in (0.25, 0.5, 0.8):
                want = quat.mul(a, axis_angle_q(axis, t * theta))
                assert same_rotation(quat.slerp(a, sign * b, t), want, 1e-9)


def test_slerp_of_antipodal_pair_stays_put():
    q = quats(15, 20)
    for t in (0.0, 0.3, 0.5, 1.0):
        got = quat.slerp(q, -q, t)
        assert all(same_rotation(g, r, 1e-12) for g, r in zip(got, q))


def test_slerp_broadcasts_t():
    a, b = quats(16, 4)[:4], quats(17, 4)[:4]
    got = quat.slerp(a, b, np.array([0.0, 1.0, 0.0, 1.0]))
    assert same_rotation(got[0], a[0], 1e-12) and same_rotation(got[1], b[1], 1e-9)


def test_nlerp_endpoints_shorter_arc_and_same_great_circle():
    rng = np.random.default_rng(18)
    for _ in range(50):
        axis, theta = rng.normal(size=3), rng.uniform(0.01, 3.0)
        a = axis_angle_q(rng.normal(size=3), rng.uniform(-3, 3))
        b = quat.mul(a, axis_angle_q(axis, theta))
        ma = quat.to_matrix(a)
        prev = 0.0
        for t in (0.0, 0.2, 0.5, 0.7, 1.0):
            for sign in (1.0, -1.0):
                n = quat.nlerp(a, sign * b, t)
                assert abs(np.linalg.norm(n) - 1) < 1e-15
                rel = quat.mul(quat.inv(a), n)  # a rotation about the same axis, angle in [0, theta]
                ang = rotation_angle(ma, quat.to_matrix(n))
                assert ang <= theta + 1e-12
                assert np.abs(np.cross(rel[1:], axis)).max() < 1e-9
            assert ang >= prev - 1e-12  # monotonic along the arc
            prev = ang
        assert same_rotation(quat.nlerp(a, b, 0.0), a, 1e-12)
        assert same_rotation(quat.nlerp(a, -b, 1.0), b, 1e-12)


def test_log_exp():
    for axis, theta in cases(19, 100):
        theta = abs(theta)
        n = np.asarray(axis) / np.linalg.norm(axis)
        q = axis_angle_q(axis, theta)
        v = quat.log(q)
        if theta < math.pi:  # half rotation vector, shorter arc
            assert np.abs(v - n * theta / 2).max() < 1e-12
        assert np.abs(quat.log(-q) - v).max() < 1e-12
        assert same_rotation(quat.exp(v), q, 1e-12)
        # exp written out: (cos |v|, sin |v| v/|v|)
        w = n * theta / 2
        assert np.abs(quat.exp(w) - np.concatenate([[math.cos(theta / 2)], math.sin(theta / 2) * n])).max() < 1e-12
    assert np.array_equal(quat.exp(np.zeros(3)), [1, 0, 0, 0])
    assert np.array_equal(quat.log(np.array([1.0, 0, 0, 0])), [0, 0, 0])


def test_swing_twist_recovers_a_known_split():
    rng = np.random.default_rng(20)
    for _ in range(100):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        perp = np.cross(axis, rng.normal(size=3))
        twist0 = axis_angle_q(axis, rng.uniform(-3.1, 3.1))
        swing0 = axis_angle_q(perp, rng.uniform(-3.1, 3.1))
        q = quat.mul(swing0, twist0)
        swing, twist = quat.swing_twist(q, axis * rng.uniform(0.5, 5))  # axis need not be unit
        assert np.abs(quat.mul(swing, twist) - q).max() < 1e-12
        assert np.abs(np.cross(twist[1:], axis)).max() < 1e-12    # twist is about the axis
        assert abs(np.dot(swing[1:], axis)) < 1e-12                # swing axis is normal to it
        assert same_rotation(twist, twist0, 1e-9) and same_rotation(swing, swing0, 1e-9)


def test_swing_twist_degenerate_cases():
    axis = np.array([0.0, 1.0, 0.0])
    pure_twist = axis_angle_q(axis, 1.2)
    swing, twist = quat.swing_twist(pure_twist, axis)
    assert same_rotation(swing, [1, 0, 0, 0], 1e-15) and same_rotation(twist, pure_twist, 1e-15)
    half_turn = axis_angle_q([1.0, 0, 0], math.pi)  # 180 deg swing: twist undefined -> identity
    swing, twist = quat.swing_twist(half_turn, axis)
    assert np.array_equal(twist, [1, 0, 0, 0]) and same_rotation(swing, half_turn, 1e-15)


def test_swing_twist_keeps_leading_shape():
    q = quats(21, 10)[:10].reshape(2, 5, 4)
    swing, twist = quat.swing_twist(q, [0, 0, 1])
    assert swing.shape == twist.shape == (2, 5, 4)
    assert np.abs(quat.mul(swing, twist) - q).max() < 1e-12


def test_yaw_convention():
    z_fwd = np.array([0.0, 0.0, 1.0])
    # yaw 0 faces +Z, +90 deg faces +X (the character's left), counter-clockwise from above
    assert np.abs(quat.rotate(quat.from_yaw(0.0), z_fwd) - [0, 0, 1]).max() < 1e-15
    assert np.abs(quat.rotate(quat.from_yaw(math.pi / 2), z_fwd) - [1, 0, 0]).max() < 1e-15
    left = np.cross([0, 1, 0], z_fwd)  # left = up x forward
    assert np.array_equal(left, [1, 0, 0])
    for th in np.linspace(-3, 3, 13):
        # a positive rotation about +Y (right-hand rule: CCW seen from above), written out
        m = rot_axis("Y", th)
        assert np.abs(quat.to_matrix(quat.from_yaw(th)) - m).max() < 1e-15
        facing = m @ z_fwd
        assert np.abs(facing - [math.sin(th), 0, math.cos(th)]).max() < 1e-15
        assert abs(quat.yaw(quat.from_yaw(th)) - th) < 1e-12


def test_yaw_ignores_pitch_and_roll_and_uses_the_given_forward_axis():
    rng = np.random.default_rng(22)
    for _ in range(50):
        th = rng.uniform(-3, 3)
        tilt = euler_matrix([rng.uniform(-1, 1), rng.uniform(-1, 1)], "XZ")  # small pitch/roll
        m = rot_axis("Y", th) @ tilt
        q = quat.from_matrix(m)
        f = tilt.T @ np.array([0.0, 0.0, 1.0])  # the local axis that the tilt maps onto +Z
        assert abs(math.remainder(quat.yaw(q, f) - th, 2 * math.pi)) < 1e-9
        # bones along local X (the mocap's convention): heading of the rotated X axis
        fx = m @ np.array([1.0, 0, 0])
        assert abs(quat.yaw(q, [1.0, 0, 0]) - math.atan2(fx[0], fx[2])) < 1e-12
    qs = quat.from_yaw(np.array([[0.1, 0.2], [0.3, 0.4]]))
    assert qs.shape == (2, 2, 4) and np.abs(quat.yaw(qs) - [[0.1, 0.2], [0.3, 0.4]]).max() < 1e-12


def test_from_axis_angle_matches_rodrigues():
    for axis, theta in cases(23, 50):
        assert np.abs(quat.to_matrix(quat.from_axis_angle(axis, theta)) - rodrigues(axis, theta)).max() < TOL

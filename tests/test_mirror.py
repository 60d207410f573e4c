"""mirror(clip): an exact reflection of the motion with left and right swapped."""
import numpy as np
import pytest

from conftest import mocap_files, needs_mocap
from locomotion import quat
from locomotion.analysis import analyse
from locomotion.analysis.mirror import mirror, partners, symmetric_pairs
from locomotion.io import bvh
from locomotion.model import Clip, Skeleton

pytestmark = needs_mocap


@pytest.fixture(scope="module")
def turn_left():
    return bvh.load(mocap_files("*walk-turn-left_normal_001.bvh")[0]).to_metres_y_up()


def _named_partner(names):
    swap = {"_L": "_R", "_R": "_L"}
    return np.array([names.index(n[:-2] + swap[n[-2:]]) if n[-2:] in swap else i
                     for i, n in enumerate(names)])


def _fit_reflection(p, q):
    """Best improper 2-D isometry x -> R x + t taking the ground coordinates p to q (N, 2)."""
    pc, qc = p - p.mean(0), q - q.mean(0)
    U, _, Vt = np.linalg.svd(qc.T @ pc)
    R = U @ np.diag([1.0, -1.0]) @ Vt if np.linalg.det(U @ Vt) > 0 else U @ Vt
    if np.linalg.det(R) > 0:
        R = U @ np.diag([1.0, -1.0]) @ Vt
    t = q.mean(0) - p.mean(0) @ R.T
    return R, t


def _assert_reflection(orig, mirrored):
    """Heights kept, and one improper ground isometry maps the (side-swapped) original onto the
    mirror in every frame, starting where the original starts."""
    P, Q = orig.global_positions(), mirrored.global_positions()
    P = P[:, _named_partner(list(orig.skeleton.names))]     # Q's left joint = P's right joint
    assert np.allclose(Q[..., 1], P[..., 1], atol=1e-9)
    p, q = P[..., [0, 2]].reshape(-1, 2), Q[..., [0, 2]].reshape(-1, 2)
    R, t = _fit_reflection(p, q)
    assert np.linalg.det(R) == pytest.approx(-1.0)
    assert np.abs(p @ R.T + t - q).max() < 1e-6
    hips = 1
    assert np.allclose(Q[0, hips, [0, 2]], P[0, hips, [0, 2]], atol=1e-6)


def test_mirror_is_a_reflection_of_the_swapped_body(turn_left):
    _assert_reflection(turn_left, mirror(turn_left))


def test_mirror_turns_the_other_way_and_swaps_contacts(turn_left):
    a, b = analyse(turn_left), analyse(mirror(turn_left))
    assert np.allclose(b.traj_yaw, 2 * a.traj_yaw[0] - a.traj_yaw, atol=1e-9)
    assert a.ann.turn_rate > 0.3 and b.ann.turn_rate < -0.3
    assert b.ann.speed == pytest.approx(a.ann.speed, rel=1e-9)
    assert np.array_equal(b.ann.contacts, a.ann.contacts[:, ::-1])


def test_mirror_twice_is_the_original(turn_left):
    """Positions exactly; local rotations within half a degree (each mirror fits the free
    twist of end joints to its own data)."""
    mm = mirror(mirror(turn_left))
    assert np.allclose(mm.global_positions(), turn_left.global_positions(), atol=1e-9)
    dots = np.abs((mm.rotations * turn_left.rotations).sum(-1))
    assert dots.min() > np.cos(np.radians(0.25))


def _mean_rotation(q):
    U, _, Vt = np.linalg.svd(quat.to_matrix(q).mean(0))
    return U @ Vt


def test_mirrored_local_rotations_stay_like_the_originals(walk_file):
    """Mirrored local frames keep the skeleton's conventions (the mocap's left bones point
    along +X, its right ones along -X), so a mirrored clip blends with unmirrored ones: over a
    straight walk each joint's mean local rotation stays within 15 degrees of its own."""
    walk = bvh.load(walk_file).to_metres_y_up()
    m = mirror(walk)
    for j, name in enumerate(walk.skeleton.names):
        R = _mean_rotation(walk.rotations[:, j]).T @ _mean_rotation(m.rotations[:, j])
        angle = np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))
        assert angle < 15, name


def test_pairs_by_symmetry_match_pairs_by_name(turn_left):
    sk = turn_left.skeleton
    assert np.array_equal(symmetric_pairs(sk), _named_partner(list(sk.names)))
    anon = Skeleton([f"j{i}" for i in range(sk.num_joints)], sk.parents, sk.offsets,
                    sk.channels, sk.site_parents, sk.site_offsets)
    assert np.array_equal(partners(anon), partners(sk))
    clip = Clip(anon, turn_left.rotations, turn_left.translations, turn_left.frame_time)
    m = mirror(clip)
    _assert_reflection(turn_left, Clip(sk, m.rotations, m.translations, m.frame_time))

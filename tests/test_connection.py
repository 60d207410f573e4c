"""Motion connection: horizontal transforms, M = M_prev_end . M_next_begin^-1, the motion root
and the motion-root relative postures the controller stores."""
import math

import numpy as np
import pytest

from locomotion import quat
from locomotion.control import connection as C
from locomotion.io.bvh import body_root
from locomotion.library import ClipLibrary


@pytest.fixture(scope="module")
def builtin():
    return ClipLibrary.builtin()


def test_rotate_follows_the_heading_convention():
    # yaw 0 faces +Z; yaw +90 deg (a left turn) faces +X
    assert np.allclose(C.rotate(0.0, 0.0, 1.0), (0.0, 1.0))
    assert np.allclose(C.rotate(math.pi / 2, 0.0, 1.0), (1.0, 0.0))
    # the same rotation as the quaternion about +Y
    q = quat.from_yaw(np.array(0.7))
    v = quat.rotate(q, np.array([0.3, 0.0, -1.2]))
    assert np.allclose(C.rotate(0.7, 0.3, -1.2), (v[0], v[2]))


def test_compose_inverse_and_connect():
    a, b = (1.0, -2.0, 0.4), (0.5, 3.0, -1.1)
    ident = C.compose(a, C.inverse(a))
    assert np.allclose(ident, 0.0, atol=1e-12)
    # M = prev_end . next_begin^-1 takes next_begin onto prev_end
    prev_end, next_begin = (4.0, 1.0, 2.0), (-0.3, 0.7, -0.5)
    m = C.connect(prev_end, next_begin)
    assert np.allclose(C.compose(m, next_begin), prev_end)
    # composition is associative
    c = (0.1, 0.2, 0.3)
    assert np.allclose(C.compose(C.compose(a, b), c), C.compose(a, C.compose(b, c)))


def test_connection_keeps_height_and_never_tilts():
    m = (2.0, -1.0, 1.3)
    pts = np.array([[0.0, 0.9, 0.0], [0.2, 1.7, -0.1], [0.0, 0.0, 0.5]])
    out = C.apply(m, pts)
    assert np.allclose(out[:, 1], pts[:, 1])
    # distances are kept (rigid) and the ground offset is rotated by the yaw only
    assert np.allclose(np.linalg.norm(out[1] - out[0]), np.linalg.norm(pts[1] - pts[0]))
    # placing a posture: joint 0 gets yaw * rotation, so an upright root stays upright
    rel_rot = np.array([[[1.0, 0, 0, 0]]])
    rel_pos = np.array([[[0.0, 0.95, 0.0]]])
    rot, pos = C.place(rel_rot, rel_pos, [m])
    assert np.allclose(pos[0, 0], (2.0, 0.95, -1.0))
    up = quat.rotate(rot[0, 0], np.array([0.0, 1.0, 0.0]))
    assert np.allclose(up, (0.0, 1.0, 0.0))


def _arc(F, radius, turn, sway):
    """A circular walk with a per-step sideways sway: ground (x, z, yaw) per frame."""
    s = np.linspace(0.0, 1.0, F)
    yaw = turn * s
    x = radius * (1 - np.cos(yaw)) + sway * np.sin(4 * np.pi * s) * np.cos(yaw)
    z = radius * np.sin(yaw) - sway * np.sin(4 * np.pi * s) * np.sin(yaw)
    return np.column_stack([x, z, yaw + 0.05 * np.sin(4 * np.pi * s)])


def test_periodic_motion_root_is_seamless_on_a_turning_loop():
    raw = _arc(65, 2.0, 0.8, 0.04)
    root = C.smooth_root(raw, 33, periodic=True)
    g = C.connect(tuple(raw[-1]), tuple(raw[0]))
    assert np.allclose(root[-1], C.compose(g, tuple(root[0])), atol=1e-12)
    # the sway is averaged out: the yaw wobble shrinks by far
    wobble = lambda r: np.abs(np.diff(r[:, 2], 2)).max()
    assert wobble(root) < 0.1 * wobble(raw)


def test_non_periodic_motion_root_keeps_length_and_follows_the_path():
    raw = _arc(90, 3.0, 0.5, 0.03)
    root = C.smooth_root(raw, 31, periodic=False)
    assert root.shape == raw.shape
    assert np.allclose(root[0], raw[0]) and np.allclose(root[-1], raw[-1])
    assert np.abs(root[:, :2] - raw[:, :2]).max() < 0.05


def _world_from_relative(lc, root):
    rot, pos = C.relative_postures(lc.clip, root, body_root(lc.clip.skeleton))
    F = rot.shape[0]
    lrot, lpos = C.place(rot, pos, root)
    from locomotion.kernels.fk import fk_into
    wr, wp = np.empty_like(lrot), np.empty_like(lpos)
    fk_into(wr, wp, lrot, lpos, lc.clip.skeleton.parents)
    return wp, F


def test_relative_postures_placed_back_reproduce_the_clip(builtin):
    lc = builtin.get("walk_turn_left")
    root = C.motion_root(lc.traj_pos, lc.traj_yaw, lc.clip.frame_time, 1.0, True)
    wp, F = _world_from_relative(lc, root)
    assert np.abs(wp - lc.clip.global_positions()).max() < 1e-9


def test_dummy_root_is_folded_into_the_hips(walk_file):
    lib = ClipLibrary.load(walk_file.parent)
    lc = lib.get("walk")
    b = body_root(lc.clip.skeleton)
    assert b == 1   # joint_Root above Hips
    root = C.motion_root(lc.traj_pos, lc.traj_yaw, lc.clip.frame_time, 1.1, False)
    rot, pos = C.relative_postures(lc.clip, root, b)
    # the dummy sits on the motion root (identity), the hips carry everything
    assert np.allclose(rot[:, 0], (1, 0, 0, 0)) and np.allclose(pos[:, 0], 0.0)
    wp, _ = _world_from_relative(lc, root)
    world = lc.clip.global_positions()
    assert np.abs(wp[:, 1:] - world[:, 1:]).max() < 1e-9
    # the dummy joint now stands on the ground under the body, not at the file's origin
    assert np.allclose(wp[:, 0, 1], 0.0)
    assert np.linalg.norm(wp[:, 0, [0, 2]] - world[:, b, [0, 2]], axis=1).max() < 0.2


def test_placement_of_a_tilted_root_applies_the_yaw_in_the_world():
    """A root pitched 25 deg forward and rolled 10 deg, placed with yaw 1.1: the world
    rotation is yaw . tilt (the yaw about the world's +Y, on the left). Applied on the wrong
    side (tilt . yaw) the tilt would turn with it: no such tilt may survive."""
    tilt = quat.mul(quat.from_euler(np.radians([[25.0, 10.0]]), "XZ")[0], np.array([1.0, 0, 0, 0]))
    rel_rot = np.array([[tilt]])
    rel_pos = np.array([[[0.1, 0.9, -0.2]]])
    yaw = 1.1
    rot, pos = C.place(rel_rot, rel_pos, [(0.5, -2.0, yaw)])
    for v in np.eye(3):
        local = quat.rotate(tilt, v)
        x, z = C.rotate(yaw, local[0], local[2])
        assert np.allclose(quat.rotate(rot[0, 0], v), (x, local[1], z), atol=1e-12)
    # the body's up axis leans by the tilt alone, towards the yawed direction
    up = quat.rotate(rot[0, 0], np.array([0.0, 1.0, 0.0]))
    assert np.degrees(np.arccos(up[1])) == pytest.approx(
        np.degrees(np.arccos(quat.rotate(tilt, np.array([0.0, 1.0, 0.0]))[1])))
    # the root's ground offset turns with the yaw; its height is kept
    x, z = C.rotate(yaw, 0.1, -0.2)
    assert np.allclose(pos[0, 0], (0.5 + x, 0.9, -2.0 + z))

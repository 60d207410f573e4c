"""Orientation warping: with the facing locked, every move direction is reachable (the
recorded directions nearest it blended, the rest warped), the chest keeps the facing, the
root travels where the input points, the feet do not skate, a direction change does not pop;
a crowd matches its characters run alone, for any thread count."""
import math

import numpy as np
import pytest

from locomotion import ClipLibrary, Crowd
from locomotion.analysis import skate as SK
from locomotion.analysis.body_parts import BodyParts
from control_metrics import accelerations, source_acceleration

DT = 1 / 60
FACING = 0.4                  # rad: the locked facing (not the world's +Z)
DIRECTIONS = np.radians(np.arange(16) * 22.5)      # the move, relative to the facing
SETTLE, MEASURE = 90, 120     # steps: 1.5 s to settle, then 2 s (about two strides) measured
STRAFE_CLIPS = ("walk", "strafe_left", "walk_back", "strafe_right")


@pytest.fixture(scope="module")
def library():
    return ClipLibrary.builtin()


def moves(rel, facing=FACING):
    a = facing + np.asarray(rel, float)
    return np.column_stack([np.sin(a), np.cos(a)])


def run(crowd, move_of_step, steps, facing=FACING):
    """World joint positions (T, N, J, 3), chest yaws (T, N) and root positions (T, N, 3)."""
    body = BodyParts(crowd.skeleton, ((crowd.store.feet[0], -1), (crowd.store.feet[1], -1)))
    joints, chest, root = [], [], []
    still = np.zeros(crowd.n, bool)
    for k in range(steps):
        crowd.step(move_of_step(k), still, np.full(crowd.n, facing))
        q = crowd.rotations[:, body.chest]
        f = body.forward
        # the rest forward turned by the chest's world rotation (w x y z), on the ground
        w, v = q[:, :1], q[:, 1:]
        t = 2.0 * np.cross(v, np.broadcast_to(f, v.shape))
        fw = f + w * t + np.cross(v, t)
        chest.append(np.arctan2(fw[:, 0], fw[:, 2]))
        joints.append(crowd.positions.copy())
        root.append(crowd.root_position.copy())
    return np.array(joints), np.array(chest), np.array(root)


def wrapped(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


@pytest.fixture(scope="module")
def circle(library):
    """16 characters strafing at 22.5 degree steps around the locked facing."""
    crowd = Crowd(library, len(DIRECTIONS))
    crowd.reset(slice(None), heading=FACING)
    m = moves(DIRECTIONS)
    joints, chest, root = run(crowd, lambda k: m, SETTLE + MEASURE)
    return crowd, joints, chest, root


def test_every_direction_keeps_the_chest_on_the_facing(circle):
    _, _, chest, _ = circle
    err = np.degrees(np.abs(wrapped(chest[SETTLE:] - FACING)))
    assert err.mean(0).max() <= 5.0          # per direction, over the strides measured
    assert err.max() <= 10.0                 # the stride's own chest swing on top


def test_every_direction_travels_along_the_input(circle):
    _, _, _, root = circle
    d = root[-1] - root[SETTLE]
    travel = np.arctan2(d[:, 0], d[:, 2])
    err = np.degrees(np.abs(wrapped(travel - (FACING + DIRECTIONS))))
    assert err.max() <= 5.0
    assert (np.hypot(d[:, 0], d[:, 2]) / (MEASURE * DT) > 0.6).all()   # walking, not shuffling


def test_every_direction_has_no_foot_skate(circle, library):
    crowd, joints, _, _ = circle
    names = np.array(crowd.skeleton.names)
    feet = SK.trace_feet({"joint_names": names, "feet": np.array(crowd.store.feet)})
    frames = np.arange(len(joints)) >= SETTLE
    for i in range(len(DIRECTIONS)):
        s = SK.foot_skate(joints[:, i], DT, feet, crowd.store.height,
                          SK.library_ground(library), frames)
        assert s.mean <= 15.0, (math.degrees(DIRECTIONS[i]), s.mean)


@pytest.mark.parametrize("step_deg", [22.5, 45.0])
def test_a_direction_change_does_not_pop(library, step_deg):
    """Strafing diagonally, the input turns by a step (across members of the blend and a
    change of state): joints accelerate no more than in the recorded clips (x 1.5)."""
    starts = np.radians([30.0, 60.0, 120.0, -45.0])
    crowd = Crowd(library, len(starts))
    crowd.reset(slice(None), heading=FACING)
    before, after = moves(starts), moves(starts + math.radians(step_deg))
    joints, _, _ = run(crowd, lambda k: before if k < 80 else after, 160)
    acc = accelerations(joints[40:].reshape(len(joints) - 40, -1, 3), DT)
    assert acc.max() <= 1.5 * source_acceleration(library, STRAFE_CLIPS, 60)


def test_without_strafe_clips_nothing_is_warped(library):
    lib = ClipLibrary(library.skeleton, [c for c in library if "strafe" not in c.name])
    crowd = Crowd(lib, 2)
    run(crowd, lambda k: moves([math.radians(30.0), math.radians(160.0)]), 60)
    assert not crowd.s.warp.any()
    assert "strafe_forward" not in {crowd.state_names[s] for s in crowd.state}


def test_a_crowd_matches_its_characters_alone(library):
    rel = np.radians([20.0, 135.0, -70.0])
    def move_of(k, r=rel):
        return moves(r + (0.6 if k >= 50 else 0.0))
    crowd = Crowd(library, 3)
    joints, _, root = run(crowd, move_of, 90)
    for i in range(3):
        one = Crowd(library, 1)
        j1, _, r1 = run(one, lambda k, i=i: move_of(k)[i:i + 1], 90)
        assert np.array_equal(j1[:, 0], joints[:, i]) and np.array_equal(r1[:, 0], root[:, i])


def test_one_and_two_threads_agree(library):
    n = 256            # the parallel kernels' size
    rel = np.radians(np.linspace(-180.0, 180.0, n, endpoint=False))
    out = []
    for threads in (1, 2):
        crowd = Crowd(library, n, threads=threads)
        joints, _, root = run(crowd, lambda k: moves(rel + (0.5 if k >= 20 else 0.0)), 40)
        out.append((joints, root, crowd.s.warp.copy()))
    assert all(np.array_equal(a, b) for a, b in zip(*out))
    assert np.abs(out[0][2]).max() > math.radians(5.0)      # the warp was at work

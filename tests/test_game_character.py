"""Issue 13, the game-owned character: teleport and correct without a reset, root-motion
readouts, render_root, play rate; for a Controller and for a Crowd of 16 characters with
different inputs."""
import math
import shutil

import numpy as np
import pytest

from locomotion import ClipLibrary, Controller, Crowd, Input
from locomotion.analysis import skate as SK
from locomotion.errors import LocomotionError
from locomotion.kernels.fk import fk_into

from conftest import ASSETS
from control_metrics import accelerations, source_acceleration
from test_crowd import random_inputs

HZ = 60
DT = 1.0 / HZ
N = 16


def turn_xz(v, yaw):
    """Ground vectors (..., 2) (x, z) turned by yaw about +Y (facing (sin yaw, cos yaw))."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * v[..., 0] + s * v[..., 1], -s * v[..., 0] + c * v[..., 1]], -1)


def moved(p, old, new, yaw):
    """World points p (..., 3) under the rigid move: turn by yaw about old, then to new."""
    out = p - old
    out[..., [0, 2]] = turn_xz(out[..., [0, 2]], yaw)
    return out + new


def feet_of(ctrl):
    names = np.array(ctrl.skeleton.names)
    return SK.trace_feet({"joint_names": names, "feet": np.array(ctrl.store.feet)})


def skate(ctrl, joints, frames, lib):
    return SK.foot_skate(joints, DT, feet_of(ctrl), ctrl.store.height, SK.library_ground(lib),
                         frames)


def walk_input(k):
    """A walk that turns: ahead, then to the left, then running to the right."""
    if k < 80:
        return (0.0, 1.0), False
    if k < 140:
        return (0.8, 0.6), False
    return (-0.9, 0.3), True


# ---------------------------------------------------------------- teleport
# A turning teleport matches the run turned as a whole to 1e-9 as a moving one does: world
# offsets snap to 0 by their ground length (kernels/spring.py spring_decay_snap_h), the same
# in any yaw frame.
TOL = 1e-9


@pytest.mark.parametrize("turn", [0.0, 0.7, -2.9])
def test_teleport_keeps_state_and_phase_and_matches_a_run_started_there(library, turn):
    a = Controller(library, hz=HZ)
    T0, T1 = 150, 60
    for k in range(T0):
        m, r = walk_input(k)
        a.step(Input(m, r))
    old, yaw_old = a.root_position, a.crowd.s.root_yaw[0]
    new = np.array([3.0, 0.0, -2.0])
    before = (a.pose.positions - old, a.state, a.active_clips, a.contacts,
              a.foot_lock.phase.copy())
    a.teleport(new, yaw_old + turn if turn else None)
    assert np.allclose(a.root_position, new) and a.heading == pytest.approx(
        math.remainder(yaw_old + turn, 2 * math.pi))
    # the pose relative to the root is the same, turned; the playback untouched
    back = moved(a.pose.positions, new, old, -turn) - old
    assert np.abs(back - before[0]).max() < 1e-12
    assert (a.state, a.active_clips, a.contacts) == before[1:4]
    assert np.array_equal(a.foot_lock.phase, before[4])
    # nothing smears across the jump: both ends of the interpolation are the new place
    assert np.array_equal(a.render_pose(0.0).positions, a.render_pose(1.0).positions)
    assert np.allclose(a.render_root(0.0)[0], new)
    # a run that started at the moved start with the turned input is the same run
    b = Controller(library, hz=HZ)
    start = moved(np.zeros(3), old, new, turn)
    b.reset(start, turn)
    for k in range(T0 + T1):
        m, r = walk_input(k)
        mb = tuple(turn_xz(np.array(m), turn))
        b.step(Input(mb, r))
        if k >= T0:
            a.step(Input(mb, r))
            assert np.abs(a.pose.positions - b.pose.positions).max() < TOL, k
            assert a.state == b.state and a.contacts == b.contacts, k


def test_teleport_through_a_crowd_of_16(library):
    T0, T1 = 150, 60
    move, run, facing, queued = random_inputs(N, T0 + T1, DT, seed=3)
    rng = np.random.default_rng(5)
    a = Crowd(library, N, hz=HZ)
    b = Crowd(library, N, hz=HZ)
    new = np.column_stack([rng.uniform(-9, 9, N), np.zeros(N), rng.uniform(-9, 9, N)])
    turn = rng.uniform(-math.pi, math.pi, N)
    turn[::4] = 0.0                       # some keep their heading (heading=None rows below)

    def step(c, k, turned):
        for (kk, i), clip in queued.items():
            if kk == k:
                c.queue(i, clip)
        m = turn_xz(move[k], turn) if turned else move[k]
        c.step(m, run[k], facing[k] + turn if turned else facing[k])

    for k in range(T0):
        step(a, k, False)
    old = a.root_position.copy()
    rel = a.positions - old[:, None]
    keep = np.arange(N) % 4 == 0
    a.teleport(keep, new[keep])
    a.teleport(~keep, new[~keep], a.s.root_yaw[~keep] + turn[~keep])
    back = moved(a.positions, new[:, None], old[:, None], -turn[:, None]) - old[:, None]
    assert np.abs(back - rel).max() < 1e-12
    b.reset(slice(None), moved(np.zeros((N, 3)), old, new, turn), turn)
    for k in range(T0 + T1):
        step(b, k, True)
        if k >= T0:
            step(a, k, True)
            err = np.abs(a.positions - b.positions).max(axis=(1, 2))
            assert err.max() < TOL, k
            assert np.array_equal(a.state, b.state), k


def test_teleport_takes_y_from_the_ground_and_validates(library):
    c = Controller(library)
    c.teleport((1.0, 5.0, 2.0))
    assert c.root_position.tolist() == [1.0, 0.0, 2.0]     # the flat floor for now
    for bad, field in [((np.nan, 0, 0), "position"), ((1, 2), "position"),
                       ("here", "position")]:
        with pytest.raises(LocomotionError) as e:
            c.teleport(bad)
        assert e.value.where == field
    with pytest.raises(LocomotionError) as e:
        c.teleport((0, 0, 0), float("inf"))
    assert e.value.where == "heading"


# ---------------------------------------------------------------- correct
def _walls(lib, n, run, steps):
    """n characters walking (or running) straight at walls 2 m ahead in their own
    directions, clamped by `correct` every step. Joints (T, n, J, 3), pressed (T, n)."""
    c = Crowd(lib, n, hz=HZ)
    yaw = np.linspace(-math.pi, math.pi, n, endpoint=False)
    c.reset(slice(None), np.zeros(3), yaw)
    ahead = np.column_stack([np.sin(yaw), np.cos(yaw)])
    joints, pressed = [], []
    for k in range(steps):
        c.step(ahead, np.full(n, run))
        p = c.root_position
        depth = p[:, 0] * ahead[:, 0] + p[:, 2] * ahead[:, 1] - 2.0
        hit = depth > 0
        if hit.any():
            fixed = p[hit].copy()
            fixed[:, 0] -= depth[hit] * ahead[hit, 0]
            fixed[:, 2] -= depth[hit] * ahead[hit, 1]
            c.correct(hit, fixed)
        joints.append(c.positions.copy())
        pressed.append(hit)
    return c, np.array(joints), np.array(pressed)


@pytest.fixture(scope="module", params=["builtin", "mocap"])
def wall_library(request, builtin_library):
    return builtin_library if request.param == "builtin" else request.getfixturevalue(
        "mocap_library")


@pytest.mark.parametrize("run", [False, True])
def test_walking_into_a_wall_stands_pressed_to_it_without_skate_or_pop(wall_library, run):
    library = wall_library
    c, joints, pressed = _walls(library, N, run, steps=480)
    ctrl = Controller(library)
    limit = source_acceleration(library, [library.roles.get(r) for r in ("walk", "run")], HZ)
    for i in range(N):
        first = int(np.argmax(pressed[:, i]))
        assert pressed[:, i].any() and first < 200
        # standing pressed to it: from 1 s after the wall stopped it (it has come to rest)
        frames = np.zeros(len(joints), bool)
        frames[first + HZ:] = True
        s = skate(ctrl, joints[:, i], frames, library)
        assert s.mean <= 0.02, (i, s.mean)
        # it stays at the wall, not bouncing back off it
        assert c.root_position[i, [0, 2]] @ [math.sin(c.s.root_yaw[i]), math.cos(c.s.root_yaw[i])] \
            > 1.9
        assert accelerations(joints[:, i], DT).max() <= 1.5 * limit, i


@pytest.mark.parametrize("small, large", [(0.03, 0.25), (0.048, 0.052)])   # either side of 5 cm
def test_small_corrections_keep_planted_feet_large_ones_step_over(library, small, large):
    c = Controller(library)
    for _ in range(100):
        c.step(Input((0.0, 1.0)))
    was = c.contacts        # a foot just planted (late in its stance the lock lets it roll)
    while True:
        c.step(Input((0.0, 1.0)))
        fresh = [now and not before for now, before in zip(c.contacts, was)]
        if any(fresh):
            break
        was = c.contacts
    side = fresh.index(True)
    ankle = c.store.feet[side]
    planted = c.pose.positions[ankle].copy()
    x0 = c.root_position[0]
    c.correct(c.root_position + [small, 0.0, 0.0])    # small: a graze
    assert c.root_delta[0] == pytest.approx(small, abs=0.002)  # the last step, corrected
    c.step()
    assert c.contacts[side]
    assert np.linalg.norm(c.pose.positions[ankle] - planted) < 0.005
    assert c.root_position[0] - x0 > small - 0.005    # on from the corrected place
    while not any(c.contacts):
        c.step()
    side = c.contacts.index(True)
    c.correct(c.root_position + [large, 0.0, 0.0])    # large: the feet step over
    c.step()
    assert not c.contacts[side]


# ---------------------------------------------------------------- readouts
def test_readouts_velocity_delta_heading_skeleton_local_pose(library):
    c = Controller(library)
    yaws = []
    for k in range(600):   # circles: the heading passes +-pi several times
        a = 0.02 * k
        c.step(Input((math.sin(a), math.cos(a))))
        d = c.root_delta
        assert np.allclose(c.root_velocity, np.array([d[0], 0.0, d[1]]) / c.dt)
        assert -math.pi < c.heading <= math.pi
        yaws.append(c.crowd.s.root_yaw[0])
    yaws = np.array(yaws)
    assert np.ptp(yaws) > 2 * math.pi                      # the yaw itself is continuous
    assert np.abs(np.diff(yaws)).max() < 0.2
    assert math.isclose(c.heading, math.remainder(yaws[-1], 2 * math.pi), abs_tol=1e-12)
    assert np.linalg.norm(c.root_velocity) > 1.0
    sk = c.skeleton
    assert len(sk.names) == len(sk.parents) == len(sk.offsets) == c.pose.positions.shape[0]
    rot, pos = c.local_pose()
    wr, wp = np.empty((1,) + rot.shape), np.empty((1,) + pos.shape)
    fk_into(wr, wp, rot[None].copy(), pos[None].copy(), np.ascontiguousarray(sk.parents))
    assert np.abs(wp[0] - c.pose.positions).max() < 1e-9   # foot locking included
    p = c.update(0.5 * c.dt)
    where, heading = c.render_root(c.clock.alpha)
    assert np.array_equal(p.root_position, where) and p.heading == heading


def test_readouts_through_a_crowd_of_16(library):
    """root_delta, root_velocity, heading, local_pose and skeleton of 16 characters with
    different inputs (stops, turns, runs, strafes), every step."""
    steps = 420
    move, run, facing, queued = random_inputs(N, steps, DT, seed=11)
    c = Crowd(library, N, hz=HZ)
    yaw0 = np.linspace(-math.pi, math.pi, N, endpoint=False)
    c.reset(slice(None), np.zeros(3), yaw0)
    sk = c.skeleton
    assert len(sk.names) == len(sk.parents) == len(sk.offsets) == c.positions.shape[1]
    parents = np.ascontiguousarray(sk.parents)
    was, yaws = c.root_position.copy(), [yaw0]
    for k in range(steps):
        for (kk, i), clip in queued.items():
            if kk == k:
                c.queue(i, clip)
        c.step(move[k], run[k], facing[k])
        now, d = c.root_position.copy(), c.root_delta
        assert np.allclose(d[:, :2], (now - was)[:, [0, 2]], rtol=0, atol=1e-12)
        assert np.allclose(c.root_velocity, (now - was) / c.dt, rtol=0, atol=1e-9)
        assert ((-math.pi < c.heading) & (c.heading <= math.pi)).all()
        yaws.append(c.s.root_yaw.copy())
        assert np.allclose(d[:, 2], yaws[-1] - yaws[-2], rtol=0, atol=1e-12)
        wrapped = [math.remainder(y, 2 * math.pi) for y in yaws[-1]]
        assert np.allclose(c.heading, wrapped, rtol=0, atol=1e-12)
        if k % 60 == 59:
            rot, pos = c.local_pose()
            wr, wp = np.empty_like(rot), np.empty_like(pos)
            fk_into(wr, wp, rot, pos, parents)
            assert np.abs(wp - c.positions).max() < 1e-9, k    # foot locking included
        was = now
    assert np.ptp(np.array(yaws), axis=0).max() > 2 * math.pi    # some turned round and on
    assert (np.abs(c.root_velocity).max(axis=1) > 0).sum() > N // 4


def test_render_root_at_144_hz_moves_smoothly(library):
    c = Controller(library, hz=HZ)
    for _ in range(120):
        c.update(1 / 144, Input((0.0, 1.0)))
    where, turns = [], []
    for k in range(144 * 3):
        a = 0.004 * k
        p = c.update(1 / 144, Input((math.sin(a), math.cos(a))))
        where.append(p.root_position)
        turns.append(p.heading)
    jump = np.linalg.norm(np.diff(np.array(where), axis=0), axis=1)
    assert jump.max() <= 1.5 * jump.mean()
    turn = np.abs(np.diff(np.unwrap(turns)))
    assert turn.max() <= 1.5 * turn.mean() + 1e-9


def test_render_root_at_144_hz_through_a_crowd_of_16(library):
    c = Crowd(library, N, hz=HZ)
    yaw0 = np.linspace(-math.pi, math.pi, N, endpoint=False)
    rate = np.linspace(-0.5, 0.5, N)          # each turns at its own rate
    run = np.arange(N) % 2 == 1

    def ahead(t):
        a = yaw0 + rate * t
        return np.column_stack([np.sin(a), np.cos(a)])
    for k in range(240):
        c.update(1 / 144, ahead(k / 144), run)
    where, heading = [], []
    for k in range(240, 240 + 144 * 3):
        p = c.update(1 / 144, ahead(k / 144), run)
        r, h = c.render_root(c.clock.alpha)
        assert np.array_equal(p.root_position, r) and np.array_equal(p.heading, h)
        assert (np.abs(h) <= math.pi).all()
        where.append(r)
        heading.append(h)
    jump = np.linalg.norm(np.diff(np.array(where), axis=0), axis=2)     # (F-1, N)
    assert (jump.max(0) <= 1.5 * jump.mean(0)).all()
    turn = np.abs(np.diff(np.unwrap(np.array(heading), axis=0), axis=0))
    assert (turn.max(0) <= 1.5 * turn.mean(0) + 1e-9).all()


def test_render_root_turns_the_short_way_round(library):
    c = Crowd(library, 1)
    c.s.prev_root_yaw[0], c.s.root_yaw[0] = math.pi - 0.1, -math.pi + 0.1   # via +pi
    _, h = c.render_root(0.5)
    assert h[0] == pytest.approx(math.pi)
    _, h = c.render_root(0.75)
    assert h[0] == pytest.approx(-math.pi + 0.05)


# ---------------------------------------------------------------- play rate
def _walk(lib, rate, steps=360):
    c = Controller(lib)
    c.play_rate = rate
    joints, where = [], []
    for _ in range(steps):
        c.step(Input((0.0, 1.0)))
        joints.append(c.pose.positions)
        where.append(c.root_position)
    return c, np.array(joints), np.array(where)


def test_play_rate_half_travels_at_half_speed_without_more_skate(library):
    c1, j1, w1 = _walk(library, 1.0)
    c2, j2, w2 = _walk(library, 0.5)
    frames = np.zeros(len(j1), bool)
    frames[120:] = True
    v1 = np.linalg.norm(w1[-1] - w1[120]) / (len(w1) - 121) / DT
    v2 = np.linalg.norm(w2[-1] - w2[120]) / (len(w2) - 121) / DT
    assert v2 / v1 == pytest.approx(0.5, abs=0.03)
    s1, s2 = skate(c1, j1, frames, library).mean, skate(c2, j2, frames, library).mean
    assert s2 <= s1 + 0.002


def test_play_rate_per_character_in_a_crowd(library):
    c = Crowd(library, N)
    rates = np.linspace(0.25, 2.0, N)
    c.set_play_rate(slice(None), rates)
    ahead = np.tile([0.0, 1.0], (N, 1))
    for _ in range(240):
        c.step(ahead, np.zeros(N, bool))
    start = c.root_position.copy()
    for _ in range(120):
        c.step(ahead, np.zeros(N, bool))
    speed = np.linalg.norm(c.root_position - start, axis=1) / 2.0
    assert np.all(np.diff(speed) > 0)
    assert speed[-1] / speed[N // 2 - 1] > 1.5
    # one at rate 1 is the plain controller, bit for bit
    one = Controller(library)
    for _ in range(360):
        one.step(Input((0.0, 1.0)))
    c2 = Crowd(library, 3)
    c2.set_play_rate([0, 2], 0.5)
    for _ in range(360):
        c2.step(np.tile([0.0, 1.0], (3, 1)), np.zeros(3, bool))
    assert np.array_equal(c2.positions[1], one.pose.positions)


def test_play_rate_half_through_a_crowd_of_16(library):
    """Eight pairs of characters, each pair on its own input (heading, stick magnitude, walk
    or run), one of the pair at play rate 1 and one at 0.5: the slowed one travels at half
    the speed, its feet skate no more."""
    P = N // 2
    rng = np.random.default_rng(7)
    yaw = rng.uniform(-math.pi, math.pi, P)
    mag = np.where(np.arange(P) % 3 == 1, rng.uniform(0.5, 0.9, P), 1.0)
    run = np.arange(P) % 4 == 3
    c = Crowd(library, N, hz=HZ)
    c.reset(slice(None), np.zeros(3), np.tile(yaw, 2))
    c.set_play_rate(slice(P, N), 0.5)
    move = np.tile(np.column_stack([np.sin(yaw), np.cos(yaw)]) * mag[:, None], (2, 1))
    joints, where = [], []
    for _ in range(480):
        c.step(move, np.tile(run, 2))
        joints.append(c.positions.copy())
        where.append(c.root_position.copy())
    joints, where = np.array(joints), np.array(where)
    frames = np.arange(len(joints)) >= 150
    ctrl = Controller(library)
    speed = np.linalg.norm(where[-1] - where[150], axis=1)
    for i in range(P):
        assert speed[P + i] / speed[i] == pytest.approx(0.5, abs=0.03), i
        s1 = skate(ctrl, joints[:, i], frames, library).mean
        s2 = skate(ctrl, joints[:, P + i], frames, library).mean
        assert s2 <= s1 + 0.002, (i, s1, s2)


@pytest.fixture(scope="module")
def walkless_library(tmp_path_factory):
    """The built-in clips less the walk: no walk speed to scale from, so no analog stage
    (control/analog.py): its slots' rates are the play rate alone."""
    d = tmp_path_factory.mktemp("walkless")
    for f in [*ASSETS.glob("*.bvh"), *ASSETS.glob("*.clip.json")]:
        if not f.name.startswith("walk."):
            shutil.copy(f, d / f.name)
    return ClipLibrary.load(d)


def _run(lib, rate, steps=600):
    """A controller running ahead at `rate`: (controller, joints, roots, contacts (T, 2))."""
    c = Controller(lib)
    c.play_rate = rate
    joints, where, contacts = [], [], []
    for _ in range(steps):
        c.step(Input((0.0, 1.0), True))
        joints.append(c.pose.positions)
        where.append(c.root_position)
        contacts.append(c.contacts)
    return c, np.array(joints), np.array(where), np.array(contacts)


def test_play_rate_half_without_the_analog_stage(walkless_library, builtin_library):
    """Without the analog stage the play rate still reaches the foot lock: feet land and lift
    at the clips' pace (in contact the same share of the time as with the analog stage at
    that rate; at pace 1 a slowed clip's feet stayed locked 0.27 of the time, not 0.20); the
    root at half the speed, the skate not above the full rate's."""
    lib = walkless_library
    c1, j1, w1, k1 = _run(lib, 1.0)
    c2, j2, w2, k2 = _run(lib, 0.5)
    assert c1.crowd.analog is None and c1.state == c2.state == "run"
    frames = np.zeros(len(j1), bool)
    frames[120:] = True
    v1 = np.linalg.norm(w1[-1] - w1[120]) / (len(w1) - 121) / DT
    v2 = np.linalg.norm(w2[-1] - w2[120]) / (len(w2) - 121) / DT
    assert v2 / v1 == pytest.approx(0.5, abs=0.03)
    assert skate(c2, j2, frames, lib).mean <= skate(c1, j1, frames, lib).mean + 0.002
    c3, _, _, k3 = _run(builtin_library, 0.5)
    assert c3.crowd.analog is not None
    assert abs(k2[120:].mean() - k3[120:].mean()) < 0.01
    # a crowd row at rate 0.5 is the controller
    crowd = Crowd(lib, 2)
    crowd.set_play_rate(1, 0.5)
    for _ in range(len(j2)):
        crowd.step(np.tile([0.0, 1.0], (2, 1)), np.ones(2, bool))
    assert np.array_equal(crowd.positions[1], j2[-1]) and np.array_equal(crowd.positions[0], j1[-1])


@pytest.mark.parametrize("bad", [0.2, 2.5, float("nan"), "fast", True, None])
def test_play_rate_out_of_range_names_the_field(library, bad):
    c = Controller(library)
    with pytest.raises(LocomotionError) as e:
        c.play_rate = bad
    assert e.value.where == "play_rate"
    assert c.play_rate == 1.0

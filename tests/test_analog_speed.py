"""Issue 15 part 5, analog speed: the input's magnitude sets the speed continuously (cadence
and stride warping below the clip's speed), planted feet stay planted, a change of magnitude
has no pop, and a Crowd of different magnitudes is its characters stepped alone."""
import numba
import numpy as np
import pytest

from locomotion import Controller, Crowd, Input
from locomotion.analysis import motion_quality as mq
from locomotion.analysis import skate as SK
from locomotion.control.machine import BLEND_PATH

from control_metrics import accelerations, source_acceleration

HZ = 60
DT = 1.0 / HZ
SETTLE = 150          # steps before the speed is steady (the walk in, the springs settled)
STEPS = 390


def clip_speed(library, role):
    """m/s of a clip's own root trajectory (hips on the ground) over the whole clip."""
    lc = library.by_role(role)
    path = np.linalg.norm(np.diff(lc.traj_pos[:, [0, 2]], axis=0), axis=1).sum()
    return path / ((len(lc.traj_pos) - 1) * lc.clip.frame_time)


def walked(library, mags, run=False, steps=STEPS, plain=None, **kw):
    """A controller (`plain`, else a new one) walking ahead at magnitude mags[k] on step k:
    (controller, joints (T, J, 3), roots (T, 3), states)."""
    c = plain or Controller(library, hz=HZ, **kw)
    joints, roots, states = [], [], []
    for k in range(steps):
        c.step(Input((0.0, float(mags[k])), run=run))
        joints.append(c.pose.positions)
        roots.append(c.root_position)
        states.append(c.state)
    return c, np.array(joints), np.array(roots), states


def without_analog(ctrl):
    """The controller as it was before analog speed (the reference for "as before")."""
    ctrl.crowd.analog, ctrl.crowd._analog = None, False
    return ctrl


def steady_speed(roots, start=SETTLE):
    return np.linalg.norm(roots[-1, [0, 2]] - roots[start, [0, 2]]) / ((len(roots) - 1 - start) * DT)


def skate(ctrl, joints, library, start=SETTLE):
    feet = SK.trace_feet({"joint_names": np.array(ctrl.skeleton.names),
                          "feet": np.array(ctrl.store.feet)})
    frames = np.zeros(len(joints), bool)
    frames[start:] = True
    return SK.foot_skate(joints, DT, feet, ctrl.store.height, SK.library_ground(library),
                         frames).mean


def gait(machine, name):
    return name if machine is None else "locomote"     # the blend space plays walk and run


@pytest.mark.parametrize("machine", [None, BLEND_PATH])
@pytest.mark.parametrize("mag", [0.2, 0.4, 0.6, 0.8, 1.0])
def test_magnitude_sets_the_walk_speed_and_feet_stay_planted(library, mag, machine):
    walk = clip_speed(library, "walk")
    c, joints, roots, states = walked(library, np.full(STEPS, mag), machine=machine)
    assert set(states[SETTLE:]) == {gait(machine, "walk")}
    assert steady_speed(roots) == pytest.approx(mag * walk, rel=0.05)
    assert skate(c, joints, library) <= 0.15
    # the shortened legs still bend forward, never flip (walking ahead: heading 0)
    legs = mq.leg_chains(library.skeleton, library.by_role("walk").ann.feet)
    assert mq.knees(joints[SETTLE:], legs, np.zeros(STEPS - SETTLE)).report()["ok"]


def _pelvis_drops(library, mag):
    c = Controller(library, hz=HZ)
    drop = []
    for k in range(STEPS):
        c.step(Input((0.0, mag)))
        drop.append(c.crowd.foot_lock.drop[0])
    return np.array(drop[SETTLE:])


@pytest.mark.parametrize("mag", [0.3, 0.5])
def test_a_shortened_stride_does_not_lower_the_pelvis(library, mag):
    """The foot lock carries the slowed stride (its one leg solve per leg): the shortened
    legs reach as the full stride's do, so the pelvis goes down no more than at full
    magnitude, where the walk's planted legs take it down a few mm at the bob's top (feet
    land at the clips' pace, on the floor as at full pace)."""
    full, slowed = _pelvis_drops(library, 1.0), _pelvis_drops(library, mag)
    assert 0.0 < full.max() < 0.01
    assert slowed.max() <= full.max() and slowed.mean() <= full.mean()


def test_without_foot_locking_the_legs_still_take_the_shortened_stride(library):
    """Foot locking off, the stride warp solves the legs itself: the slowed feet slide no
    more than the clip's own at full magnitude (not a third of each stride), knees forward."""
    skates = {}
    for mag in (1.0, 0.5):
        c, joints, roots, _ = walked(library, np.full(STEPS, mag), footlock=False)
        assert steady_speed(roots) == pytest.approx(mag * clip_speed(library, "walk"), rel=0.05)
        skates[mag] = skate(c, joints, library)
    assert skates[0.5] <= skates[1.0]
    legs = mq.leg_chains(library.skeleton, library.by_role("walk").ann.feet)
    assert mq.knees(joints[SETTLE:], legs, np.zeros(STEPS - SETTLE)).report()["ok"]


@pytest.mark.parametrize("machine", [None, BLEND_PATH])
@pytest.mark.parametrize("mag", [0.2, 0.5, 1.0])
def test_with_run_held_the_run_slows_down_to_the_walk_speed(library, mag, machine):
    walk, run = clip_speed(library, "walk"), clip_speed(library, "run")
    c, joints, roots, states = walked(library, np.full(STEPS, mag), run=True, machine=machine)
    assert set(states[SETTLE:]) == {gait(machine, "run")}
    assert steady_speed(roots) == pytest.approx(max(mag * run, walk), rel=0.05)


@pytest.mark.parametrize("mag", [0.0, 0.05, 0.095])
def test_below_the_deadzone_the_character_stands(library, mag):
    c, joints, roots, states = walked(library, np.full(120, mag), steps=120)
    assert set(states) == {"idle"}
    assert np.abs(roots[:, [0, 2]]).max() < 1e-6


def test_a_magnitude_change_mid_walk_has_no_pop(library):
    """Full walk, down to 0.3, up to 0.8: joints accelerate no more than in the clips, the
    speed follows the magnitude."""
    walk = clip_speed(library, "walk")
    mags = np.concatenate([np.full(150, 1.0), np.full(240, 0.3), np.full(240, 0.8)])
    c, joints, roots, states = walked(library, mags, steps=len(mags))
    assert set(states[120:]) == {"walk"}     # after the start clip (about 1.2 s)
    acc = accelerations(joints, DT)[120:]
    assert acc.max() <= 1.5 * source_acceleration(library, ["walk"], HZ)
    assert steady_speed(roots[:390], 300) == pytest.approx(0.3 * walk, rel=0.05)
    assert steady_speed(roots, 540) == pytest.approx(0.8 * walk, rel=0.05)
    assert skate(c, joints, library, 150) <= 0.15


MIXED = [((0.0, 0.2), False), ((0.3, 0.3), False), ((0.0, 1.0), False), ((0.0, 0.5), True),
         ((0.0, 0.05), False), ((-0.6, 0.0), False), ((0.2, 0.2), True)]


def _mixed_inputs(n, steps):
    """Per character a magnitude schedule that changes every second (stops, turns, runs)."""
    move, run = np.zeros((steps, n, 2)), np.zeros((steps, n), bool)
    for k in range(steps):
        for i in range(n):
            m, r = MIXED[(i + k // HZ) % len(MIXED)]
            move[k, i], run[k, i] = m, r
    return move, run


@pytest.mark.parametrize("machine", [None, BLEND_PATH])
def test_a_crowd_of_magnitudes_is_its_characters_alone_bit_for_bit(library, machine):
    n, steps = 5, 420
    move, run = _mixed_inputs(n, steps)
    crowd = Crowd(library, n, hz=HZ, machine=machine)
    out = []
    for k in range(steps):
        crowd.step(move[k], run[k])
        out.append((crowd.positions.copy(), crowd.rotations.copy()))
    for i in range(n):
        c = Controller(library, hz=HZ, machine=machine)
        for k in range(steps):
            c.step(Input(tuple(move[k, i]), bool(run[k, i])))
            assert np.array_equal(c.pose.positions, out[k][0][i]), (i, k)
            assert np.array_equal(c.pose.rotations, out[k][1][i]), (i, k)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="numba has one thread here")
def test_threads_do_not_change_a_bit_of_a_slow_crowd(library):
    n, steps = 260, 150
    move, run = _mixed_inputs(n, steps)
    out = []
    for threads in (1, 2):
        crowd = Crowd(library, n, hz=HZ, threads=threads)
        for k in range(steps):
            crowd.step(move[k], run[k])
        out.append((crowd.positions.copy(), crowd.rotations.copy()))
    assert np.array_equal(out[0][0], out[1][0]) and np.array_equal(out[0][1], out[1][1])


def test_a_snapshot_mid_slowdown_continues_bit_for_bit(library):
    c = Controller(library, hz=HZ)
    for k in range(160):
        c.step(Input((0.0, 1.0 if k < 150 else 0.4)))
    data = c.save()
    speed = np.linalg.norm(c.root_velocity[[0, 2]])    # on its way from the walk to 0.4 of it
    assert 0.45 * clip_speed(library, "walk") < speed < 0.95 * clip_speed(library, "walk")
    a, b = [], []
    for out in (a, b):
        c.restore(data)
        for _ in range(60):
            c.step(Input((0.0, 0.4)))
            out.append(c.pose.positions)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))


def test_full_magnitude_is_what_it_was(library):
    """At magnitude 1 (walk, run, turn, stop) the steps are those of a controller without
    analog speed, bit for bit."""
    plain = without_analog(Controller(library, hz=HZ))
    c = Controller(library, hz=HZ)
    for k in range(420):
        move = (0.0, 1.0) if k < 120 else (1.0, 0.0) if k < 300 else (0.0, 0.0)
        inp = Input(move, run=120 <= k < 200)
        c.step(inp)
        plain.step(inp)
        assert np.array_equal(c.pose.positions, plain.pose.positions), k
        assert np.array_equal(c.pose.rotations, plain.pose.rotations), k


def test_a_mocap_library_scales_its_own_walk(mocap_library):
    """../shared/mocap (a walk and a run, few other roles): full magnitude plays as it did,
    half magnitude walks at half that speed with the feet planted."""
    lib = mocap_library
    plain = without_analog(Controller(lib, hz=HZ))
    _, _, full, _ = walked(lib, np.full(STEPS, 1.0))
    _, _, before, _ = walked(lib, np.full(STEPS, 1.0), plain=plain)
    assert np.array_equal(full, before)
    c, joints, half, states = walked(lib, np.full(STEPS, 0.5))
    assert set(states[SETTLE:]) == {"walk"}
    assert steady_speed(half) == pytest.approx(0.5 * steady_speed(full), rel=0.05)
    assert skate(c, joints, lib) <= 0.15


def test_run_pressed_and_released_and_a_slow_stop_and_start_have_no_pop(library):
    """At half magnitude: run held (the run slowed, never below the walk) and released; at
    0.3: a stop and a start. No joint accelerates more than in the clips."""
    c = Controller(library, hz=HZ)
    joints, roots = [], []
    for k in range(720):
        mag = 0.5 if k < 420 else 0.0 if k < 540 else 0.3
        c.step(Input((0.0, mag), run=150 <= k < 300))
        joints.append(c.pose.positions)
        roots.append(c.root_position)
    acc = accelerations(np.array(joints), DT)[60:]
    assert acc.max() <= 1.5 * source_acceleration(library, ["walk", "run", "idle"], HZ)
    roots = np.array(roots)
    walk, run = clip_speed(library, "walk"), clip_speed(library, "run")
    assert steady_speed(roots[:300], 240) == pytest.approx(0.5 * run, rel=0.05)
    assert steady_speed(roots[:420], 360) == pytest.approx(0.5 * walk, rel=0.05)
    assert c.state == "walk" and steady_speed(roots, 660) == pytest.approx(0.3 * walk, rel=0.05)

"""The batched runtime: a Crowd of N characters is N Controllers, bit for bit; selection,
validation, footsteps, memory, and the pipeline's batch kernels."""
import math
import tracemalloc

import numba
import numpy as np
import pytest

from locomotion import Controller, Crowd, Input
from locomotion.control.machine import BLEND_PATH
from locomotion.control.store import ClipStore
from locomotion.errors import LocomotionError
from locomotion.kernels import pipeline as P
from locomotion.kernels.spring import SNAP

N, STEPS = 64, 1200


def random_inputs(n, steps, dt, seed):
    """Per character, input that changes every 0.3-1.5 s: stops, turns in any direction,
    walks, runs, sometimes a held facing (strafing, walking back); and a few queued clips.
    Moves stay within the unit disc, so nothing depends on how the clamp rounds."""
    rng = np.random.default_rng(seed)
    move, run, facing = np.zeros((steps, n, 2)), np.zeros((steps, n), bool), np.full((steps, n), np.nan)
    queued = {}
    for i in range(n):
        k = 0
        while k < steps:
            span = int(rng.uniform(0.3, 1.5) / dt)
            mag = rng.choice([0.0, 0.0, 0.6, 1.0, 1.0])
            ang = rng.uniform(-math.pi, math.pi)
            move[k:k + span, i] = 0.999 * mag * math.sin(ang), 0.999 * mag * math.cos(ang)
            run[k:k + span, i] = rng.uniform() < 0.35
            if rng.uniform() < 0.15:
                facing[k:k + span, i] = rng.uniform(-math.pi, math.pi)
            k += span
        if rng.uniform() < 0.2:
            queued[(int(rng.integers(0, steps - 60)), i)] = rng.choice(["walk", "run", "idle"])
    return move, run, facing, queued


def _stepped_crowd(library, machine, footlock, inputs, steps):
    move, run, facing, queued = inputs
    crowd = Crowd(library, N, machine=machine, footlock=footlock)
    out = []
    for k in range(steps):
        for (kq, i), clip in queued.items():
            if kq == k:
                crowd.queue(i, clip)
        crowd.step(move[k], run[k], facing[k])
        out.append((crowd.positions.copy(), crowd.rotations.copy(), crowd.state.copy(),
                    crowd.contacts.copy()))
    return crowd, out


@pytest.mark.parametrize("machine,footlock", [(None, True), (None, False), (BLEND_PATH, True),
                                              (BLEND_PATH, False)])
def test_a_crowd_is_its_characters_stepped_alone_bit_for_bit(library, machine, footlock):
    steps = STEPS
    inputs = random_inputs(N, steps, 1 / 60, seed=11)
    move, run, facing, queued = inputs
    crowd, out = _stepped_crowd(library, machine, footlock, inputs, steps)
    states = set()
    for i in range(N):
        ctrl = Controller(library, machine=machine, footlock=footlock)
        for k in range(steps):
            if (k, i) in queued:
                ctrl.queue(queued[(k, i)])
            f = facing[k, i]
            ctrl.step(Input(tuple(move[k, i]), bool(run[k, i]), None if np.isnan(f) else f))
            pos, rot, state, contacts = out[k]
            assert np.array_equal(ctrl.pose.positions, pos[i]), (i, k)
            assert np.array_equal(ctrl.pose.rotations, rot[i]), (i, k)
            assert ctrl.state == crowd.state_names[state[i]], (i, k)
            assert ctrl.contacts == tuple(contacts[i]), (i, k)
            states.add(ctrl.state)
        assert np.array_equal(ctrl.root_position, crowd.root_position[i])
        assert ctrl.heading == crowd.heading[i]
    # the input really exercised the machine: stops, runs, turns, strafes, queued clips
    assert {"idle", "run" if machine is None else "locomote", "queue", "walk_back"} <= states
    assert len(states) >= 6


def test_selection_reset_and_queue_act_on_the_selected_rows_only(library):
    crowd = Crowd(library, 5)
    move = np.tile([0.0, 1.0], (5, 1))
    for _ in range(60):
        crowd.step(move, np.zeros(5, bool))
    before = crowd.positions.copy()
    crowd.reset(np.array([False, True, False, True, False]), position=(3.0, 7.0, 4.0),
                heading=1.0)
    assert np.allclose(crowd.root_position[[1, 3]], [3.0, 0.0, 4.0])
    assert np.allclose(crowd.heading[[1, 3]], 1.0)
    assert np.array_equal(crowd.positions[[0, 2, 4]], before[[0, 2, 4]])
    idle = crowd.state_names.index("idle")
    assert crowd.state[1] == idle and crowd.state[0] != idle
    crowd.queue(slice(0, 2), "run")
    crowd.queue(4, "walk_back")
    crowd.step(move, np.zeros(5, bool))
    queue = crowd.state_names.index("queue")
    assert crowd.state_names[-1] == "queue"
    visited = np.zeros(5, bool)
    for _ in range(240):
        crowd.step(move, np.zeros(5, bool))
        visited |= crowd.state == queue
    assert visited.tolist() == [True, True, False, False, True]


def test_bad_input_names_the_field(library):
    crowd = Crowd(library, 3)
    ok_move, ok_run = np.zeros((3, 2)), np.zeros(3, bool)
    for args, field in [((np.zeros((2, 2)), ok_run), "move"),
                        ((np.full((3, 2), np.nan), ok_run), "move"),
                        ((ok_move, np.zeros(3)), "run"),
                        ((ok_move, ok_run, np.full(3, np.inf)), "facing")]:
        with pytest.raises(LocomotionError) as e:
            crowd.step(*args)
        assert e.value.where == field
    with pytest.raises(LocomotionError) as e:
        crowd.reset(7)
    assert e.value.where == "i"
    with pytest.raises(LocomotionError) as e:
        crowd.queue(0, "moonwalk")
    assert e.value.where == "queue"
    for n in (0, 2.5, True):
        with pytest.raises(LocomotionError):
            Crowd(library, n)
    crowd.step(ok_move, ok_run, np.full(3, np.nan))      # NaN facing is "none"


def test_footsteps_are_planted_feet_since_the_last_call(library):
    crowd = Crowd(library, 4)
    move = np.tile([0.0, 1.0], (4, 1))
    seen = []
    for k in range(240):
        crowd.step(move, np.zeros(4, bool))
        if k % 30 == 29:
            seen.append(crowd.footsteps())
    who = np.concatenate([s[0] for s in seen])
    foot = np.concatenate([s[1] for s in seen])
    pos = np.concatenate([s[2] for s in seen])
    assert set(who.tolist()) == {0, 1, 2, 3}
    assert set(foot.tolist()) == {0, 1}
    per = [np.sum(who == i) for i in range(4)]
    assert min(per) >= 4           # a walk plants about 1.9 feet a second
    assert np.all(pos[:, 1] < 0.25) and np.all(pos[:, 1] > 0.0)   # ankles on the floor
    assert len(crowd.footsteps()[0]) == 0


def test_per_character_state_is_small_and_controllers_share_the_store(library):
    crowd = Crowd(library, 8)
    assert crowd.bytes_per_character <= 64 * 1024
    assert crowd.store is ClipStore.of(library)
    Controller(library)                      # everything shared is built
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    ctrls = [Controller(library) for _ in range(100)]
    grown = tracemalloc.get_traced_memory()[0] - base
    tracemalloc.stop()
    assert all(c.store is crowd.store for c in ctrls)
    assert grown < 10 * 1024 * 1024, f"100 controllers took {grown / 1e6:.1f} MB"


def test_after_a_long_run_offsets_are_zero_or_above_the_snap_threshold(library):
    crowd = Crowd(library, 16)
    inputs = random_inputs(16, 60 * 60, 1 / 60, seed=5)
    tiny = np.finfo(np.float64).tiny
    s = crowd.s
    for k in range(60 * 60):
        crowd.step(*(a[k] for a in inputs[:3]))
        if k % 300 == 299:    # in play: nothing subnormal, no pair left decaying below SNAP
            for x, v in ((s.off_rot, s.off_rot_vel), (s.off_pos, s.off_pos_vel)):
                x, v = np.abs(x), np.abs(v)
                assert not (((x > 0) & (x < tiny)) | ((v > 0) & (v < tiny))).any()
                assert not ((x < SNAP) & (v < SNAP) & ((x > 0) | (v > 0))).any()
    stop = np.zeros((16, 2))
    for _ in range(20 * 60):                 # a long stand: every offset decays away
        crowd.step(stop, np.zeros(16, bool))
    for name in ("off_rot", "off_rot_vel", "off_pos", "off_pos_vel", "root_off", "root_off_vel"):
        a = np.abs(getattr(s, name))
        assert (a[a != 0.0] >= SNAP).all(), name
    assert (s.off_rot == 0).all() and (s.off_pos == 0).all()


def test_wrapping_a_seamless_loop_is_the_clip_connected_to_itself(library):
    """Root motion across the seam equals the clip's motion to its end composed with the
    motion from its begin: M = M_end . M_begin^-1 (one step over the seam vs two pieces)."""
    store = ClipStore.of(library)
    walk = store.index["walk_turn_left"]
    info = store.infos[walk]
    b, e = info.cycle
    clip = np.array([[walk, -1]], np.int64)
    t0, dt = e - 0.004, 0.01
    times, delta = np.array([[t0, 0.0]]), np.zeros((1, 3))
    P.root_motion_into(delta, times, times, clip, np.ones((1, 2)), np.ones((1, 2), np.uint8),
                       np.zeros(1), store.traj, store.clip_start, store.clip_frames,
                       store.clip_dt, store.clip_wrap, dt)
    assert times[0, 0] == pytest.approx(b + 0.006)
    s, dt_f = store.clip_start[walk], store.clip_dt[walk]
    traj = store.traj[s:s + store.clip_frames[walk]]
    at = lambda t: np.array([np.interp(t / dt_f, np.arange(len(traj)), traj[:, c]) for c in range(3)])

    def seg(ta, tb):
        a, c = at(ta), at(tb)
        d = c[:2] - a[:2]
        co, si = np.cos(-a[2]), np.sin(-a[2])
        return np.array([co * d[0] + si * d[1], -si * d[0] + co * d[1], c[2] - a[2]])
    p1, p2 = seg(t0, e), seg(b, b + 0.006)
    co, si = np.cos(p1[2]), np.sin(p1[2])
    expect = np.array([p1[0] + co * p2[0] + si * p2[1], p1[1] - si * p2[0] + co * p2[1], p1[2] + p2[2]])
    assert np.allclose(delta[0], expect, atol=1e-12)
    assert delta[0, 2] == pytest.approx(info.turn_rate * dt, rel=0.05)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="numba has one thread here")
def test_threads_do_not_change_a_bit(library):
    """A crowd large enough for the parallel kernels gives the same bits on 1 and 2 threads,
    and the same as stepping serially (rows are independent: no reduction across them)."""
    n, steps = 300, 240
    move, run, facing, _ = random_inputs(n, steps, 1 / 60, seed=3)
    out = []
    for threads in (1, 2):
        crowd = Crowd(library, n, threads=threads)
        assert crowd.parallel == (threads > 1)
        for k in range(steps):
            crowd.step(move[k], run[k], facing[k])
        out.append((crowd.positions.copy(), crowd.rotations.copy(), crowd.contacts.copy()))
    for a, b in zip(*out):
        assert np.array_equal(a, b)

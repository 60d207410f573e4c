"""Issue 4 acceptance, on the built-in clips and on the real mocap: continuity, response,
connection (loops, straight lines), determinism across runs and step rates, soak."""
import math
import tracemalloc

import numpy as np
import pytest

from locomotion import Controller, Input
from locomotion.control import simulate as sim
from locomotion.io.bvh import body_root

from control_metrics import (accelerations, clip_world, clip_world_transforms, first_time,
                             source_acceleration, speeds, transition_frames, yaw_error)

MIXED = {"duration": 20, "events": [
    {"t": 0, "move": [0, 0]}, {"t": 1, "move": [0, 1]}, {"t": 4, "move": [1, 0]},
    {"t": 6, "move": [1, 0], "run": True}, {"t": 9, "move": [0, -1], "run": True},
    {"t": 11, "move": [0, -1]}, {"t": 13, "move": [-1, 0]}, {"t": 13.2, "move": [0, 1]},
    {"t": 15, "move": [0, 0]}, {"t": 17, "move": [0, 1], "run": True}, {"t": 18.5, "move": [0, 0]}]}


@pytest.fixture(scope="module", params=["builtin", "mocap"])
def library(request):
    return request.getfixturevalue(f"{request.param}_library")


def simulate(library, script, hz=60, mode=None):
    duration, events = sim.parse_script(script)
    ctrl = Controller(library, hz=hz, transition=mode)
    return sim.run(ctrl, duration, events), ctrl


def role_clips(ctrl):
    return [n for n in ctrl.store.roles.values() if n in ctrl.library.clips]


@pytest.mark.parametrize("mode", ["overlap", "endpose", "inertialize"])
def test_continuity(library, mode):
    tr, ctrl = simulate(library, MIXED, mode=mode)
    dt = 1 / 60
    assert np.isfinite(tr["joints"]).all() and np.isfinite(tr["root_pos"]).all()
    step = np.linalg.norm(np.diff(tr["root_pos"], axis=0), axis=1)
    assert step.max() <= 1.5 * ctrl.store.fastest_speed * dt
    assert set(tr["state"]) >= {"idle", "walk", "run", "turn_left"}
    acc = accelerations(tr["joints"], dt)
    during = transition_frames(tr, 60)[1:-1]
    assert during.sum() > 100
    assert acc[during].max() <= 1.5 * source_acceleration(library, role_clips(ctrl), 60)
    # connecting clips never makes the body root jump in height
    hips = body_root(ctrl.skeleton)
    src_dy = max(np.abs(np.diff(clip_world(library.clips[n].clip, 60)[:, hips, 1])).max()
                 for n in role_clips(ctrl))
    assert np.abs(np.diff(tr["joints"][:, hips, 1])).max() <= 1.5 * src_dy


def test_response(library):
    tr, ctrl = simulate(library, MIXED)
    t, yaw = tr["t"], tr["root_yaw"]
    # input turns 90 degrees at t = 4 (+Z -> +X)
    assert first_time(t, yaw_error(yaw, math.pi / 2) < math.radians(15), 4.0) < 1.5
    # the reversal at t = 9 (180 degrees) is followed too, at a bounded rate
    assert first_time(t, yaw_error(yaw, math.pi) < math.radians(15), 9.0) < 2.0
    rate = np.abs(np.diff(np.unwrap(yaw))) * 60
    assert rate.max() <= ctrl.machine.steering.max_turn_rate + 1e-9
    v = speeds(tr)
    stop = ctrl.store.by_role("stop_walk")
    if stop is None:                                    # a stop snaps to idle
        assert first_time(t, v < 0.05, 15.0) < 1.0
        assert tr["state"][int(16.0 * 60)] == "idle"
    else:   # a stop clip brakes over its own travel (issue 15): at rest before it is done
        done = ctrl.store.infos[stop].blend["blend_begin"]
        assert first_time(t, v < 0.05, 15.0) < min(done, 2.0)
        assert tr["state"][int(16.0 * 60)] == "stop_walk"
    walk = ctrl.store.infos[ctrl.store.by_role("walk")].speed
    assert first_time(t, v > 0.9 * walk, 1.0) < 1.0     # start


def _hips_motion(pos, rot, hips, dt):
    """Per-step height change and rotation angle of the body root."""
    dy = np.abs(np.diff(pos[:, hips, 1]))
    q = rot[:, hips]
    d = np.abs((q[1:] * q[:-1]).sum(-1)).clip(0, 1)
    return dy, 2 * np.arccos(d)


def test_loops_and_connections_keep_height_tilt_and_a_straight_line(library):
    script = {"duration": 62, "events": [{"t": 0, "move": [0.6, 0.8]}]}
    duration, events = sim.parse_script(script)
    ctrl = Controller(library, hz=60)
    rot = []
    step = ctrl.step

    def step_keeping_rotations(inp=None):
        pose = step(inp)
        rot.append(pose.rotations)
        return pose
    ctrl.step = step_keeping_rotations
    tr = sim.run(ctrl, duration, events)
    k = int(2.0 * 60)
    p = tr["root_pos"][k:, [0, 2]] - tr["root_pos"][k, [0, 2]]
    along, lateral = p @ [0.6, 0.8], p @ [-0.8, 0.6]
    assert along[-1] > 60 * 0.9 * ctrl.store.infos[ctrl.store.by_role("walk")].speed
    assert np.abs(lateral).max() < 0.02 * along[-1]
    # at every loop the body root's height and tilt change no more than inside the clip
    hips = body_root(ctrl.skeleton)
    dy, turn = _hips_motion(tr["joints"][k:], np.array(rot)[k:], hips, 1 / 60)
    walk = ctrl.library.clips[ctrl.store.roles["walk"]].clip
    src_pos = clip_world(walk, 60)
    src_rot = clip_world_transforms(walk, 60)[0]
    sdy, sturn = _hips_motion(src_pos, src_rot, hips, 1 / 60)
    assert dy.max() <= 1.5 * sdy.max() + 1e-6
    assert turn.max() <= 1.5 * sturn.max() + 1e-6
    assert tr["joints"][k:, :, 1].min() > -0.05        # never sinks through the floor


def test_same_script_twice_is_bit_identical(library):
    a, _ = simulate(library, MIXED)
    b, _ = simulate(library, MIXED)
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k]), k


def test_step_rates_follow_the_same_path(library):
    script = {"duration": 10, "events": [
        {"t": 0, "move": [0, 1]}, {"t": 2, "move": [1, 0]}, {"t": 4, "move": [1, 0], "run": True},
        {"t": 6, "move": [-1, -1]}, {"t": 7.5, "move": [0, 0]}, {"t": 8.5, "move": [0, 1], "run": True}]}
    ends = {hz: simulate(library, script, hz=hz)[0]["root_pos"][-1] for hz in (30, 60, 120)}
    assert np.linalg.norm(ends[30] - ends[60]) < 0.02
    assert np.linalg.norm(ends[120] - ends[60]) < 0.02


def _random_script(seed, minutes):
    rng = np.random.default_rng(seed)
    events, t = [], 0.0
    while t < minutes * 60:
        kind = rng.integers(6)
        move = [0.0, 0.0] if kind == 0 else [float(v) for v in rng.uniform(-1, 1, 2)]
        e = {"t": round(t, 3), "move": move, "run": bool(rng.integers(2))}
        if kind == 5:
            e["facing"] = float(rng.uniform(-math.pi, math.pi))
        events.append(e)
        t += float(rng.uniform(0.2, 3.0))
    return {"duration": minutes * 60, "events": events}


def test_soak_ten_minutes_of_random_input(library):
    """10 simulated minutes at 30 Hz (18,000 steps): no error, no NaN, memory flat. Memory is
    traced over the last two minutes only: tracing makes a step about 6x slower, and a leak per
    step shows there as it would over all ten."""
    duration, events = sim.parse_script(_random_script(7, 10))
    steps = int(duration * 30)
    trace_from, mark_from = steps - 2 * 60 * 30, steps - 90 * 30
    ctrl = Controller(library, hz=30)
    k_event, inp = 0, Input()
    marks = {}
    for k in range(steps):
        if k == trace_from:
            tracemalloc.start()
        while k_event < len(events) and events[k_event][0] <= k / 30:
            inp = events[k_event][1]
            k_event += 1
        pose = ctrl.update(1 / 30, inp)
        if not np.isfinite(pose.positions).all():
            raise AssertionError(f"NaN at step {k}")
        if k in (mark_from, steps - 1):
            marks[k] = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    grown = marks[max(marks)] - marks[min(marks)]
    assert grown < 16 * 1024, f"memory grew by {grown} bytes over the last 90 s"
    assert abs(ctrl.steps - int(duration * 30)) <= 1
    assert ctrl.queued == []

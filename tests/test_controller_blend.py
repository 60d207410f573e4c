"""Walk/run as a blend space in the controller (issue 6 item 7), on the built-in clips and on
../shared/mocap: the input's magnitude and run flag set the speed, which changes continuously
(weights re-solved every step, root integrated per step, no clip switching); the blend state
meets the issue-4 acceptance bounds; blend-space entries of the machine are validated."""
import copy
import dataclasses
import json
import math

import numpy as np
import pytest

from locomotion import ClipLibrary, Controller, Input
from locomotion.cli import main
from locomotion.control import simulate as sim
from locomotion.control.machine import BLEND_PATH, Machine
from locomotion.errors import LocomotionError
from locomotion.io.bvh import body_root

from control_metrics import (accelerations, clip_world, first_time, source_acceleration, speeds,
                             yaw_error)

BLEND = json.loads(BLEND_PATH.read_text())
MEMBERS = ("walk", "run", "turn_left", "turn_right")   # the roles the blend machine blends
MIXED = {"duration": 20, "events": [
    {"t": 0, "move": [0, 0]}, {"t": 1, "move": [0, 1]}, {"t": 4, "move": [1, 0]},
    {"t": 6, "move": [1, 0], "run": True}, {"t": 9, "move": [0, -1], "run": True},
    {"t": 11, "move": [0, -0.6], "run": True}, {"t": 13, "move": [-1, 0]},
    {"t": 13.2, "move": [0, 1]}, {"t": 14, "move": [1, 0], "facing": 0.0},
    {"t": 15, "move": [0, 0]}, {"t": 17, "move": [0, 1], "run": True}, {"t": 18.5, "move": [0, 0]}]}


@pytest.fixture(scope="module", params=["builtin", "mocap"])
def library(request):
    return request.getfixturevalue(f"{request.param}_library")


def blend_controller(library, **kw):
    """A controller on the blend machine. Foot locking (stage 11, its own tests) is off: these
    tests measure the blended motion itself, which the foot lock then corrects."""
    return Controller(library, machine=Machine.load(BLEND_PATH), footlock=False, **kw)


def simulate(library, script, hz=60, mode=None):
    duration, events = sim.parse_script(script)
    ctrl = blend_controller(library, hz=hz, transition=mode)
    return sim.run(ctrl, duration, events), ctrl


def clip_speed(library, role):
    """A clip's own travel speed: ground displacement over its annotated cycle / duration."""
    lc = library.get(role)
    dt, F = lc.clip.frame_time, lc.clip.num_frames
    fb, fe = (min(int(round(t / dt)), F - 1) for t in lc.ann.cycle[:2])
    d = lc.traj_pos[fe, [0, 2]] - lc.traj_pos[fb, [0, 2]]
    return float(np.hypot(*d)) / ((fe - fb) * dt)


def member_clips(library):
    return [library.roles[r] for r in MEMBERS if r in library.roles]


# ---------------------------------------------------------------- speed from the input
# (magnitude, run) -> desired speed = magnitude * (run speed if run else walk speed)
SEGMENTS = ((1.0, False), (0.6, True), (1.0, True), (0.8, True), (0.45, True), (1.0, False))
SEGMENT_S = 3.0


def test_input_drives_the_speed_continuously(library):
    ctrl = blend_controller(library)
    walk, run = clip_speed(library, "walk"), clip_speed(library, "run")
    steps, roots, joints, weights, slots, states = [], [], [], [], [], set()
    ctrl.on("footstep", lambda foot, pos, t: steps.append((foot, t)))
    n = int(SEGMENT_S * 60)
    for magnitude, run_flag in SEGMENTS:
        for _ in range(n):
            ctrl.step(Input((0.0, magnitude), run=run_flag))
            roots.append(ctrl.root_position)
            joints.append(ctrl.pose.positions)
            weights.append(list(ctrl.blend_weights.values()))
            slots.append(len(ctrl.active_clips))
            states.add(ctrl.state)
    roots, joints, w = np.array(roots), np.array(joints), np.array(weights[60:])
    v = np.linalg.norm(np.diff(roots[:, [0, 2]], axis=0), axis=1) * 60
    for k, (magnitude, run_flag) in enumerate(SEGMENTS):
        want = magnitude * (run if run_flag else walk)
        assert walk * 0.99 <= want <= run * 1.01             # between the slowest and fastest
        got = v[k * n + n // 2:(k + 1) * n - 1].mean()        # the segment's second half
        assert got == pytest.approx(want, rel=0.05), (magnitude, run_flag)
    # one state, one slot: the speed changed by weights, never by switching clips
    assert states == {"locomote"} and max(slots[60:]) == 1
    assert w.min() >= 0.0 and w.max() <= 1.0 and np.abs(w.sum(1) - 1.0).max() < 1e-9
    assert np.abs(np.diff(w, axis=0)).max() < 0.1           # weights glide, step by step
    assert (w[:, 1] > 0.9).any() and (w[:, 0] > 0.9).any()  # it really ran and walked
    # continuity: root steps and joint accelerations like the clips' own
    assert v.max() / 60 <= 1.5 * max(walk, run) / 60
    acc = accelerations(joints, 1 / 60)
    assert acc.max() <= 1.5 * source_acceleration(library, member_clips(library), 60)
    # the feet keep alternating through every speed change
    feet = [f for f, t in steps if t > 1.0]
    assert len(feet) > 25 and all(a != b for a, b in zip(feet, feet[1:]))


def test_turning_leans_into_the_turn_clips(library):
    ctrl = blend_controller(library)
    names = (library.roles["turn_left"], library.roles["turn_right"])
    left, right = [], []
    for k in range(int(5 * 60)):
        ctrl.step(Input((0, 1)) if k < 120 else Input((1, 0)))      # +Z, then a 90 deg left turn
        if k >= 120:
            left.append(ctrl.blend_weights[names[0]])
            right.append(ctrl.blend_weights[names[1]])
    turning = slice(0, 30)                                            # the turn's first 0.5 s
    assert max(left[turning]) > 0.3 and max(right[turning]) == 0.0
    assert left[-1] < 0.2 and right[-1] < 0.2                         # straight again: walking
    assert yaw_error(np.array([ctrl.heading]), math.pi / 2)[0] < math.radians(5)


# ---------------------------------------------------------------- issue-4 acceptance on it
@pytest.mark.parametrize("mode", ["overlap", "endpose", "inertialize"])
def test_transitions_into_and_out_of_the_blend_are_continuous(library, mode):
    tr, ctrl = simulate(library, MIXED, mode=mode)
    dt = 1 / 60
    assert np.isfinite(tr["joints"]).all()
    assert {"idle", "locomote"} <= set(tr["state"])
    assert "strafe_left" in set(tr["state"]) or "strafe_left" not in library.roles
    step = np.linalg.norm(np.diff(tr["root_pos"], axis=0), axis=1)
    assert step.max() <= 1.5 * ctrl.store.fastest_speed * dt
    roles = [n for n in ctrl.store.roles.values() if n in library.clips]
    acc = accelerations(tr["joints"], dt)                 # every frame, not only transitions
    assert acc.max() <= 1.5 * source_acceleration(library, roles, 60)
    hips = body_root(ctrl.skeleton)
    src_dy = max(np.abs(np.diff(clip_world(library.clips[n].clip, 60)[:, hips, 1])).max()
                 for n in roles)
    assert np.abs(np.diff(tr["joints"][:, hips, 1])).max() <= 1.5 * src_dy


def test_response_through_the_blend(library):
    tr, ctrl = simulate(library, MIXED)
    t, yaw, v = tr["t"], tr["root_yaw"], speeds(tr)
    assert first_time(t, yaw_error(yaw, math.pi / 2) < math.radians(15), 4.0) < 1.5
    assert first_time(t, yaw_error(yaw, math.pi) < math.radians(15), 9.0) < 2.0
    assert first_time(t, v < 0.05, 15.0) < 1.0                       # stop
    assert tr["state"][int(16.0 * 60)] == "idle"
    assert first_time(t, v > 0.9 * clip_speed(library, "walk"), 1.0) < 1.0   # start
    assert first_time(t, v > 0.95 * clip_speed(library, "run"), 6.0) < 1.5   # walk -> run


def test_straight_walking_stays_on_a_line(library):
    duration, events = sim.parse_script({"duration": 62, "events": [{"t": 0, "move": [0.6, 0.8]}]})
    tr = sim.run(blend_controller(library), duration, events)
    p = tr["root_pos"][120:, [0, 2]] - tr["root_pos"][120, [0, 2]]
    along, lateral = p @ [0.6, 0.8], p @ [-0.8, 0.6]
    assert along[-1] > 60 * 0.95 * clip_speed(library, "walk")
    assert np.abs(lateral).max() < 0.02 * along[-1]


def test_deterministic_and_independent_of_the_step_rate(library):
    a, _ = simulate(library, MIXED)
    b, _ = simulate(library, MIXED)
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    script = {"duration": 10, "events": [
        {"t": 0, "move": [0, 1]}, {"t": 2, "move": [1, 0]}, {"t": 4, "move": [1, 0], "run": True},
        {"t": 5, "move": [0.5, 0], "run": True}, {"t": 6, "move": [-1, -1]},
        {"t": 7.5, "move": [0, 0]}, {"t": 8.5, "move": [0, 1], "run": True}]}
    ends = {hz: simulate(library, script, hz=hz)[0]["root_pos"][-1] for hz in (30, 60, 120)}
    assert np.linalg.norm(ends[30] - ends[60]) < 0.02
    assert np.linalg.norm(ends[120] - ends[60]) < 0.02


def test_queue_from_the_blend_plays_the_clip_and_resumes():
    library = ClipLibrary.builtin()
    ctrl = blend_controller(library)
    states, joints = [], []
    for k in range(int(7 * 60)):
        if k == 120:
            ctrl.queue("walk_turn_left")
        ctrl.step(Input((0, 1)))
        states.append(ctrl.state)
        joints.append(ctrl.pose.positions)
    assert states[119] == "locomote" and "queue" in states and states[-1] == "locomote"
    acc = accelerations(np.array(joints), 1 / 60)
    assert acc.max() <= 1.5 * source_acceleration(library, member_clips(library) + ["idle"], 60)


def test_simulate_cli_takes_the_blend_machine(tmp_path):
    script = tmp_path / "s.json"
    script.write_text(json.dumps({"duration": 3, "events": [
        {"t": 0, "move": [0, 1]}, {"t": 1.5, "move": [0, 0.7], "run": True}]}))
    out = tmp_path / "t.npz"
    assert main(["simulate", "--script", str(script), "--out", str(out),
                 "--machine", str(BLEND_PATH), "--no-footlock"]) == 0
    z = np.load(out)
    assert z["state"][-1] == "locomote"
    assert any("walk+run" in c for c in z["clips"])         # the blend's members, mid-change
    assert np.allclose(z["weights"].sum(1), 1.0)


# ---------------------------------------------------------------- machine file and libraries
BAD = [
    (lambda s: s.update(blend_space=[]), "blend_space"),
    (lambda s: s["blend_space"].update(clips=["walk"]), "blend_space.clips"),
    (lambda s: s["blend_space"].update(clips="walk"), "blend_space.clips"),
    (lambda s: s["blend_space"].update(clips=["walk", ""]), "blend_space.clips[1]"),
    (lambda s: s["blend_space"].update(clips=["walk", "run", "walk"]), "blend_space.clips[2]"),
    (lambda s: s["blend_space"].pop("clips"), "blend_space.clips"),
    (lambda s: s["blend_space"].update(params=[]), "blend_space.params"),
    (lambda s: s["blend_space"].update(params=["speed", "height"]), "blend_space.params[1]"),
    (lambda s: s["blend_space"].update(params=["speed", "speed"]), "blend_space.params[1]"),
    (lambda s: s["blend_space"].update(halflife=0), "blend_space.halflife"),
    (lambda s: s["blend_space"].update(halflife="slow"), "blend_space.halflife"),
    (lambda s: s["blend_space"].update(sync="feet"), "blend_space.sync"),
    (lambda s: s["blend_space"].update(weights=[0.5, 0.5]), "blend_space.weights"),
    (lambda s: s.update(role="walk"), ""),            # a state plays one thing
]


@pytest.mark.parametrize("edit,field", BAD, ids=[f or "two sources" for _, f in BAD])
def test_bad_blend_space_entries_name_the_field(edit, field):
    data = copy.deepcopy(BLEND)
    edit(data["states"]["locomote"])
    with pytest.raises(LocomotionError) as e:
        Machine.from_dict(data)
    assert e.value.where == "machine:states.locomote" + (f".{field}" if field else "")


def test_the_blend_machine_loads():
    m = Machine.load(BLEND_PATH)
    spec = m.states["locomote"].blend
    assert spec.clips == MEMBERS and spec.params == ("speed", "turn_rate")
    assert m.states["walk"].blend is None and m.initial == "idle"


def _without(library, *roles):
    names = {library.roles[r] for r in roles}
    return ClipLibrary(library.skeleton, [c for c in library if c.name not in names])


def test_missing_members_degrade():
    library = ClipLibrary.builtin()
    # no turn clips: a speed-only space (turn_rate spans nothing), still tracking the speed
    ctrl = blend_controller(_without(library, "turn_left", "turn_right"))
    assert ctrl.sources["locomote"].axes == ("speed",)
    roots = []
    for _ in range(240):
        ctrl.step(Input((0, 0.7), run=True))
        roots.append(ctrl.root_position)
    assert ctrl.state == "locomote"
    v = np.linalg.norm(roots[-1] - roots[-61])            # metres over the last second
    assert v == pytest.approx(0.7 * clip_speed(library, "run"), rel=0.05)
    # only a walk left: the blend is unavailable and the machine falls through to "walk"
    ctrl = blend_controller(_without(library, "run", "turn_left", "turn_right"))
    assert "locomote" not in ctrl.sources
    for _ in range(120):
        ctrl.step(Input((0, 1)))
    assert ctrl.state == "walk"


def test_members_that_are_the_same_clip_are_an_error_naming_the_field():
    library = ClipLibrary.builtin()
    twin = dataclasses.replace(library.get("walk"), name="walk_twin", role=None)
    lib = ClipLibrary(library.skeleton, list(library) + [twin])
    data = copy.deepcopy(BLEND)
    data["states"]["locomote"]["blend_space"]["clips"] = ["walk", "walk_twin", "run", "turn_left"]
    with pytest.raises(LocomotionError) as e:
        Controller(lib, machine=Machine.from_dict(data))
    assert e.value.where == "states.locomote.blend_space.clips"

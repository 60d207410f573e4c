"""The embedding API: fixed steps with an accumulator, the render pose, readable state,
events, the clip queue, input validation, facing-locked strafing and missing roles."""
import math

import numpy as np
import pytest

from locomotion import ClipLibrary, Controller, Input
from locomotion.control.controller import MAX_STEPS_PER_UPDATE, WorldPose
from locomotion.errors import LocomotionError


@pytest.fixture
def ctrl(library):
    return Controller(library, hz=60)


def test_update_runs_whole_steps_and_interpolates_the_leftover(ctrl):
    J = ctrl.skeleton.num_joints
    pose = ctrl.update(0.01, Input((0, 1)))
    assert ctrl.steps == 0 and isinstance(pose, WorldPose)
    assert pose.positions.shape == (J, 3) and pose.rotations.shape == (J, 4)
    for _ in range(30):
        ctrl.update(0.01, Input((0, 1)))
    assert ctrl.steps == int(0.31 * 60 + 1e-9)
    prev, last = ctrl.render_pose(0.0).positions, ctrl.pose.positions
    alpha = ctrl.accumulator / ctrl.dt
    pose = ctrl.update(0.0)
    assert np.allclose(pose.positions, (1 - alpha) * prev + alpha * last)
    assert np.allclose(np.linalg.norm(pose.rotations, axis=1), 1.0)


def test_update_caps_the_steps_of_a_long_frame(ctrl):
    ctrl.update(2.0, Input((0, 1)))
    assert ctrl.steps == MAX_STEPS_PER_UPDATE
    assert ctrl.accumulator <= ctrl.dt
    ctrl.update(ctrl.dt * 0.5)
    assert ctrl.steps <= MAX_STEPS_PER_UPDATE + 1


def test_readable_state_while_walking(ctrl):
    for _ in range(120):
        ctrl.step(Input((0, 1)))
    assert ctrl.state == "walk"
    assert ctrl.time == pytest.approx(2.0)
    p = ctrl.root_position
    assert p.shape == (3,) and p[1] == 0.0 and p[2] > 1.5 and abs(p[0]) < 0.05
    assert abs(ctrl.heading) < math.radians(5)
    clips = ctrl.active_clips
    assert sum(w for _, _, w in clips) == pytest.approx(1.0)
    assert all(0.0 <= t <= ctrl.library.clips[n].clip.duration for n, t, _ in clips)
    assert len(ctrl.contacts) == 2 and all(isinstance(c, bool) for c in ctrl.contacts)
    # the pose stands on the floor around the root
    pos = ctrl.pose.positions
    assert pos[:, 1].min() > -0.05 and pos[:, 1].max() > 1.4
    assert np.linalg.norm(pos[:, [0, 2]] - p[[0, 2]], axis=1).max() < 1.0


def test_events_report_state_changes_and_alternating_footsteps(ctrl):
    states, steps = [], []
    ctrl.on("state", lambda old, new, t: states.append((old, new, t)))
    ctrl.on("footstep", lambda foot, pos, t: steps.append((foot, pos, t)))
    for k in range(360):
        ctrl.step(Input((0, 1)) if k < 180 else Input())
    # the built-in clips start and stop with their one-shots (issue 15), then idle
    assert states[0][:2] == ("idle", "start_walk") and states[1][1] == "walk"
    assert states[-2][1] == "stop_walk" and states[-1][1] == "idle"
    feet = [f for f, _, _ in steps]
    assert len(feet) >= 5 and all(a != b for a, b in zip(feet, feet[1:]))
    ankles = np.array([p for _, p, _ in steps])
    assert ankles[:, 1].max() < 0.25                 # planted: near the floor
    left = np.array([p[0] for f, p, _ in steps if f == "left"])
    right = np.array([p[0] for f, p, _ in steps if f == "right"])
    assert left.mean() > right.mean()                # facing +Z the left foot is at +X
    with pytest.raises(LocomotionError):
        ctrl.on("jump", print)


def test_queue_plays_clips_in_order_then_resumes(ctrl, library):
    with pytest.raises(LocomotionError) as e:
        ctrl.queue("somersault")
    assert e.value.where == "queue"
    seen = []
    ctrl.queue("walk_turn_left")
    ctrl.queue("turn_left")           # a role works too
    for _ in range(int(6 * 60)):
        ctrl.step(Input())
        seen.append((ctrl.state, tuple(n for n, _, _ in ctrl.active_clips)))
    states = [s for s, _ in seen]
    assert "queue" in states and states[-1] == "idle"
    played = {c for _, cs in seen for c in cs}
    assert "walk_turn_left" in played
    # two turn cycles at 45 deg/s turned the character left by roughly their length
    turn = library.get("walk_turn_left")
    assert ctrl.heading > 0.5 * turn.ann.turn_rate * turn.clip.duration


def test_input_is_validated_and_clamped():
    assert Input((3, 4)).move == pytest.approx((0.6, 0.8))
    assert Input((0.3, 0)).magnitude == pytest.approx(0.3)
    for bad in [("a", 1), (1,), (math.nan, 0)]:
        with pytest.raises(LocomotionError) as e:
            Input(bad)
        assert e.value.where.startswith("move")     # "move" or "move[k]"
    with pytest.raises(LocomotionError):
        Input((0, 1), facing=math.inf)


def test_bad_construction_arguments_are_named(library):
    with pytest.raises(LocomotionError) as e:
        Controller(library, hz=0)
    assert e.value.where == "hz"
    c = Controller(library)
    with pytest.raises(LocomotionError) as e:
        c.update(-1.0)
    assert e.value.where == "dt"


def test_facing_lock_strafes_and_keeps_the_heading(ctrl):
    for _ in range(180):
        ctrl.step(Input((1, 0), facing=0.0))
    assert ctrl.state == "strafe_left"
    assert abs(ctrl.heading) < math.radians(5)
    assert ctrl.root_position[0] > 1.0 and abs(ctrl.root_position[2]) < 0.2


def test_without_strafe_clips_a_sideways_input_turns_and_walks(library):
    lib = ClipLibrary(library.skeleton, [c for c in library if "strafe" not in c.name])
    assert "strafe_left" not in lib.roles
    c = Controller(lib)
    states = set()
    for _ in range(240):
        c.step(Input((1, 0), facing=0.0))
        states.add(c.state)
    assert not any(s.startswith("strafe") for s in states)
    assert c.state == "walk"
    assert abs(c.heading - math.pi / 2) < math.radians(10)   # turned towards +X
    assert c.root_position[0] > 2.0


def test_without_a_walk_no_clip_ends_into_a_freeze(library):
    """No walk: start_walk and the turns on the spot would end with nowhere to go on (their
    clip_done leads to walk) and freeze there while the stick is held; they are dropped, so
    the character stands, and runs when asked."""
    lib = ClipLibrary(library.skeleton, [c for c in library if c.name != "walk"])
    c = Controller(lib)
    states = set()
    for _ in range(300):
        c.step(Input((0, 1)))
        states.add(c.state)
    assert states == {"idle"}
    for _ in range(120):
        c.step(Input((0, 1), run=True))
    assert c.state == "run" and c.root_velocity[2] > 2.0
    with_walk = Controller(library)
    for _ in range(120):
        with_walk.step(Input((0, 1)))
    assert with_walk.state in ("start_walk", "walk")


def test_reset_starts_over(ctrl):
    for _ in range(60):
        ctrl.step(Input((0, 1)))
    ctrl.reset(position=(1.0, 5.0, 2.0), heading=1.0)
    assert ctrl.state == "idle" and ctrl.steps == 0
    assert np.allclose(ctrl.root_position, (1.0, 0.0, 2.0)) and ctrl.heading == 1.0


def _entered(c, inp, state, steps):
    """Step `c` with `inp` until `state` starts; seconds spent in the state before it."""
    before, since = c.state, c.time
    for _ in range(steps):
        c.step(inp)
        if c.state != before:
            if c.state == state:
                return c.time - since
            before, since = c.state, c.time - c.dt
    raise AssertionError(f"never entered {state}")


@pytest.mark.parametrize("min_time", [0.25, 1.0])
def test_min_time_holds_the_state_that_long(library, min_time):
    """walk -> run waits until walk has lasted min_time: run is held from the start."""
    from locomotion.control.machine import Machine
    m = Machine.from_dict({
        "initial": "idle",
        "states": {"idle": {"role": "idle"}, "walk": {"role": "walk"}, "run": {"role": "run"}},
        "transitions": [
            {"from": "*", "to": "idle", "when": ["!moving"]},
            {"from": "idle", "to": "walk", "when": []},
            {"from": "walk", "to": "run", "when": ["run"], "min_time": min_time},
        ]})
    c = Controller(library, hz=60, machine=m)
    go = Input((0, 1), run=True)
    _entered(c, go, "walk", 30)
    lasted = _entered(c, go, "run", 120)
    assert min_time <= lasted + 1e-9 <= min_time + 2 * c.dt, lasted


@pytest.mark.parametrize("side,move", [("left", (1.0, 0.0)), ("right", (-1.0, 0.0))])
def test_a_sideways_input_plays_the_turn_of_its_side(ctrl, library, side, move):
    """Walking along +Z, a move towards +X (positive yaw: the character's left) plays the
    turn_left clip; towards -X turn_right; never the other one."""
    for _ in range(90):
        ctrl.step(Input((0, 1)))
    assert ctrl.state == "walk"
    seen, playing = [], []
    for _ in range(60):
        ctrl.step(Input(move))
        seen.append(ctrl.state)
        playing.append([n for n, _, _ in ctrl.active_clips])
    other = "turn_right" if side == "left" else "turn_left"
    assert f"turn_{side}" in seen and other not in seen, seen
    k = seen.index(f"turn_{side}")
    assert k < 20, seen                          # the turn starts promptly
    clip = library.roles[f"turn_{side}"]
    assert clip in playing[k] and library.roles[other] not in sum(playing, [])

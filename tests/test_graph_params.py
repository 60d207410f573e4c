"""Issue 14, parameters and one-shots: the machine's own parameters and triggers, one-shot
states, play / cancel from code, the built-in jump and crouch walk; a Crowd with
per-character parameters is its characters stepped alone, bit for bit."""
import json

import numpy as np
import pytest

from control_metrics import accelerations, source_acceleration
from locomotion import Controller, Crowd, Input
from locomotion.control.machine import DEFAULT_PATH, Machine
from locomotion.errors import LocomotionError

HZ = 60
WALK = Input(move=(0.0, 1.0))
# the clips every earlier built-in role had before the jump and the crouch walk came
EARLIER_ROLES = {"idle": "idle", "walk": "walk", "run": "run", "turn_left": "walk_turn_left",
                 "turn_right": "walk_turn_right", "walk_back": "walk_back",
                 "strafe_left": "strafe_left", "strafe_right": "strafe_right"}


def _machine(**changes):
    data = json.loads(DEFAULT_PATH.read_text())
    data.update(changes)
    return data


def _run(ctrl, steps, inp=WALK):
    """(states, world positions (T, J, 3), weights of slot 1) over the steps."""
    states, pos = [], []
    for _ in range(steps):
        ctrl.step(inp)
        states.append(ctrl.state)
        pos.append(ctrl.pose.positions.copy())
    return states, np.array(pos)


def _ratio(library, pos, names):
    return accelerations(pos, 1.0 / HZ).max() / source_acceleration(library, names, HZ)


def _clip(ctrl):
    s = ctrl.crowd.s
    return ctrl.crowd.store.infos[int(s.slot_clip[0, 0])].name


# ---------------------------------------------------------------- the built-in clips
def test_new_clips_have_their_roles_and_earlier_roles_keep_their_clips(library):
    for role, name in EARLIER_ROLES.items():
        assert library.roles[role] == name, role
    assert library.roles["jump"] == "jump" and library.roles["crouch_walk"] == "crouch_walk"
    jump = library.clips["jump"]
    feet = jump.ann.contacts
    assert not feet.all(1).all() and (~feet.any(1)).sum() * jump.clip.frame_time > 0.25


def test_jump_feet_leave_the_ground_in_flight_and_crouch_walk_is_lower(library):
    from locomotion.kernels.fk import fk_into
    jump = library.clips["jump"].clip
    pos = jump.global_positions()
    sk = jump.skeleton
    feet = [sk.index("LeftFoot"), sk.index("RightFoot")]
    off = ~library.clips["jump"].ann.contacts.any(1)
    assert (pos[off][:, feet, 1].min() > pos[0, feet, 1].max() + 0.02)
    hips = lambda n: library.clips[n].clip.global_positions()[:, 0, 1].mean()
    assert hips("crouch_walk") < hips("walk") - 0.06
    # same stride timing: the crouch walk syncs with the walk
    assert library.clips["crouch_walk"].ann.cadence == pytest.approx(
        library.clips["walk"].ann.cadence, rel=0.02)


# ---------------------------------------------------------------- parameters and triggers
def test_crouch_switches_walk_and_crouch_walk_at_the_next_foot_plant(library):
    ctrl = Controller(library, hz=HZ)
    states, p0 = _run(ctrl, 120)
    assert states[-1] == "walk"
    walk = library.clips["walk"]
    c = walk.ann.contacts
    plants = [(np.flatnonzero(c[1:, f] & ~c[:-1, f]) + 1) * walk.clip.frame_time
              for f in (0, 1)]
    plants = np.concatenate(plants)
    b, e = walk.ann.cycle[:2]
    ctrl.set("crouch", True)
    times, states, p1 = [], [], []
    for _ in range(90):
        times.append(float(ctrl.crowd.s.slot_time[0, 0]))     # the walk's clock
        ctrl.step(WALK)
        states.append(ctrl.state)
        p1.append(ctrl.pose.positions.copy())
    k = states.index("crouch_walk")
    # not at once: the step after the walk's clock passed one of its foot plants (entered
    # from the start at the start's phase, the walk's clock need not fall on its frames)
    t1 = times[k] + 1 / HZ      # the walk's clock at the end of the switching step
    wrapped = lambda t: b + (t - b) % (e - b)  # noqa: E731
    assert any(abs(wrapped(t1) - wrapped(p)) <= 2.0 / HZ + 1e-6 for p in plants), (t1, plants)
    assert k < 0.6 * HZ
    ctrl.set("crouch", False)
    states, p2 = _run(ctrl, 90)
    assert states[-1] == "walk" and states[0] == "crouch_walk"
    pos = np.concatenate([p0, np.array(p1), p2])
    assert _ratio(library, pos, ["walk", "crouch_walk"]) <= 1.5


def test_jump_from_a_walk_starts_within_a_step_lands_and_walks_on(library):
    ctrl = Controller(library, hz=HZ)
    _, p0 = _run(ctrl, 120)
    ctrl.trigger("jump")
    states, p1 = _run(ctrl, 150)
    assert states[0] == "jump" and _clip(ctrl) in ("walk", "jump")
    assert ctrl.parameter("jump") is False          # consumed
    assert states[-1] == "walk" and "walk" in states[states.index("jump"):]
    n_jump = sum(1 for a, b in zip(states, states[1:]) if b == "jump" and a != "jump")
    assert n_jump == 0 and states.count("jump") < 1.3 * HZ     # once: the trigger is gone
    # it flew: the feet left the ground together, and came down
    sk = library.clips["walk"].clip.skeleton
    feet = [sk.index("LeftFoot"), sk.index("RightFoot")]
    ground = p0[:, feet, 1].min()
    assert p1[:, feet, 1].min(1).max() > ground + 0.15
    assert p1[-1, feet, 1].min() < ground + 0.05
    pos = np.concatenate([p0, p1])
    assert _ratio(library, pos, ["walk", "jump"]) <= 1.5


def test_a_trigger_no_transition_takes_is_dropped_at_the_end_of_the_step(library):
    ctrl = Controller(library, hz=HZ)
    _run(ctrl, 30, Input())
    m = _machine()
    ctrl.trigger("jump")          # from idle the jump is taken
    ctrl.step(Input())
    assert ctrl.state == "jump" and ctrl.parameter("jump") is False
    # a machine whose jump needs moving: a trigger while idle is dropped, not kept
    m["transitions"][0]["when"] = ["jump", "moving"]
    ctrl = Controller(library, hz=HZ, machine=Machine.from_dict(m))
    _run(ctrl, 30, Input())
    ctrl.trigger("jump")
    ctrl.step(Input())
    assert ctrl.state == "idle" and ctrl.parameter("jump") is False
    states, _ = _run(ctrl, 30)
    assert "jump" not in states


def test_comparisons_and_negations_decide(library):
    m = _machine(parameters={"aim": {"type": "float", "default": 0}, "crouch": {"type": "bool"},
                             "jump": {"type": "trigger"}})
    m["transitions"] = [t for t in m["transitions"] if "crouch" not in str(t["when"])]
    m["transitions"].insert(0, {"from": "walk", "to": "crouch_walk", "when": ["aim > 0.5"]})
    m["transitions"].insert(1, {"from": "crouch_walk", "to": "walk", "when": ["!crouch",
                                                                             "aim <= 0.5"]})
    ctrl = Controller(library, hz=HZ, machine=Machine.from_dict(m))
    states, _ = _run(ctrl, 90)      # the start (a one-shot) hands over to the walk
    assert states[-1] == "walk"
    ctrl.set("aim", 0.7)
    states, _ = _run(ctrl, 5)
    assert states[0] == "crouch_walk"
    ctrl.set("aim", 0.5)
    states, _ = _run(ctrl, 5)
    assert states[0] == "walk"


def test_machine_validation_names_the_field():
    def refused(data, field):
        with pytest.raises(LocomotionError) as e:
            Machine.from_dict(data)
        assert field in str(e.value), str(e.value)
        return str(e.value)

    m = _machine()
    m["transitions"][0]["when"] = ["jumpp"]
    assert "jumpp" in refused(m, "transitions[0].when[0]")
    m = _machine()
    m["transitions"][0]["when"] = ["speed > 2"]
    assert "unknown parameter 'speed'" in refused(m, "transitions[0].when[0]")
    m["transitions"][0]["when"] = ["crouch > 1; import os"]
    refused(m, "transitions[0].when[0]")
    m["transitions"][0]["when"] = ["jump > 0"]
    assert "trigger" in refused(m, "transitions[0].when[0]")
    refused(_machine(parameters={"run": {"type": "bool"}}), "parameters.run")
    refused(_machine(parameters={"moving": {"type": "float"}}), "parameters.moving")
    refused(_machine(parameters={"x": {"type": "int"}}), "parameters.x.type")
    refused(_machine(parameters={"x": {"type": "bool", "default": 1}}), "parameters.x.default")
    refused(_machine(parameters={"x": {"type": "float", "default": "a"}}), "parameters.x.default")
    m = _machine()
    m["states"]["jump"]["then"] = "nowhere"
    refused(m, "states.jump.then")
    m = _machine()
    m["states"]["walk"]["then"] = "idle"
    refused(m, "states.walk.then")
    m = _machine()
    m["states"]["queue"] = {"role": "walk"}
    refused(m, "states.queue")


def test_set_and_trigger_check_their_arguments(library):
    ctrl = Controller(library, hz=HZ)
    for call, field in ((lambda: ctrl.set("nope", True), "parameter"),
                        (lambda: ctrl.set("crouch", 1.5), "crouch"),
                        (lambda: ctrl.set("jump", True), "jump"),
                        (lambda: ctrl.trigger("crouch"), "crouch")):
        with pytest.raises(LocomotionError) as e:
            call()
        assert field in str(e.value)


# ---------------------------------------------------------------- one-shots from code
def test_play_interrupts_within_a_step_and_cancel_returns_without_a_pop(library):
    ctrl = Controller(library, hz=HZ)
    _, p0 = _run(ctrl, 100)
    ends = []
    ctrl.on("clip_end", lambda clip, time: ends.append(clip))
    ctrl.play("jump", fade=0.2)
    states, p1 = _run(ctrl, 1)
    assert states[0] == "queue"
    assert "jump" in [c[0] for c in ctrl.active_clips]
    states, p2 = _run(ctrl, 150)
    assert states[-1] == "walk" and "jump" in ends
    assert _ratio(library, np.concatenate([p0, p1, p2]), ["walk", "jump"]) <= 1.5
    # cancel mid-clip: back to the machine's state, with a transition (at the same phase)
    for clip, steps in (("jump", 10), ("run", 20)):
        ctrl.play(clip, fade=0.2)
        ctrl.queue("idle")
        _, p3 = _run(ctrl, steps)
        assert ctrl.state == "queue" and clip in [c[0] for c in ctrl.active_clips]
        ctrl.cancel()
        states, p4 = _run(ctrl, 60)
        assert set(states) == {"walk"} and ctrl.queued == []
        assert "walk" in [c[0] for c in ctrl.active_clips]
        _, p5 = _run(ctrl, 60)
        assert _ratio(library, np.concatenate([p3, p4, p5]), ["walk", clip]) <= 1.5


def test_queue_still_waits_for_the_blend_window(library):
    ctrl = Controller(library, hz=HZ)
    _run(ctrl, 30, Input())
    ctrl.queue("walk")
    states, _ = _run(ctrl, 5, Input())
    assert states == ["idle"] * 5 or states[0] == "idle"


# ---------------------------------------------------------------- crowds
def test_a_crowd_with_per_character_parameters_is_its_controllers_bit_for_bit(library):
    N, steps = 64, 300
    rng = np.random.default_rng(3)
    move = np.zeros((steps, N, 2))
    move[:, :, 1] = np.where(rng.uniform(size=N) < 0.8, 0.999, 0.0)[None]
    crouch = rng.uniform(size=(steps // 60 + 1, N)) < 0.5
    jumps = {(int(rng.integers(10, steps - 10)), i) for i in range(N) if rng.uniform() < 0.6}
    plays = {(int(rng.integers(10, steps - 10)), i) for i in range(N) if rng.uniform() < 0.3}
    cancels = {(k + 12, i) for k, i in plays if rng.uniform() < 0.5}
    crowd = Crowd(library, N, hz=HZ)
    out = []
    run = np.zeros(N, bool)
    for k in range(steps):
        if k % 60 == 0:
            crowd.set(slice(None), "crouch", crouch[k // 60])
        for kk, i in jumps | plays | cancels:
            if kk == k:
                if (k, i) in jumps:
                    crowd.trigger(i, "jump")
                if (k, i) in plays:
                    crowd.play(i, "jump", fade=0.15)
                if (k, i) in cancels:
                    crowd.cancel(i)
        crowd.step(move[k], run)
        out.append((crowd.positions.copy(), crowd.state.copy()))
    seen = set()
    for i in range(N):
        ctrl = Controller(library, hz=HZ)
        for k in range(steps):
            if k % 60 == 0:
                ctrl.set("crouch", bool(crouch[k // 60, i]))
            if (k, i) in jumps:
                ctrl.trigger("jump")
            if (k, i) in plays:
                ctrl.play("jump", fade=0.15)
            if (k, i) in cancels:
                ctrl.cancel()
            ctrl.step(Input(tuple(move[k, i])))
            assert np.array_equal(ctrl.pose.positions, out[k][0][i]), (i, k)
            assert ctrl.state == crowd.state_names[out[k][1][i]], (i, k)
            seen.add(ctrl.state)
    assert {"walk", "crouch_walk", "jump", "queue", "idle"} <= seen


def test_parameters_and_triggers_are_in_the_snapshot(library):
    crowd = Crowd(library, 2, hz=HZ)
    crowd.set(0, "crouch", True)
    crowd.trigger(1, "jump")
    data = crowd.save()
    other = Crowd(library, 2, hz=HZ)
    other.restore(data)
    assert list(other.parameter("crouch")) == [True, False]
    assert list(other.parameter("jump")) == [False, True]
    go = np.tile([0.0, 1.0], (2, 1))
    for c in (crowd, other):
        for _ in range(30):
            c.step(go, np.zeros(2, bool))
    assert np.array_equal(crowd.positions, other.positions)
    assert crowd.state_names[other.state[1]] == "jump"


def test_a_clip_played_over_a_one_shot_does_not_resume_the_one_shot(library):
    ctrl = Controller(library, hz=HZ)
    _run(ctrl, 60)
    ctrl.trigger("jump")
    _run(ctrl, 10)
    assert ctrl.state == "jump"
    ctrl.play("run", fade=0.2)
    states, _ = _run(ctrl, 150)
    assert states[0] == "queue" and states[-1] == "walk"
    assert "jump" not in states


def test_a_state_naming_a_clip_plays_it_once_then_its_next_state(library):
    m = _machine()
    m["parameters"]["hop"] = {"type": "trigger"}
    m["states"]["hop"] = {"clip": "jump", "loop": False, "then": "run"}
    m["transitions"].insert(0, {"from": "walk", "to": "hop", "when": ["hop"]})
    ctrl = Controller(library, hz=HZ, machine=Machine.from_dict(m))
    ends = []
    ctrl.on("clip_end", lambda clip, time: ends.append((clip, time)))
    _run(ctrl, 90)
    ctrl.trigger("hop")
    states, _ = _run(ctrl, 2)
    assert states == ["hop", "hop"]
    states, _ = _run(ctrl, 120, Input(move=(0.0, 1.0)))
    k = states.index("run")          # "then", though the input asks for a walk
    jump = library.clips["jump"].ann
    # at the clip's blend window (the clip ran k + 2 steps from its begin), within a step
    assert abs((k + 2) / HZ - jump.blend["blend_begin"]) <= 1.5 / HZ
    assert [c for c, _ in ends] == ["start_walk", "jump"]    # the start is a one-shot too

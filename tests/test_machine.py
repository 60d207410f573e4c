"""State machine as data: the default file, validation naming the field, rule priority."""
import copy
import json
import math

import pytest

from locomotion.control.machine import CONDITIONS, DEFAULT_PATH, Machine
from locomotion.errors import LocomotionError
from locomotion.synth import STARTS_STOPS

DEFAULT = json.loads(DEFAULT_PATH.read_text())


def conds(**on):
    c = {name: False for name in CONDITIONS}
    c.update(on)
    return c


def test_default_machine_loads_with_every_role_and_mode():
    m = Machine.default()
    assert m.initial == "idle"
    turns = {f"turn_in_place_{s}_{a}" for s in ("left", "right") for a in (90, 180)}
    assert set(m.states) == {"idle", "walk", "run", "turn_left", "turn_right", "walk_back",
                             "strafe_left", "strafe_right", "strafe_forward", "crouch_walk",
                             "jump"} | turns | set(STARTS_STOPS)
    # the jump, the turns on the spot, starts and stops begin inertialized (at once, from any
    # pose: a turn's heading follows its clip from the first step; a start or stop is entered
    # at the gait's phase, so nothing is left to blend); everything else crossfades
    once = turns | {"jump"} | set(STARTS_STOPS)
    assert {t.mode for t in m.transitions if t.target not in once} == {"overlap"}
    assert {t.mode for t in m.transitions if t.target in STARTS_STOPS} == {"inertialize"}
    assert m.steering.max_turn_rate == pytest.approx(math.radians(200.0))
    # defaults are inherited, per-transition fields override them
    stop = next(t for t in m.transitions if t.sources == ("*",) and t.target == "idle")
    assert (stop.target, stop.sync, stop.duration, stop.curve) == ("idle", "foot", 0.3, "smooth")
    assert m.queue.sync == "window" and m.queue.duration == "window"


BAD = [
    (lambda d: d.update(extra=1), "machine.extra"),
    (lambda d: d.update(initial="fly"), "machine:initial"),
    (lambda d: d["defaults"].update(mode="teleport"), "machine:defaults.mode"),
    (lambda d: d["defaults"].update(curve="cubic"), "machine:defaults.curve"),
    (lambda d: d["defaults"].update(duration=-0.1), "machine:defaults.duration"),
    (lambda d: d["loop"].update(halflife=0), "machine:loop.halflife"),
    (lambda d: d["states"]["walk"].update(clip="x"), "machine:states.walk"),
    (lambda d: d["states"]["walk"].update(role="moonwalk"), "machine:states.walk.role"),
    (lambda d: d["states"]["idle"].update(steer="wherever"), "machine:states.idle.steer"),
    (lambda d: d["transitions"][2].update(to="swim"), "machine:transitions[2].to"),
    (lambda d: d["transitions"][10].update({"from": ["walk", "crawl"]}), "machine:transitions[10].from[1]"),
    (lambda d: d["transitions"][1].update(when=["run", "sprint"]), "machine:transitions[1].when[1]"),
    (lambda d: d["transitions"][1].update(when="run"), "machine:transitions[1].when"),
    (lambda d: d["transitions"][3].update(sync="later"), "machine:transitions[3].sync"),
    (lambda d: d["transitions"][3].update(min_time="soon"), "machine:transitions[3].min_time"),
    (lambda d: d["transitions"][3].update(speed=2), "machine:transitions[3].speed"),
    (lambda d: d["steering"].update(max_turn_rate_deg=0), "machine:steering.max_turn_rate_deg"),
    (lambda d: d["steering"].update(turn_exit_deg=90), "machine:steering.turn_exit_deg"),
    (lambda d: d.update(transitions={}), "machine:transitions"),
    (lambda d: d.update(states={}), "machine:states"),
]


@pytest.mark.parametrize("edit,field", BAD, ids=[f for _, f in BAD])
def test_each_bad_field_is_named(edit, field):
    data = copy.deepcopy(DEFAULT)
    edit(data)
    with pytest.raises(LocomotionError) as e:
        Machine.from_dict(data)
    assert e.value.where == field


def test_json_syntax_error_names_file_and_line(tmp_path):
    p = tmp_path / "m.json"
    p.write_text('{\n  "initial": "idle",\n  "states": {,\n}')
    with pytest.raises(LocomotionError) as e:
        Machine.load(p)
    assert e.value.where == f"{p}:3"


def test_first_matching_rule_wins_and_a_rule_to_the_current_state_means_stay():
    m = Machine.default()
    every = lambda name: True
    earlier = lambda name: name not in STARTS_STOPS     # a library without starts and stops
    t = m.choose("idle", conds(moving=True, run=True), 0.0, earlier)
    assert t.target == "run" and t.sync == "none"
    assert m.choose("idle", conds(moving=True, run=True), 0.0, every).target == "start_run"
    # running with run held: the "* -> run" rule leads to the current state, so stay
    assert m.choose("run", conds(moving=True, run=True), 5.0, every) is None
    # stop beats everything
    assert m.choose("run", conds(run=True), 5.0, earlier).target == "idle"
    assert m.choose("run", conds(run=True), 5.0, every).target == "stop_run"
    # turn rules need the state to have lasted min_time
    assert m.choose("walk", conds(moving=True, turn_left=True), 0.1, every) is None
    assert m.choose("walk", conds(moving=True, turn_left=True), 0.3, every).target == "turn_left"


def test_missing_roles_fall_through_to_the_next_rule():
    m = Machine.default()
    no_strafe = lambda name: not name.startswith("strafe")
    c = conds(moving=True, facing_locked=True, move_left=True)
    assert m.choose("idle", c, 0.0, lambda n: True).target == "strafe_left"
    # without strafe clips the character just walks (and steering turns it)
    assert m.choose("idle", c, 0.0, no_strafe).target == "walk"
    no_turns = lambda name: not name.startswith("turn")
    assert m.choose("walk", conds(moving=True, turn_left=True), 1.0, no_turns) is None


def test_with_mode_sets_every_transition_and_keeps_endpose_loops_crossfaded():
    m = Machine.default()
    for mode in ("overlap", "endpose", "inertialize"):
        mm = m.with_mode(mode)
        assert {t.mode for t in mm.transitions} == {mode}
        assert mm.queue.mode == mode
    assert m.with_mode("inertialize").loop.mode == "inertialize"
    assert m.with_mode("endpose").loop.mode == "overlap"
    with pytest.raises(LocomotionError) as e:
        m.with_mode("snap")
    assert e.value.where == "transition"

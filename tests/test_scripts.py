"""Deterministic simulate scripts: the transition stress script and the random soak script."""
import json
import math

import numpy as np
import pytest

from locomotion import ClipLibrary, Controller
from locomotion.control import scripts as S
from locomotion.control import simulate as sim
from locomotion.errors import LocomotionError


def heading(e):
    return math.atan2(*e["move"])


def test_stress_script_is_bit_identical_per_seed_and_simulate_accepts_it():
    a, b = S.transition_stress_script(60, 7), S.transition_stress_script(60, 7)
    assert json.dumps(a) == json.dumps(b)
    assert json.dumps(a) != json.dumps(S.transition_stress_script(60, 8))
    assert json.loads(json.dumps(a)) == a
    duration, events = sim.parse_script(a)
    assert duration == 60 and len(events) == len(a["events"])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_stress_script_forces_a_transition_every_1_to_2_s(seed):
    script = S.transition_stress_script(120, seed)
    actions = S.transition_stress_actions(120, seed)
    ev = script["events"]
    assert len(actions) == len(ev) and actions[0] == "walk" and ev[0]["t"] == 0
    gaps = np.diff([e["t"] for e in ev])
    assert gaps.min() >= 1.0 and gaps.max() <= 2.0 and ev[-1]["t"] < 120
    assert set(actions) == set(S.ACTIONS)
    for prev, cur, e0, e1 in zip(actions, actions[1:], ev, ev[1:]):
        assert cur in S.NEXT[prev] and cur != prev
        assert e1["run"] == (cur == "run")
        if cur == "stop":
            assert e1["move"] == [0.0, 0.0]
            continue
        assert math.hypot(*e1["move"]) == pytest.approx(1.0, abs=1e-3)
        if cur.startswith("turn"):
            last = next(e for e in reversed(ev[:ev.index(e1)]) if e["move"] != [0.0, 0.0])
            swing = math.degrees((heading(e1) - heading(last) + math.pi) % (2 * math.pi) - math.pi)
            assert 59.9 <= abs(swing) <= 120.1
            assert (swing > 0) == (cur == "turn_left")     # positive yaw turns left
        elif prev != "stop":
            assert heading(e1) == pytest.approx(heading(e0), abs=1e-3)


def test_stress_script_changes_the_controllers_state_after_every_event():
    script = S.transition_stress_script(40, 0)
    actions = S.transition_stress_actions(40, 0)
    lib = ClipLibrary.builtin()
    tr = sim.run(Controller(lib, hz=60), *sim.parse_script(script))
    state, t = tr["state"], tr["t"]
    # starting and stopping go through the start and stop one-shots (issue 15)
    want = {"walk": {"walk", "start_walk"}, "run": {"run", "start_run"},
            "stop": {"idle", "stop_walk", "stop_run"},
            "turn_left": {"turn_left"}, "turn_right": {"turn_right"}}
    for e, action in zip(script["events"][1:], actions[1:]):
        after = (t > e["t"]) & (t <= e["t"] + 1.0)
        assert want[action] & set(state[after]), (e, action, set(state[after]))


def test_soak_script_random_inputs_every_02_to_3_s():
    a = S.random_soak_script(600, 3)
    assert json.dumps(a) == json.dumps(S.random_soak_script(600, 3))
    assert json.dumps(a) != json.dumps(S.random_soak_script(600, 4))
    ev = a["events"]
    gaps = np.diff([e["t"] for e in ev])
    assert gaps.min() >= 0.2 and gaps.max() <= 3.0 and len(ev) > 300
    mags = np.array([math.hypot(*e["move"]) for e in ev])
    assert mags.max() <= 1.0 + 1e-4
    assert 0.1 < np.mean(mags == 0) < 0.3 and 0.3 - 1e-4 <= mags[mags > 0].min()
    assert 0.35 < np.mean([e["run"] for e in ev]) < 0.65
    angles = np.array([heading(e) for e in ev if e["move"] != [0.0, 0.0]])
    assert np.histogram(angles, bins=4, range=(-math.pi, math.pi))[0].min() > 40
    assert not any("facing" in e for e in ev)
    sim.parse_script(a)


def test_soak_script_with_facing_holds_some_yaws():
    ev = S.random_soak_script(300, 5, facing=True)["events"]
    held = [e for e in ev if "facing" in e]
    assert 0.1 < len(held) / len(ev) < 0.35
    assert all(e["move"] != [0.0, 0.0] and -math.pi <= e["facing"] <= math.pi for e in held)
    sim.parse_script({"duration": 300, "events": ev})


@pytest.mark.parametrize("duration", [0, -1, float("nan"), "10"])
def test_bad_duration_names_the_field(duration):
    for make in (S.transition_stress_script, S.random_soak_script):
        with pytest.raises(LocomotionError) as e:
            make(duration, 0)
        assert e.value.where == "duration"


def test_command_writes_the_script(tmp_path):
    out = tmp_path / "s.json"
    assert S.main(["stress", "--duration", "30", "--seed", "4", "--out", str(out)]) == 0
    assert json.loads(out.read_text()) == S.transition_stress_script(30, 4)
    assert S.main(["soak", "--duration", "30", "--seed", "4", "--facing", "--out", str(out)]) == 0
    assert json.loads(out.read_text()) == S.random_soak_script(30, 4, facing=True)
    bad = tmp_path / "bad.json"
    assert S.main(["soak", "--duration", "0", "--out", str(bad)]) == 2
    assert not bad.exists()

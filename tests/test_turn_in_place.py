"""Turning on the spot and pivots (issue 15): from standing a large turn plays a turn in place
before the walk, a reversal while walking pivots, the side of a turn is the side the body
turns, and libraries without the clips keep the old transitions."""
import math

import numpy as np
import pytest

from locomotion import Controller, Crowd, Input
from locomotion.analysis.roles import TURN_IN_PLACE_ROLES
from locomotion.analysis.skate import library_ground, trace_skate
from locomotion.control import simulate as sim
from locomotion.library import ClipLibrary

from control_metrics import accelerations, source_acceleration, transition_frames, yaw_error

HZ = 60
START = 0.5           # s: the input turns at this time (after standing or walking)


def move_at(deg):
    a = math.radians(deg)
    return [math.sin(a), math.cos(a)]


def run(library, events, duration):
    ctrl = Controller(library, hz=HZ)
    return sim.run(ctrl, *sim.parse_script({"duration": duration, "events": events})), ctrl


def after(tr, t0):
    return tr["t"] >= t0 - 1e-9


def sides(tr, k0):
    """Signs of each step's heading change from step k0 on (steps that turn at all)."""
    d = np.diff(np.unwrap(tr["root_yaw"][k0 - 1:]))
    return np.sign(d[np.abs(d) > 1e-9])


def played(tr, t0):
    """States entered from t0 on, in order."""
    st = tr["state"][after(tr, t0)]
    return [s for i, s in enumerate(st) if i == 0 or st[i - 1] != s]


def no_pop(library, ctrl, tr):
    acc = accelerations(tr["joints"], 1.0 / HZ)
    during = transition_frames(tr, HZ)[1:-1]
    names = [n for n in ctrl.store.roles.values() if n in library.clips]
    return acc[during].max() <= 1.5 * source_acceleration(library, names, HZ)


@pytest.fixture(scope="module")
def without_turns(builtin_library):
    """The built-in clips less the turns on the spot."""
    lib = builtin_library
    return ClipLibrary(lib.skeleton, [c for c in lib.clips.values()
                                      if c.role not in TURN_IN_PLACE_ROLES])


@pytest.mark.parametrize("deg, side, angle", [(90, "left", 90), (-90, "right", 90),
                                              (180, "left", 180), (160, "left", 180),
                                              (-160, "right", 180)])
def test_turning_from_standing_turns_on_the_spot_then_walks(builtin_library, deg, side, angle):
    lib = builtin_library
    tr, ctrl = run(lib, [{"t": 0, "move": [0, 0]}, {"t": START, "move": move_at(deg)}], 2.5)
    assert played(tr, START)[:3] == ["idle", f"turn_in_place_{side}_{angle}", "walk"]
    t, pos = tr["t"], tr["root_pos"][:, [0, 2]]
    walking = np.flatnonzero((tr["state"] == "walk") & after(tr, START))[0]
    k0 = int(START * HZ)
    assert np.linalg.norm(pos[k0:walking + 1] - pos[k0], axis=1).max() < 0.10
    near = np.flatnonzero((yaw_error(tr["root_yaw"], math.radians(deg)) < math.radians(15))
                          & after(tr, START))
    assert t[near[0]] - START <= 1.2
    # the heading turns one way only: the turn's, then the walk's spring finishes it
    turned = sides(tr, k0)
    assert (turned == (1 if side == "left" else -1)).all()
    # feet planted while the body turns over them, and nothing pops
    turning = (t >= START) & (t <= t[walking])
    assert trace_skate(tr, library_ground(lib), turning).mean * 100 < 15
    assert no_pop(lib, ctrl, tr)


def _reversal_times(library):
    """Two times in the steady walk, one with only the left foot down and one with only the
    right (the walk's phase there depends on the start before it: found, not assumed)."""
    probe, _ = run(library, [{"t": 0, "move": [0, 1]}], 3.5)
    c, steady = probe["contacts"], probe["t"] >= 2.0
    left_only = np.flatnonzero(steady & c[:, 0] & ~c[:, 1])[0]
    right_only = np.flatnonzero(steady & ~c[:, 0] & c[:, 1])[0]
    return [(k + 1) / HZ for k in (left_only, right_only)]


def test_reversal_while_walking_pivots_the_way_the_body_turns(builtin_library):
    """Straight back while walking: the foot in contact picks the side (reversals half a step
    apart take both), the pivot plays that side, the heading never turns the other way, the
    body stays near its line and faces back within 1.5 s."""
    lib = builtin_library
    seen = set()
    for at in _reversal_times(lib):
        tr, ctrl = run(lib, [{"t": 0, "move": [0, 1]}, {"t": at, "move": [0, -1]}], at + 2.0)
        k0 = int(round(at * HZ))
        left, right = tr["contacts"][k0 - 1]
        side = "right" if left and not right else "left"
        seen.add(side)
        assert played(tr, at)[:3] == ["walk", f"turn_in_place_{side}_180", "walk"]
        assert (sides(tr, k0) == (1 if side == "left" else -1)).all()
        line = tr["root_pos"][k0:, 0] - tr["root_pos"][k0, 0]     # walked along +Z
        assert np.abs(line).max() < 0.3
        near = np.flatnonzero((yaw_error(tr["root_yaw"], math.pi) < math.radians(15))
                              & after(tr, at))
        assert tr["t"][near[0]] - at <= 1.5
        pivot = (tr["t"] >= at) & (tr["t"] <= at + 1.5)
        assert trace_skate(tr, library_ground(lib), pivot).mean * 100 < 15
        assert no_pop(lib, ctrl, tr)
    assert seen == {"left", "right"}


def test_without_turn_clips_the_turn_state_is_the_side_turned(without_turns):
    """No turns on the spot: the old transitions; a reversal plays turn_left or turn_right,
    the side the heading turns, and never switches."""
    lib = without_turns
    for at in _reversal_times(lib):
        tr, _ = run(lib, [{"t": 0, "move": [0, 1]}, {"t": at, "move": [0, -1]}], at + 2.5)
        assert not any(s.startswith("turn_in_place") for s in tr["state"])
        k0 = int(round(at * HZ))
        turns = [s for s in played(tr, at) if s in ("turn_left", "turn_right")]
        assert len(turns) == 1
        turned = sides(tr, k0)
        assert (turned == (1 if turns[0] == "turn_left" else -1)).all()
    tr, _ = run(lib, [{"t": 0, "move": [0, 0]}, {"t": START, "move": move_at(180)}], 2.0)
    assert played(tr, START)[:2] == ["idle", "start_walk"]    # the built-in starts remain


def test_a_crowd_turns_as_its_characters_alone_and_a_snapshot_resumes_a_turn(builtin_library):
    lib = builtin_library
    inputs = [  # (time, move) per character: turns from standing, a reversal, a pivot back
        [(0.0, [0, 0]), (0.3, move_at(120))],
        [(0.0, [0, 0]), (0.2, move_at(-180))],
        [(0.0, [0, 1]), (1.5, move_at(175))],
        [(0.0, [0, 1]), (1.2, move_at(-150)), (2.0, move_at(30))],
    ]
    steps = 3 * HZ

    def moves(k):
        t = k / HZ
        return np.array([[m for at, m in row if at <= t + 1e-9][-1] for row in inputs], float)

    crowd = Crowd(lib, len(inputs), hz=HZ)
    out, saved = [], None
    for k in range(steps):
        crowd.step(moves(k), np.zeros(len(inputs), bool))
        out.append((crowd.positions.copy(), crowd.state.copy()))
        if k == HZ:
            saved = crowd.save()
    assert {crowd.state_names[s] for _, st in out for s in st} >= {
        "turn_in_place_left_90", "turn_in_place_left_180", "turn_in_place_right_180"}
    for i in range(len(inputs)):
        ctrl = Controller(lib, hz=HZ)
        for k in range(steps):
            ctrl.step(Input(tuple(moves(k)[i])))
            assert np.array_equal(ctrl.pose.positions, out[k][0][i]), (i, k)
            assert ctrl.state == crowd.state_names[out[k][1][i]], (i, k)
    crowd.restore(saved)
    for k in range(HZ + 1, steps):
        crowd.step(moves(k), np.zeros(len(inputs), bool))
        assert np.array_equal(crowd.positions, out[k][0]), k

"""Leaning into turns (issue 15, part 3): a running circle leans by the machine's formula,
measured from the pose (the chest's roll about the travel direction against the same run
with the lean off) and from the readout; nothing on a straight line; planted feet, no
pop; a Crowd against Controllers, threads, snapshot; the machine's "lean" section."""
import json
import math
from dataclasses import replace

import numba
import numpy as np
import pytest

from locomotion import ClipLibrary, Controller, Crowd, Input, quat
from locomotion.analysis import skate as SK
from locomotion.control import simulate as sim
from locomotion.control.machine import DEFAULT_PATH, Machine
from locomotion.control.scripts import transition_stress_script
from locomotion.errors import LocomotionError

from control_metrics import accelerations, source_acceleration

HZ = 60
DT = 1.0 / HZ
G = 9.81
LEAD = HZ            # steps of straight running before the circle starts
STEPS = 4 * HZ


@pytest.fixture(scope="module")
def lib():
    return ClipLibrary.builtin()


@pytest.fixture(scope="module")
def off():
    return replace(Machine.default(), lean=None)


def circle_move(rate, k):
    """The move direction at step k: ahead, then turning at `rate` rad/s (a circle)."""
    a = rate * max(0, k - LEAD) * DT
    return math.sin(a), math.cos(a)


def record(ctrl, inputs):
    """Per step: root position (T, 3), root yaw (T,), lean readout (T,), world rotations and
    positions (T, J, 4 / 3), the reported (locked) contacts (T, 2)."""
    out = {k: [] for k in ("root", "yaw", "lean", "rot", "pos", "contacts")}
    for inp in inputs:
        ctrl.step(inp)
        s = ctrl.crowd.s
        out["root"].append(s.root_pos[0].copy())
        out["yaw"].append(s.root_yaw[0])
        out["lean"].append(ctrl.lean)
        out["rot"].append(s.world_rot[0].copy())
        out["pos"].append(s.world_pos[0].copy())
        out["contacts"].append(ctrl.contacts)
    return {k: np.array(v) for k, v in out.items()}


def circle(lib, machine, rate, steps=STEPS):
    return record(Controller(lib, machine=machine),
                  [Input(circle_move(rate, k), run=True) for k in range(steps)])


def formula(tr, gain=1.0, max_deg=15.0, halflife=0.15):
    """(raw target, target followed on a critically damped spring) per step, from the root
    trajectory alone."""
    step = np.diff(tr["root"][:, [0, 2]], axis=0, prepend=tr["root"][:1, [0, 2]])
    v = np.linalg.norm(step, axis=1) / DT
    omega = np.diff(tr["yaw"], prepend=tr["yaw"][0]) / DT
    limit = math.radians(max_deg)
    target = np.clip(gain * np.arctan(v * omega / G), -limit, limit)
    y = 2.0 * math.log(2.0) / halflife      # exact critically damped spring (Holden)
    e = math.exp(-y * DT)
    x = xv = 0.0
    followed = np.zeros_like(target)
    for k, t in enumerate(target):
        j = xv + (x - t) * y
        x, xv = t + e * (x - t + j * DT), e * (xv - j * y * DT)
        followed[k] = x
    return target, followed


def pose_roll(on, off, joint):
    """(T,) roll (radians, positive to the left) of a joint's world rotation in `on` against
    `off`, about the root's travel direction."""
    d = quat.mul(on["rot"][:, joint], quat.inv(off["rot"][:, joint]))
    axis = 2.0 * quat.log(d)
    step = np.diff(on["root"], axis=0, prepend=on["root"][:1])
    step[:, 1] = 0.0
    n = np.linalg.norm(step, axis=1, keepdims=True)
    travel = np.where(n > 1e-9, step / np.maximum(n, 1e-12),
                      np.stack([np.sin(on["yaw"]), 0 * on["yaw"], np.cos(on["yaw"])], -1))
    return -(axis * travel).sum(-1)       # about -travel: the body's up turns to its left


@pytest.mark.parametrize("rate", [0.5, 2.0, -2.0])
def test_running_circle_leans_by_the_formula(lib, off, rate):
    """0.5 rad/s at run speed leans ~10 deg (under the limit); 2 rad/s would lean 35 deg and
    holds the 15 deg limit; to the right, the other way."""
    on, flat = circle(lib, None, rate), circle(lib, off, rate)
    assert np.array_equal(on["root"], flat["root"])      # the lean never moves the root
    target, followed = formula(on)
    chest = Controller(lib).crowd.body.chest
    measured = pose_roll(on, flat, chest)
    limit = math.radians(15.0)
    turning = slice(LEAD, None)
    assert np.abs(np.degrees(measured - followed)).max() < 3.0
    steady = slice(LEAD + HZ, None)
    assert np.abs(np.degrees(measured[steady] - target[steady])).max() < 3.0
    assert np.abs(measured).max() <= limit + 1e-9
    assert np.abs(on["lean"]).max() <= limit + 1e-12
    assert np.abs(on["lean"][turning] - measured[turning]).max() < math.radians(0.5)
    # into the turn: the steady lean has the turn's sign and is under / at the limit
    mean = np.degrees(measured[steady].mean())
    assert np.sign(mean) == np.sign(rate)
    expect = 15.0 if abs(rate) > 1.0 else math.degrees(math.atan(
        np.median(np.linalg.norm(np.diff(on["root"][:, [0, 2]], axis=0), axis=1)[steady])
        / DT * abs(rate) / G))
    assert abs(abs(mean) - expect) < 1.0
    # the head moves toward the inside of the turn (its left in a left turn)
    head = lib.skeleton.names.index("Head")
    yaw = on["yaw"][steady]
    left = np.stack([np.cos(yaw), np.sin(yaw) * 0, -np.sin(yaw)], -1)
    shift = ((on["pos"][steady, head] - flat["pos"][steady, head]) * left).sum(-1)
    assert (np.sign(rate) * shift).min() > 0.1


def test_a_straight_line_does_not_lean(lib, off):
    """Starting and running or walking straight (the root's yaw settling after the start
    leans under the 0.5 deg that counts), and standing, the lean is exactly 0 and the pose
    is the upright one bit for bit."""
    n = 8
    heading = np.linspace(-3.0, 3.0, n)
    move = np.stack([np.sin(heading), np.cos(heading)], -1)
    run = np.arange(n) % 2 == 0
    crowd, ref = Crowd(lib, n, HZ), Crowd(lib, n, HZ, machine=off)
    for c in (crowd, ref):
        c.reset(slice(None), heading=heading)
    for k in range(4 * HZ):
        m = move * (k >= 10)
        crowd.step(m, run)
        ref.step(m, run)
        assert np.array_equal(crowd.lean, np.zeros(n))
        assert np.array_equal(crowd.positions, ref.positions), k
        assert np.array_equal(crowd.rotations, ref.rotations), k
    assert (crowd.s.root_yaw != heading).any()      # the root did turn a little


def _feet(ctrl):
    names = np.array(ctrl.skeleton.names)
    return SK.trace_feet({"joint_names": names, "feet": np.array(ctrl.store.feet)})


def turns(k):
    """Run ahead, a 90 degree running turn (the players' case), a left circle, then the
    circle reversed to the right."""
    if k < LEAD:
        return Input((0.0, 1.0), run=True)
    if k < 2 * LEAD:
        return Input((1.0, 0.0), run=True)
    a = math.pi / 2 + 1.0 * min(k - 2 * LEAD, HZ * 2) * DT - 1.0 * max(0, k - 2 * LEAD - 2 * HZ) * DT
    return Input((math.sin(a), math.cos(a)), run=True)


def test_feet_stay_planted_and_nothing_pops(lib, off):
    inputs = [turns(k) for k in range(6 * HZ)]
    ctrl = Controller(lib)
    on = record(ctrl, inputs)
    flat = record(Controller(lib, machine=off), inputs)
    assert np.abs(on["lean"]).max() > math.radians(14.0)     # it did lean, both ways
    assert on["lean"].min() < -math.radians(10.0)
    feet = _feet(ctrl)
    frames = np.ones(len(inputs), bool)
    frames[:10] = False
    # the locked feet hold still (as tests/test_foot_lock.py's reported contacts)
    assert SK.contact_speed(on["pos"], DT, feet, on["contacts"], frames).mean < 0.01
    # skate (a run's lift-offs count near the ground: 0.16-0.2 m/s upright) grows by at most
    # 30 %: the inside foot, tilted lower, lifts off a frame later (its locked speed, above,
    # stays under 1 cm/s)
    s_on, s_off = (SK.foot_skate(tr["pos"], DT, feet, ctrl.store.height,
                                 SK.library_ground(lib), frames).mean for tr in (on, flat))
    assert s_on <= 1.3 * s_off
    base = max(accelerations(flat["pos"], DT).max(),
               source_acceleration(lib, [lib.roles["run"]], HZ))
    assert accelerations(on["pos"], DT).max() / base <= 1.5


def test_skate_on_the_stress_script_with_lean(lib):
    """tests/test_foot_lock.py's threshold on its transition-stress script, leaning."""
    duration, events = sim.parse_script(transition_stress_script(12.0, 1))
    ctrl = Controller(lib)
    tr = sim.run(ctrl, duration, events)
    assert SK.trace_skate(tr, SK.library_ground(lib)).mean <= 0.15


def test_a_crowd_leans_as_controllers(lib):
    rates = np.array([0.5, -2.0, 0.0, 1.2])
    n = len(rates)
    crowd = Crowd(lib, n, HZ)
    ctrls = [Controller(lib) for _ in range(n)]
    run = np.array([True, True, False, True])
    for k in range(150):
        move = np.array([circle_move(r, k) for r in rates])
        crowd.step(move, run)
        for i, c in enumerate(ctrls):
            c.step(Input(tuple(move[i]), run=bool(run[i])))
    assert np.abs(crowd.lean).max() > 0.1
    for i, c in enumerate(ctrls):
        assert crowd.lean[i] == c.lean
        assert np.array_equal(crowd.positions[i], c.crowd.positions[0]), i
        assert np.array_equal(crowd.rotations[i], c.crowd.rotations[0]), i


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="numba has one thread here")
def test_threads_do_not_change_a_bit(lib):
    n = 300
    rates = np.random.default_rng(7).uniform(-2.0, 2.0, n)
    out = []
    for threads in (1, 2):
        crowd = Crowd(lib, n, HZ, threads=threads)
        assert crowd.parallel == (threads > 1)
        for k in range(LEAD + 30):
            a = rates * max(0, k - LEAD) * DT
            crowd.step(np.stack([np.sin(a), np.cos(a)], -1), np.ones(n, bool))
        out.append((crowd.lean.copy(), crowd.positions.copy(), crowd.rotations.copy()))
    assert np.abs(out[0][0]).max() > 0.1
    for a, b in zip(*out):
        assert np.array_equal(a, b)


def test_snapshot_keeps_the_lean(lib):
    a = Controller(lib)
    for k in range(LEAD + 20):
        a.step(Input(circle_move(1.0, k), run=True))
    assert a.lean > 0.1
    b = Controller(lib)
    b.restore(a.save())
    assert b.lean == a.lean
    for k in range(LEAD + 20, LEAD + 40):
        a.step(Input(circle_move(1.0, k), run=True))
        b.step(Input(circle_move(1.0, k), run=True))
    assert np.array_equal(a.crowd.positions, b.crowd.positions)


def test_machine_lean_section(lib):
    lean = Machine.default().lean
    assert (lean.gain, math.degrees(lean.max_roll), lean.halflife) == pytest.approx((1.0, 15.0, 0.15))
    d = json.loads(DEFAULT_PATH.read_text())
    del d["lean"]
    assert Machine.from_dict(d).lean is None                 # a machine without it: upright
    c = Controller(lib, machine=Machine.from_dict(d))
    for k in range(LEAD + 30):
        c.step(Input(circle_move(2.0, k), run=True))
    assert c.lean == 0.0
    d["lean"] = {"max_deg": 5}
    small = Machine.from_dict(d).lean
    assert (small.gain, small.max_roll, small.halflife) == pytest.approx((1.0, math.radians(5), 0.15))
    for bad, field in (({"gain": "x"}, "lean.gain"), ({"gain": -1}, "lean.gain"),
                       ({"max_deg": 90}, "lean.max_deg"), ({"halflife": 0}, "lean.halflife"),
                       ({"tilt": 1}, "lean.tilt"), ([1], "lean")):
        d["lean"] = bad
        with pytest.raises(LocomotionError) as e:
            Machine.from_dict(d)
        assert str(e.value).startswith(f"machine:{field}"), (bad, str(e.value))

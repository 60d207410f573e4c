"""Pose layers (override, additive) with body-part masks, and look-at (issue 14, parts 4-5):
masked joints follow the layer, unmasked ones keep their bits, the additive formula, the
look-at's aim, limits and continuity, a Crowd against Controllers."""
import json
import math

import numpy as np
import pytest

from locomotion import ClipLibrary, Controller, Crowd, Input
from locomotion.analysis.body_parts import BodyParts
from locomotion.control.machine import DEFAULT_PATH, Machine
from locomotion.errors import LocomotionError
from locomotion.quat import inv, log, mul, rotate

from control_metrics import accelerations, source_acceleration

HZ = 60
WALK = Input(move=(0.0, 1.0))


@pytest.fixture(scope="module")
def lib():
    return ClipLibrary.builtin()


def machine(**layer):
    d = json.loads(DEFAULT_PATH.read_text())
    d["layers"] = [dict({"name": "upper", "mask": ["upper_body"], "mode": "override"}, **layer)]
    return Machine.from_dict(d)


def same_sign(q, ref):
    return np.where((np.sum(q * ref, -1) < 0)[..., None], -q, q)


def test_default_machine_has_an_upper_override_layer():
    (layer,) = Machine.default().layers
    assert (layer.name, layer.mask, layer.mode, layer.weight) == ("upper", ("upper_body",),
                                                                 "override", 1.0)


def test_every_earlier_builtin_role_keeps_its_clip(lib):
    earlier = {"idle": "idle", "walk": "walk", "run": "run", "turn_left": "walk_turn_left",
               "turn_right": "walk_turn_right", "walk_back": "walk_back",
               "strafe_left": "strafe_left", "strafe_right": "strafe_right"}
    assert {r: lib.roles[r] for r in earlier} == earlier
    assert lib.roles["wave"] == "wave"


def test_wave_moves_the_arm_and_holds_the_legs(lib):
    clip = lib.clips["wave"].clip
    body = BodyParts(lib.skeleton, lib.by_role("walk").ann.feet)
    pos = clip.global_positions()
    still = body.parts["lower_body"]
    assert np.ptp(pos[:, still], axis=0).max() < 1e-9
    hand = lib.skeleton.names.index("RightHand")
    assert np.ptp(pos[:, hand, 0]) > 0.1                       # it waves side to side
    assert pos[:, hand, 1].min() > pos[:, lib.skeleton.names.index("Head"), 1].min() - 0.1


def test_body_parts_split_the_skeleton(lib):
    sk = lib.skeleton
    body = BodyParts(sk, lib.by_role("walk").ann.feet)
    p = body.parts
    names = lambda m: {sk.names[j] for j in np.flatnonzero(m)}
    assert (p["upper_body"] | p["lower_body"]).all() and not (p["upper_body"] & p["lower_body"]).any()
    assert "Head" in names(p["head"]) and "LeftHand" in names(p["left_arm"])
    assert "RightFoot" in names(p["right_leg"]) and "Spine" in names(p["spine"])
    assert not (p["left_arm"] & p["right_arm"]).any()
    assert np.allclose(body.forward, [0, 0, 1])       # the built-in rest pose faces +Z


def test_layer_validation_names_the_field(lib):
    with pytest.raises(LocomotionError, match=r"layers\[0\]\.mode"):
        machine(mode="multiply")
    with pytest.raises(LocomotionError, match=r"layers\[0\]\.weight"):
        machine(weight=2)
    with pytest.raises(LocomotionError, match=r"layers\[0\]\.mask\[0\]"):
        Controller(lib, machine=machine(mask=["tail"]))
    ctrl = Controller(lib)
    with pytest.raises(LocomotionError, match="layer"):
        ctrl.play_layer("lower", "wave")
    with pytest.raises(LocomotionError, match="clip"):
        ctrl.play_layer("upper", "no_such_clip")


def run_pair(lib, m, setup, steps=40, footlock=False):
    """Two controllers on the same input, one with `setup` applied: their local poses."""
    a, b = Controller(lib, machine=m, footlock=footlock), Controller(lib, machine=m, footlock=footlock)
    setup(b)
    for _ in range(steps):
        a.step(WALK)
        b.step(WALK)
    return a, b


def layer_rotation(lib, ctrl, clip):
    """The layer clip's local rotations at the layer's time (on a frame: steps of 1/60 s)."""
    t = ctrl.crowd.s.layer_time[0, 0]
    c = lib.clips[clip].clip
    k = int(round(t / c.frame_time))
    assert abs(k * c.frame_time - t) < 1e-9
    return c.rotations[k], c.rotations[0]


def test_override_keeps_unmasked_joints_and_follows_the_clip(lib):
    a, b = run_pair(lib, machine(), lambda c: c.play_layer("upper", "wave", fade=0.0))
    base, layered = a.local_pose()[0], b.local_pose()[0]
    body = BodyParts(lib.skeleton, lib.by_role("walk").ann.feet)
    mask = body.parts["upper_body"]
    assert np.array_equal(base[~mask], layered[~mask])           # bit for bit
    want, _ = layer_rotation(lib, b, "wave")
    assert np.abs(same_sign(layered[mask], want[mask]) - want[mask]).max() < 1e-9


@pytest.mark.parametrize("w", [0.35, 1.0])
def test_additive_adds_w_times_the_clip_delta(lib, w):
    def setup(c):
        c.play_layer("upper", "run", fade=0.0)
        c.set_layer_weight("upper", w)
    a, b = run_pair(lib, machine(mask=["spine"], mode="additive"), setup)
    base, layered = a.local_pose()[0], b.local_pose()[0]
    spine = BodyParts(lib.skeleton, lib.by_role("walk").ann.feet).parts["spine"]
    q_t, q_ref = layer_rotation(lib, b, "run")
    got = log(mul(inv(base[spine]), layered[spine]))
    want = w * log(mul(inv(q_ref[spine]), q_t[spine]))
    assert np.abs(got - want).max() < 1e-9
    assert np.abs(want).max() > 1e-3          # the clip does lean the spine
    assert np.array_equal(base[~spine], layered[~spine])


def head_forward(ctrl, body):
    h = body.look_chain[-1]
    return rotate(ctrl.crowd.s.world_rot[0, h], body.forward), ctrl.crowd.s.world_pos[0, h]


def angles(v):
    return math.degrees(math.atan2(v[0], v[2])), math.degrees(math.atan2(v[1], math.hypot(v[0], v[2])))


def test_look_at_within_limits_aims_the_head(lib):
    body = BodyParts(lib.skeleton, lib.by_role("walk").ann.feet)
    for yaw, pitch in ((40.0, 0.0), (-55.0, 15.0), (10.0, -25.0)):
        ctrl = Controller(lib)
        for _ in range(10):
            ctrl.step()
        _, head = head_forward(ctrl, body)
        y, p = math.radians(yaw), math.radians(pitch)
        target = head + 3.0 * np.array([math.cos(p) * math.sin(y), math.sin(p), math.cos(p) * math.cos(y)])
        ctrl.look_at(target)
        for _ in range(int(0.5 * HZ)):
            ctrl.step()
        f, head = head_forward(ctrl, body)
        d = (target - head) / np.linalg.norm(target - head)
        assert math.degrees(math.acos(min(1.0, float(f @ d)))) < 5.0, (yaw, pitch)


def test_look_at_clamps_without_flipping_behind(lib):
    body = BodyParts(lib.skeleton, lib.by_role("walk").ann.feet)
    ctrl = Controller(lib)
    yaws = []
    for k in range(3 * HZ):                 # the target circles from ahead to behind-right
        a = math.radians(min(250.0, 20.0 + 150.0 * k / HZ))
        ctrl.look_at((4 * math.sin(a), 1.6, 4 * math.cos(a)))
        ctrl.step()
        yaws.append(angles(head_forward(ctrl, body)[0])[0])
    yaws = np.array(yaws)
    assert yaws[HZ:].min() > 20.0            # it stays on the side the target went round
    assert abs(yaws[-30:].mean() - 70.0) < 4.0   # at the limit
    assert np.abs(np.diff(yaws)).max() < 5.0     # no jump


def test_look_at_and_layers_do_not_pop(lib):
    ctrl, ref = Controller(lib), Controller(lib)
    pos, ref_pos = [], []
    for k in range(5 * HZ):
        if k == 30:
            ctrl.look_at((2.0, 1.2, 3.0))
        if k == 60:
            ctrl.play_layer("upper", "wave", fade=0.5)   # the arm travels ~0.8 m: a slow fade
        if k == 150:
            ctrl.stop_layer("upper", fade=0.5)
        if k == 180:
            ctrl.look_at(None)
        inp = WALK if k < 200 else Input()
        ctrl.step(inp)
        ref.step(inp)
        pos.append(ctrl.crowd.s.world_pos[0].copy())
        ref_pos.append(ref.crowd.s.world_pos[0].copy())
    dt = 1.0 / HZ
    base = max(accelerations(np.array(ref_pos), dt).max(), source_acceleration(lib, ["wave"], HZ))
    assert accelerations(np.array(pos), dt).max() / base <= 1.5
    assert ctrl.crowd.s.layer_clip[0, 0] == -1 and ctrl.crowd.s.look_w[0] == 0.0


def test_crowd_matches_controllers_with_layers_and_look_at(lib):
    n, steps = 16, 150
    rng = np.random.default_rng(3)
    weights = rng.uniform(0.2, 1.0, n)
    targets = rng.uniform(-4, 4, (n, 3))
    crowd = Crowd(lib, n, HZ)
    ctrls = [Controller(lib) for _ in range(n)]
    odd = np.arange(n) % 2 == 1
    crowd.play_layer(odd, "upper", "wave", fade=0.3)
    crowd.set_layer_weight(slice(None), "upper", weights)
    crowd.look_at(~odd, targets[~odd], 0.8)
    for i, c in enumerate(ctrls):
        if odd[i]:
            c.play_layer("upper", "wave", fade=0.3)
        else:
            c.look_at(targets[i], 0.8)
        c.set_layer_weight("upper", weights[i])
    move = np.zeros((n, 2))
    move[:, 1] = np.linspace(0, 1, n)
    for k in range(steps):
        if k == 100:
            crowd.look_at(slice(None), None)
            for c in ctrls:
                c.look_at(None)
        crowd.step(move, np.zeros(n, bool))
        for i, c in enumerate(ctrls):
            c.step(Input(move=tuple(move[i])))
    for i, c in enumerate(ctrls):
        assert np.array_equal(crowd.positions[i], c.crowd.positions[0]), i
        assert np.array_equal(crowd.rotations[i], c.crowd.rotations[0]), i


def test_snapshot_keeps_layer_and_look_state(lib):
    a = Controller(lib)
    a.play_layer("upper", "wave")
    a.look_at((1.0, 1.5, 2.0))
    for _ in range(20):
        a.step(WALK)
    data = a.save()
    b = Controller(lib)
    b.restore(data)
    for _ in range(20):
        a.step(WALK)
        b.step(WALK)
    assert np.array_equal(a.crowd.positions, b.crowd.positions)


def test_parallel_twins_give_the_serial_bits(lib):
    """A crowd large enough for the prange twins gives the serial crowd's bits."""
    n = 300
    rng = np.random.default_rng(5)
    targets, weights = rng.uniform(-4, 4, (n, 3)), rng.uniform(0, 1, n)
    move = np.zeros((n, 2))
    move[:, 1] = rng.uniform(0, 1, n)
    crowds = [Crowd(lib, n, HZ, threads=t) for t in (1, 2)]
    assert not crowds[0].parallel and crowds[1].parallel
    for c in crowds:
        c.play_layer(slice(0, n, 2), "upper", "wave", fade=0.1)
        c.set_layer_weight(slice(None), "upper", weights)
        c.look_at(slice(1, n, 3), targets[1::3])
        for _ in range(40):
            c.step(move, np.zeros(n, bool))
    assert np.array_equal(crowds[0].rotations, crowds[1].rotations)
    assert np.array_equal(crowds[0].positions, crowds[1].positions)


def test_additive_reference_from_the_sidecar(tmp_path):
    import shutil

    from locomotion.analysis.sidecar import read
    from locomotion.control.store import ClipStore
    from locomotion.io import bvh
    assets = DEFAULT_PATH.parents[2] / "assets"
    for name in ("idle", "walk", "run"):
        shutil.copy(assets / f"{name}.bvh", tmp_path)
    (tmp_path / "run.bvh.clip.json").write_text('{"additive_reference": 0.25}')
    store = ClipStore.of(ClipLibrary.load(tmp_path, cache=False))
    assert store.clip_ref[store.index["run"]] == 15 and store.clip_ref[store.index["walk"]] == 0
    bad = tmp_path / "bad.clip.json"
    bad.write_text('{"additive_reference": 99}')
    with pytest.raises(LocomotionError, match="additive_reference"):
        read(bad, bvh.load(assets / "run.bvh"))

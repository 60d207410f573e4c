"""Issue 15, starts and stops: the generated start / stop one-shots (feet planted, speed ramps,
idle pose at the still end, the gait's stride at the moving end), their roles, and the
controller playing them by distance: a stop comes to rest at the clip's own braking distance
without sliding feet, a start reaches the walk or run without a pop; a crowd matches
controllers bit for bit; a library without them behaves as before."""
import json

import numpy as np
import pytest

from locomotion import Controller, Crowd, Input, quat, synth
from locomotion.analysis import skate as SK
from locomotion.control.machine import DEFAULT_PATH, Machine
from locomotion.io import bvh
from locomotion.synth import startstop
from locomotion.synth.skeleton import HEEL

from conftest import ASSETS, needs_mocap
from control_metrics import accelerations, clip_world, source_acceleration

HZ = 60
DT = 1.0 / HZ
# the role -> clip mapping of the built-in library before starts and stops (main at 8276f30)
EARLIER_ROLES = {"idle": "idle", "walk": "walk", "run": "run", "turn_left": "walk_turn_left",
                 "turn_right": "walk_turn_right", "walk_back": "walk_back",
                 "strafe_left": "strafe_left", "strafe_right": "strafe_right",
                 "jump": "jump", "crouch_walk": "crouch_walk", "wave": "wave"}
NEW = ("start_walk", "start_run", "stop_walk", "stop_run")
REST_TOL_M = 0.10
SKATE_M_S = 0.05
ACCEL_RATIO = 1.5


# ---------------------------------------------------------------- the clips
@pytest.fixture(scope="module")
def clips():
    return {n: bvh.load(ASSETS / f"{n}.bvh") for n in NEW + ("idle", "walk", "run")}


def sidecar(name):
    return json.loads((ASSETS / f"{name}.bvh.clip.json").read_text())


def body_local(pos):
    """World joint positions relative to the hips' ground point (no yaw in these clips)."""
    return pos - pos[:, :1] * np.array([1.0, 0.0, 1.0])


def test_regenerating_gives_the_committed_starts_and_stops(tmp_path):
    synth.write_all(tmp_path)
    for name in NEW:
        for f in (f"{name}.bvh", f"{name}.bvh.clip.json"):
            assert (tmp_path / f).read_bytes() == (ASSETS / f).read_bytes(), f


@pytest.mark.parametrize("name", NEW)
def test_feet_stay_planted_while_in_contact(name, clips):
    clip = clips[name]
    rot, pos = clip.global_transforms()
    sk = clip.skeleton
    contacts = sidecar(name)["contacts"]
    for side, prefix in (("left", "Left"), ("right", "Right")):
        a, t = sk.index(f"{prefix}Foot"), sk.index(f"{prefix}ToeBase")
        heel, toe = pos[:, a] + quat.rotate(rot[:, a], HEEL), pos[:, t]
        on = np.zeros(clip.num_frames, bool)
        for b, e in contacts[side]:
            on[b:e] = True
        both = on[:-1] & on[1:]
        slide = np.minimum(np.linalg.norm(np.diff(heel, axis=0), axis=1),
                           np.linalg.norm(np.diff(toe, axis=0), axis=1))[both]
        assert slide.max() < 0.002, (side, slide.max())
        assert np.minimum(heel[on, 1], toe[on, 1] - 0.025).max() < 0.003   # on the ground
        assert (~on).sum() > 20                                           # it steps


@pytest.mark.parametrize("name", NEW)
def test_speed_ramps_smoothly_between_rest_and_the_gait(name, clips):
    gait = startstop.RAMPS[name].gait
    speed = synth.CATALOGUE[gait].speed
    z = clips[name].translations[:, 0, 2]
    v = np.diff(z) / DT
    assert (v > -1e-9).all()                                 # never backwards
    # a start leans in a few frames after its first; a stop holds still to its end
    still, moving = (v[:3], v[-10:]) if name.startswith("start") else (v[-30:], v[:10])
    assert np.abs(still).max() < 1e-9
    assert moving == pytest.approx(speed, abs=0.05 * speed)
    assert np.abs(np.diff(v)).max() / DT < 15.0              # m/s^2: no jolt in the hips


@pytest.mark.parametrize("name", NEW)
def test_still_end_is_the_idle_and_moving_end_the_gait(name, clips):
    pos = body_local(clips[name].global_positions())
    idle = body_local(clips["idle"].global_positions())
    gait_name = startstop.RAMPS[name].gait
    gait = body_local(clips[gait_name].global_positions())
    n = synth.CATALOGUE[gait_name].cycle_frames
    if name.startswith("stop"):
        assert np.abs(pos[-1] - idle[0]).max() < 1e-3
        assert np.abs(pos[-20:] - pos[-1]).max() < 1e-9      # held for the blend into idle
        assert np.abs(pos[:n + 1] - gait).max() < 5e-4       # its first stride is the gait's
    else:
        assert np.abs(pos[0] - idle[0]).max() < 5e-3     # the hips dip for the first step
        lead = int(round(startstop.LEAD * HZ))               # gait time 0 at the first lift
        last = np.arange(len(pos) - n - 1, len(pos))
        assert np.abs(pos[last] - gait[(last - lead) % n]).max() < 1e-4


def test_builtin_roles_keep_their_clips(builtin_library):
    roles = builtin_library.roles
    assert {r: roles.get(r) for r in EARLIER_ROLES} == EARLIER_ROLES
    assert {r: roles.get(r) for r in NEW} == {r: r for r in NEW}


# ---------------------------------------------------------------- the controller
def run_script(ctrl, events, duration):
    """Step through [(t, Input)], recording root, joints, states and the slots."""
    T = int(round(duration * HZ))
    out = {"root": np.zeros((T, 3)), "joints": [], "state": [], "clips": []}
    k_ev, inp = 0, Input()
    for k in range(T):
        while k_ev < len(events) and events[k_ev][0] <= k * DT + 1e-9:
            inp = events[k_ev][1]
            k_ev += 1
        pose = ctrl.step(inp)
        out["root"][k] = ctrl.root_position
        out["joints"].append(pose.positions.copy())
        out["state"].append(ctrl.state)
        out["clips"].append(ctrl.active_clips)
    out["joints"] = np.array(out["joints"])
    return out


def earlier_source_acceleration(lib):
    return source_acceleration(lib, [n for r, n in lib.roles.items() if r not in NEW], HZ)


def braking_distance(lib, name, t):
    """The stop clip's own travel from clip time t to its end, from its root trajectory."""
    lc = lib.clips[name]
    z = lc.traj_pos[:, 2]
    return float(z[-1] - np.interp(t, np.arange(len(z)) * lc.clip.frame_time, z))


@pytest.fixture(scope="module", params=["walk", "run"])
def stop_trace(request, builtin_library):
    gait = request.param
    ctrl = Controller(builtin_library, hz=HZ)
    run = gait == "run"
    tr = run_script(ctrl, [(0.0, Input(move=(0.0, 1.0), run=run)), (3.5, Input())], 7.0)
    return gait, ctrl, tr


def stop_window(tr, gait):
    entry = tr["state"].index(f"stop_{gait}")
    return entry, len(tr["state"])


def test_stop_rests_at_the_clips_braking_distance(stop_trace, builtin_library):
    gait, ctrl, tr = stop_trace
    entry, end = stop_window(tr, gait)
    assert tr["state"][entry - 1] == gait and tr["state"][-1] == "idle"
    (name, t, w), = tr["clips"][entry]
    assert name == f"stop_{gait}" and w == 1.0
    speed = np.linalg.norm(tr["root"][entry - 1] - tr["root"][entry - 2]) / DT
    assert speed == pytest.approx(synth.CATALOGUE[gait].speed, rel=0.02)   # steady before
    want = braking_distance(builtin_library, name, t)
    along = (tr["root"][entry:] - tr["root"][entry])[:, 2]      # it walks along +Z
    got = along[-1]
    assert abs(got - want) < REST_TOL_M, (got, want)
    assert (np.diff(along) >= -1e-6).all()                      # never backwards
    assert np.abs(np.diff(along[-30:])).max() < 1e-6            # at rest


def test_a_stop_entered_faster_than_its_clip_still_rests_at_its_distance(builtin_library):
    """Released right after run -> walk, the character enters the walk's stop at ~2.7 m/s
    (the run's speed still in the inertialized root offset, ~0.4 m of extra travel were it
    played by the clock): the clip runs ahead to take it up, the root rests the clip's own
    remaining travel ahead and the feet hold."""
    ctrl = Controller(builtin_library, hz=HZ)
    tr = run_script(ctrl, [(0.0, Input(move=(0.0, 1.0), run=True)),
                           (2.5, Input(move=(0.0, 1.0))), (2.62, Input())], 6.5)
    entry = tr["state"].index("stop_walk")
    speed = np.linalg.norm(tr["root"][entry - 1] - tr["root"][entry - 2]) / DT
    assert speed > 1.5 * synth.CATALOGUE["walk"].speed
    (name, t, _), = tr["clips"][entry]
    along = (tr["root"][entry:] - tr["root"][entry])[:, 2]
    assert abs(along[-1] - braking_distance(builtin_library, name, t)) < REST_TOL_M
    assert (np.diff(along) >= -1e-6).all() and tr["state"][-1] == "idle"
    frames = np.zeros(len(tr["joints"]), bool)
    frames[entry:] = True
    skate = SK.foot_skate(tr["joints"], DT, _feet(builtin_library), ctrl.store.height,
                          SK.library_ground(builtin_library), frames)
    assert skate.mean <= SKATE_M_S, skate.summary(100)


def test_stop_feet_hold_and_nothing_pops(stop_trace, builtin_library):
    gait, ctrl, tr = stop_trace
    entry, end = stop_window(tr, gait)
    frames = np.zeros(len(tr["joints"]), bool)
    frames[entry:end] = True
    skate = SK.foot_skate(tr["joints"], DT, _feet(builtin_library), ctrl.store.height,
                          SK.library_ground(builtin_library), frames)
    assert skate.mean <= SKATE_M_S, skate.summary(100)
    acc = accelerations(tr["joints"], DT)[entry - 3:end - 2]
    assert acc.max() <= ACCEL_RATIO * earlier_source_acceleration(builtin_library)


def _feet(lib):
    ann = lib.clips["walk"].ann
    return (ann.feet["left"], ann.feet["right"])


@pytest.mark.parametrize("gait", ["walk", "run"])
def test_start_reaches_the_gait_without_a_pop(gait, builtin_library):
    ctrl = Controller(builtin_library, hz=HZ)
    tr = run_script(ctrl, [(0.0, Input()), (0.5, Input(move=(0.0, 1.0), run=gait == "run"))],
                    5.0)
    states = tr["state"]
    assert f"start_{gait}" in states and states[-1] == gait
    begin = states.index(f"start_{gait}")
    speed = np.linalg.norm(np.diff(tr["root"], axis=0), axis=1) / DT
    assert speed[-30:] == pytest.approx(synth.CATALOGUE[gait].speed, rel=0.02)
    assert (np.diff(tr["root"][:, 2]) >= -1e-6).all()
    def skate(frames):
        return SK.foot_skate(tr["joints"], DT, _feet(builtin_library), ctrl.store.height,
                             SK.library_ground(builtin_library), frames)
    st = np.array(states)
    starting = skate(st == f"start_{gait}")
    steady = skate((st == gait) & (np.arange(len(st)) > states.index(gait) + 30))
    # the built-in clips' own threshold (test_skate), and no worse than the gait it reaches
    # (a run's swinging feet skim the ground fast: the measure reads ~20 cm/s on its loop)
    assert starting.mean < 0.12 and starting.mean <= max(steady.mean, SKATE_M_S), (
        starting.summary(100), steady.summary(100))
    acc = accelerations(tr["joints"], DT)[begin - 3:]
    assert acc.max() <= ACCEL_RATIO * earlier_source_acceleration(builtin_library)


def test_a_crowd_matches_controllers_and_a_snapshot_resumes_mid_stop(builtin_library):
    """Three characters: a walk stopped, a run stopped, a late start; a crowd of them steps
    bit for bit like three controllers, and restoring a snapshot taken mid-stop continues
    identically."""
    inputs = [[(0.0, (0, 1), False), (2.6, (0, 0), False)],
              [(0.0, (0, 1), True), (2.2, (0, 0), False)],
              [(0.0, (0, 0), False), (1.5, (1, 0), False)]]
    T, n = int(4.4 * HZ), len(inputs)

    def at(k, script):
        now = [e for e in script if e[0] <= k * DT + 1e-9][-1]
        return np.array(now[1], float), now[2]

    crowd = Crowd(builtin_library, n, hz=HZ)
    ctrls = [Controller(builtin_library, hz=HZ) for _ in range(n)]
    snap, after = None, None
    for k in range(T):
        moves = [at(k, s) for s in inputs]
        crowd.step(np.array([m for m, _ in moves]), np.array([r for _, r in moves]))
        for c, (m, r) in zip(ctrls, moves):
            c.step(Input(move=tuple(m), run=r))
        for i, c in enumerate(ctrls):
            assert np.array_equal(crowd.positions[i], c.crowd.positions[0]), (k, i)
            assert np.array_equal(crowd.root_position[i], c.crowd.root_position[0]), (k, i)
        if k == int(3.6 * HZ):
            assert crowd.state_names[crowd.state[0]] == "stop_walk"
            snap = crowd.save()
            after = k
    assert [crowd.state_names[s] for s in crowd.state] == ["stop_walk", "idle", "walk"]
    other = Crowd(builtin_library, n, hz=HZ)
    other.restore(snap)
    crowd.restore(snap)
    for k in range(after + 1, T):
        moves = [at(k, s) for s in inputs]
        m, r = np.array([m for m, _ in moves]), np.array([r for _, r in moves])
        crowd.step(m, r)
        other.step(m, r)
        assert np.array_equal(crowd.positions, other.positions), k


def _earlier_machine():
    """The default machine without the start and stop states and their transitions."""
    data = json.loads(DEFAULT_PATH.read_text())
    data["states"] = {k: v for k, v in data["states"].items() if k not in NEW}
    keep = []
    for t in data["transitions"]:
        src = t["from"] if isinstance(t["from"], list) else [t["from"]]
        if t["to"] not in NEW and not set(src) & set(NEW):
            keep.append(t)
    data["transitions"] = keep
    return Machine.from_dict(data)


@needs_mocap
def test_a_library_without_starts_and_stops_behaves_as_before(mocap_library):
    assert not set(NEW) & set(mocap_library.roles)
    events = [(0.0, Input()), (0.3, Input(move=(0.0, 1.0))), (2.0, Input()),
              (3.0, Input(move=(0.0, 1.0), run=True)), (4.5, Input())]
    now = run_script(Controller(mocap_library, hz=HZ), events, 5.5)
    before = run_script(Controller(mocap_library, hz=HZ, machine=_earlier_machine()), events,
                        5.5)
    assert np.array_equal(now["joints"], before["joints"])
    assert np.array_equal(now["root"], before["root"])
    assert now["state"] == before["state"]

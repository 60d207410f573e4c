"""Issue 11 acceptance through the controller: diagonals never play forward, a short sprint is
not an idle, a synthesized idle stands still, an in-place walk plays without foot sliding."""
import json
import math

import numpy as np
import pytest

import variants as V
from control_metrics import yaw_error
from locomotion import Controller, synth
from locomotion.analysis.skate import library_ground, trace_skate
from locomotion.cli import main
from locomotion.control import simulate as sim
from locomotion.library import ClipLibrary

HZ = 60


def _run(lib, script, **kw):
    duration, events = sim.parse_script(script)
    return sim.run(Controller(lib, hz=HZ, **kw), duration, events)


def _path_yaw(tr):
    v = np.gradient(tr["root_pos"], 1 / HZ, axis=0)
    return np.arctan2(v[:, 0], v[:, 2]), np.hypot(v[:, 0], v[:, 2])


@pytest.fixture(scope="module")
def diagonal_folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("diagonals")
    V.save(V.gait("walk", 3), d, "walk")
    for deg in (20, 35, -20, -35):
        V.save(V.diagonal_walk(deg), d, f"a_diag{deg:+d}")   # names sort before "walk"
    V.save(synth.generate("idle"), d, "idle")
    return d


def test_diagonals_never_play_forward(diagonal_folder):
    lib = ClipLibrary.load(diagonal_folder, cache=False)
    assert lib.roles["walk"] == "walk"
    assert {lib.clips[n].direction_class for n in lib.clips if "diag" in n} == \
        {"diagonal_left", "diagonal_right"}
    tr = _run(lib, {"duration": 6, "events": [{"t": 0, "move": [0, 1]},
                                               {"t": 3, "move": [1, 0]}]})
    t, yaw = tr["t"], tr["root_yaw"]
    path, speed = _path_yaw(tr)
    after = (t >= 1.5) & (t < 3.0) & (speed > 0.3)
    assert after.sum() > 60
    off = np.abs(np.remainder(yaw[after] - path[after] + np.pi, 2 * np.pi) - np.pi)
    assert np.degrees(off).max() < 5
    settled = t[(t > 3) & (np.degrees(yaw_error(yaw, math.pi / 2)) < 15)]
    assert len(settled) and settled[0] - 3 <= 1.5
    assert all("diag" not in str(c) for c in tr["clips"])


def _sprint():
    run = V.gait("run", 3, new_name="sprint", speed=5.0, cycle_frames=48, swing_frames=32)
    return V.cut(run, 0.7, start=10)


@pytest.mark.parametrize("with_idle", [False, True])
def test_a_short_sprint_is_not_idle_and_the_idle_stands_still(tmp_path, with_idle, capsys):
    V.save(V.gait("walk", 3), tmp_path, "walk")
    V.save(_sprint(), tmp_path, "sprint")
    V.save(V.cut(V.gait("run", 3), 1 / 60, start=3), tmp_path, "a_slide")   # 2 frames
    if with_idle:
        V.save(synth.generate("idle"), tmp_path, "idle")
    lib = ClipLibrary.load(tmp_path, cache=False)
    assert lib.clips["sprint"].role == "run" and not lib.clips["sprint"].loopable
    assert lib.clips[lib.roles["idle"]].synthesized != with_idle
    assert main(["library", str(tmp_path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    sprint = next(c for c in out["clips"] if c["name"] == "sprint")
    assert sprint["loopable"] is False and sprint["role"] == "run"
    assert {w["code"] for w in out["warnings"]} >= {"not_loopable", "too_short"}
    tr = _run(lib, {"duration": 8, "events": [{"t": 0, "move": [0, 0]},
                                               {"t": 2, "move": [0, 1], "run": True},
                                               {"t": 4, "move": [0, 0]}]})
    assert "idle" in set(tr["state"]) and "run" in set(tr["state"])
    t = tr["t"]
    steps = np.linalg.norm(np.diff(tr["root_pos"][:, [0, 2]], axis=0), axis=1) * HZ
    idle = (tr["state"][1:] == "idle") & (tr["state"][:-1] == "idle")
    settled = idle & ((t[1:] < 2) | (t[1:] > 5.5))          # after the stop's fade
    assert settled.sum() > 150 and steps[settled].max() <= 0.02


def test_a_clip_without_a_full_stride_loops_by_an_inertialized_seam(tmp_path):
    """The library's only run is a 0.7 s sprint, too short to loop by crossfade: the run state
    plays it again and again, each time jumping back to its start with the difference
    decaying, so the character keeps its speed and no joint pops at a seam."""
    V.save(V.gait("walk", 3), tmp_path, "walk")
    V.save(_sprint(), tmp_path, "sprint")
    lib = ClipLibrary.load(tmp_path, cache=False)
    # the seam itself (foot locking's reaction to the jump is not what this measures)
    tr = _run(lib, {"duration": 6, "events": [{"t": 0, "move": [0, 1], "run": True}]},
              footlock=False)
    running = (tr["state"] == "run") & (tr["t"] > 1.5)
    assert running.sum() > 200
    step = np.linalg.norm(np.diff(tr["root_pos"][:, [0, 2]], axis=0), axis=1) * HZ
    speed = lib.clips["sprint"].ann.speed
    assert np.abs(step[running[1:]] - speed).max() < 0.05 * speed       # never stalls
    # the sprint looped several times: its playing time went back to its start
    ctrl = Controller(lib, hz=HZ, footlock=False)
    local = []
    for _ in range(240):
        ctrl.step(((0.0, 1.0), True))
        local.append(next(t for name, t, _ in ctrl.active_clips if name == "sprint")
                     if any(name == "sprint" for name, _, _ in ctrl.active_clips) else np.nan)
    local = np.array(local)
    assert (np.diff(local[~np.isnan(local)]) < -0.3).sum() >= 3
    # no pop: joints move per step no more than 1.5x the most they move inside the clip
    joints = tr["joints"][running]
    moved = np.linalg.norm(np.diff(joints, axis=0), axis=2).max()
    clip = lib.clips["sprint"].clip
    own = np.linalg.norm(np.diff(clip.global_positions(), axis=0), axis=2).max()
    assert moved <= 1.5 * own / (clip.frame_time * HZ)


def test_the_synthesized_idle_loops_with_planted_feet(tmp_path):
    V.save(V.gait("walk", 3), tmp_path, "walk")
    lib = ClipLibrary.load(tmp_path, cache=False)
    idle = lib.by_role("idle")
    assert idle.synthesized and idle.loopable and idle.role == "idle"
    assert idle.clip.duration >= 4.0
    pos = idle.clip.global_positions()
    assert np.abs(pos[-1] - pos[0]).max() < 1e-9                 # a seamless loop
    feet = [idle.ann.feet[s][k] for s in ("left", "right") for k in (0, 1)]
    assert np.abs(pos[:, feet] - pos[:1, feet]).max() < 1e-9     # feet planted
    assert idle.ann.contacts.all()
    moving = np.abs(pos - pos[:1]).max(axis=(0, 2))
    assert 0.002 < moving.max() < 0.05                           # breathes, subtly
    tr = _run(lib, {"duration": 3, "events": [{"t": 0, "move": [0, 0]}]})
    assert set(tr["state"]) == {"idle"} and all("idle.synth" in str(c) for c in tr["clips"])


@pytest.mark.parametrize("source", ["synth", "mocap"])
def test_an_in_place_walk_plays_without_foot_sliding(tmp_path, source, request):
    from locomotion.io import bvh
    if source == "synth":
        walk = V.gait("walk", 3)
    else:
        walk = bvh.load(request.getfixturevalue("walk_file")).to_metres_y_up()
    V.save(V.in_place(walk), tmp_path, "walk_in_place")
    lib = ClipLibrary.load(tmp_path, cache=False)
    c = lib.clips["walk_in_place"]
    assert c.in_place and lib.roles["walk"] == "walk_in_place"
    tr = _run(lib, {"duration": 6, "events": [{"t": 0, "move": [0, 0]},
                                               {"t": 0.5, "move": [0, 1]}]})
    walking = tr["t"] > 1.5
    assert set(tr["state"][walking]) == {"walk"}
    skate = trace_skate(tr, library_ground(lib), walking)
    assert skate.mean * 100 <= 15
    _, speed = _path_yaw(tr)
    assert np.median(speed[walking]) > 0.8 * c.ann.speed          # it travels, as a walk

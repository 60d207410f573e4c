"""ClipLibrary on the real mocap: roles from features, lookups, trajectories, mirrored
roles, sidecar overrides, skeleton checks."""
import json
import os

import numpy as np
import pytest

from conftest import mocap_files, needs_mocap
from locomotion import quat
from locomotion.errors import LocomotionError
from locomotion.io import bvh
from locomotion.library import ClipLibrary, make_clip
from locomotion.model import Clip, Skeleton

pytestmark = needs_mocap


def _truth(name):
    """The role a take's name says (the library never reads it)."""
    for key, role in (("walk-turn-left", "turn_left"), ("walk-turn-right", "turn_right"),
                      ("_run_", "run"), ("_walk_", "walk")):
        if key in name:
            return role


@pytest.fixture(scope="module")
def lib(mocap_dir):
    return ClipLibrary.load(mocap_dir)


def _linked(tmp_path, pattern_list):
    """A folder of symlinks to some mocap takes (nothing copied)."""
    for pattern in pattern_list:
        for f in mocap_files(pattern):
            os.symlink(f, tmp_path / f.name)
    return tmp_path


def test_roles_come_from_features(lib):
    assert list(lib.clips) == sorted(lib.clips)
    read = {n: c for n, c in lib.clips.items() if not c.synthesized}
    assert len(read) == 36
    wrong = {n: c.role for n, c in read.items() if c.role != _truth(n)}
    assert not wrong
    assert set(lib.roles) == {"idle", "walk", "run", "turn_left", "turn_right"}
    assert lib.clips[lib.roles["idle"]].synthesized
    for role, name in lib.roles.items():
        assert lib.clips[name].role == role and lib.get(role) is lib.clips[name]
        assert lib.by_role(role) is lib.clips[name]
    assert lib.by_role("strafe_left") is None


def test_get_unknown_names_the_field(lib):
    with pytest.raises(LocomotionError) as e:
        lib.get("moonwalk")
    assert e.value.where == "moonwalk" and "roles" in e.value.what


def test_clips_are_metres_y_up_on_one_skeleton(lib):
    for c in lib:
        assert c.clip.units == "m" and c.clip.up_axis == "Y"
        assert c.clip.skeleton.same_topology(lib.skeleton) is None
        assert 1.0 < c.ann.body_height < 2.0


def test_trajectory_is_the_hips_on_the_ground_and_faces_the_travel(lib):
    c = lib.get("walk")
    hips = c.clip.global_positions()[:, c.clip.skeleton.index("Hips")]
    assert np.allclose(c.traj_pos[:, [0, 2]], hips[:, [0, 2]]) and not c.traj_pos[:, 1].any()
    v = np.diff(c.traj_pos, axis=0)
    facing = np.stack([np.sin(c.traj_yaw), np.zeros_like(c.traj_yaw), np.cos(c.traj_yaw)], 1)
    forward = (v * facing[1:]).sum() / np.linalg.norm(v[:, [0, 2]], axis=1).sum()
    assert forward > 0.95


def test_facing_follows_a_turned_world_not_bone_axes(lib):
    """Turning the whole take by 70 degrees about up turns traj_yaw by exactly that."""
    src = lib.get("turn_left")
    turn = quat.from_yaw(np.radians(70.0))
    rot = src.clip.rotations.copy()
    pos = src.clip.translations.copy()
    rot[:, 0] = quat.mul(turn, rot[:, 0])
    pos[:, 0] = quat.rotate(turn, pos[:, 0])
    turned = make_clip("t", "t", Clip(src.clip.skeleton, rot, pos, src.clip.frame_time))
    assert np.allclose(turned.traj_yaw - src.traj_yaw, np.radians(70.0), atol=1e-9)
    assert turned.ann.turn_rate == pytest.approx(src.ann.turn_rate, abs=1e-9)


def test_mirror_fills_a_missing_turn(tmp_path):
    lib = ClipLibrary.load(_linked(tmp_path, ["*_walk_normal_001.bvh",
                                              "*walk-turn-left_normal_00[12].bvh"]))
    name = lib.roles["turn_right"]
    c = lib.clips[name]
    assert c.mirrored_from == lib.roles["turn_left"] and name.endswith(".mirror")
    assert c.role == "turn_right" and c.ann.turn_rate < -0.3
    assert c.file == lib.clips[c.mirrored_from].file
    assert "strafe_right" not in lib.roles


def test_sidecar_overrides_role_and_fields(tmp_path):
    folder = _linked(tmp_path, ["*_walk_normal_001.bvh", "*_run_normal_001.bvh"])
    walk = next(folder.glob("*walk*.bvh"))
    (folder / (walk.name + ".clip.json")).write_text(json.dumps({"role": "run", "speed": 9.5}))
    lib = ClipLibrary.load(folder)
    c = lib.clips[walk.stem]
    assert c.role == "run" and c.ann.speed == 9.5
    assert c.ann.cadence > 1.5                       # not overridden: still detected


def test_malformed_sidecar_names_file_and_field(tmp_path):
    folder = _linked(tmp_path, ["*_walk_normal_001.bvh"])
    walk = next(folder.glob("*.bvh"))
    side = folder / (walk.name + ".clip.json")
    side.write_text(json.dumps({"blend": {"begin": 1.0, "blend_end": "soon",
                                          "blend_begin": 2, "end": 3}}))
    with pytest.raises(LocomotionError) as e:
        ClipLibrary.load(folder)
    assert e.value.where == str(side) and "blend.blend_end" in e.value.what


def test_folders_that_cannot_load(tmp_path):
    with pytest.raises(LocomotionError, match="no .bvh files"):
        ClipLibrary.load(tmp_path)
    _linked(tmp_path, ["*_walk_normal_001.bvh"])
    rot3 = ("Zrotation", "Xrotation", "Yrotation")
    sk = Skeleton(["Hips", "LeftFoot", "RightFoot"], [-1, 0, 0],
                  [[0, 1, 0], [0.1, -0.9, 0], [-0.1, -0.9, 0]],
                  [("Xposition", "Yposition", "Zposition") + rot3, rot3, rot3])
    rot = np.zeros((3, 3, 4))
    rot[..., 0] = 1
    bvh.save(Clip(sk, rot, np.broadcast_to(sk.offsets, (3, 3, 3)), 1 / 30), tmp_path / "z.bvh")
    with pytest.raises(LocomotionError) as e:
        ClipLibrary.load(tmp_path)
    assert "z.bvh" in e.value.what and "skeleton" in e.value.what

"""Issue 11, the analysis side: facing and up axis from the body, units, direction classes,
roles of short and moving clips, gait at any frame rate, in-place clips, representatives and
warnings. Test clips come from the generator and from ../shared/mocap read in place
(`variants.py` re-expresses them); nothing is copied into the repository."""
import json
import math

import numpy as np
import pytest

import variants as V
from conftest import needs_mocap
from locomotion import synth
from locomotion.analysis.roles import DIRECTION_CLASSES, direction_class
from locomotion.io import bvh
from locomotion.library import ClipLibrary, make_clip
from locomotion.model.clip import UNIT_SCALE


def _clip(path):
    return bvh.load(path).to_metres_y_up()


@pytest.fixture(scope="module")
def mocap_walk(walk_file):
    return _clip(walk_file)


# ---------------------------------------------------------------- facing follows the body
@pytest.mark.parametrize("source", ["synth_turn", "mocap_walk", "mocap_run"])
def test_features_do_not_change_with_rotated_joint_frames(source, request):
    if source == "synth_turn":
        clip = V.gait("walk_turn_left", 2)
    else:
        clip = _clip(request.getfixturevalue("walk_file" if source == "mocap_walk"
                                             else "run_file"))
    turned = V.rotated_frames(clip, seed=3)
    assert np.abs(turned.global_positions(True) - clip.global_positions(True)).max() < 1e-9
    assert not np.allclose(turned.skeleton.offsets, clip.skeleton.offsets)
    a, b = make_clip("a", "", clip), make_clip("b", "", turned)
    assert b.ann.speed == pytest.approx(a.ann.speed, rel=0.01)
    assert abs(math.degrees(b.ann.direction - a.ann.direction)) < 3
    assert b.ann.turn_rate == pytest.approx(a.ann.turn_rate, abs=0.01)
    assert b.role == a.role and b.direction_class == a.direction_class


def test_facing_on_zero_offset_lateral_joints():
    """CMU's LHipJoint/RHipJoint and clavicle joints sit on one point: facing uses the pairs
    below them, so a turning walk still turns and travels forward."""
    turn = V.gait("walk_turn_left", 2)
    cmu = V.cmu_like(turn)
    assert "LHipJoint" in cmu.skeleton.names
    a, b = make_clip("a", "", turn), make_clip("b", "", cmu)
    assert b.ann.turn_rate == pytest.approx(a.ann.turn_rate, rel=0.01) and b.ann.turn_rate > 0.5
    assert abs(math.degrees(b.ann.direction)) < 3 and b.role == "turn_left"


def test_facing_follows_the_toes_when_the_sides_are_mislabelled():
    """Left and right names swapped on the upper body: the shoulder pair points backwards, the
    planted toes say where forward is."""
    clip = V.gait("walk", 2)
    names = [n.replace("Left", "Tmp").replace("Right", "Left").replace("Tmp", "Right")
             if ("Shoulder" in n or "Arm" in n or "Hand" in n) else n
             for n in clip.skeleton.names]
    sk = clip.skeleton
    from locomotion.model import Clip, Skeleton
    swapped = Clip(Skeleton(tuple(names), sk.parents, sk.offsets, sk.channels, sk.site_parents,
                            sk.site_offsets), clip.rotations, clip.translations, clip.frame_time)
    lc = make_clip("s", "", swapped)
    assert lc.role == "walk" and abs(math.degrees(lc.ann.direction)) < 3


# ---------------------------------------------------------------- units and up axis
@pytest.mark.parametrize("unit", ["asf", "mm", "dm", "in", "cm"])
def test_units_are_detected_from_the_body(tmp_path, mocap_walk, unit):
    path = V.save(V.scaled(mocap_walk, UNIT_SCALE[unit]), tmp_path, f"walk_{unit}")
    raw = bvh.load(path)
    assert raw.units == unit and raw.scale_to_metres == UNIT_SCALE[unit]
    lib = ClipLibrary.load(tmp_path, cache=False)
    c = lib.clips[f"walk_{unit}"]
    ref = make_clip("ref", "", mocap_walk)
    assert c.ann.body_height == pytest.approx(ref.ann.body_height, rel=0.05)
    assert c.ann.speed == pytest.approx(ref.ann.speed, rel=0.05)


def test_inspect_reports_asf_units_and_scale(tmp_path, mocap_walk, capsys):
    from locomotion.cli import main
    path = V.save(V.scaled(mocap_walk, UNIT_SCALE["asf"]), tmp_path, "walk")
    assert main(["inspect", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["units"] == "asf" and info["scale_to_m"] == pytest.approx(0.0254 / 0.45)


def test_a_body_no_unit_makes_human_gets_a_plain_scale_and_a_warning(tmp_path):
    walk = V.gait("walk", 2)
    V.save(V.scaled(walk, 0.37), tmp_path, "giant")          # 1 unit = 0.37 m: 4 units tall
    raw = bvh.load(tmp_path / "giant.bvh")
    assert raw.units == "scaled" and raw.scale_to_metres * 4.2 == pytest.approx(1.55, rel=0.1)
    lib = ClipLibrary.load(tmp_path, cache=False)
    assert any(w["code"] == "units" and w["clip"] == "giant" for w in lib.warnings)


def test_sidecar_units_win_over_detection(tmp_path):
    walk = V.gait("walk", 2)
    V.save(V.scaled(walk, 0.01), tmp_path, "walk")            # detected as cm
    (tmp_path / "walk.bvh.clip.json").write_text(json.dumps({"units": "mm"}))
    lib = ClipLibrary.load(tmp_path, cache=False)
    c = lib.clips["walk"]
    assert c.clip.height() == pytest.approx(walk.height() / 10, rel=1e-6)
    (tmp_path / "walk.bvh.clip.json").write_text(json.dumps({"units": "furlong"}))
    with pytest.raises(Exception) as e:
        ClipLibrary.load(tmp_path, cache=False)
    assert "units" in str(e.value)


def test_z_up_t_pose_with_a_long_end_site_along_minus_y_stays_z_up(tmp_path):
    from locomotion import quat
    from locomotion.model import Clip, Skeleton
    still = V.gait("walk", 1).frames(0, 5)
    rot = np.zeros_like(still.rotations)
    rot[..., 0] = 1.0                                         # the rest (T-)pose
    tpose = V.z_up(Clip(still.skeleton, rot, still.translations, still.frame_time, "t"))
    sk = tpose.skeleton
    head = sk.index("Head")
    root_rot = tpose.rotations[0, 0]
    site = quat.rotate(quat.inv(root_rot), np.array([0.0, -1.9, 0.0]))   # world -Y, 1.9 m
    skel = Skeleton(sk.names, sk.parents, sk.offsets, sk.channels,
                    np.concatenate([sk.site_parents, [head]]),
                    np.concatenate([sk.site_offsets, site[None]]))
    clip = Clip(skel, tpose.rotations, tpose.translations, tpose.frame_time, "t")
    ext = clip.global_positions(True)[0]
    assert np.ptp(ext[:, 1]) > np.ptp(ext[:, 2])              # the widest extent is Y
    path = V.save(clip, tmp_path, "tpose")
    loaded = bvh.load(path)
    assert loaded.up_axis == "Z" and loaded.units == "m"
    up = loaded.to_metres_y_up().global_positions()[0]
    rest = Clip(still.skeleton, rot, still.translations, still.frame_time).global_positions()[0]
    assert np.ptp(up[:, 1]) == pytest.approx(np.ptp(rest[:, 1]), rel=1e-6)


# ---------------------------------------------------------------- direction classes
def test_direction_classes_cover_the_circle():
    seen = [direction_class(math.radians(d)) for d in range(-180, 181, 5)]
    assert set(seen) == set(DIRECTION_CLASSES)
    assert direction_class(math.radians(10)) == "forward"
    assert direction_class(math.radians(20)) == "diagonal_left"
    assert direction_class(math.radians(-35)) == "diagonal_right"
    assert direction_class(math.radians(90)) == "strafe_left"
    assert direction_class(math.radians(-140)) == "back_diagonal_right"
    assert direction_class(math.radians(175)) == "back"


@pytest.mark.parametrize("degrees", [20, 35, -20, -35])
def test_diagonal_walks_are_never_walks(degrees):
    lc = make_clip("d", "", V.diagonal_walk(degrees))
    side = "left" if degrees > 0 else "right"
    assert lc.direction_class == f"diagonal_{side}" and lc.role == f"diagonal_{side}"


def test_a_diagonal_turning_walk_is_not_a_turn():
    lc = make_clip("d", "", V.gait("walk_turn_left", 2, direction=math.radians(30)))
    assert lc.ann.turn_rate > 0.5 and lc.role == "diagonal_left"


def test_turning_on_the_spot_is_a_turn_in_place():
    lc = make_clip("t", "", V.gait("walk", 2, speed=0.0, turn_rate=math.radians(60)))
    assert lc.role == "turn_in_place_left"


# ---------------------------------------------------------------- short and moving clips
def _sprint():
    """A 5 m/s sprint with 0.8 s strides, cut to 0.7 s: less than one stride, not a loop."""
    run = V.gait("run", 3, new_name="sprint", speed=5.0, cycle_frames=48, swing_frames=32)
    return V.cut(run, 0.7, start=10)


def test_a_sprint_cut_to_0_7_s_is_a_one_shot_run():
    lc = make_clip("sprint", "", _sprint())
    assert len(lc.ann.key_times) == 0 and not lc.loopable and not lc.ann.loop
    assert lc.role == "run" and lc.ann.speed > 4.0


@needs_mocap
def test_a_mocap_run_cut_to_0_7_s_is_a_one_shot_run(run_file):
    lc = make_clip("sprint", "", V.cut(_clip(run_file), 0.7, start=5))
    assert len(lc.ann.key_times) == 0 and not lc.loopable and lc.role == "run"


def test_moving_clips_are_never_idle_and_tiny_ones_take_no_role(tmp_path):
    walk = V.gait("walk", 3)
    V.save(walk, tmp_path, "walk")
    V.save(synth.generate("idle"), tmp_path, "idle")
    V.save(V.cut(walk, 1 / 60, start=5), tmp_path, "a_slide")            # 2 frames, 1.4 m/s
    V.save(walk.frames(3, 4), tmp_path, "a_frame")                        # 1 frame
    V.save(_sprint(), tmp_path, "sprint")
    lib = ClipLibrary.load(tmp_path, cache=False)
    assert lib.roles["idle"] == "idle" and lib.roles["walk"] == "walk"
    assert lib.clips["a_slide"].role is None and lib.clips["a_frame"].role is None
    assert lib.clips["sprint"].role == "run" and lib.roles["run"] == "sprint"
    codes = {(w["clip"], w["code"]) for w in lib.warnings}
    assert {("a_slide", "too_short"), ("a_frame", "too_short"), ("sprint", "not_loopable"),
            ("sprint", "role_not_loopable")} <= codes
    for c in lib:
        if c.role == "idle":
            assert c.ann.speed < 0.1 * c.ann.body_height


def test_a_loopable_clip_represents_its_role_before_a_one_shot(tmp_path):
    V.save(V.gait("run", 3), tmp_path, "run_long")
    V.save(_sprint(), tmp_path, "a_sprint")
    lib = ClipLibrary.load(tmp_path, cache=False)
    assert lib.roles["run"] == "run_long"
    assert not any(w["code"] == "role_not_loopable" for w in lib.warnings)


def test_exact_ties_are_decided_by_name_and_reported(tmp_path):
    walk = V.gait("walk", 3)
    V.save(walk, tmp_path, "walk_b")
    V.save(walk, tmp_path, "walk_a")
    lib = ClipLibrary.load(tmp_path, cache=False)
    assert lib.roles["walk"] == "walk_a"
    assert any(w["code"] == "tie" and w["clip"] == "walk_a" for w in lib.warnings)
    missing = [w for w in lib.warnings if w["code"] == "missing_roles"]
    assert missing and "run" in missing[0]["message"] and missing[0]["clip"] is None


# ---------------------------------------------------------------- gait at any frame rate
@needs_mocap
@pytest.mark.parametrize("fps", [24, 120])
@pytest.mark.parametrize("take,role", [("walk_normal_001", "walk"), ("walk_active_001", "walk"),
                                       ("walk_elderly_001", "walk"), ("run_normal_001", "run"),
                                       ("run_elderly_001", "run"), ("run_exhausted_001", "run")])
def test_walks_stay_walks_and_runs_stay_runs_at_any_frame_rate(mocap_dir, fps, take, role):
    clip = V.resampled(_clip(mocap_dir / f"dataset-2_{take}.bvh"), fps)
    assert clip.frame_time == pytest.approx(1 / fps)
    lc = make_clip(take, "", clip)
    assert lc.role == role
    if role == "walk":
        assert lc.ann.flight == 0.0 and lc.ann.bounce > 0


@pytest.mark.parametrize("cycle_frames,swing_frames", [(52, 21), (50, 20)])
def test_a_quick_walk_is_not_a_run(cycle_frames, swing_frames):
    """A brisk walk at 2.3-2.4 steps a second (CMU's walks reach 2.29) keeps double support
    and vaults over the stance leg: a walk, whatever its cadence."""
    lc = make_clip("w", "", V.gait("walk", 3, cycle_frames=cycle_frames,
                                   swing_frames=swing_frames, speed=1.7))
    assert lc.ann.cadence > 2.25 and lc.ann.bounce > 0 and lc.role == "walk"


def test_one_frame_gaps_are_not_flight():
    from locomotion.analysis.features import flight_fraction
    c = np.ones((40, 2), bool)
    c[10, :] = False                      # one frame with both feet up at 24 fps: 42 ms
    c[20:22, :] = False                   # two frames: 83 ms
    assert flight_fraction(c, 1 / 24) == pytest.approx(2 / 40)
    assert flight_fraction(c, 1 / 120) == 0.0   # 2 frames at 120 fps: 17 ms


# ---------------------------------------------------------------- in-place clips
@pytest.mark.parametrize("source", ["synth", "mocap"])
def test_a_walk_recorded_in_place_gets_root_motion(source, request):
    walk = V.gait("walk", 3) if source == "synth" else request.getfixturevalue("mocap_walk")
    ref = make_clip("ref", "", walk)
    still = V.in_place(walk)
    lc = make_clip("in_place", "", still)
    assert lc.in_place and not ref.in_place
    assert lc.role == "walk" and lc.loopable
    assert lc.ann.speed == pytest.approx(ref.ann.speed, rel=0.05)


def test_an_idle_is_not_in_place_locomotion():
    lc = make_clip("idle", "", synth.generate("idle"))
    assert not lc.in_place and lc.role == "idle"

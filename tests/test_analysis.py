"""Feet detection, contact cleaning, and invariance of the analysis to frame rate, body size
and units (mocap where needed)."""
import numpy as np
import pytest

from locomotion import quat
from locomotion.analysis import annotate
from locomotion.analysis import contacts as C
from locomotion.analysis.feet import find_feet, side_of, side_pairs, tokens
from locomotion.io import bvh
from locomotion.model import Clip, Skeleton

# A CMU-like skeleton standing in its rest pose (metres, Y up, facing +Z, left at +X).
CMU = [("Hips", -1, (0, 0.95, 0)),
       ("LHipJoint", 0, (0, 0, 0)), ("LeftUpLeg", 1, (0.09, -0.05, 0)),
       ("LeftLeg", 2, (0, -0.42, 0)), ("LeftFoot", 3, (0, -0.41, 0)),
       ("LeftToeBase", 4, (0, -0.05, 0.13)),
       ("RHipJoint", 0, (0, 0, 0)), ("RightUpLeg", 6, (-0.09, -0.05, 0)),
       ("RightLeg", 7, (0, -0.42, 0)), ("RightFoot", 8, (0, -0.41, 0)),
       ("RightToeBase", 9, (0, -0.05, 0.13)),
       ("Spine", 0, (0, 0.1, 0)), ("Neck", 11, (0, 0.45, 0)), ("Head", 12, (0, 0.15, 0)),
       ("LeftShoulder", 12, (0.05, 0, 0)), ("LeftArm", 14, (0.15, 0, 0)),
       ("RightShoulder", 12, (-0.05, 0, 0)), ("RightArm", 16, (-0.15, 0, 0))]


def _skeleton(names=None):
    n = names or [j[0] for j in CMU]
    return Skeleton(n, [j[1] for j in CMU], np.array([j[2] for j in CMU], float))


def _rest_positions(sk):
    F, J = 2, sk.num_joints
    rot = np.zeros((F, J, 4))
    rot[..., 0] = 1
    clip = Clip(sk, rot, np.broadcast_to(sk.offsets, (F, J, 3)), 1 / 30)
    return clip.global_positions()


def test_name_tokens_and_sides():
    assert tokens("mixamorig:LeftToeBase") == ["mixamorig", "left", "toe", "base"]
    assert tokens("lAnkle") == ["l", "ankle"]
    for name, side in [("LeftFoot", "left"), ("Foot_L", "left"), ("lAnkle", "left"),
                       ("Toes_R", "right"), ("Bip01 R Foot", "right"), ("foot.l", "left"),
                       ("RightToeBase", "right"), ("Hips", None), ("Spine", None)]:
        assert side_of(name) == side, name


def test_feet_by_name_in_several_conventions():
    sk = _skeleton()
    assert find_feet(sk, _rest_positions(sk)) == {"left": (4, 5), "right": (9, 10)}
    conventions = [("Foot_L", "Toes_L", "Foot_R", "Toes_R"),
                   ("lAnkle", "lToe", "rAnkle", "rToe"),
                   ("mixamorig:LeftFoot", "mixamorig:LeftToeBase",
                    "mixamorig:RightFoot", "mixamorig:RightToeBase"),
                   ("Bip01 L Foot", "Bip01 L Toe0", "Bip01 R Foot", "Bip01 R Toe0")]
    for lf, lt, rf, rt in conventions:
        names = [j[0] for j in CMU]
        names[4], names[5], names[9], names[10] = lf, lt, rf, rt
        sk = _skeleton(names)
        assert find_feet(sk, _rest_positions(sk)) == {"left": (4, 5), "right": (9, 10)}, lf


def test_feet_by_topology_when_names_say_nothing():
    """Ankle = end of the second long bone of the two lowest chains; left from geometry."""
    sk = _skeleton([f"joint{j}" for j in range(len(CMU))])
    assert find_feet(sk, _rest_positions(sk)) == {"left": (4, 5), "right": (9, 10)}


def test_side_pairs_by_name():
    sk = _skeleton()
    p = side_pairs(sk)
    assert p[sk.index("LeftFoot")] == sk.index("RightFoot")
    assert p[sk.index("RightArm")] == sk.index("LeftArm")
    assert p[sk.index("LHipJoint")] == sk.index("RHipJoint")
    assert p[sk.index("Spine")] == sk.index("Spine")


def test_clean_scales_with_frame_rate():
    """The same contact pattern at 30 and 120 fps cleans to the same times."""
    pattern = [(0.0, 0.5), (0.52, 0.9), (1.3, 1.32), (1.6, 2.0)]   # a 20 ms gap, a 20 ms blip
    cleaned = []
    for fps in (30, 120):
        t = np.arange(int(2.0 * fps)) / fps
        mask = np.zeros(len(t), bool)
        for a, b in pattern:
            mask[(t >= a - 1e-9) & (t < b - 1e-9)] = True
        r = C.runs(C.clean(mask, 1 / fps)) / fps
        cleaned.append(r)
    for r in cleaned:
        assert r.shape == (2, 2)          # gap filled, blip dropped
    assert np.allclose(cleaned[0], cleaned[1], atol=1 / 30)


def test_ranges_round_trip():
    c = np.zeros((50, 2), bool)
    c[3:10, 0] = c[20:50, 0] = c[0:15, 1] = True
    r = C.ranges(c)
    assert r == {"left": [[3, 10], [20, 50]], "right": [[0, 15]]}
    assert np.array_equal(C.from_ranges(r, 50), c)


def _upsample(clip, k):
    """Every frame interval split into k by slerp/lerp: the same motion at k x the rate."""
    F = clip.num_frames
    t = np.arange((F - 1) * k + 1) / k
    i = np.minimum(t.astype(int), F - 2)
    a = (t - i)[:, None]
    rot = quat.slerp(clip.rotations[i], clip.rotations[i + 1], np.broadcast_to(a, (len(t), clip.skeleton.num_joints)))
    pos = clip.translations[i] * (1 - a[..., None]) + clip.translations[i + 1] * a[..., None]
    return Clip(clip.skeleton, rot, pos, clip.frame_time / k, clip.name, clip.units, clip.up_axis)


def _contact_times(ann):
    return {s: np.array(r, float) * ann.frame_time for s, r in C.ranges(ann.contacts).items()}


def test_frame_rate_does_not_change_the_analysis(walk_file):
    clip = bvh.load(walk_file)
    a30, a60 = annotate(clip), annotate(_upsample(clip, 2))
    t30, t60 = _contact_times(a30), _contact_times(a60)
    for side in ("left", "right"):
        assert t30[side].shape == t60[side].shape
        assert np.abs(t30[side] - t60[side]).max() <= 2 / 30 + 1e-6
    assert a60.speed == pytest.approx(a30.speed, rel=0.01)
    assert a60.cadence == pytest.approx(a30.cadence, rel=0.03)
    assert len(a60.key_times) == len(a30.key_times)


def test_body_size_and_units_do_not_change_contacts(walk_file):
    clip = bvh.load(walk_file)                                    # centimetres
    metres = clip.to_metres_y_up()
    tall = Clip(metres.skeleton.scaled(1.3), metres.rotations, metres.translations * 1.3,
                metres.frame_time, units="m")
    a_cm, a_m, a_tall = annotate(clip), annotate(metres), annotate(tall)
    assert np.array_equal(a_cm.contacts, a_m.contacts)
    assert np.array_equal(a_m.contacts, a_tall.contacts)
    assert a_cm.ground == pytest.approx(100 * a_m.ground)          # the clip's own units
    assert a_cm.speed == pytest.approx(a_m.speed)                  # m/s always
    assert a_tall.speed == pytest.approx(1.3 * a_m.speed)
    assert a_tall.turn_rate == pytest.approx(a_m.turn_rate, abs=1e-9)


def test_single_frame_and_stationary_clips(walk_file):
    clip = bvh.load(walk_file)
    still = clip.frames(0, 1)
    a = annotate(still)
    assert a.key_times.shape == (0, 5) and not a.locomotion and a.speed == 0.0
    standing = clip.frames(0, 12)                                  # the take starts standing
    b = annotate(standing)
    assert not b.locomotion and b.contacts.all()
    assert b.blend["begin"] < b.blend["blend_end"] <= b.blend["blend_begin"] < b.blend["end"]


def test_z_up_clip_gives_the_same_analysis(walk_file):
    clip = bvh.load(walk_file)
    to_z = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0])    # +90 deg about X
    rot, pos = clip.rotations.copy(), clip.translations.copy()
    rot[:, 0] = quat.mul(to_z, rot[:, 0])
    pos[:, 0] = quat.rotate(to_z, pos[:, 0])
    z_up = Clip(clip.skeleton, rot, pos, clip.frame_time, units="cm", up_axis="Z")
    a, b = annotate(clip), annotate(z_up)
    assert np.array_equal(a.contacts, b.contacts)
    assert b.speed == pytest.approx(a.speed) and b.turn_rate == pytest.approx(a.turn_rate)
    assert b.ground == pytest.approx(a.ground)

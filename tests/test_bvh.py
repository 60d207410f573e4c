"""BVH reader/writer: layouts and formatting variants, units and up axis, save/load round
trips, and every malformed case naming the file and the 1-based line."""
import itertools
import math

import numpy as np
import pytest

from test_fk import parse_bvh, reference_positions
from locomotion import quat
from locomotion.io import bvh
from locomotion.io.bvh import BVHError
from locomotion.model import Clip, Skeleton

ORDERS = ["".join(p) for p in itertools.permutations("XYZ")]

# A tiny valid file; the malformed cases below edit single lines of it (1-based numbers).
BASE = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Spine
\t{
\t\tOFFSET 0 10 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 5 0
\t\t}
\t}
\tJOINT Leg
\t{
\t\tOFFSET 5 -10 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 -10 0
\t\t}
\t}
}
MOTION
Frames: 3
Frame Time: 0.04
1 90 3 10 20 30 5 6 7 -8 9 10
2 91 3 11 21 31 6 7 8 -9 10 11
3 92 3 12 22 32 7 8 9 -10 11 12
""".splitlines()


def write(tmp_path, lines, name="bad.bvh", newline="\n", prefix=b""):
    path = tmp_path / name
    path.write_bytes(prefix + (newline.join(lines) + newline).encode())
    return path


def edit(line_no, text):
    lines = list(BASE)
    lines[line_no - 1] = text
    return lines


def check_against_reference(path, tol=1e-9):
    """Our loader's FK equals the independent parser + matrix chain of test_fk."""
    clip = bvh.load(path)
    joints, sites, frame_time, data = parse_bvh(path)
    want = reference_positions(joints, sites, data)
    got = clip.global_positions(end_sites=True)
    assert got.shape == want.shape
    assert np.abs(got - want).max() < tol * max(1.0, np.abs(want).max())
    assert clip.frame_time == frame_time
    return clip


# ---------------------------------------------------------------- layouts and formatting
@pytest.mark.parametrize("order", ORDERS)
def test_any_rotation_order_and_position_channels_anywhere(tmp_path, order):
    rng = np.random.default_rng(sum(map(ord, order)))
    rot = " ".join(f"{a}rotation" for a in order)
    pos_mixed = "Zposition Xposition Yposition"
    lines = ["HIERARCHY", "ROOT R", "{", "OFFSET 1 2 3",
             f"CHANNELS 6 {rot[:10]} {pos_mixed} {rot[10:]}",  # positions between rotations
             "JOINT A", "{", "OFFSET 0 4 0", f"CHANNELS 3 {rot}",
             "JOINT B", "{", "OFFSET 2 0 0", f"CHANNELS 6 {rot} Xposition Yposition Zposition",
             "End Site", "{", "OFFSET 0 0 3", "}", "}", "}", "}", "MOTION", "Frames: 4",
             "Frame Time: 0.0333333"]
    lines += [" ".join(f"{x:.6f}" for x in row) for row in rng.uniform(-180, 180, (4, 15))]
    clip = check_against_reference(write(tmp_path, lines))
    assert clip.skeleton.channels[1] == tuple(rot.split())
    assert list(clip.skeleton.has_translation) == [True, False, True]


def test_zero_three_six_channels_and_rotation_subsets(tmp_path):
    lines = ["HIERARCHY", "ROOT R", "{", "OFFSET 0 0 0", "CHANNELS 0",
             "JOINT A", "{", "OFFSET 0 1 0", "CHANNELS 3 Xposition Yposition Zposition",
             "JOINT B", "{", "OFFSET 0 1 0", "CHANNELS 1 Yrotation",
             "JOINT C", "{", "OFFSET 1 0 0", "CHANNELS 2 Zrotation Xrotation",
             "End Site", "{", "OFFSET 0 1 0", "}", "}", "}", "}",
             "JOINT D", "{", "OFFSET -1 0 0", "CHANNELS 0", "End Site", "{", "OFFSET 0 0 1", "}", "}",
             "}", "MOTION", "Frames: 2", "Frame Time: 0.1",
             "0.5 1.5 -0.5 30 45 -60", "0 2 0 -90 10 170"]
    clip = check_against_reference(write(tmp_path, lines))
    assert [len(c) for c in clip.skeleton.channels] == [0, 3, 1, 2, 0]
    assert clip.skeleton.num_end_sites == 2
    # the joint with position channels only takes them as its translation, unrotated
    assert np.array_equal(clip.translations[:, 1], [[0.5, 1.5, -0.5], [0, 2, 0]])
    assert np.array_equal(clip.rotations[:, 1], [[1, 0, 0, 0]] * 2)


def test_end_sites_keep_file_order(tmp_path):
    clip = bvh.load(write(tmp_path, BASE))
    assert list(clip.skeleton.site_parents) == [1, 2]
    assert np.array_equal(clip.skeleton.site_offsets, [[0, 5, 0], [0, -10, 0]])


def test_crlf_bom_tabs_and_blank_lines_read_the_same(tmp_path):
    plain = bvh.load(write(tmp_path, BASE, "plain.bvh"))
    messy = []
    for i, ln in enumerate(BASE):
        messy.append("  \t " + ln.replace(" ", " \t  ") + "\t ")
        if i % 3 == 0:
            messy.append("")
            messy.append("   \t")
    variants = [write(tmp_path, BASE, "crlf.bvh", newline="\r\n"),
                write(tmp_path, BASE, "bom.bvh", prefix=b"\xef\xbb\xbf"),
                write(tmp_path, messy, "messy.bvh", newline="\r\n", prefix=b"\xef\xbb\xbf")]
    for path in variants:
        clip = bvh.load(path)
        assert clip.skeleton.names == plain.skeleton.names
        assert np.array_equal(clip.rotations, plain.rotations)
        assert np.array_equal(clip.translations, plain.translations)
        assert clip.frame_time == plain.frame_time == 0.04


def test_many_frames_and_trailing_extra_rows(tmp_path):
    rows = [" ".join(["0"] * 12)] * 2000
    lines = BASE[:25] + ["Frames: 2000", "Frame Time: 0.008333"] + rows + ["", "1 2 3"]
    clip = bvh.load(write(tmp_path, lines))
    assert clip.num_frames == 2000 and clip.frame_time == 0.008333


# ---------------------------------------------------------------- units and up axis
def humanoid_lines(scale, up="Y", frames=2):
    """A 1.70 m person (metres * scale), feet at 0; `up` "Z" maps (x, y, z) -> (x, -z, y)."""
    def off(x, y, z):
        v = np.array([x, y, z]) * scale
        if up == "Z":
            v = np.array([v[0], -v[2], v[1]])
        return "OFFSET " + " ".join(f"{c:.6f}" for c in v)
    ch = "CHANNELS 3 Zrotation Xrotation Yrotation"
    leg = lambda s, n: [f"JOINT {n}Hip", "{", off(0.1 * s, -0.05, 0), ch, f"JOINT {n}Knee", "{",
                        off(0, -0.43, 0), ch, f"JOINT {n}Ankle", "{", off(0, -0.42, 0), ch,
                        "End Site", "{", off(0, -0.05, 0.12), "}", "}", "}", "}"]
    arm = lambda s, n: [f"JOINT {n}Shoulder", "{", off(0.18 * s, 0.15, 0), ch, f"JOINT {n}Elbow", "{",
                        off(0.28 * s, 0, 0), ch, "End Site", "{", off(0.25 * s, 0, 0), "}", "}", "}"]
    lines = ["HIERARCHY", "ROOT Hips", "{", off(0, 0.95, 0),
             "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
             "JOINT Spine", "{", off(0, 0.3, 0), ch, "JOINT Chest", "{", off(0, 0.2, 0), ch,
             *arm(1, "L"), *arm(-1, "R"), "JOINT Head", "{", off(0, 0.1, 0), ch,
             "End Site", "{", off(0, 0.15, 0), "}", "}", "}", "}", *leg(1, "L"), *leg(-1, "R"), "}"]
    root = np.array([0, 0.95, 0]) * scale
    if up == "Z":
        root = np.array([root[0], -root[2], root[1]])
    joints = sum(1 for ln in lines if ln.startswith(("ROOT", "JOINT")))
    row = " ".join(f"{c:.6f}" for c in root) + " 0" * (3 * joints)
    return lines + ["MOTION", f"Frames: {frames}", "Frame Time: 0.0333333"] + [row] * frames


@pytest.mark.parametrize("units,scale", [("m", 1.0), ("cm", 100.0), ("in", 1 / 0.0254)])
@pytest.mark.parametrize("up", ["Y", "Z"])
def test_units_and_up_axis_detection_without_rescaling(tmp_path, units, scale, up):
    path = write(tmp_path, humanoid_lines(scale, up), "person.bvh")
    clip = bvh.load(path)
    assert (clip.units, clip.up_axis) == (units, up)
    assert clip.height() == pytest.approx(1.70 * scale, rel=1e-5)
    assert clip.scale_to_metres == {"m": 1.0, "cm": 0.01, "in": 0.0254}[units]
    joints, _, _, _ = parse_bvh(path)
    assert np.array_equal(clip.skeleton.offsets, [j["offset"] for j in joints])  # raw file values
    metres = clip.to_metres_y_up()
    assert (metres.units, metres.up_axis) == ("m", "Y")
    assert metres.height() == pytest.approx(1.70, rel=1e-5)
    ref = bvh.load(write(tmp_path, humanoid_lines(1.0, "Y"), "ref.bvh")).global_positions(True)
    assert np.abs(metres.global_positions(True) - ref).max() < 1e-5


# ---------------------------------------------------------------- writer round trips
def assert_round_trip(clip, tmp_path, tol=1e-6, same_detection=True):
    path = tmp_path / "copy.bvh"
    bvh.save(clip, path)
    back = bvh.load(path)
    assert back.skeleton.names == clip.skeleton.names
    assert np.array_equal(back.skeleton.parents, clip.skeleton.parents)
    assert back.num_frames == clip.num_frames and back.frame_time == clip.frame_time
    if same_detection:  # a file carries no units: they are detected again from the data
        assert (back.units, back.up_axis) == (clip.units, clip.up_axis)
    err = np.abs(back.global_positions(True) - clip.global_positions(True)).max()
    assert err < tol * clip.height(), err
    return back


def test_round_trip_of_random_layouts_in_metres(tmp_path):
    rng = np.random.default_rng(5)
    for order in ORDERS:
        lines = humanoid_lines(1.0)
        lines = [ln.replace("Zrotation Xrotation Yrotation", " ".join(f"{a}rotation" for a in order))
                 for ln in lines]
        clip = bvh.load(write(tmp_path, lines, "person.bvh"))
        F, J = 6, clip.skeleton.num_joints
        rot = quat.normalize(rng.normal(size=(F, J, 4)))
        pos = np.repeat(clip.skeleton.offsets[None], F, 0)
        pos[:, 0] = rng.uniform(-5, 5, (F, 3))
        moved = Clip(clip.skeleton, rot, pos, 1 / 120, "x", clip.units, clip.up_axis)
        back = assert_round_trip(moved, tmp_path, same_detection=False)  # random limbs: any axis
        assert back.skeleton.channels == clip.skeleton.channels  # the file's own layout
        # translations off the offsets (e.g. after retargeting) get position channels
        pos[:, 1:] += rng.uniform(-1e-3, 1e-3, (F, J - 1, 3))
        stretched = Clip(clip.skeleton, rot, pos, 1 / 120, "x", clip.units, clip.up_axis)
        back = assert_round_trip(stretched, tmp_path, same_detection=False)
        assert back.skeleton.has_translation.all()


def test_round_trip_of_a_code_built_clip_without_channels(tmp_path):
    rng = np.random.default_rng(6)
    sk = Skeleton(("root", "a", "b", "c"), [-1, 0, 1, 1], rng.uniform(-0.5, 0.5, (4, 3)) + [0, 0.6, 0],
                  site_parents=[2, 3], site_offsets=[[0, 0.2, 0], [0.1, 0, 0]])
    rot = quat.normalize(rng.normal(size=(5, 4, 4)))
    pos = np.repeat(sk.offsets[None], 5, 0)
    pos[:, 0] = rng.normal(size=(5, 3))
    clip = Clip(sk, rot, pos, 0.05, "code")
    assert_round_trip(clip, tmp_path, same_detection=False)


def test_round_trip_of_a_mocap_file(walk_file, tmp_path):
    assert_round_trip(bvh.load(walk_file), tmp_path)


def test_save_is_atomic_and_leaves_no_temporary(tmp_path):
    clip = bvh.load(write(tmp_path, BASE, "base.bvh"))
    bvh.save(clip, tmp_path / "out.bvh")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["base.bvh", "out.bvh"]


# ---------------------------------------------------------------- malformed input
MALFORMED = {
    # name: (lines or bytes, expected 1-based line, words the message must contain)
    "truncated hierarchy at end of file": (BASE[:18], 18, "truncated"),
    "truncated inside an OFFSET": (BASE[:16] + ["\t\tOFFSET 5 -10"], 17, "truncated"),
    "joint not closed before MOTION": (BASE[:22] + BASE[24:], 23, "truncated"),
    "no MOTION section": (BASE[:24], 24, "MOTION"),
    "fewer frame rows than Frames:": (edit(26, "Frames: 5"), 26, "5 frames"),
    "row with too many numbers": (edit(29, BASE[28] + " 13"), 29, "13 values"),
    "row with too few numbers": (edit(30, "3 92 3 12 22 32 7 8 9 -10 11"), 30, "11 values"),
    "non-numeric frame value": (edit(29, BASE[28].replace("91", "9l")), 29, "not a number"),
    "non-numeric OFFSET": (edit(17, "\t\tOFFSET 5 x 0"), 17, "not a number"),
    "NaN in a frame row": (edit(28, BASE[27].replace("90", "nan")), 28, "not finite"),
    "inf in an OFFSET": (edit(8, "\t\tOFFSET 0 inf 0"), 8, "not finite"),
    "unknown channel name": (edit(9, "\t\tCHANNELS 3 Zrotation Wrotation Yrotation"), 9, "unknown channel"),
    "CHANNELS count too small": (edit(18, "\t\tCHANNELS 2 Zrotation Xrotation Yrotation"), 18, "declares 2"),
    "CHANNELS count too large": (edit(18, "\t\tCHANNELS 4 Zrotation Xrotation Yrotation"), 18, "declares 4"),
    "CHANNELS count not an integer": (edit(18, "\t\tCHANNELS three Zrotation"), 18, "not an integer"),
    "extra closing brace": (BASE[:24] + ["}"] + BASE[24:], 25, "unbalanced"),
    "missing opening brace": (BASE[:6] + BASE[7:], 7, "expected '{'"),
    "extra opening brace": (BASE[:7] + ["\t{"] + BASE[7:], 8, "unexpected '{'"),
    "duplicate joint name": (edit(15, "\tJOINT Spine"), 15, "duplicate joint name 'Spine'"),
    "missing Frame Time": (BASE[:26] + BASE[27:], 27, "Frame Time"),
    "zero Frame Time": (edit(27, "Frame Time: 0"), 27, "positive"),
    "negative Frame Time": (edit(27, "Frame Time: -0.04"), 27, "positive"),
    "non-numeric Frame Time": (edit(27, "Frame Time: fast"), 27, "not a number"),
    "missing Frames": (BASE[:25] + BASE[26:], 26, "Frames"),
    "empty file": (b"", 1, "empty"),
    "blank file": (b"  \n\t\n\r\n", 1, "empty"),
    "binary file": (bytes(range(256)) * 4, 1, "binary"),
    "not UTF-8 text": (b"HIERARCHY\nROOT \xff\xfe\n{\n", 2, "UTF-8"),
    "not a BVH file": (b"hello world\n", 1, "HIERARCHY"),
}


def write_case(tmp_path, content):
    if isinstance(content, bytes):
        path = tmp_path / "bad.bvh"
        path.write_bytes(content)
        return path
    return write(tmp_path, content)


@pytest.mark.parametrize("case", list(MALFORMED))
def test_malformed_input_names_file_and_line(tmp_path, case):
    content, line, words = MALFORMED[case]
    path = write_case(tmp_path, content)
    with pytest.raises(BVHError) as info:
        bvh.load(path)
    e = info.value
    assert (e.path, e.line) == (str(path), line)
    assert str(e).startswith(f"{path}:{line}: ")
    assert words.lower() in e.what.lower(), e.what


def test_missing_file_is_a_bvh_error(tmp_path):
    with pytest.raises(BVHError) as info:
        bvh.load(tmp_path / "nope.bvh")
    assert "nope.bvh" in str(info.value)


def test_fuzzed_files_raise_only_bvh_errors(tmp_path):
    """Random cuts and edits of a valid file either load or raise BVHError with a line in
    range, never a bare IndexError/ValueError."""
    rng = np.random.default_rng(7)
    text = "\n".join(BASE) + "\n"
    junk = ["{", "}", "JOINT", "End", "Site", "OFFSET", "CHANNELS", "MOTION", "Frames:", "1e400",
            "-", "6", "Xrotation", "\0", "ROOT", "Frame", "Time:", "nan", "\t", "\n", "3.5.1"]
    for i in range(400):
        kind = i % 4
        if kind == 0:  # cut anywhere
            t = text[:int(rng.integers(0, len(text)))]
        elif kind == 1:  # delete a token
            toks = text.split(" ")
            del toks[int(rng.integers(0, len(toks)))]
            t = " ".join(toks)
        elif kind == 2:  # insert junk
            k = int(rng.integers(0, len(text)))
            t = text[:k] + " " + junk[int(rng.integers(0, len(junk)))] + " " + text[k:]
        else:  # drop or duplicate a line
            lines = text.splitlines()
            k = int(rng.integers(0, len(lines)))
            lines[k:k + 1] = [] if rng.random() < 0.5 else [lines[k]] * 2
            t = "\n".join(lines)
        path = tmp_path / f"f{i}.bvh"
        path.write_text(t)
        try:
            bvh.load(path)
        except BVHError as e:
            assert e.path == str(path) and 1 <= e.line <= max(1, t.count("\n") + 1), (t, e)

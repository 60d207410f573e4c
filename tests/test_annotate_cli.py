"""`annotate` and `library` commands: JSON shape, sidecar round trip and errors, refusal to
write into the shared folder, the plot, progress on stderr."""
import json
import os
import shutil

import numpy as np
import pytest
from PIL import Image

from conftest import mocap_files, needs_mocap
from locomotion.analysis.contacts import ranges
from locomotion.cli import main
from locomotion.library import ClipLibrary

pytestmark = needs_mocap


def _run(capsys, *argv):
    code = main(list(map(str, argv)))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def user_walk(tmp_path, walk_file):
    """A user's own copy of a take (in a temporary folder, never the repository)."""
    dst = tmp_path / walk_file.name
    shutil.copy(walk_file, dst)
    return dst


def test_annotate_json(capsys, walk_file):
    code, out, _ = _run(capsys, "annotate", walk_file, "--json")
    assert code == 0
    a = json.loads(out)
    assert a["feet"] == {"left": ["Foot_L", "Toes_L"], "right": ["Foot_R", "Toes_R"]}
    for side in ("left", "right"):
        r = np.array(a["contacts"][side])
        assert r.dtype.kind == "i" and (r[:, 0] < r[:, 1]).all() and (r[1:, 0] > r[:-1, 1]).all()
    k = np.array(a["key_times"])
    assert k.shape[1] == 5 and (np.diff(k, axis=1) > 0).all()        # a walk: in order
    assert set(a["cycle"]) == {"begin", "end", "seam_error"}
    assert list(a["blend"]) == ["begin", "blend_end", "blend_begin", "end"]
    assert 0.0 < a["ground"] < 0.1                                    # metres, not cm
    assert a["role"] == "walk" and 1.0 < a["speed"] < 1.3


def test_write_round_trip_and_field_override(capsys, user_walk):
    code, first, _ = _run(capsys, "annotate", user_walk, "--json", "--write")
    side = user_walk.parent / (user_walk.name + ".clip.json")
    assert code == 0 and side.exists()
    assert json.loads(side.read_text()) == json.loads(first)
    _, again, _ = _run(capsys, "annotate", user_walk, "--json")
    assert json.loads(again) == json.loads(first)                     # round trip
    c = ClipLibrary.load(user_walk.parent).clips[user_walk.stem]    # the library reads it too
    assert ranges(c.ann.contacts) == json.loads(first)["contacts"]
    assert c.ann.cycle == pytest.approx(tuple(json.loads(first)["cycle"].values()))
    # Override only the contacts: key times, cycle and blend windows follow them.
    edited = {"contacts": {"left": [[0, 40], [70, 100], [110, 150]],
                           "right": [[30, 80], [95, 120], [140, 170]]}}
    side.write_text(json.dumps(edited))
    _, out, _ = _run(capsys, "annotate", user_walk, "--json")
    a = json.loads(out)
    assert a["contacts"] == edited["contacts"]
    fps = 1 / a["frame_time"]
    assert np.allclose(np.array(a["key_times"]) * fps, [[80, 95, 100, 110, 120]], atol=1e-3)
    assert np.allclose(np.array(list(a["blend"].values())) * fps, [80, 95, 110, 120], atol=1e-3)
    assert a["speed"] == pytest.approx(json.loads(first)["speed"])   # not overridden


BAD_SIDECARS = [
    ({"speed": "fast"}, "'speed'"),
    ({"contacts": {"left": [[5, 2]], "right": []}}, "'contacts.left[0]'"),
    ({"feet": {"left": ["Nope", "Toes_L"], "right": ["Foot_R", "Toes_R"]}}, "'feet.left'"),
    ({"key_times": [[0.1, 0.2, 0.3]]}, "'key_times[0]'"),
    ({"cycle": {"begin": 0.5, "end": 99.0, "seam_error": 0}}, "'cycle.end'"),
    ({"blend": {"begin": 2.0, "blend_end": 1.0, "blend_begin": 3.0, "end": 4.0}}, "'blend'"),
    ({"role": "dance"}, "'role'"),
    ({"speeed": 1.0}, "'speeed'"),
    ({"frames": 12}, "'frames'"),
]


@pytest.mark.parametrize("content,field", BAD_SIDECARS, ids=[b[1] for b in BAD_SIDECARS])
def test_malformed_sidecar_is_one_error_line(capsys, user_walk, content, field):
    side = user_walk.parent / (user_walk.name + ".clip.json")
    side.write_text(json.dumps(content))
    code, out, err = _run(capsys, "annotate", user_walk, "--json")
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1
    assert err.startswith(f"error: {side}: field {field}")


def test_sidecar_that_is_not_json(capsys, user_walk):
    side = user_walk.parent / (user_walk.name + ".clip.json")
    side.write_text('{"speed": 1.0,\n "cycle": }')
    code, _, err = _run(capsys, "annotate", user_walk)
    assert code == 2 and err.startswith(f"error: {side}:2: not valid JSON")


def test_write_refused_in_the_shared_folder(capsys, walk_file):
    side = str(walk_file) + ".clip.json"
    code, out, err = _run(capsys, "annotate", walk_file, "--write")
    assert code == 2 and not os.path.exists(side) and out == ""
    assert "shared" in err and len(err.strip().splitlines()) == 1


def test_write_refused_through_a_link_into_shared(capsys, tmp_path, walk_file):
    link = tmp_path / walk_file.name
    os.symlink(walk_file, link)
    code, _, err = _run(capsys, "annotate", link, "--write")
    assert code == 2 and "shared" in err
    assert not list(tmp_path.glob("*.clip.json"))


@pytest.mark.skipif(os.name != "posix", reason="POSIX permission bits")
def test_write_refused_in_a_read_only_folder(capsys, user_walk):
    # a folder without write bits is refused even for root, who could write there anyway
    os.chmod(user_walk.parent, 0o555)
    try:
        code, _, err = _run(capsys, "annotate", user_walk, "--write")
    finally:
        os.chmod(user_walk.parent, 0o755)
    assert code == 2 and "read-only" in err
    assert not list(user_walk.parent.glob("*.clip.json"))


def test_plot_draws_feet_contacts_and_marks(capsys, tmp_path, run_file):
    pytest.importorskip("matplotlib", reason="--plot needs the optional matplotlib")
    out = tmp_path / "run.png"
    code, text, _ = _run(capsys, "annotate", run_file, "--plot", out)
    assert code == 0 and "cycle" in text
    img = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert img.shape[0] > 400 and img.shape[1] > 700
    red = (img[..., 0] > 180) & (img[..., 1] < 90) & (img[..., 2] < 90)       # right foot
    blue = (img[..., 2] > 150) & (img[..., 0] < 80)                             # left foot
    assert red.sum() > 500 and blue.sum() > 500
    assert not list(tmp_path.glob(".tmp-*"))


def test_library_json_and_progress(capsys, tmp_path, mocap_dir):
    for f in mocap_files("*_normal_001.bvh"):
        os.symlink(f, tmp_path / f.name)
    code, out, err = _run(capsys, "library", tmp_path, "--json")
    assert code == 0 and err == ""                                   # 4 files: no progress
    lib = json.loads(out)
    roles = {c["name"].split("_")[1]: c["role"] for c in lib["clips"] if not c["synthesized"]}
    assert roles == {"run": "run", "walk-turn-left": "turn_left",
                     "walk-turn-right": "turn_right", "walk": "walk"}
    assert all(c["mirrored_from"] is None for c in lib["clips"])
    assert all(c["direction_class"] == "forward" and c["loopable"] for c in lib["clips"])
    code, out, err = _run(capsys, "library", mocap_dir, "--json")
    assert code == 0 and len([c for c in json.loads(out)["clips"] if not c["synthesized"]]) == 36
    assert err == ""                                 # progress only when stderr is a terminal

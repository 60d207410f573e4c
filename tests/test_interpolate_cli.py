"""`python -m locomotion interpolate`: trace format, weights/schedule, and every error path."""
import numpy as np
import pytest

from locomotion.cli import main
from locomotion.io import bvh
from conftest import needs_mocap

KEYS = ("t", "root_pos", "root_yaw", "joints", "joint_names", "state", "clips", "weights",
        "contacts", "feet", "height")


def interpolate(*args):
    return main(["interpolate", *map(str, args)])


@needs_mocap
def test_weights_trace(walk_file, run_file, tmp_path, capsys):
    out = tmp_path / "t.npz"
    assert interpolate(walk_file, run_file, "--weights", "1,3", "--duration", 4, "--out", out) == 0
    assert "wrote" in capsys.readouterr().out
    z = np.load(out)
    assert set(KEYS) <= set(z.files)
    T, J = 240, len(z["joint_names"])
    assert z["t"].shape == (T,) and np.allclose(np.diff(z["t"]), 1 / 60)
    assert z["joints"].shape == (T, J, 3) and np.isfinite(z["joints"]).all()
    assert z["root_pos"].shape == (T, 3) and z["root_yaw"].shape == (T,)
    assert np.allclose(z["weights"], [0.25, 0.75])  # normalised, one column per clip
    assert z["contacts"].dtype == bool and z["contacts"].shape == (T, 2)
    assert z["contacts"].any(0).all() and not z["contacts"].all(0).any()  # both feet step
    assert (z["state"] == "interpolate").all()
    assert (z["clips"] == "dataset-2_walk_normal_001+dataset-2_run_normal_001").all()
    left, right = (str(z["joint_names"][j]) for j in z["feet"])
    assert left.endswith("_L") and right.endswith("_R")
    src = bvh.load(walk_file)
    assert float(z["height"]) == pytest.approx(src.height() * src.scale_to_metres, rel=1e-6)
    # the feet stand on the floor and the root moves continuously
    feet_y = z["joints"][:, z["feet"], 1]
    assert feet_y.min() > -0.05 and feet_y.min() < 0.15
    assert np.linalg.norm(np.diff(z["root_pos"], axis=0), axis=1).max() < 1.5 * 4.0 / 60


@needs_mocap
def test_schedule_and_hz(walk_file, run_file, tmp_path):
    out = tmp_path / "s.npz"
    assert interpolate(walk_file, run_file, "--schedule", "0:1,0;2:1,0;4:0,1", "--duration", 6,
                       "--hz", 30, "--out", out) == 0
    z = np.load(out)
    assert z["t"].shape == (180,) and np.allclose(np.diff(z["t"]), 1 / 30)
    t, w = z["t"], z["weights"]
    assert np.allclose(w[t <= 2], [1, 0]) and np.allclose(w[t >= 4], [0, 1])
    mid = np.argmin(np.abs(t - 3.0))
    assert np.allclose(w[mid], [0.5, 0.5])
    step = np.linalg.norm(np.diff(z["root_pos"][:, [0, 2]], axis=0), axis=1) * 30
    assert step[t[1:] < 2].mean() < 0.5 * step[t[1:] > 4].mean()  # it speeds up walk -> run
    assert (z["clips"][t <= 2] == "dataset-2_walk_normal_001").all()


@needs_mocap
def test_dtw_alignment_option(walk_file, mocap_dir, tmp_path):
    out = tmp_path / "d.npz"
    other = mocap_dir / "dataset-2_walk_active_001.bvh"
    assert interpolate(walk_file, other, "--weights", "0.5,0.5", "--duration", 2,
                       "--align", "dtw", "--out", out) == 0
    assert np.isfinite(np.load(out)["joints"]).all()


TINY = """HIERARCHY
ROOT Hips
{
  OFFSET 0 90 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Leg
  {
    OFFSET 0 -45 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -45 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
0 90 0 0 0 0 0 0 0
0 90 1 0 0 0 0 0 0
"""


@needs_mocap
@pytest.mark.parametrize("case", ["count", "zero", "negative", "text", "order", "syntax",
                                  "skeleton", "no_keys", "both", "one_clip", "duration"])
def test_errors_exit_2_with_one_line_and_no_file(case, walk_file, run_file, tmp_path, capsys):
    out = tmp_path / "never.npz"
    a, b = walk_file, run_file
    extra = {"count": ["--weights", "1,2,3"], "zero": ["--weights", "0,0"],
             "negative": ["--weights", "-1,2"], "text": ["--weights", "a,b"],
             "order": ["--schedule", "0:1,0;3:0,1;2:1,1"], "syntax": ["--schedule", "0=1,0"],
             "both": ["--weights", "1,1", "--schedule", "0:1,0"],
             "duration": ["--weights", "1,1", "--duration", "-1"]}.get(case, ["--weights", "1,1"])
    files = [a, b]
    if case == "skeleton":
        (tmp_path / "tiny.bvh").write_text(TINY)
        files = [a, tmp_path / "tiny.bvh"]
    elif case == "no_keys":  # a few frames of a walk: no full stride in them
        bvh.save(bvh.load(walk_file).frames(0, 12), tmp_path / "short.bvh")
        files = [a, tmp_path / "short.bvh"]
    elif case == "one_clip":
        files = [a]
    args = [*files, *extra, "--out", out]
    if "--duration" not in extra:
        args += ["--duration", 2]
    assert interpolate(*args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "Traceback" not in err[0]
    assert not out.exists() and not list(tmp_path.glob("*.npz"))
    want = {"skeleton": "skeleton", "no_keys": "key times", "zero": "positive",
            "count": "3 weights for 2 clips"}.get(case)
    if want:
        assert want in err[0]

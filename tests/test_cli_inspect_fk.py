"""`python -m locomotion inspect|fk`: outputs, and on every malformed file exit 2 with one
`error: FILE:LINE: what` line on stderr, no traceback and no output file left behind."""
import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT
from test_bvh import BASE, MALFORMED, write, write_case
from locomotion import cli


def run_cli(capsys, *argv):
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_error_line(code, out, err, starts):
    assert code == 2
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ") and lines[0].startswith(starts), lines[0]
    assert "Traceback" not in err


@pytest.mark.parametrize("case", list(MALFORMED))
def test_malformed_file_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, case):
    content, line, _ = MALFORMED[case]
    path = write_case(tmp_path, content)
    assert_one_error_line(*run_cli(capsys, "inspect", path, "--json"), f"error: {path}:{line}: ")
    assert_one_error_line(*run_cli(capsys, "inspect", path), f"error: {path}:{line}: ")
    out = tmp_path / "p.npy"
    assert_one_error_line(*run_cli(capsys, "fk", path, "--out", out, "--end-sites"), f"error: {path}:{line}: ")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.bvh"]  # no output, no temporary


def test_failed_fk_keeps_an_existing_output_untouched(tmp_path, capsys):
    out = tmp_path / "p.npy"
    np.save(out, np.arange(3.0))
    bad = write(tmp_path, BASE[:18])
    assert_one_error_line(*run_cli(capsys, "fk", bad, "--out", out), f"error: {bad}:18: ")
    assert np.array_equal(np.load(out), np.arange(3.0))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.bvh", "p.npy"]


def test_missing_file_unwritable_output_and_bad_arguments(tmp_path, capsys):
    missing = tmp_path / "nope.bvh"
    assert_one_error_line(*run_cli(capsys, "inspect", missing), f"error: {missing}: ")
    good = write(tmp_path, BASE, "good.bvh")
    # the error names the output the user gave, not atomic_path's temporary name
    out = tmp_path / "no" / "dir" / "p.npy"
    assert_one_error_line(*run_cli(capsys, "fk", good, "--out", out), f"error: {out}: ")
    assert_one_error_line(*run_cli(capsys, "fk", good, "--out", tmp_path), f"error: {tmp_path}: ")
    assert_one_error_line(*run_cli(capsys, "fk", good), "error: arguments: ")  # --out is required
    assert_one_error_line(*run_cli(capsys, "inspect"), "error: arguments: ")
    assert_one_error_line(*run_cli(capsys, "nosuchcommand"), "error: arguments: ")


@pytest.mark.parametrize("case", ["truncated hierarchy at end of file", "NaN in a frame row", "binary file"])
def test_real_process_exit_code_and_stderr(tmp_path, case):
    content, line, _ = MALFORMED[case]
    path = write_case(tmp_path, content)
    out = tmp_path / "p.npy"
    for argv in (["inspect", path, "--json"], ["fk", path, "--out", out]):
        r = subprocess.run([sys.executable, "-m", "locomotion", *map(str, argv)], cwd=ROOT,
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and r.stdout == ""
        assert r.stderr.splitlines() == [r.stderr.strip()] and r.stderr.startswith(f"error: {path}:{line}: ")
        assert "Traceback" not in r.stderr
    assert not out.exists()


def test_inspect_json_and_text_on_a_small_file(tmp_path, capsys):
    path = write(tmp_path, BASE, "small.bvh")
    code, out, err = run_cli(capsys, "inspect", path, "--json")
    assert code == 0 and err == ""
    info = json.loads(out)
    assert out.count("\n") == 1
    assert info == {"joints": 3, "names": ["Hips", "Spine", "Leg"], "parents": [-1, 0, 0],
                    "frames": 3, "frame_time": 0.04, "duration": pytest.approx(0.08),
                    "height": info["height"], "units": info["units"], "up_axis": info["up_axis"],
                    "scale_to_m": info["scale_to_m"], "end_sites": 2, "warnings": []}
    assert isinstance(info["scale_to_m"], float) and info["scale_to_m"] > 0
    code, out, _ = run_cli(capsys, "inspect", path)
    assert code == 0 and "3 joints" in out and "2 end sites" in out and "Spine" in out


def test_fk_writes_joints_then_end_sites_in_file_order(tmp_path, capsys):
    # frame 0: root at (1, 90, 3); Spine/Leg rotated, their end sites after the joints
    path = write(tmp_path, BASE, "small.bvh")
    out = tmp_path / "p.npy"
    code, stdout, _ = run_cli(capsys, "fk", path, "--out", out, "--end-sites")
    assert code == 0 and "wrote" in stdout
    p = np.load(out)
    assert p.shape == (3, 5, 3) and p.dtype == np.float64
    assert np.allclose(p[:, 0], [[1, 90, 3], [2, 91, 3], [3, 92, 3]])
    # bone lengths are kept: Spine 10 above the root, its site 5 above Spine, Leg at |(5,-10,0)|
    assert np.allclose(np.linalg.norm(p[:, 1] - p[:, 0], axis=1), 10)
    assert np.allclose(np.linalg.norm(p[:, 3] - p[:, 1], axis=1), 5)
    assert np.allclose(np.linalg.norm(p[:, 2] - p[:, 0], axis=1), np.hypot(5, 10))
    assert np.allclose(np.linalg.norm(p[:, 4] - p[:, 2], axis=1), 10)
    code, _, _ = run_cli(capsys, "fk", path, "--out", out)
    assert code == 0 and np.array_equal(np.load(out), p[:, :3])
    assert sorted(x.name for x in tmp_path.iterdir()) == ["p.npy", "small.bvh"]

"""`--json` on simulate, fk and interpolate: one JSON object on stdout whose figures agree with
the file each command wrote (run_demo.py's is in test_app_headless.py)."""
import json

import numpy as np
import pytest

from conftest import ASSETS
from locomotion.analysis.skate import trace_feet
from locomotion.cli import main

SCRIPT = {"duration": 3.0, "events": [{"t": 0.0, "move": [0.0, 1.0]},
                                      {"t": 1.5, "move": [1.0, 0.0], "run": True}]}


def run_json(capsys, *argv):
    assert main([*map(str, argv), "--json"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1           # one object, one line
    return json.loads(out)


def test_simulate_json_summarises_the_trace_it_wrote(tmp_path, capsys):
    script, out = tmp_path / "s.json", tmp_path / "t.npz"
    script.write_text(json.dumps(SCRIPT))
    s = run_json(capsys, "simulate", "--script", script, "--out", out, "--hz", "50")
    assert set(s) >= {"out", "steps", "duration", "hz", "clips_used", "states_visited",
                      "distance_m", "skate_cm_s"}
    z = np.load(out)
    assert s["out"] == str(out) and s["steps"] == len(z["t"]) == 150
    assert s["hz"] == 50 and s["duration"] == pytest.approx(3.0)
    assert s["states_visited"] == ["start_walk", "walk", "run"]   # the built-in start first
    assert {"walk", "run"} <= set(s["clips_used"])
    assert all(any(c in step for step in z["clips"]) for c in s["clips_used"])
    # walked then ran for 3 s: the root's path, and it is no shorter than start to end
    path = np.linalg.norm(np.diff(z["root_pos"], axis=0), axis=1).sum()
    assert s["distance_m"] == pytest.approx(path)
    assert 3.0 < s["distance_m"] and s["distance_m"] >= np.linalg.norm(z["root_pos"][-1] - z["root_pos"][0])
    # foot locking holds planted feet: they barely slide while the trace marks them down
    ankles = z["joints"][:, [a for a, _ in trace_feet(z)]][..., [0, 2]]
    planted = z["contacts"][1:] & z["contacts"][:-1]
    ankle_speed = np.linalg.norm(np.diff(ankles, axis=0), axis=-1) * 50.0
    assert planted.sum() > 50
    # per step the slower of heel and toe counts, so no more than the ankles' own mean
    assert 0.0 <= s["skate_cm_s"] <= 100.0 * ankle_speed[planted].mean() + 1e-9
    assert s["skate_cm_s"] < 15.0


def test_simulate_without_json_prints_its_one_line(tmp_path, capsys):
    script, out = tmp_path / "s.json", tmp_path / "t.npz"
    script.write_text(json.dumps({"duration": 0.5, "events": []}))
    assert main(["simulate", "--script", str(script), "--out", str(out)]) == 0
    assert capsys.readouterr().out.startswith(f"wrote {out}: 30 steps")


def test_fk_json_gives_the_array_shape_and_file_units(tmp_path, capsys):
    out = tmp_path / "p.npy"
    s = run_json(capsys, "fk", ASSETS / "walk.bvh", "--out", out, "--end-sites")
    inspect = run_json(capsys, "inspect", ASSETS / "walk.bvh")
    assert set(s) >= {"out", "shape", "units"}
    assert s["out"] == str(out) and s["shape"] == list(np.load(out).shape)
    assert s["shape"][0] == inspect["frames"] and s["shape"][1] == inspect["joints"] + inspect["end_sites"]
    assert s["units"] == inspect["units"]


@pytest.mark.parametrize("weights, want_steps", [(["--weights", "1,3"], 45),
                                                 (["--schedule", "0:1,0;0.5:0,1"], 45)])
def test_interpolate_json_gives_steps_and_weights(tmp_path, capsys, weights, want_steps):
    out = tmp_path / "i.npz"
    s = run_json(capsys, "interpolate", ASSETS / "walk.bvh", ASSETS / "run.bvh", *weights,
                 "--duration", "0.75", "--out", out)
    assert set(s) >= {"out", "steps", "weights"}
    z = np.load(out)
    assert s["out"] == str(out) and s["steps"] == len(z["t"]) == want_steps
    if weights[0] == "--weights":
        assert s["weights"] == [0.25, 0.75] and np.allclose(z["weights"], [0.25, 0.75])
    else:
        assert s["weights"] == [{"t": 0.0, "weights": [1.0, 0.0]},
                                {"t": 0.5, "weights": [0.0, 1.0]}]
        assert np.allclose(z["weights"][-1], [0.0, 1.0])

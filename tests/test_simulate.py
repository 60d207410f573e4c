"""`python -m locomotion simulate`: the trace format, flags, and one-line errors with no file."""
import json
import subprocess
import sys

import numpy as np
import pytest

from locomotion.cli import main
from locomotion.control import simulate as sim
from locomotion.errors import LocomotionError

SCRIPT = {"duration": 4.0, "events": [{"t": 0, "move": [0, 1], "run": False},
                                      {"t": 2, "move": [1, 0], "run": True}]}


def write(tmp_path, obj, name="s.json"):
    p = tmp_path / name
    p.write_text(json.dumps(obj) if not isinstance(obj, str) else obj)
    return p


def test_trace_has_every_key_with_its_shape(tmp_path):
    out = tmp_path / "t.npz"
    assert main(["simulate", "--script", str(write(tmp_path, SCRIPT)), "--out", str(out)]) == 0
    z = np.load(out)               # no pickles needed
    T, J = 240, z["joint_names"].shape[0]
    assert np.allclose(z["t"], np.arange(1, T + 1) / 60)
    assert z["root_pos"].shape == (T, 3) and z["root_yaw"].shape == (T,)
    assert z["joints"].shape == (T, J, 3) and z["joints"].dtype == np.float64
    assert z["weights"].shape == (T, 2) and np.allclose(z["weights"].sum(1), 1.0)
    assert z["contacts"].shape == (T, 2) and z["contacts"].dtype == bool
    assert z["feet"].shape == (2,) and z["height"].shape == ()
    assert 1.5 < float(z["height"]) < 2.0
    names = list(z["joint_names"])
    assert "left" in names[z["feet"][0]].lower() and "right" in names[z["feet"][1]].lower()
    assert z["state"][0] == "start_walk" and z["state"][-1] == "run"   # the built-in start
    assert any(">" in c for c in z["clips"])        # a blend was recorded
    # the trace's root follows the input: first +Z, then turning to +X
    assert z["root_pos"][119, 2] > 1.0
    assert abs(((z["root_yaw"][-1] - np.pi / 2 + np.pi) % (2 * np.pi)) - np.pi) < 0.3
    # joints are world positions around the root, on the floor
    assert z["joints"][..., 1].min() > -0.05


def test_flags_hz_transition_and_no_footlock(tmp_path):
    s = write(tmp_path, SCRIPT)
    for mode in ("overlap", "endpose", "inertialize"):
        out = tmp_path / f"{mode}.npz"
        assert main(["simulate", "--script", str(s), "--out", str(out), "--hz", "30",
                     "--transition", mode, "--no-footlock"]) == 0
        z = np.load(out)
        assert z["t"].shape == (120,)
        if mode == "inertialize":   # one clip at a time (loops of mocap would blend)
            assert np.all(z["weights"][:, 1] == 0.0)


def test_two_runs_write_identical_traces(tmp_path):
    s = write(tmp_path, SCRIPT)
    a, b = tmp_path / "a.npz", tmp_path / "b.npz"
    for out in (a, b):
        assert main(["simulate", "--script", str(s), "--out", str(out)]) == 0
    za, zb = np.load(a), np.load(b)
    assert za.files == zb.files
    assert all(np.array_equal(za[k], zb[k]) for k in za.files)


def test_mocap_folder(tmp_path, mocap_dir):
    out = tmp_path / "m.npz"
    assert main(["simulate", "--clips", str(mocap_dir), "--script", str(write(tmp_path, SCRIPT)),
                 "--out", str(out)]) == 0
    z = np.load(out)
    assert z["joint_names"][0] == "joint_Root"
    assert "idle" not in set(z["state"]) and "run" in set(z["state"])


BAD_SCRIPTS = [
    ({"duration": "long", "events": []}, "duration"),
    ({"events": []}, "duration"),
    ({"duration": 2, "events": {}}, "events"),
    ({"duration": 2, "events": [{"move": [0, 1]}]}, "events[0].t"),
    ({"duration": 2, "events": [{"t": 3, "move": [0, 1]}]}, "events[0].t"),
    ({"duration": 2, "events": [{"t": 1}, {"t": 0.5}]}, "events[1].t"),
    ({"duration": 2, "events": [{"t": 0, "move": [0]}]}, "events[0].move"),
    ({"duration": 2, "events": [{"t": 0, "move": [0, "x"]}]}, "events[0].move[1]"),
    ({"duration": 2, "events": [{"t": 0, "run": "yes"}]}, "events[0].run"),
    ({"duration": 2, "events": [{"t": 0, "jump": True}]}, "events[0].jump"),
    ({"duration": 2, "speed": 1}, "speed"),
]


@pytest.mark.parametrize("script,field", BAD_SCRIPTS, ids=[f for _, f in BAD_SCRIPTS])
def test_bad_scripts_name_the_field(script, field):
    with pytest.raises(LocomotionError) as e:
        sim.parse_script(script)
    assert e.value.where == field


def cli(*args):
    return subprocess.run([sys.executable, "-m", "locomotion", "simulate", *args],
                          capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("case", ["bad_field", "json", "queue", "clips", "hz", "transition"])
def test_errors_are_one_line_exit_2_and_leave_no_file(tmp_path, case):
    good = write(tmp_path, SCRIPT)
    args = {"bad_field": [write(tmp_path, {"duration": "long", "events": []}, "b.json")],
            "json": [write(tmp_path, '{"duration": 2,\n "events": [', "j.json")],
            "queue": [write(tmp_path, {"duration": 1, "events": [{"t": 0, "queue": "moonwalk"}]}, "q.json")],
            "clips": [good, "--clips", str(tmp_path / "nowhere")],
            "hz": [good, "--hz", "0"],
            "transition": [good, "--transition", "teleport"]}[case]
    out = tmp_path / "never.npz"
    r = cli("--script", *map(str, args), "--out", str(out))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in r.stderr
    where = {"bad_field": "duration", "json": "j.json:2", "queue": "events[0].queue",
             "clips": "nowhere", "hz": "--hz", "transition": "arguments"}[case]
    assert where in lines[0]
    assert not out.exists() and not list(tmp_path.glob(".tmp-*"))

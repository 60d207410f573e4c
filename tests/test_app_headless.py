"""Headless scripted runs: GIF frame count / size / timing, the contact sheet, the run being
the simulated one step for step, and the run_demo.py command line (with no display)."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from locomotion.app import headless as H
from locomotion.app import launch
from locomotion.app.demo import App
from locomotion.control import simulate as sim
from locomotion.control.controller import Controller

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = {"duration": 1.5, "events": [{"t": 0.0, "move": [0.0, 1.0]},
                                      {"t": 0.8, "move": [1.0, 0.0], "run": True}]}


@pytest.fixture(scope="module")
def app(library):
    try:
        a = App.headless((160, 120), library, "locomotion", samples=0)
    except Exception as e:
        pytest.skip(f"no headless OpenGL context (EGL): {e}")
    yield a
    a.release()


def no_display_env():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    return env


def demo(*args, cwd=ROOT):
    return subprocess.run([sys.executable, os.path.join(ROOT, "run_demo.py"), *args], cwd=cwd,
                          env=no_display_env(), capture_output=True, text=True, timeout=300)


def gif_frames(path):
    with Image.open(path) as im:
        frames, durations = [], []
        for k in range(im.n_frames):
            im.seek(k)
            durations.append(im.info["duration"])
            frames.append(np.asarray(im.convert("RGB")))
        return im.size, frames, durations


def orange(img):
    img = img.astype(int)
    return (img[..., 0] - img[..., 2] > 70) & (img[..., 0] > 120)


def test_script_renders_a_gif_with_one_frame_per_output_tick_and_a_contact_sheet(tmp_path, app):
    out = tmp_path / "walk.gif"
    gif, png, n = H.render_script(sim.parse_script(SCRIPT), str(out), fps=10, app=app)
    assert (gif, png, n) == (str(out), str(tmp_path / "walk.png"), 15)
    size, frames, durations = gif_frames(gif)
    assert size == (160, 120) and len(frames) == 15
    assert sum(durations) == pytest.approx(1500, abs=10)
    # the character is in every frame, and the view moves as it walks (floor scrolls by)
    assert all(orange(f).sum() > 20 for f in frames)
    assert np.abs(frames[0].astype(int) - frames[-1]).sum(-1).mean() > 5
    with Image.open(png) as sheet:
        assert sheet.format == "PNG"
        w, h = sheet.size
    assert w > 2 * 160 and h > 2 * 120          # a grid of several frames


def test_headless_run_is_the_simulated_run_step_for_step(library, app):
    duration, events = sim.parse_script(SCRIPT)
    H.script_frames(app, duration, events, fps=20)   # render-free check needs no frames kept
    trace = sim.run(Controller(library), duration, events)
    c = app.mode.controller
    assert c.steps == len(trace["t"]) == 90
    assert np.array_equal(c.root_position, trace["root_pos"][-1])
    assert c.heading == trace["root_yaw"][-1]
    assert c.state == trace["state"][-1] == "run"


def test_run_demo_headless_script_writes_gif_and_sheet_and_prints_both(tmp_path):
    script = tmp_path / "s.json"
    script.write_text(json.dumps(SCRIPT))
    out = tmp_path / "o.gif"
    r = demo("--headless", "--script", str(script), "--out", str(out), "--size", "96x64",
             "--fps", "8")
    assert r.returncode == 0, r.stderr
    assert str(out) in r.stdout and str(tmp_path / "o.png") in r.stdout
    size, frames, _ = gif_frames(out)
    assert size == (96, 64) and len(frames) == 12
    assert (tmp_path / "o.png").exists()


def test_run_demo_without_display_runs_the_tour(tmp_path):
    r = demo("--size", "96x64", "--fps", "4", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    gif, png = tmp_path / "out" / "demo_tour.gif", tmp_path / "out" / "demo_tour.png"
    assert os.path.join("out", "demo_tour.gif") in r.stdout and os.path.join("out", "demo_tour.png") in r.stdout
    size, frames, _ = gif_frames(gif)
    assert len(frames) == int(H.TOUR["duration"] * 4) and size == (96, 64)
    assert png.exists()


@pytest.mark.parametrize("args, where", [
    (["--size", "big"], "--size"),
    (["--out", "x.mp4"], "--out"),
    (["--fps", "0"], "--fps"),
    (["--script", "missing.json"], "missing.json"),
    (["--bogus"], "arguments"),
])
def test_run_demo_bad_arguments_are_one_line_errors_and_write_nothing(tmp_path, monkeypatch, capsys,
                                                                      args, where):
    monkeypatch.chdir(tmp_path)
    assert launch.main(["--headless", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and where in err[0], err
    assert not any(tmp_path.rglob("*"))


@pytest.mark.parametrize("duration, where", [(0.0, "duration"), (0.01, "duration"),
                                             (86400.0, "duration")])
def test_run_demo_scripts_of_no_frames_or_too_many_are_one_line_errors(tmp_path, monkeypatch,
                                                                       capsys, duration, where):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.json").write_text(json.dumps({"duration": duration, "events": []}))
    assert launch.main(["--headless", "--script", "s.json", "--out", "o.gif"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {where}: "), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json"]


def test_run_demo_unwritable_outputs_are_one_line_errors_and_write_nothing(tmp_path, monkeypatch,
                                                                           capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.json").write_text(json.dumps(SCRIPT))
    (tmp_path / "o.png").mkdir()                 # where the contact sheet would go
    for out, where in (("o.gif", "o.png"), ("no/o.gif", "no/o.gif")):
        assert launch.main(["--headless", "--script", "s.json", "--out", out]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"error: {where}: "), err
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["o.png", "s.json"]


def test_a_contact_sheet_that_cannot_be_written_takes_the_gif_with_it(tmp_path):
    frames = [np.full((24, 32, 3), 40 * k, np.uint8) for k in range(3)]
    (tmp_path / "o.png").mkdir()
    with pytest.raises(H.LocomotionError) as e:
        H.write_outputs(frames, str(tmp_path / "o.gif"), 10)
    assert e.value.where == str(tmp_path / "o.png")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.png"]

"""Headless scripted runs: GIF and MP4 frame count / size / timing, the contact sheet, the run
being the simulated one step for step, and the run_demo.py command line (with no display)."""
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


def mp4_frames(path):
    """(size, fps, codec, frames) of an MP4, decoded by the video extra's own ffmpeg."""
    import imageio_ffmpeg
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    frames = [np.frombuffer(b, np.uint8).reshape(h, w, 3) for b in reader]
    return (w, h), meta["fps"], meta["codec"], frames


needs_video = pytest.mark.skipif(not H.mp4_available(),
                                 reason="the video extra (imageio-ffmpeg) is not installed")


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
    video = H.default_out()          # an MP4 with the video extra, else a GIF
    png = tmp_path / "out" / "demo_tour.png"
    assert video in r.stdout and os.path.join("out", "demo_tour.png") in r.stdout
    assert ("MP4" if video.endswith(".mp4") else "GIF") in r.stdout
    if video.endswith(".mp4"):
        size, _, _, frames = mp4_frames(tmp_path / video)
    else:
        size, frames, _ = gif_frames(tmp_path / video)
    assert len(frames) == int(H.TOUR["duration"] * 4) and size == (96, 64)
    assert png.exists()
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(
        [os.path.basename(video), "demo_tour.png"])      # no temporary file left behind


@needs_video
def test_an_mp4_decodes_to_one_non_blank_frame_per_tick_and_beats_the_gif(tmp_path, app):
    duration, events = sim.parse_script(SCRIPT)
    frames = H.script_frames(app, duration, events, fps=10)
    mp4, gif = str(tmp_path / "walk.mp4"), str(tmp_path / "walk.gif")
    H.write_outputs(frames, mp4, 10)
    H.write_outputs(frames, gif, 10)
    size, fps, codec, decoded = mp4_frames(mp4)
    assert size == (160, 120) and fps == 10 and codec == "h264" and len(decoded) == 15
    # the character is in every frame, the view moves, and each frame is close to its source
    assert all(orange(f).sum() > 20 for f in decoded)
    assert np.abs(decoded[0].astype(int) - decoded[-1]).sum(-1).mean() > 5
    assert all(np.abs(d.astype(int) - f).mean() < 6 for d, f in zip(decoded, frames))
    assert os.path.getsize(gif) >= 3 * os.path.getsize(mp4)


@needs_video
def test_odd_sized_frames_become_an_even_sized_mp4(tmp_path):
    frames = [np.full((33, 45, 3), (200, 90, 20), np.uint8) for _ in range(4)]
    H.write_outputs(frames, str(tmp_path / "odd.mp4"), 8)
    size, _, _, decoded = mp4_frames(tmp_path / "odd.mp4")
    assert size == (46, 34) and len(decoded) == 4
    assert np.abs(decoded[2].astype(int) - (200, 90, 20)).max() < 12
    assert sorted(p.name for p in tmp_path.iterdir()) == ["odd.mp4", "odd.png"]


def test_mp4_without_the_video_extra_is_an_error_naming_the_extra(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)     # as if not installed
    monkeypatch.chdir(tmp_path)
    assert H.default_out() == H.TOUR_GIF
    assert launch.main(["--headless", "--out", "x.mp4"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --out: ") and ".[video]" in err[0], err
    assert not any(tmp_path.rglob("*"))


@needs_video
def test_run_demo_json_summarises_what_it_wrote(tmp_path):
    script = tmp_path / "s.json"
    script.write_text(json.dumps(SCRIPT))
    out = tmp_path / "o.mp4"
    r = demo("--headless", "--script", str(script), "--out", str(out), "--size", "96x64",
             "--fps", "8", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["out"] == str(out) and s["frames"] == 12 and s["size"] == [96, 64]
    assert s["contact_sheet"] == str(tmp_path / "o.png") and s["format"] == "mp4"
    assert len(mp4_frames(out)[3]) == 12 and os.path.exists(s["contact_sheet"])


@pytest.mark.parametrize("args, where", [
    (["--size", "big"], "--size"),
    (["--out", "x.avi"], "--out"),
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

"""The real demo window (pygame OPENGL | DOUBLEBUF on X11) under Xvfb: key presses posted into
its event queue walk the character forward and turn it left; checked from the controller state
and from screenshots read back from the window's framebuffer (glReadPixels).

The window runs in a subprocess (xvfb-run, with a timeout) so a hung X server or GL driver
cannot hang the suite; `drive` below is what that subprocess runs."""
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SIZE = (320, 240)


def drive(out):
    """Runs in the Xvfb subprocess: walk 2 s (W), turn left 2 s (A), quit with Esc."""
    import pygame
    from locomotion.app.demo import Window

    win = Window(SIZE)
    app = win.app
    c = app.mode.controller
    report = {"driver": pygame.display.get_driver(), "gl": win.ctx.info["GL_RENDERER"]}

    def keys(kind, *codes):
        for k in codes:
            pygame.event.post(pygame.event.Event(kind, key=k, mod=0, unicode="", scancode=0))

    # the heading readout is wrapped to (-pi, pi]: the turn is summed frame by frame
    turn = {"total": 0.0, "last": c.heading}

    def frames_for(seconds):
        end = app.time + seconds
        frames = 0
        while app.time < end and app.running:
            win.frame()
            frames += 1
            d = c.heading - turn["last"]
            turn["total"] += (d + np.pi) % (2 * np.pi) - np.pi
            turn["last"] = c.heading
        return frames

    def snapshot(name):
        shot = win.frame(capture=True)
        from PIL import Image
        Image.fromarray(shot).save(os.path.join(out, name + ".png"))
        report[name] = {"root": c.root_position.tolist(), "heading": turn["total"],
                        "state": c.state, "time": app.time,
                        "hips_px": app.view.world_to_screen(c.pose.positions[app.body_root],
                                                            app.size)[0][0].tolist()}

    frames_for(0.3)
    snapshot("start")
    keys(pygame.KEYDOWN, pygame.K_w)
    report["walk_frames"] = frames_for(2.0)
    snapshot("walked")
    keys(pygame.KEYUP, pygame.K_w)
    keys(pygame.KEYDOWN, pygame.K_a)
    frames_for(2.0)
    snapshot("turned")
    keys(pygame.KEYUP, pygame.K_a)
    keys(pygame.KEYDOWN, pygame.K_ESCAPE)
    frames_for(1.0)
    report["quit"] = not app.running
    win.close()
    with open(os.path.join(out, "report.json"), "w") as f:
        json.dump(report, f)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    if shutil.which("xvfb-run") is None:
        pytest.skip("Xvfb is not installed (apt-get install xvfb; .ci/run installs it)")
    out = tmp_path_factory.mktemp("window")
    env = {k: v for k, v in os.environ.items() if k not in ("SDL_VIDEODRIVER", "DISPLAY")}
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    env["SDL_AUDIODRIVER"] = "dummy"
    code = f"import sys; sys.path.insert(0, {HERE!r}); import test_window_xvfb as t; t.drive({str(out)!r})"
    try:
        r = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 640x480x24", sys.executable, "-c", code],
                           env=env, capture_output=True, text=True, timeout=180)
    except subprocess.TimeoutExpired:
        pytest.fail("the window run did not finish within 180 s")
    assert r.returncode == 0, r.stderr[-2000:]
    with open(out / "report.json") as f:
        report = json.load(f)
    from PIL import Image
    shots = {k: np.asarray(Image.open(out / f"{k}.png").convert("RGB")).astype(int)
             for k in ("start", "walked", "turned")}
    return report, shots


def orange(img):
    return (img[..., 0] - img[..., 2] > 70) & (img[..., 0] > 120)


def test_the_window_is_a_real_x11_opengl_window_that_quits_on_escape(run):
    report, shots = run
    assert report["driver"] == "x11"
    assert report["quit"]
    assert all(s.shape == (SIZE[1], SIZE[0], 3) for s in shots.values())


def test_w_walks_forward_and_a_turns_left(run):
    report, _ = run
    start, walked, turned = report["start"], report["walked"], report["turned"]
    assert start["state"] == "idle" and walked["state"] == "walk"
    step = np.subtract(walked["root"], start["root"])
    assert step[2] > 1.5 and abs(step[0]) < 0.3           # forward: away from the camera, +Z
    assert turned["heading"] - walked["heading"] > np.radians(45)   # A: to the left
    assert turned["root"][0] - walked["root"][0] > 0.5     # and it walked that way (+X is left)


def test_screenshots_show_the_character_where_it_stands_and_the_hud(run):
    report, shots = run
    for name, img in shots.items():
        mask = orange(img)
        assert mask.sum() > 80, name
        ys, xs = np.nonzero(mask)
        hx, hy = report[name]["hips_px"]
        assert abs(np.median(xs) - hx) < 0.1 * SIZE[0] and abs(np.median(ys) - hy) < 0.2 * SIZE[1], name
        assert (img[:40, :150].min(-1) > 220).sum() > 30, f"{name}: no HUD text"
    # the floor under the camera changed as the character walked and turned
    floor = slice(SIZE[1] // 2, None)
    assert np.abs(shots["walked"][floor] - shots["start"][floor]).sum(-1).mean() > 5
    assert np.abs(shots["turned"][floor] - shots["walked"][floor]).sum(-1).mean() > 5

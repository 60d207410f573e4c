"""Headless output: a scripted run of the locomotion mode rendered offscreen (EGL) into an
H.264 MP4 (with the `video` extra) or an animated GIF, and a PNG contact sheet of evenly
spaced frames.

The script is the simulate format ({"duration": s, "events": [{"t", "move", "run", ...}]});
its inputs reach the controller at the same fixed steps as `python -m locomotion simulate`,
so the rendered run is the simulated one. Frames are taken every 1/fps s of simulated time
through the App's fixed-step clock and render interpolation, exactly as a window would.
"""
import os

from ..control.simulate import check_queues, load_script, parse_script
from ..control.controller import Input
from ..errors import LocomotionError
from ..fileio import check_output as check_writable
from ..progress import Progress
from ..render.offscreen import VIDEO_EXTRA, mp4_available, write_contact_sheet, write_gif, \
    write_mp4
from .demo import App

DEFAULT_SIZE = (640, 360)
DEFAULT_FPS = 30
CONTACT_FRAMES = 12
MAX_FRAME_BYTES = 2 << 30      # a run's frames, all held in memory: ~100 s of 640x360 at 30 fps
TOUR_GIF = os.path.join("out", "demo_tour.gif")
TOUR_MP4 = os.path.join("out", "demo_tour.mp4")
FORMATS = (".mp4", ".gif")

# walk away from the camera, turn left, run, run a curve, stop: the README's main job
TOUR = {"duration": 10.0, "events": [
    {"t": 0.0, "move": [0.0, 0.0]},
    {"t": 0.5, "move": [0.0, 1.0]},
    {"t": 2.5, "move": [1.0, 0.0]},
    {"t": 4.5, "move": [1.0, 0.0], "run": True},
    {"t": 6.0, "move": [0.0, -1.0], "run": True},
    {"t": 7.5, "move": [0.0, 0.0]},
]}


class ScriptInput:
    """The script as the locomotion mode's input source: each event holds from its time on;
    queued clips are handed to the controller when their event starts (as simulate does)."""

    def __init__(self, events):
        self.events, self.next, self.input = list(events), 0, Input()

    def __call__(self, controller, t):
        while self.next < len(self.events) and self.events[self.next][0] <= t + 1e-9:
            _, self.input, queue = self.events[self.next]
            if queue is not None:
                controller.queue(queue)
            self.next += 1
        return self.input


def default_out():
    """Where a run without --out goes: an MP4 when the video extra is installed, else a GIF."""
    return TOUR_MP4 if mp4_available() else TOUR_GIF


def contact_sheet_path(out):
    return os.path.splitext(out)[0] + ".png"


def parse_size(text):
    try:
        w, h = (int(v) for v in str(text).lower().split("x"))
    except ValueError:
        raise LocomotionError("--size", f"want WxH such as 640x360, got {text!r}") from None
    if not (16 <= w <= 7680 and 16 <= h <= 4320):
        raise LocomotionError("--size", f"{w}x{h} is outside 16x16 .. 7680x4320")
    return w, h


def render_script(script, out, size=DEFAULT_SIZE, fps=DEFAULT_FPS, library=None, samples=4,
                  app=None, overlays=False, make_folder=False):
    """Renders a script (a path, or a parsed (duration, events) pair) into OUT (.mp4 or
    .gif) and a contact sheet OUT.png next to it; `overlays` shows the F1 debug overlays (root trail,
    foot contacts, velocity and heading); `make_folder` creates OUT's folder (once the input
    is known good). Returns (video path, png path, frames rendered). Bad input fails before
    anything is rendered and leaves no file."""
    check_output(out, fps)
    duration, events = load_script(script) if isinstance(script, (str, os.PathLike)) else script
    frame_count(duration, fps, app.size if app is not None else size)
    if make_folder:
        os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    check_folder(out)
    own = app is None
    app = app or App.headless(size, library, "locomotion", samples)
    app.show_debug = overlays
    try:
        frames = script_frames(app, duration, events, fps)
    finally:
        if own:
            app.release()
    png = write_outputs(frames, out, fps)
    return out, png, len(frames)


def check_output(out, fps):
    ext = os.path.splitext(str(out))[1].lower()
    if ext not in FORMATS:
        raise LocomotionError("--out", f"{out}: want an .mp4 (H.264) or .gif file")
    if ext == ".mp4" and not mp4_available():
        raise LocomotionError("--out", f"{out}: MP4 output needs the video extra "
                              f"(imageio-ffmpeg): {VIDEO_EXTRA}")
    if not (isinstance(fps, (int, float)) and 1 <= fps <= 120):
        raise LocomotionError("--fps", f"must be between 1 and 120, got {fps!r}")


def check_folder(out):
    """The outputs can be written, checked before any (slow) rendering."""
    for path in (out, contact_sheet_path(out)):
        check_writable(path, "--out")


def frame_count(duration, fps, size):
    """Frames of a duration at fps; at least one, and few enough to hold in memory (the GIF
    is assembled from all of them at once)."""
    n = int(round(duration * fps))
    if n < 1:
        raise LocomotionError("duration", f"{duration:g} s is less than one frame at {fps:g} fps")
    if n * size[0] * size[1] * 3 > MAX_FRAME_BYTES:
        raise LocomotionError("duration", f"{duration:g} s at {fps:g} fps is {n} frames of "
                              f"{size[0]}x{size[1]}, more than {MAX_FRAME_BYTES >> 30} GB in "
                              "memory: shorten the script or lower --fps or --size")
    return n


def write_outputs(frames, out, fps):
    """The video (MP4 or GIF by OUT's extension), then its contact sheet; if the sheet cannot
    be written the video is removed again, so a failed run leaves neither. Returns the
    sheet's path."""
    png = contact_sheet_path(out)
    labels = [f"t = {(k + 1) / fps:.2f} s" for k in range(len(frames))]
    write = write_mp4 if str(out).lower().endswith(".mp4") else write_gif
    try:
        write(frames, out, fps)
    except OSError as e:        # its filename is atomic_path's temporary name: name `out`
        raise LocomotionError(out, f"cannot write: {e.strerror or e}") from None
    try:
        write_contact_sheet(frames, png, CONTACT_FRAMES, labels=labels)
    except LocomotionError:
        os.remove(out)
        raise
    except OSError as e:
        os.remove(out)
        raise LocomotionError(png, f"cannot write: {e.strerror or e}") from None
    return png


def script_frames(app, duration, events, fps):
    """Frames (h, w, 3) of the scripted run, one every 1/fps s from t = 1/fps to duration."""
    if app.mode_name != "locomotion":
        app.switch("locomotion")
    mode = app.mode
    check_queues(mode.controller, events)
    mode.restart()                 # a script starts from the controller's initial state
    mode.source = ScriptInput(events)
    app.accumulator, app.steps = 0.0, 0
    app.snap_camera()
    frames, n = [], frame_count(duration, fps, app.size)
    with Progress(n, "render") as bar:
        for _ in range(n):
            app.tick(1.0 / fps)
            frames.append(app.image())
            bar.tick()
    return frames


def tour(out=None, size=DEFAULT_SIZE, fps=DEFAULT_FPS, library=None):
    """The default ~10 s tour (walk, turn, run, stop) rendered headless, with the debug
    overlays on so the root path and the planted feet show; `out` defaults to default_out()."""
    return render_script(parse_script(TOUR), out or default_out(), size, fps, library, overlays=True,
                         make_folder=True)

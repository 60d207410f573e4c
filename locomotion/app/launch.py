"""`python run_demo.py [--headless] [--script SCRIPT.json] [--out OUT.gif] [--size WxH]
[--fps N] [--clips DIR] [--mode MODE]`: a window when a display exists, else (or with
--headless) a scripted run rendered offscreen to an MP4 (with the `video` extra) or a GIF,
and a PNG contact sheet; without a script the headless run is the default ~10 s tour.
`--json` (headless) prints one JSON object: out, frames, size, contact_sheet, format.
Errors are one line, exit code 2."""
import argparse
import os
import sys

from ..cli import guarded
from ..commands import print_json
from ..errors import LocomotionError


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise LocomotionError("arguments", message)


def build_parser():
    from .modes import MODES
    p = _Parser(prog="python run_demo.py", description=__doc__.splitlines()[0])
    p.add_argument("--headless", action="store_true", help="render offscreen, no window")
    p.add_argument("--script", help="simulate-format script JSON (headless; default: the tour)")
    p.add_argument("--out", help="output .mp4 (H.264, needs the video extra) or .gif (default "
                                 "out/demo_tour.mp4 with the video extra, else "
                                 "out/demo_tour.gif); the contact sheet goes next to it as .png")
    p.add_argument("--size", default=None, help="WxH (window default 1280x720, headless 640x360)")
    p.add_argument("--fps", type=float, default=None, help="video frame rate (default 30)")
    p.add_argument("--json", action="store_true",
                   help="headless: print one JSON object summarising what was written")
    p.add_argument("--clips", default=None, help="folder of BVH clips (default: built-in assets)")
    p.add_argument("--set", default=None, metavar="NAME",
                   help="with --clips: load only this set of the folder's library.json")
    p.add_argument("--mode", choices=[m.name for m in MODES], default=None,
                   help="window: the mode to start in (default locomotion)")
    return p


def display_available():
    """A window can open: an X or Wayland display on Linux (not SDL's dummy driver)."""
    if os.environ.get("SDL_VIDEODRIVER", "") in ("dummy", "offscreen"):
        return False
    if sys.platform.startswith(("linux", "freebsd")):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def _library(args):
    from ..library import ClipLibrary
    return ClipLibrary.load(args.clips, set=args.set) if args.clips else ClipLibrary.builtin()


def run_headless(args):
    from . import headless as H
    size = H.parse_size(args.size) if args.size else H.DEFAULT_SIZE
    fps = args.fps if args.fps is not None else H.DEFAULT_FPS
    out = args.out or H.default_out()
    library = _library(args)
    if args.script:
        video, png, n = H.render_script(args.script, out, size, fps, library,
                                        make_folder=args.out is None)
    else:
        video, png, n = H.tour(out, size, fps, library)
    mp4 = video.lower().endswith(".mp4")
    if args.json:
        print_json({"out": video, "frames": n, "size": list(size), "contact_sheet": png,
                    "format": "mp4" if mp4 else "gif"})
        return 0
    kind = "MP4 (H.264)" if mp4 else "GIF"
    print(f"wrote {video} ({kind}, {n} frames, {size[0]}x{size[1]}, {fps:g} fps)")
    print(f"wrote {png} (contact sheet of {min(n, H.CONTACT_FRAMES)} frames)")
    if not mp4 and args.out is None:
        print(f"note: a GIF, as the video extra is not installed; for MP4: {H.VIDEO_EXTRA}",
              file=sys.stderr)
    return 0


def run_window(args):
    import pygame
    from .demo import Window
    from .headless import parse_size
    size = parse_size(args.size) if args.size else (1280, 720)
    library = _library(args)
    try:
        window = Window(size, library, args.mode)
    except pygame.error as e:
        print(f"note: no window ({e}); running headless", file=sys.stderr)
        return run_headless(args)
    window.run()
    return 0


def main(argv=None):
    def run():
        args = build_parser().parse_args(argv)
        if args.headless or args.script or not display_available():
            return run_headless(args)
        return run_window(args)
    return guarded(run)

"""`python -m locomotion <command>`: argument parsing and error lines only.

Each command lives in `locomotion/commands/<name>.py` with `add_arguments(parser)` and
`run(args) -> int`. Any LocomotionError (or OSError) becomes one stderr line
`error: <file or field>: <what>` and exit code 2, never a traceback.
"""
import argparse
import importlib
import sys

from .errors import LocomotionError

COMMANDS = {
    "inspect": "print a BVH file's skeleton and timing",
    "fk": "write global joint positions of every frame to a .npy file",
    "annotate": "detect contacts, key times, cycle and features of a clip",
    "library": "list a folder of clips with their roles and features",
    "simulate": "run the controller on a scripted input and write a trace",
    "interpolate": "blend synchronised clips with fixed or scheduled weights",
    "profile": "frame times of a crowd of 1 to thousands of characters, per stage",
}


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise LocomotionError("arguments", message)


def _available():
    found = {}
    for name, help_ in COMMANDS.items():
        try:
            found[name] = (importlib.import_module(f".commands.{name}", __package__), help_)
        except ModuleNotFoundError as e:
            if e.name != f"{__package__}.commands.{name}":
                raise
    return found


def version():
    """The installed distribution's version; this source's own when it is not installed (run
    from a checkout)."""
    from importlib import metadata
    try:
        return metadata.version("locomotion")
    except metadata.PackageNotFoundError:
        from . import __version__
        return __version__


def build_parser():
    parser = _Parser(prog="python -m locomotion",
                     description="Character locomotion: clips, analysis, controller and blending tools.")
    parser.add_argument("--version", action="version", version=f"locomotion {version()}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, (mod, help_) in _available().items():
        p = sub.add_parser(name, help=help_, description=help_)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def guarded(run):
    """Call run() -> exit code; any user-facing failure becomes one stderr line and exit 2."""
    try:
        return run() or 0
    except LocomotionError as e:
        print(f"error: {e.where}: {e.what}", file=sys.stderr)
    except OSError as e:
        print(f"error: {e.filename or 'io'}: {e.strerror or e}", file=sys.stderr)
    except KeyboardInterrupt:
        print("error: interrupted: stopped by the user", file=sys.stderr)
    return 2


def main(argv=None):
    def run():
        args = build_parser().parse_args(argv)
        return args._run(args)
    return guarded(run)

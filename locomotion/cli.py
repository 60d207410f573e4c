"""`python -m locomotion <command>`: argument parsing and error lines only.

Each command lives in `locomotion/commands/<name>.py` with `add_arguments(parser)` and
`run(args) -> int`. The error contract: a failing command prints exactly one stderr line
`error: <file or field>: <what>` and exits 2, never a traceback, whatever the exception
(a LocomotionError, an OSError, anything unforeseen, Ctrl-C or SIGTERM, which both unwind so
that no temporary file is left behind). Lines `warning: <where>: <what>` (any Python warning,
each printed once) may come before it and are the only other stderr output.
"""
import argparse
import importlib
import re
import signal
import sys
import warnings

from .errors import LocomotionError
from .validation import LocomotionWarning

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


class Terminated(BaseException):
    """SIGTERM, raised where the program is so that cleanup (temporary files) runs."""


def _terminate(signum, frame):
    raise Terminated()


def _show_warning(message, category, filename, lineno, file=None, line=None):
    text = " ".join(str(message).split())
    print(f"warning: {text}", file=sys.stderr)


def error_line(e):
    """The one `error:` line for any exception the CLI can meet."""
    if isinstance(e, LocomotionError):
        return f"error: {e.where}: {e.what}"
    if isinstance(e, OSError):
        return f"error: {e.filename or 'io'}: {e.strerror or e}"
    if isinstance(e, KeyboardInterrupt):
        return "error: interrupted: stopped by the user"
    if isinstance(e, Terminated):
        return "error: terminated: stopped by SIGTERM"
    if isinstance(e, MemoryError):
        return "error: memory: out of memory (try a lower --hz or a shorter run)"
    if isinstance(e, RecursionError):
        return "error: input: nested too deeply"
    what = " ".join(str(e).split())[:300] or "no message"
    return f"error: internal: {type(e).__name__}: {what} (a bug: please report it)"


def guarded(run):
    """Call run() -> exit code; any failure becomes one stderr line and exit 2; warnings
    print as one `warning:` line each."""
    term = None
    try:
        term = signal.signal(signal.SIGTERM, _terminate)
    except ValueError:   # not the main thread: the caller owns signals
        pass
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("default", category=LocomotionWarning)   # each once
            warnings.showwarning = _show_warning
            return run() or 0
    except SystemExit:
        raise
    except BaseException as e:   # the contract: one line, whatever it is
        print(error_line(e), file=sys.stderr)
        return 2
    finally:
        if term is not None:
            signal.signal(signal.SIGTERM, term)


_NEGATIVE = re.compile(r"^-\d|^-\.\d")


def _join_negative_values(parser, argv):
    """`--weights -1,2` -> `--weights=-1,2`: argparse takes a value starting with '-' that is
    not a plain number for an option, so the command would never see (and refuse) it."""
    takes = set()
    for p in [parser] + [sp for a in parser._actions if isinstance(a, argparse._SubParsersAction)
                         for sp in a.choices.values()]:
        for a in p._actions:
            if a.option_strings and a.nargs is None and not a.const and a.type is not bool:
                takes.update(o for o in a.option_strings if o.startswith("--"))
    out, k = [], 0
    while k < len(argv):
        if argv[k] in takes and k + 1 < len(argv) and _NEGATIVE.match(argv[k + 1]):
            out.append(f"{argv[k]}={argv[k + 1]}")
            k += 2
        else:
            out.append(argv[k])
            k += 1
    return out


def main(argv=None):
    def run():
        parser = build_parser()
        args = parser.parse_args(_join_negative_values(parser, list(
            sys.argv[1:] if argv is None else argv)))
        return args._run(args)
    return guarded(run)

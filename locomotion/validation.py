"""The validation layer at the edges: every input file and every value a user hands in is
checked here, once, and every failure is a LocomotionError naming the file or field.

- `input_file(path, where)`: a regular file (a FIFO or a device would hang or never end);
- `read_text(path)`: that, at most MAX_FILE_BYTES, decoded as UTF-8 (a bad byte names its
  line);
- `load_json(path)` / `parse_json(text, where)`: JSON nested at most MAX_JSON_DEPTH deep,
  integers of more than MAX_INT_DIGITS digits read as (infinite) floats so that the range
  checks refuse them instead of float() overflowing;
- `number`, `integer`, `boolean`, `text`: strict types. bool is never a number and a number
  never a bool; numpy scalars (np.float32, np.int64, np.bool_) are accepted; numbers are
  finite and inside the bounds given; messages show the value as the user wrote it
  (`0.016`, not `np.float32(0.016)`).
"""
import json
import math
import os
import re
import stat
import warnings

import numpy as np

from .errors import LocomotionError

MAX_FILE_BYTES = 64 << 20     # a script, machine, sidecar or manifest: far below this
MAX_BVH_BYTES = 2 << 30       # a BVH take of hours at 120 fps is under 1 GB
MAX_JSON_DEPTH = 64           # the deepest real document (a sidecar) nests 4 deep
MAX_INT_DIGITS = 20           # longer integers are read as floats (inf when too large)
_STRINGS = re.compile(r'"(?:[^"\\]|\\.)*"', re.S)


class LocomotionWarning(UserWarning):
    """Something a user should know that does not stop the work (the CLI prints each once
    as `warning: <where>: <what>`)."""


def warn(where, what):
    warnings.warn(LocomotionWarning(f"{where}: {what}"), stacklevel=2)


def shown(v):
    """A value as the user wrote it, for messages: numpy scalars as plain Python ones,
    long values cut short."""
    if isinstance(v, np.generic):
        return str(v)   # numpy's shortest form for its own precision: float32 0.016 is "0.016"
    if isinstance(v, float):
        return repr(v)
    try:
        s = repr(v)
    except (ValueError, OverflowError):   # an int too long to print
        s = f"<an integer of more than {MAX_INT_DIGITS} digits>"
    return s if len(s) <= 60 else s[:57] + "..."


# ---------------------------------------------------------------- files
def input_file(path, where=None, limit=MAX_FILE_BYTES):
    """`path` as str after checking it names a regular file (not a FIFO, a device or a
    folder), so reading it ends, of at most `limit` bytes."""
    path = os.fspath(path)
    where = where or path
    if path == "":
        raise LocomotionError(where, "an empty path")
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise LocomotionError(where, "no such file") from None
    except OSError as e:
        raise LocomotionError(where, e.strerror or str(e)) from None
    if stat.S_ISDIR(st.st_mode):
        raise LocomotionError(where, "is a folder, not a file")
    if not stat.S_ISREG(st.st_mode):
        raise LocomotionError(where, f"not a regular file ({_kind(st.st_mode)}): give a file")
    if st.st_size > limit:
        raise LocomotionError(where, f"{st.st_size} bytes, more than the {limit >> 20} MB "
                              "this input file may have")
    return path


def _kind(mode):
    return ("a FIFO" if stat.S_ISFIFO(mode) else "a character device" if stat.S_ISCHR(mode)
            else "a block device" if stat.S_ISBLK(mode) else "a socket" if stat.S_ISSOCK(mode)
            else "a special file")


def read_bytes(path, where=None, limit=MAX_FILE_BYTES):
    path = input_file(path, where, limit)
    try:
        with open(path, "rb") as f:
            return f.read(limit + 1)
    except OSError as e:
        raise LocomotionError(where or path, e.strerror or str(e)) from None


def decode(raw, where):
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = raw[:e.start].count(b"\n") + 1
        raise LocomotionError(f"{where}:{line}", "not UTF-8 text") from None


def read_text(path, where=None):
    """A regular file's text (UTF-8, a BOM allowed)."""
    return decode(read_bytes(path, where), where or os.fspath(path))


def _int_or_float(digits):
    return int(digits) if len(digits.lstrip("-")) <= MAX_INT_DIGITS else float(digits)


def parse_json(text, where):
    """JSON text -> object, nested at most MAX_JSON_DEPTH deep (deeper is refused before
    the parser recurses); `where` names the file in messages."""
    depth, line = _depth(text)
    if depth > MAX_JSON_DEPTH:
        raise LocomotionError(f"{where}:{line}", f"JSON nested more than {MAX_JSON_DEPTH} deep")
    try:
        return json.loads(text, parse_int=_int_or_float)
    except json.JSONDecodeError as e:
        raise LocomotionError(f"{where}:{e.lineno}", f"not valid JSON: {e.msg}") from None


def _depth(text):
    """(deepest nesting of [ and {, the line where it is reached), strings skipped."""
    bare = _STRINGS.sub(lambda m: "\n" * m.group(0).count("\n"), text)
    b = np.frombuffer(bare.encode("utf-8", "replace"), np.uint8)
    step = (np.isin(b, (91, 123)).astype(np.int64) - np.isin(b, (93, 125)))
    if not step.size:
        return 0, 1
    level = np.cumsum(step)
    k = int(np.argmax(level))
    return int(level[k]), int((b[:k] == 10).sum()) + 1


def load_json(path, where=None):
    where = where or os.fspath(path)
    return parse_json(read_text(path, where), where)


# ---------------------------------------------------------------- values
def is_number(v):
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(
        v, (bool, np.bool_))


def number(v, where, low=None, high=None, low_open=False, what="a number"):
    """float(v) for a real number that is finite and within [low, high] (low excluded when
    `low_open`); otherwise a LocomotionError at `where`."""
    ok = is_number(v)
    if ok:
        try:
            x = float(v)
        except OverflowError:
            raise LocomotionError(where, f"must be {what}, got an integer too large for a "
                                  f"float ({shown(v)})") from None
        ok = math.isfinite(x)
    if not ok:
        raise LocomotionError(where, f"must be {what} (finite), got {shown(v)}")
    if (low is not None and (x < low or (low_open and x == low))) or (
            high is not None and x > high):
        raise LocomotionError(where, f"must be {what} {_bounds(low, high, low_open)}, got {shown(v)}")
    return x


def _bounds(low, high, low_open):
    if low is not None and high is not None:
        return f"in {'(' if low_open else '['}{low:g}, {high:g}]"
    if low is not None:
        return f"{'>' if low_open else '>='} {low:g}"
    return f"<= {high:g}"


def integer(v, where, low=None, high=None, what="a whole number"):
    if not (isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))):
        raise LocomotionError(where, f"must be {what}, got {shown(v)}")
    if (low is not None and v < low) or (high is not None and v > high):
        raise LocomotionError(where, f"must be {what} {_bounds(low, high, False)}, got {shown(v)}")
    return int(v)


def boolean(v, where):
    if not isinstance(v, (bool, np.bool_)):
        raise LocomotionError(where, f"must be true or false, got {shown(v)}")
    return bool(v)


def text(v, where, what="a non-empty string"):
    if not (isinstance(v, str) and v):
        raise LocomotionError(where, f"must be {what}, got {shown(v)}")
    return v


def vector(v, size, where, bound=None, what=None):
    """(size,) float64 of finite numbers (each within +-bound when given)."""
    what = what or f"{size} numbers"
    if not (isinstance(v, (list, tuple)) or (isinstance(v, np.ndarray) and v.ndim == 1)) \
            or len(v) != size:
        raise LocomotionError(where, f"must be {what}, got {shown(v)}")
    return np.array([number(x, f"{where}[{k}]", -bound if bound else None, bound)
                     for k, x in enumerate(v)])

"""The analysis cache of `ClipLibrary.load`: one pickle per BVH file, keyed by the file's
content, its sidecar, the folder's manifest, the package version and the package's source
(so a changed analysis never reads stale results). It lives in a user cache folder
($XDG_CACHE_HOME/locomotion, else locomotion-cache-UID in the temp folder), never beside the
data. Entries are pickles, so the folder must be the user's own and closed to others (made
0700; one owned by someone else, or writable by others, is never read). A damaged or
unreadable entry is a miss; a cache that cannot be written is skipped.
"""
import hashlib
import os
import pathlib
import pickle
import tempfile

import numpy as np

from . import __version__
from .validation import read_bytes

_PACKAGE = pathlib.Path(__file__).resolve().parent
_SOURCE = None


def folder():
    base = os.environ.get("XDG_CACHE_HOME")
    if base:
        return pathlib.Path(base) / "locomotion"
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    return pathlib.Path(tempfile.gettempdir()) / f"locomotion-cache-{uid}"


def _private(d):
    """Whether folder d is ours and closed to others (a pickle from elsewhere runs code)."""
    try:
        st = os.stat(d)
    except OSError:
        return False
    mine = not hasattr(os, "getuid") or st.st_uid == os.getuid()
    return mine and not st.st_mode & 0o022


def _source_fingerprint():
    global _SOURCE
    if _SOURCE is None:
        h = hashlib.sha256()
        for p in sorted(_PACKAGE.rglob("*.py")):
            st = p.stat()
            h.update(f"{p.relative_to(_PACKAGE)}:{st.st_size}:{st.st_mtime_ns};".encode())
        _SOURCE = h.hexdigest()
    return _SOURCE


def key(path, manifest_text=""):
    """Hex key of one file's analysis inputs, or None when the file cannot be read."""
    h = hashlib.sha256(f"{__version__}\0{_source_fingerprint()}\0".encode())
    try:
        h.update(pathlib.Path(path).read_bytes())
        side = os.fspath(path) + ".clip.json"
        h.update(b"\0sidecar\0" + (read_bytes(side) if os.path.lexists(side) else b""))
    except OSError:
        return None
    h.update(b"\0manifest\0" + manifest_text.encode())
    return h.hexdigest()


def _freeze(obj, seen=None):
    """Arrays read back from a pickle are writeable: shared data is frozen again."""
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        obj.flags.writeable = False
    elif isinstance(obj, (list, tuple)):
        for x in obj:
            _freeze(x, seen)
    elif isinstance(obj, dict):
        for x in obj.values():
            _freeze(x, seen)
    elif hasattr(obj, "__dict__"):
        for x in vars(obj).values():
            _freeze(x, seen)


def get(k):
    d = folder()
    if not _private(d):
        return None
    path = d / f"{k}.pickle"
    try:
        with open(path, "rb") as f:
            value = pickle.load(f)
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError,
            TypeError, ValueError):
        return None
    _freeze(value)
    return value


def put(k, value):
    d = folder()
    try:
        d.mkdir(mode=0o700, parents=True, exist_ok=True)
        if not _private(d):
            return
        fd, tmp = tempfile.mkstemp(dir=d, suffix=".tmp")
    except OSError:
        return
    try:
        with os.fdopen(fd, "wb") as f:
            pickle.dump(value, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, d / f"{k}.pickle")
    except OSError:
        pass
    finally:   # Ctrl-C or SIGTERM mid-write too: no .tmp left in the cache
        if os.path.exists(tmp):
            os.unlink(tmp)

"""Where numba caches the compiled kernels, so that the cache can never go stale.

numba's `cache=True` checks only the source of the file that defines a function, so a kernel
that inlines a function or constant from another module (`kernels/quat.py` into
`pipeline.py`) would keep running its old machine code after that module changed. Here every
compiled function of the package is cached in a folder named after a hash of all
`locomotion/kernels/*.py` sources: any kernel change starts a fresh folder, which recompiles
everything.

The folder, the first that can be written:
1. `$NUMBA_CACHE_DIR/locomotion-<hash>` when NUMBA_CACHE_DIR is set (the user's choice: if it
   cannot be written nothing else is tried);
2. `locomotion/kernels/.numba-cache/<hash>` in the package (older hash folders beside it are
   removed);
3. `$XDG_CACHE_HOME/locomotion/numba-<hash>`, else `<temp>/locomotion-numba-<uid>/<hash>`.
When none can be written the kernels compile on every run, and one `warning:` line says so.

`kernels/__init__.py` imports this module first, so it is set up before any kernel compiles.

A first run compiles for about 20 s: when one of the package's kernels is about to compile
(its cache entry is missing), one line, `NOTICE`, goes to stderr, once per process and only
when stderr is a terminal, so the command does not look hung (numba's "numba:compile" event
fires only on a cache miss, never for a kernel loaded from the cache).
"""
import hashlib
import os
import pathlib
import shutil
import sys
import tempfile
import time

from numba.core import caching, dispatcher, event

# numba renamed _CacheImpl to CacheImpl (0.6x); the locator list is the class attribute
_IMPL = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl")

KERNELS = pathlib.Path(__file__).resolve().parent
PACKAGE = KERNELS.parent
PACKAGE_BASE = KERNELS / ".numba-cache"
NOTICE = "compiling kernels (first run only, ~20 s)\u2026"


def source_hash(folder=KERNELS):
    """Hex digest (16 chars) of every kernels/*.py file's name and bytes."""
    h = hashlib.sha256()
    for p in sorted(pathlib.Path(folder).glob("*.py")):
        h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def writable(folder):
    """Whether `folder` exists or can be made, and a file can be created in it."""
    try:
        os.makedirs(folder, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
        return True
    except OSError:
        return False


def candidates(digest, env=os.environ):
    """The cache folders to try, in order (see the module doc)."""
    if env.get("NUMBA_CACHE_DIR"):
        return [os.path.join(env["NUMBA_CACHE_DIR"], f"locomotion-{digest}")]
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    user = (os.path.join(env["XDG_CACHE_HOME"], "locomotion", f"numba-{digest}")
            if env.get("XDG_CACHE_HOME") else None)
    temp = os.path.join(tempfile.gettempdir(), f"locomotion-numba-{uid}", digest)
    return [str(PACKAGE_BASE / digest)] + [p for p in (user, temp) if p]


def choose(paths):
    """The first writable folder of `paths`, or None."""
    return next((p for p in paths if writable(p)), None)


def _prune(folder):
    """Remove the package's cache folders of older sources (only those: a user folder may
    serve other installs)."""
    here = pathlib.Path(folder)
    if here.parent != PACKAGE_BASE:
        return
    now = time.time()
    for other in PACKAGE_BASE.iterdir():
        # an hour's grace: a process started before the sources changed may still write there
        if other != here and other.is_dir() and now - other.stat().st_mtime > 3600:
            shutil.rmtree(other, ignore_errors=True)


def _ours(py_file):
    try:
        return pathlib.Path(py_file).resolve().is_relative_to(PACKAGE)
    except (OSError, ValueError):
        return False


class HashedLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
    """numba cache locator for the package's functions: one folder per source hash, laid
    out as numba's user-provided cache folder is."""
    folder = None

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = os.path.join(self.folder, self.get_suitable_cache_subpath(py_file))

    def get_cache_path(self):
        return self._cache_path

    @classmethod
    def from_function(cls, py_func, py_file):
        if cls.folder is None or not _ours(py_file):
            return None   # someone else's function: numba's own locators
        return super().from_function(py_func, py_file)


def _enable_caching_unless_ours(self, _enable=dispatcher.Dispatcher.enable_caching):
    if not _ours(getattr(self.py_func, "__code__", None) and self.py_func.__code__.co_filename):
        _enable(self)


class CompileNotice(event.Listener):
    """Prints NOTICE at the first compile of one of the package's kernels, then leaves."""

    def on_start(self, ev):
        py_func = getattr(ev.data.get("dispatcher"), "py_func", None)
        if py_func is None or not _ours(py_func.__code__.co_filename):
            return
        event.unregister("numba:compile", self)
        stream = sys.stderr
        if stream is not None and stream.isatty():
            print(NOTICE, file=stream, flush=True)

    def on_end(self, ev):
        pass


def install(env=os.environ):
    """Point numba's cache for the package at the hash folder (or switch it off, with a
    warning, when no folder can be written). Returns the folder or None."""
    digest = source_hash()
    folder = choose(candidates(digest, env))
    HashedLocator.folder = folder
    if HashedLocator not in _IMPL._locator_classes:
        _IMPL._locator_classes.insert(0, HashedLocator)
    if folder is None:
        dispatcher.Dispatcher.enable_caching = _enable_caching_unless_ours
        print(f"warning: numba cache: no writable folder (tried {', '.join(candidates(digest, env))}): "
              "kernels compile on every run", file=sys.stderr)
    else:
        _prune(folder)
    event.register("numba:compile", CompileNotice())
    return folder


FOLDER = install()

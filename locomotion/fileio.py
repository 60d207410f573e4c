"""Atomic output: write to a temporary name in the target folder, then rename, so an error
(or Ctrl-C, or SIGTERM: the CLI turns both into exceptions) never leaves a half-written file
or a temporary one behind.

What an output path may name: a new file in an existing folder, or an existing regular file
(replaced, keeping its permissions); a symlink is followed and its target replaced. An
existing character device (`/dev/null`) is written through directly, never replaced; any
other existing non-regular file (a FIFO, a folder, a socket) is refused. `check_output`
says so before any work is done.
"""
import os
import stat
import tempfile
from contextlib import contextmanager

from .errors import LocomotionError


def check_output(path, where="--out"):
    """The real path output to `path` goes to (symlinks followed), after checking it can be
    written: LocomotionError naming `where` otherwise. Returns (real path, is a device)."""
    path = os.fspath(path)
    if path == "":
        raise LocomotionError(where, "an empty path: give a file name")
    real = os.path.realpath(path)
    try:
        st = os.stat(real)
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise LocomotionError(path, e.strerror or str(e)) from None
    if st is not None and stat.S_ISCHR(st.st_mode):
        if not os.access(real, os.W_OK):
            raise LocomotionError(path, "the device is not writable")
        return real, True
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise LocomotionError(path, "not a regular file" + (" (a folder)" if stat.S_ISDIR(
            st.st_mode) else "") + ": give a file name")
    folder = os.path.dirname(real)
    if not os.path.isdir(folder):
        raise LocomotionError(path, f"the folder {folder} does not exist")
    try:   # a real try: os.access is true for root on a read-only file system
        fd, probe = tempfile.mkstemp(prefix=".tmp-", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise LocomotionError(path, f"cannot write in {folder}: {e.strerror or e}") from None
    return real, False


@contextmanager
def atomic_path(path, suffix="", where="--out"):
    """Yields a path to write to: a temporary one next to `path`'s real target, renamed
    onto it only if the block succeeds (a character device: the device itself). `suffix`
    keeps an extension that writers (np.save, PIL) key on. File-system errors stay OSErrors
    but name `path`, never the temporary name the user has not heard of."""
    path = os.fspath(path)
    real, device = check_output(path, where)
    if device:
        yield real
        return
    folder = os.path.dirname(real)
    try:
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=suffix or os.path.splitext(real)[1],
                                   dir=folder)
    except OSError as e:
        raise type(e)(e.errno, e.strerror, path) from None
    os.close(fd)
    try:
        yield tmp
        # mkstemp makes the file owner-only (0600): keep the mode of the file replaced, else
        # give it the permissions a plain open() would
        try:
            mode = stat.S_IMODE(os.stat(real).st_mode)
        except FileNotFoundError:
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
        os.chmod(tmp, mode)
        os.replace(tmp, real)
    except OSError as e:
        if e.filename in (tmp, real, path) and e.errno is not None:
            raise type(e)(e.errno, e.strerror, path) from None
        raise
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def atomic_write_text(path, text, where="--out"):
    with atomic_path(path, where=where) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)


__all__ = ["atomic_path", "atomic_write_text", "check_output"]

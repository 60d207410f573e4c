"""Atomic output: write to a temporary name in the target folder, then rename, so an error
never leaves a half-written file behind."""
import errno
import os
import tempfile
from contextlib import contextmanager


@contextmanager
def atomic_path(path, suffix=""):
    """Yields a temporary path next to `path`; renamed onto it only if the block succeeds.
    `suffix` keeps an extension that writers (np.save, PIL) key on. File-system errors stay
    OSErrors but name `path`, never the temporary name the user has not heard of."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise FileNotFoundError(errno.ENOENT, f"the folder {folder} does not exist", path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=suffix or os.path.splitext(path)[1],
                                   dir=folder)
    except OSError as e:
        raise type(e)(e.errno, e.strerror, path) from None
    os.close(fd)
    try:
        yield tmp
        # mkstemp makes the file owner-only (0600); give it the permissions a plain open() would
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except OSError as e:
        if e.filename in (tmp, path) and e.errno is not None:
            raise type(e)(e.errno, e.strerror, path) from None
        raise
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def atomic_write_text(path, text):
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)

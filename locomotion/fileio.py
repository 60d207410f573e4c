"""Atomic output: write to a temporary name in the target folder, then rename, so an error
never leaves a half-written file behind."""
import os
import tempfile
from contextlib import contextmanager


@contextmanager
def atomic_path(path, suffix=""):
    """Yields a temporary path next to `path`; renamed onto it only if the block succeeds.
    `suffix` keeps an extension that writers (np.save, PIL) key on."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=suffix or os.path.splitext(path)[1], dir=folder)
    os.close(fd)
    try:
        yield tmp
        # mkstemp makes the file owner-only (0600); give it the permissions a plain open() would
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def atomic_write_text(path, text):
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)

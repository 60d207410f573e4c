"""The first-run compile notice (kernels/cache.py): one stderr line when a kernel is about to
compile and stderr is a terminal; nothing on a warm cache, nothing on stdout, nothing when
stderr is a pipe. Each run uses its own empty NUMBA_CACHE_DIR as the cache base."""
import os
import subprocess
import sys

import pytest

from locomotion.kernels.cache import NOTICE

pty = pytest.importorskip("pty", reason="pseudo-terminals are POSIX only")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# two kernels of two modules compile: the notice is still printed once per process
PROGRAM = ("import locomotion.kernels.spring as s, locomotion.kernels.playback as p; "
           "print(s.wrap_angle(7.0), s.smoothstep(0.5), p.gait_phase(0.0, 0.5, 1.0, 0.25))")


def run(cache_dir, terminal):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    if not terminal:
        p = subprocess.run([sys.executable, "-c", PROGRAM], capture_output=True, env=env,
                           cwd=ROOT, timeout=300)
        return p.returncode, p.stdout.decode(), p.stderr.decode()
    master, slave = pty.openpty()
    try:
        p = subprocess.run([sys.executable, "-c", PROGRAM], stdout=subprocess.PIPE,
                           stderr=slave, env=env, cwd=ROOT, timeout=300)
    finally:
        os.close(slave)
    err = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:     # the pty's other end is closed: all read
            break
        if not chunk:
            break
        err += chunk
    os.close(master)
    return p.returncode, p.stdout.decode(), err.decode()


def test_notice_on_a_cold_cache_in_a_terminal_only_once(tmp_path):
    code, out, err = run(tmp_path, terminal=True)
    assert code == 0
    assert err.count(NOTICE) == 1 and err.strip() == NOTICE
    assert NOTICE not in out
    code, out, err = run(tmp_path, terminal=True)      # the same cache, now warm
    assert code == 0 and err == "" and NOTICE not in out


def test_no_notice_when_stderr_is_not_a_terminal(tmp_path):
    code, out, err = run(tmp_path, terminal=False)     # cold: it compiles, silently
    assert code == 0 and err == "" and NOTICE not in out

"""Progress bars: on stderr when it is a terminal (a pty here), nothing extra when it is not
(logs and CI stay clean), for simulate, interpolate, library and headless renders."""
import json
import os
import subprocess
import sys

import pytest

from conftest import ASSETS, ROOT
from locomotion.progress import Progress

pytestmark = pytest.mark.skipif(not hasattr(os, "openpty"), reason="no pseudo-terminals here")

SCRIPT = {"duration": 1.0, "events": [{"t": 0.0, "move": [0.0, 1.0]}]}


def env():
    e = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    return e


def run(args, cwd, tty):
    """(exit code, stdout, stderr) of a command whose stderr is a pty (tty) or a pipe."""
    if not tty:
        r = subprocess.run(args, cwd=cwd, env=env(), capture_output=True, text=True, timeout=300)
        return r.returncode, r.stdout, r.stderr
    master, slave = os.openpty()
    p = subprocess.Popen(args, cwd=cwd, env=env(), stdout=subprocess.PIPE, stderr=slave,
                         stdin=subprocess.DEVNULL)
    os.close(slave)
    err = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:            # EIO: the child closed the terminal's last end
            break
        if not chunk:
            break
        err += chunk
    out = p.stdout.read().decode()
    p.stdout.close()
    os.close(master)
    return p.wait(timeout=60), out, err.decode(errors="replace")


def commands(tmp_path):
    script = tmp_path / "s.json"
    script.write_text(json.dumps(SCRIPT))
    loco = [sys.executable, "-m", "locomotion"]
    return {
        "simulate": loco + ["simulate", "--script", str(script), "--out", str(tmp_path / "t.npz")],
        "interpolate": loco + ["interpolate", str(ASSETS / "walk.bvh"), str(ASSETS / "run.bvh"),
                               "--weights", "0.5,0.5", "--duration", "1", "--out",
                               str(tmp_path / "i.npz")],
        "library": loco + ["library", str(ASSETS), "--json"],
        "render": [sys.executable, str(ROOT / "run_demo.py"), "--headless", "--script",
                   str(script), "--out", str(tmp_path / "o.gif"), "--size", "64x48",
                   "--fps", "10"],
    }


@pytest.mark.parametrize("name", ["simulate", "interpolate", "library", "render"])
def test_a_bar_on_a_terminal_and_nothing_extra_otherwise(tmp_path, name):
    args = commands(tmp_path)[name]
    code, out, err = run(args, tmp_path, tty=False)
    assert code == 0 and err == "", err
    code, out_tty, err_tty = run(args, tmp_path, tty=True)
    assert code == 0, err_tty
    assert f"{name} [" in err_tty and "100%" in err_tty and "#" * 30 in err_tty
    assert err_tty.endswith("\r") and err_tty.split("\r")[-2].strip() == ""   # line cleared
    assert out_tty == out                         # stdout is the same either way


class Terminal:
    def __init__(self):
        self.text = ""

    def isatty(self):
        return True

    def write(self, s):
        self.text += s

    def flush(self):
        pass


def test_the_bar_redraws_in_place_and_clears_its_line():
    term = Terminal()
    with Progress(4, "work", stream=term) as bar:
        for name in "abcd":
            bar.tick(label=name)
    # the first tick draws; then at most one redraw per REDRAW_S, and always the last
    first, *_, last, cleared, end = term.text.split("\r")[1:]
    assert first.startswith("work [" + "#" * 7 + ".") and first.rstrip().endswith("25% a")
    assert last.startswith("work [" + "#" * 30 + "] 100% d")
    assert cleared == " " * len(cleared) and len(cleared) >= len(last.rstrip()) and end == ""


def test_no_bar_on_a_stream_that_is_not_a_terminal():
    class Log(Terminal):
        def isatty(self):
            return False
    log = Log()
    with Progress(3, "work", stream=log) as bar:
        bar.tick(3)
    assert log.text == ""

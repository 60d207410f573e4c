"""Install check: the package as a user gets it. Builds an sdist of the checkout and a wheel
from that sdist, installs the wheel into a fresh venv outside the checkout (system site
packages for the dependencies, `pip install --no-deps`, so it is offline and quick), and from
another folder runs: the built-in library, a controller stepping for 1 s, the README's
embedding example, `python -m locomotion --version` and `simulate` writing a trace.

    python tests/install_check.py [WORK_DIR]     (.ci/run runs it; tests/test_install.py too)
"""
import json
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import zipfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
SKIP_COPY = shutil.ignore_patterns(".git", "__pycache__", "*.pyc", "*.nbi", "*.nbc", "out",
                                   "build", "dist", "*.egg-info", ".pytest_cache")
SCRIPT = {"duration": 2.0, "events": [{"t": 0.0, "move": [0.0, 1.0]},
                                      {"t": 1.0, "move": [1.0, 0.0], "run": True}]}

# run inside the venv: the package is the installed one, its data is there, it steps
SMOKE = r'''
import pathlib, sys
import numpy as np
import locomotion
from locomotion import ClipLibrary, Controller, Input
from locomotion.control.machine import BLEND_PATH, Machine
venv = pathlib.Path(sys.prefix).resolve()
assert pathlib.Path(locomotion.__file__).resolve().is_relative_to(venv), locomotion.__file__
library = ClipLibrary.builtin()
assert {"idle", "walk", "run"} <= set(library.roles), library.roles
Machine.load(BLEND_PATH)
ctrl = Controller(library, hz=60)
start = np.array(ctrl.root_position)
for _ in range(60):
    ctrl.step(Input(move=(0.0, 1.0)))
moved = float(np.linalg.norm((np.array(ctrl.root_position) - start)[[0, 2]]))
assert moved > 0.3 and np.isfinite(ctrl.pose.positions).all(), moved
print("controller", moved, ctrl.state)
'''

# the README's names the example leaves to the reader: 60 frames of walking forward
EXAMPLE_PRELUDE = r'''
class _Frames:
    left = 60
    def __bool__(self):
        self.left -= 1
        return self.left >= 0
running, frame_dt, x, z, shift, drawn = _Frames(), 1 / 60, 0.0, 1.0, False, []
def draw(positions, rotations):
    drawn.append((positions.shape, rotations.shape))
'''
EXAMPLE_CHECK = r'''
assert len(drawn) == 60 and drawn[-1][0][1] == 3 and drawn[-1][1][1] == 4, drawn[-1:]
print("example", len(drawn), "frames")
'''


class Unavailable(Exception):
    """A wheel cannot be built here (no build backend that makes wheels, and no index)."""


def readme_example(root=ROOT):
    """The first python block of the README's embedding section."""
    text = (root / "README.md").read_text(encoding="utf-8")
    section = text.split("## Embedding the controller", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def run(cmd, cwd, env=None, timeout=1800):
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} exited {r.returncode}:\n{r.stdout}\n{r.stderr}")
    return r


def build(work, root=ROOT):
    """(sdist, wheel) built from a copy of the checkout (the build writes egg-info beside the
    sources; the checkout stays clean), the wheel from the sdist."""
    src = work / "src"
    shutil.copytree(root, src, ignore=SKIP_COPY)
    dist = work / "dist"
    run([sys.executable, "-c", "import sys; from setuptools import build_meta as b; "
         "print(b.build_sdist(sys.argv[1]))", str(dist)], cwd=src)
    sdist = next(dist.glob("*.tar.gz"))
    errors = []
    # offline first; then let pip fetch the build backend (setuptools < 70.1 needs `wheel`)
    for isolation in (["--no-build-isolation"], []):
        r = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", *isolation,
                            "-w", str(dist), str(sdist)], cwd=work, capture_output=True,
                           text=True, timeout=600)
        wheels = list(dist.glob("*.whl"))
        if r.returncode == 0 and wheels:
            return sdist, wheels[0]
        errors.append(r.stderr.strip().splitlines()[-1:] or ["?"])
    raise Unavailable(f"cannot build a wheel here: {errors}")


def install(wheel, work):
    """A fresh venv (system site packages: the dependencies are there) with the wheel in it;
    returns its python."""
    venv = work / "venv"
    run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip", str(venv)],
        cwd=work)
    py = venv / ("Scripts/python.exe" if os.name == "nt" else "bin/python")
    # the system's pip, run by the venv's python, installs into the venv
    run([str(py), "-m", "pip", "install", "-q", "--no-deps", "--ignore-installed", str(wheel)],
        cwd=work)
    return py


def smoke(py, work, root=ROOT):
    """Runs the checks from a folder outside the checkout; returns their stdout lines."""
    away = work / "elsewhere"
    away.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "DISPLAY",
                                                            "WAYLAND_DISPLAY")}
    out = [run([str(py), "-c", SMOKE], away, env).stdout.strip()]
    example = EXAMPLE_PRELUDE + readme_example(root) + EXAMPLE_CHECK
    out.append(run([str(py), "-c", example], away, env).stdout.strip().splitlines()[-1])
    out.append(run([str(py), "-m", "locomotion", "--version"], away, env).stdout.strip())
    (away / "s.json").write_text(json.dumps(SCRIPT))
    run([str(py), "-m", "locomotion", "simulate", "--script", "s.json", "--out", "t.npz"],
        away, env)
    check = ("import numpy as np; z = np.load('t.npz'); assert z['joints'].shape[0] == 120 "
             "and np.isfinite(z['joints']).all(); print('simulate', z['joints'].shape)")
    out.append(run([str(py), "-c", check], away, env).stdout.strip())
    return out


def wheel_files(wheel):
    with zipfile.ZipFile(wheel) as z:
        return set(z.namelist())


def check(work):
    """The whole check in folder `work`; returns the report lines. Raises Unavailable when
    no wheel can be built, RuntimeError / AssertionError when the installed package fails."""
    sdist, wheel = build(work)
    names = wheel_files(wheel)
    builtin = sorted(p.name for pattern in ("*.bvh", "*.clip.json")
                     for p in (ROOT / "assets").glob(pattern))
    need = [f"locomotion/assets/{n}" for n in builtin] + [
        "locomotion/control/default_machine.json", "locomotion/control/blend_machine.json"]
    missing = [n for n in need if n not in names]
    assert builtin and not missing, f"the wheel lacks {missing}"
    py = install(wheel, work)
    return [f"built {sdist.name}, {wheel.name} ({len(names)} files)"] + smoke(py, work)


class Background:
    """`check` in a thread from now on: its work is in child processes (pip, the venv's cold
    numba compile), so it runs on another core while the suite runs; `lines()` waits."""

    def __init__(self):
        self.work = pathlib.Path(tempfile.mkdtemp(prefix="install-check-")).resolve()
        self.outcome = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        try:
            self.outcome = check(self.work)
        except BaseException as e:   # raised again in the test that asks
            self.outcome = e

    def lines(self):
        self.thread.join()
        shutil.rmtree(self.work, ignore_errors=True)
        if isinstance(self.outcome, BaseException):
            raise self.outcome
        return self.outcome


def main(argv):
    work = pathlib.Path(argv[0]) if argv else pathlib.Path(tempfile.mkdtemp(prefix="install-check-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        for line in check(work.resolve()):
            print(f"install check: {line}")
    finally:
        if not argv:
            shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

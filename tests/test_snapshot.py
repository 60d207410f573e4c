"""Issue 13 save and restore: a snapshot continues bit for bit (in this process and in
another), stays within 16 kB a character at J = 22, refuses another library's, machine's or
build's; through Controller and Crowd (whole, one character into a row)."""
import json
import math
import shutil
import subprocess
import sys

import numpy as np
import pytest

from locomotion import ClipLibrary, Controller, Crowd, Input
from locomotion.control.machine import BLEND_PATH, DEFAULT_PATH
from locomotion.errors import LocomotionError

from conftest import ASSETS, ROOT
from test_crowd import random_inputs

N = 16


def script(k):
    """Deterministic input that walks, turns, runs and stops."""
    a = 0.013 * k
    mag = 0.0 if k % 400 > 340 else 1.0
    return Input((mag * math.sin(a), mag * math.cos(a)), k % 300 > 180,
                 0.5 if k % 500 > 440 else None)


def _continue(ctrl, start, stop):
    out = []
    for k in range(start, stop):
        if k == 620:
            ctrl.queue("walk_back")
        ctrl.step(script(k))
        out.append((ctrl.pose.positions.copy(), ctrl.pose.rotations.copy(), ctrl.state,
                    ctrl.contacts))
    return out


def _same(a, b):
    return all(np.array_equal(x[0], y[0]) and np.array_equal(x[1], y[1]) and x[2:] == y[2:]
               for x, y in zip(a, b)) and len(a) == len(b)


@pytest.mark.parametrize("machine", [None, BLEND_PATH], ids=["clips", "blend"])
def test_save_at_300_restore_continues_bit_identical(library, machine):
    ctrl = Controller(library, machine=machine)
    ctrl.on("footstep", lambda foot, position, t: None)     # a lambda: not in the snapshot
    ctrl.play_rate = 0.8
    _continue(ctrl, 0, 300)
    data = ctrl.save()
    assert isinstance(data, bytes) and len(data) <= 16 * 1024
    assert ctrl.pose.positions.shape[0] == 22
    first = _continue(ctrl, 300, 900)
    end = (ctrl.steps, ctrl.time, ctrl.root_position)
    ctrl.restore(data)
    assert ctrl.steps == 300 and ctrl.play_rate == 0.8
    second = _continue(ctrl, 300, 900)
    assert _same(first, second)
    assert (ctrl.steps, ctrl.time) == end[:2] and np.array_equal(ctrl.root_position, end[2])
    # the render pose right after a restore is the one at the save
    ctrl.restore(data)
    again = Controller(library, machine=machine)
    again.restore(data)
    assert np.array_equal(ctrl.render_pose(0.3).positions, again.render_pose(0.3).positions)


def test_save_restore_on_uneven_ground_is_bit_identical(library):
    """The ground follow's springs are in the snapshot: on stairs a restore continues bit for
    bit, and a snapshot of a flat-floor controller does not fit one on uneven ground."""
    from locomotion import ground
    ctrl = Controller(library, ground=ground.stairs(0.15, 0.3))
    _continue(ctrl, 0, 200)
    data = ctrl.save()
    first = _continue(ctrl, 200, 400)
    ctrl.restore(data)
    assert _same(first, _continue(ctrl, 200, 400))
    with pytest.raises(LocomotionError, match="snapshot"):
        Controller(library).restore(data)


CHILD = r"""
import sys, numpy as np
sys.path.insert(0, "tests")
from test_snapshot import script, _continue
from locomotion import ClipLibrary, Controller
ctrl = Controller(ClipLibrary.builtin())
mode, path = sys.argv[1], sys.argv[2]
if mode == "save":
    _continue(ctrl, 0, 300)
    open(path, "wb").write(ctrl.save())
else:
    ctrl.restore(open(path, "rb").read())
    out = _continue(ctrl, 300, 500)
    np.save(sys.argv[3], np.array([o[0] for o in out]))
"""


def test_a_snapshot_crosses_processes(library, tmp_path):
    snap, joints = tmp_path / "s.bin", tmp_path / "j.npy"
    for args in (["save", str(snap)], ["load", str(snap), str(joints)]):
        r = subprocess.run([sys.executable, "-c", CHILD, *args], cwd=ROOT, capture_output=True,
                           text=True, timeout=300)
        assert r.returncode == 0, r.stderr
    here = Controller(library)
    here.restore(snap.read_bytes())          # saved by another process
    ours = np.array([o[0] for o in _continue(here, 300, 500)])
    assert np.array_equal(ours, np.load(joints))
    plain = Controller(library)
    assert np.array_equal(np.array([o[0] for o in _continue(plain, 0, 500)])[300:], ours)


CROWD_CHILD = r"""
import sys, numpy as np
sys.path.insert(0, "tests")
from test_snapshot import N, _crowd_run
from test_crowd import random_inputs
from locomotion import ClipLibrary, Crowd
crowd = Crowd(ClipLibrary.builtin(), N)
crowd.set_play_rate(slice(0, N, 4), 0.6)
inputs = random_inputs(N, 500, 1 / 60, seed=13)
mode, path = sys.argv[1], sys.argv[2]
if mode == "save":
    _crowd_run(crowd, inputs, 0, 300)
    open(path, "wb").write(crowd.save())
else:
    crowd.restore(open(path, "rb").read())
    np.save(sys.argv[3], _crowd_run(crowd, inputs, 300, 500))
"""


def test_a_crowd_snapshot_crosses_processes(library, tmp_path):
    """A Crowd of 16 with different inputs (and play rates) saved in one process continues
    bit for bit in another, and here, as the run that was never saved."""
    snap, joints = tmp_path / "s.bin", tmp_path / "j.npy"
    for args in (["save", str(snap)], ["load", str(snap), str(joints)]):
        r = subprocess.run([sys.executable, "-c", CROWD_CHILD, *args], cwd=ROOT,
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
    inputs = random_inputs(N, 500, 1 / 60, seed=13)
    here = Crowd(library, N)
    here.restore(snap.read_bytes())
    assert here.play_rate[0] == 0.6 and here.play_rate[1] == 1.0
    ours = _crowd_run(here, inputs, 300, 500)
    assert np.array_equal(ours, np.load(joints))
    plain = Crowd(library, N)
    plain.set_play_rate(slice(0, N, 4), 0.6)
    assert np.array_equal(_crowd_run(plain, inputs, 0, 500)[300:], ours)


def test_another_library_machine_rate_or_garbage_is_refused(library, tmp_path):
    ctrl = Controller(library)
    data = ctrl.save()
    for f in ASSETS.glob("*.bvh"):
        if "strafe" not in f.name:
            shutil.copy(f, tmp_path / f.name)
    fewer = ClipLibrary.load(tmp_path)       # the same skeleton, other clips
    spec = json.loads(DEFAULT_PATH.read_text())
    spec["lean"]["gain"] *= 2.0                # the same states, another lean
    (tmp_path / "leaner.json").write_text(json.dumps(spec))
    for other in (Controller(fewer), Controller(library, machine=BLEND_PATH),
                  Controller(library, machine=tmp_path / "leaner.json"),
                  Controller(library, hz=30), Controller(library, footlock=False)):
        with pytest.raises(LocomotionError) as e:
            other.restore(data)
        assert e.value.where == "snapshot" and "fingerprint" in str(e.value)
    bad_version = bytearray(data)
    bad_version[8] = 99
    for bad, what in [(b"hello", "not a locomotion snapshot"), (data[:-8], "truncated"),
                      (bytes(bad_version), "version 99"), ("text", "must be bytes")]:
        with pytest.raises(LocomotionError) as e:
            ctrl.restore(bad)
        assert e.value.where == "snapshot" and what in str(e.value)
    before = ctrl.pose.positions.copy()
    ctrl.restore(data)
    assert np.array_equal(ctrl.pose.positions, before)


def _crowd_run(crowd, inputs, start, stop):
    move, run, facing, queued = inputs
    out = []
    for k in range(start, stop):
        for (kk, i), clip in queued.items():
            if kk == k:
                crowd.queue(i, clip)
        crowd.step(move[k], run[k], facing[k])
        out.append(crowd.positions.copy())
    return np.array(out)


def test_crowd_save_restore_whole_and_one_character_into_a_row(library):
    inputs = random_inputs(N, 900, 1 / 60, seed=21)
    crowd = Crowd(library, N)
    crowd.set_play_rate(slice(0, N, 3), 1.5)
    _crowd_run(crowd, inputs, 0, 300)
    data = crowd.save()
    assert len(data) <= 16 * 1024 * N
    src = next(i for i in range(N) if not any(i == j and 300 <= k < 600 for k, j in inputs[3]))
    one = crowd.save(src)
    first = _crowd_run(crowd, inputs, 300, 900)
    crowd.restore(data)
    assert crowd.steps == 300
    assert np.array_equal(_crowd_run(crowd, inputs, 300, 900), first)
    # character src's snapshot played in row 9 of another crowd with src's input
    other = Crowd(library, N)
    _crowd_run(other, random_inputs(N, 300, 1 / 60, seed=4), 0, 300)
    other.restore(one, 9)
    move, run, facing, _ = inputs
    swap = np.arange(N)
    swap[9] = src
    got = []
    for k in range(300, 600):
        other.step(move[k][swap], run[k][swap], facing[k][swap])
        got.append(other.positions[9].copy())
    assert np.array_equal(np.array(got), first[:300, src])
    # one character fills many rows; a row snapshot needs its rows
    other.restore(one, [0, 1, 2])
    assert np.array_equal(other.s.root_pos[0], other.s.root_pos[2])
    with pytest.raises(LocomotionError):
        other.restore(one)
    with pytest.raises(LocomotionError):
        other.restore(crowd.save([1, 2]), [3, 4, 5])


def test_bench_snapshot_json_keys():
    r = subprocess.run([sys.executable, "-m", "locomotion.bench", "snapshot", "--json",
                        "--quick"], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    obj = json.loads(r.stdout)
    assert set(obj) == {"joints", "pairs", "save_restore_pairs_ms", "pair_us",
                        "bytes_per_character", "crowd"}
    assert set(obj["crowd"]) == {"characters", "bytes", "save_ms", "restore_ms"}
    values = [obj["save_restore_pairs_ms"], obj["pair_us"], *obj["crowd"].values()]
    assert all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in values)
    assert obj["bytes_per_character"] <= 16 * 1024 and obj["pairs"] == 1000


def test_a_threaded_crowd_restores_bit_identical_for_any_thread_count(library):
    import numba
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has one thread here")
    n = 300                                          # over the threaded kernels' threshold
    inputs = random_inputs(n, 180, 1 / 60, seed=2)
    one = Crowd(library, n, threads=1)
    _crowd_run(one, inputs, 0, 60)
    data = one.save()
    first = _crowd_run(one, inputs, 60, 180)
    two = Crowd(library, n, threads=2)
    two.restore(data)
    assert np.array_equal(_crowd_run(two, inputs, 60, 180), first)

"""The input contract (validation.py, fileio.py, cli.py): every bad input, by class, is one
`error:` line naming the file or field and exit 2 (the CLI), or a LocomotionError (the API);
outputs never replace what is not a plain file; work is bounded; the numba cache falls back.

Classes: encoding, depth, huge numbers, shapes, reserved names, special files (devices,
FIFOs, symlinks, folders), limits, sidecar validation, clips (short, case collisions), frame
counts, API types, stale foot lock, messages, SIGTERM, read-only sidecars, read-only install.
"""
import json
import os
import shutil
import signal
import stat
import subprocess
import sys

import numpy as np
import pytest

from conftest import ASSETS, ROOT
from locomotion import cli
from locomotion.control.machine import Machine
from locomotion.errors import LocomotionError
from locomotion.fileio import atomic_path
from locomotion.validation import MAX_JSON_DEPTH, load_json, number

WALK = ASSETS / "walk.bvh"
GOOD_SCRIPT = {"duration": 0.5, "events": [{"t": 0.0, "move": [0.0, 1.0], "run": False}]}


def run(capsys, *argv):
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def one_error(code, err, starts=None):
    """Exit 2, one `error:` line, only `warning:` lines before it, no traceback."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2, err
    assert "Traceback" not in err
    assert len(lines) >= 1 and lines[-1].startswith("error: "), err
    assert all(ln.startswith("warning: ") for ln in lines[:-1]), err
    if starts:
        assert lines[-1].startswith(starts), lines[-1]
    return lines[-1]


def write(path, data):
    path.write_bytes(data if isinstance(data, bytes) else json.dumps(data).encode())
    return path


# ---------------------------------------------------------------- encoding, depth, numbers
@pytest.mark.parametrize("raw,what", [
    (b'{"duration": 1, "events": [\xff]}', "not UTF-8 text"),
    (b"[" * 100_000, f"JSON nested more than {MAX_JSON_DEPTH} deep"),
    (b'{"duration": 1' + b"0" * 400 + b"}", "got inf"),
    (b'{"duration": 1' + b"0" * 5000 + b"}", "got inf"),
    (b'{"duration": 1e400}', "got inf"),
    (b'{"duration": NaN}', "got nan"),
    (b'{"duration": 0}', "must be a time in seconds in (0"),
    (b'{"duration": 0.001}', "shorter than one step"),
    (b'{"duration": 1, "events": [{"t": 0, "move": [1e7, 0]}]}', "events[0].move[0]"),
    (b'{"duration": 1, "events": [{"t": 0, "run": "no"}]}', "events[0].run"),
])
def test_bad_scripts_are_one_error_line(tmp_path, capsys, raw, what):
    script = write(tmp_path / "s.json", raw)
    line = one_error(*run(capsys, "simulate", "--script", script, "--out",
                          tmp_path / "t.npz")[::2])
    assert what in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json"]


def test_json_depth_is_counted_outside_strings(tmp_path):
    ok = write(tmp_path / "ok.json", {"a": "[" * 1000, "b": [[[1]]]})
    assert load_json(ok)["b"] == [[[1]]]
    deep = write(tmp_path / "deep.json", b'{"x": ' + b"[" * 65 + b"]" * 65 + b"}")
    with pytest.raises(LocomotionError, match="nested more than"):
        load_json(deep)


def test_numbers_are_strict_and_accept_numpy_scalars():
    assert number(np.float32(0.5), "dt") == 0.5 and number(np.int64(60), "hz") == 60.0
    for bad in (True, np.bool_(True), "1", None, [1], float("inf"), 10 ** 400):
        with pytest.raises(LocomotionError) as e:
            number(bad, "field", 0.0)
        assert e.value.where == "field"
    with pytest.raises(LocomotionError, match=r"got -0\.016$"):   # not np.float32(-0.016)
        number(np.float32(-0.016), "dt", 0.0)


# ---------------------------------------------------------------- machines: names and shapes
def _machine(**change):
    m = json.loads((ROOT / "locomotion/control/default_machine.json").read_text())
    for path, v in change.items():
        obj, keys = m, path.split("__")
        for k in keys[:-1]:
            obj = obj[int(k)] if isinstance(obj, list) else obj[k]
        last = keys[-1]
        obj[int(last) if isinstance(obj, list) else last] = v
    return m


@pytest.mark.parametrize("change,field", [
    ({"initial": []}, "machine:initial"),
    ({"initial": {"a": 1}}, "machine:initial"),
    ({"transitions__0__to": ["idle"]}, "machine:transitions[0].to"),
    ({"transitions__1__from": [["idle"]]}, "machine:transitions[1].from[0]"),
    ({"transitions__0__when": [["moving"]]}, "machine:transitions[0].when[0]"),
    ({"transitions__0__min_time": 10 ** 400}, "machine:transitions[0].min_time"),
    ({"states__queue": {"role": "idle"}}, "machine:states.queue"),
    ({"states__*": {"role": "idle"}}, "machine:states.*"),
    ({"states__walk__role": ["walk"]}, "machine:states.walk.role"),
])
def test_machine_shapes_and_reserved_names_name_the_field(change, field):
    with pytest.raises(LocomotionError) as e:
        Machine.from_dict(_machine(**change))
    assert e.value.where == field, e.value


def test_missing_machine_file_is_a_locomotion_error(builtin_library):
    from locomotion import Controller
    with pytest.raises(LocomotionError, match="no such file"):
        Controller(builtin_library, machine="/nope.json")


# ---------------------------------------------------------------- special files
def test_fifo_inputs_are_refused_not_waited_on(tmp_path, capsys):
    fifo = tmp_path / "f"
    os.mkfifo(fifo)
    for argv in (("inspect", fifo), ("simulate", "--script", fifo, "--out", tmp_path / "t.npz"),
                 ("simulate", "--script", write(tmp_path / "s.json", GOOD_SCRIPT), "--machine",
                  fifo, "--out", tmp_path / "t.npz")):
        line = one_error(*run(capsys, *argv)[::2])
        assert "not a regular file (a FIFO)" in line
    clip = tmp_path / "walk.bvh"
    shutil.copy(WALK, clip)
    os.mkfifo(tmp_path / "walk.bvh.clip.json")        # a FIFO as the sidecar
    line = one_error(*run(capsys, "annotate", clip)[::2])
    assert "walk.bvh.clip.json: not a regular file" in line
    os.unlink(tmp_path / "walk.bvh.clip.json")
    os.mkfifo(tmp_path / "more.bvh")                  # a FIFO in a clip folder
    line = one_error(*run(capsys, "library", tmp_path)[::2])
    assert "more.bvh: not a regular file (a FIFO)" in line


def test_outputs_symlink_followed_fifo_and_folder_refused(tmp_path, capsys):
    target = tmp_path / "real.npy"
    np.save(target, np.zeros(1))
    link = tmp_path / "link.npy"
    link.symlink_to(target)
    code, _, err = run(capsys, "fk", WALK, "--out", link)
    assert code == 0, err
    assert link.is_symlink() and np.load(target).shape == (65, 22, 3)
    fifo = tmp_path / "out.fifo"
    os.mkfifo(fifo)
    for bad in (fifo, tmp_path):
        one_error(*run(capsys, "fk", WALK, "--out", bad)[::2], f"error: {bad}: not a regular file")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    one_error(*run(capsys, "fk", WALK, "--out", "")[::2], "error: --out: an empty path")


def test_character_device_output_is_written_through(tmp_path, capsys):
    node = tmp_path / "null"
    try:
        os.mknod(node, stat.S_IFCHR | 0o666, os.makedev(1, 3))   # the null device's numbers
        with open(node, "wb") as f:
            f.write(b"x")
    except (PermissionError, OSError) as e:
        pytest.skip(f"cannot create or write a device node here: {e}")
    code, _, err = run(capsys, "fk", WALK, "--out", node)
    assert code == 0, err
    assert stat.S_ISCHR(os.stat(node).st_mode)            # still the device, not replaced
    assert sorted(p.name for p in tmp_path.iterdir()) == ["null"]


def test_unwritable_output_fails_before_the_work(tmp_path, capsys, monkeypatch):
    from locomotion.control import simulate
    ran = []
    monkeypatch.setattr(simulate, "run", lambda *a: ran.append(1))
    script = write(tmp_path / "s.json", GOOD_SCRIPT)
    one_error(*run(capsys, "simulate", "--script", script, "--out",
                   tmp_path / "no" / "t.npz")[::2], f"error: {tmp_path / 'no' / 't.npz'}: the folder")
    assert not ran


def test_sigterm_while_saving_leaves_no_temporary(tmp_path, capsys):
    out = tmp_path / "t.npz"

    def work():
        with atomic_path(out, suffix=".npz") as tmp:
            with open(tmp, "wb") as f:
                f.write(b"half")
            os.kill(os.getpid(), signal.SIGTERM)
            for _ in range(1000):    # the handler raises at the next bytecode
                pass
    code = cli.guarded(work)
    _, err = capsys.readouterr()
    assert code == 2 and err == "error: terminated: stopped by SIGTERM\n"
    assert list(tmp_path.iterdir()) == []


def test_unexpected_exceptions_are_one_line_too(capsys):
    def boom():
        raise IndexError("list index out of range")
    assert cli.guarded(boom) == 2
    _, err = capsys.readouterr()
    assert err.count("\n") == 1 and err.startswith("error: internal: IndexError")


# ---------------------------------------------------------------- limits and messages
def test_work_limit_gives_the_figure_and_a_hint(tmp_path, capsys):
    script = write(tmp_path / "s.json", {"duration": 86400})
    line = one_error(*run(capsys, "simulate", "--script", script, "--out", tmp_path / "t.npz",
                          "--hz", "1000")[::2], "error: duration: ")
    assert "GB" in line and "2 GB limit" in line and "--hz" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json"]


def test_option_messages(tmp_path, capsys):
    script = write(tmp_path / "s.json", GOOD_SCRIPT)
    line = one_error(*run(capsys, "simulate", "--script", script, "--out", tmp_path / "t.npz",
                          "--hz", "1000.0001")[::2], "error: --hz: ")
    assert "1000.0001" in line
    for argv in (("--weights", "-1,2"), ("--weights=-1,2",)):
        one_error(*run(capsys, "interpolate", WALK, ASSETS / "run.bvh", *argv, "--duration", "1",
                       "--out", tmp_path / "i.npz")[::2], "error: --weights: weights must be "
                  "finite, >= 0")
    one_error(*run(capsys, "interpolate", WALK, ASSETS / "run.bvh", "--weights", "1e308,1e308",
                   "--duration", "1", "--out", tmp_path / "i.npz")[::2], "error: --weights: ")


# ---------------------------------------------------------------- sidecars
def _sidecar_case(tmp_path, capsys, change):
    clip = tmp_path / "walk.bvh"
    shutil.copy(WALK, clip)
    code, out, _ = run(capsys, "annotate", clip, "--json")
    side = json.loads(out)
    side.update(change)
    write(tmp_path / "walk.bvh.clip.json", side)
    return one_error(*run(capsys, "annotate", clip, "--json")[::2])


@pytest.mark.parametrize("change,what", [
    ({"frames": "65"}, "field 'frames': must be a whole number"),
    ({"frame_time": "x"}, "field 'frame_time'"),
    ({"cycle": {"begin": 0.5, "end": 0.5, "seam_error": 0.0}}, "field 'cycle': expected begin < end"),
    ({"cycle": {"begin": 0.1, "end": 9.0, "seam_error": 0.0}}, "field 'cycle.end'"),
    ({"cycle": {"begin": 0.01, "end": 1.5, "seam_error": 0.0}}, "field 'cycle': 0.01..1.5 s is "
     "not inside"),
    ({"cycle": {"begin": 0.1, "end": 0.9, "seam_error": -1.0}}, "field 'cycle.seam_error'"),
    ({"speed": -1.0}, "field 'speed': must be a number >= 0"),
    ({"speed": 1e400}, "field 'speed'"),
    ({"feet": {"left": ["LeftFoot", "LeftToeBase"], "right": ["LeftFoot", "LeftToeBase"]}},
     "field 'feet': left and right are on one leg"),
    ({"feet": {"left": ["LeftFoot", "LeftFoot"], "right": ["RightFoot", "RightToeBase"]}},
     "field 'feet.left'"),
    ({"feet": {"left": ["LeftFoot", "LeftToeBase"], "right": ["Neck", "Head"]}},
     "field 'feet.right': Neck is not on a leg"),
])
def test_sidecar_values_are_checked(tmp_path, capsys, change, what):
    assert what in _sidecar_case(tmp_path, capsys, change)


def test_write_keeps_a_read_only_sidecar(tmp_path, capsys):
    clip = tmp_path / "walk.bvh"
    shutil.copy(WALK, clip)
    code, _, err = run(capsys, "annotate", clip, "--write")
    side = tmp_path / "walk.bvh.clip.json"
    assert code == 0, err
    os.chmod(side, 0o444)
    before = side.read_bytes()
    one_error(*run(capsys, "annotate", clip, "--write")[::2], f"error: {side}: the sidecar is "
              "read-only")
    assert stat.S_IMODE(os.stat(side).st_mode) == 0o444 and side.read_bytes() == before


def test_write_replacing_a_sidecar_keeps_its_mode(tmp_path, capsys):
    clip = tmp_path / "walk.bvh"
    shutil.copy(WALK, clip)
    side = tmp_path / "walk.bvh.clip.json"
    run(capsys, "annotate", clip, "--write")
    os.chmod(side, 0o640)
    assert run(capsys, "annotate", clip, "--write")[0] == 0
    assert stat.S_IMODE(os.stat(side).st_mode) == 0o640


def test_write_refuses_a_folder_without_write_bits(tmp_path, capsys):
    folder = tmp_path / "data"
    folder.mkdir()
    shutil.copy(WALK, folder / "walk.bvh")
    link = tmp_path / "link.bvh"       # the real folder decides, not the path given
    link.symlink_to(folder / "walk.bvh")
    os.chmod(folder, 0o555)
    try:
        one_error(*run(capsys, "annotate", link, "--write")[::2], f"error: {link}: refusing")
    finally:
        os.chmod(folder, 0o755)
    assert sorted(p.name for p in folder.iterdir()) == ["walk.bvh"]


# ---------------------------------------------------------------- clips and frame counts
def test_short_clips_take_no_role_and_case_collisions_fail(tmp_path, capsys):
    from locomotion import synth
    from locomotion.io import bvh
    walk = bvh.load(WALK)
    shutil.copy(WALK, tmp_path / "walk.bvh")
    bvh.save(walk.frames(0, 2), tmp_path / "blip.bvh")
    write(tmp_path / "blip.bvh.clip.json", {"role": "idle"})    # even a sidecar cannot
    code, out, err = run(capsys, "library", tmp_path, "--json")
    assert code == 0, err
    lib = json.loads(out)
    blip = next(c for c in lib["clips"] if c["name"] == "blip")
    assert blip["role"] is None and "blip" not in lib["roles"].values()
    assert {"clip": "blip", "code": "too_short", "message": "2 frames (under 8): no role"} \
        in lib["warnings"]
    assert synth  # the generator made walk.bvh
    shutil.copy(WALK, tmp_path / "walk.BVH")
    line = one_error(*run(capsys, "library", tmp_path)[::2])
    assert "walk.BVH" in line and "walk.bvh" in line and "differ only in case" in line


def test_frame_count_mismatch_keeps_the_declared_count_and_warns(tmp_path, capsys):
    lines = WALK.read_text().splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("Frames:"))
    lines[k] = "Frames: 60"
    clip = tmp_path / "walk.bvh"
    clip.write_text("\n".join(lines) + "\n")
    code, out, err = run(capsys, "inspect", clip, "--json")
    want = f"{clip}:{k + 1}: Frames: declares 60 frames but 65 rows follow: the last 5 are ignored"
    assert code == 0 and json.loads(out)["frames"] == 60
    assert json.loads(out)["warnings"] == [want]
    assert err == f"warning: {want}\n"
    code, _, err = run(capsys, "fk", clip, "--out", tmp_path / "p.npy")
    assert code == 0 and err == f"warning: {want}\n"
    for _ in range(2):     # the library's cache hit says so too
        code, _, err = run(capsys, "library", tmp_path, "--json")
        assert code == 0 and f"warning: {want}" in err.splitlines()


# ---------------------------------------------------------------- the API
@pytest.fixture(scope="module")
def ctrl(builtin_library):
    from locomotion import Controller
    return Controller(builtin_library, hz=np.int64(60))


@pytest.mark.parametrize("call,field", [
    (lambda c, I: I(run="no"), "run"),
    (lambda c, I: I(move=(1.7e308, 1.7e308)), "move[0]"),
    (lambda c, I: I(move=(10 ** 400, 0)), "move[0]"),
    (lambda c, I: I(move=(1, 2, 3)), "move"),
    (lambda c, I: c.update(10 ** 400), "dt"),
    (lambda c, I: c.update(True), "dt"),
    (lambda c, I: c.reset((1, 2)), "position"),
    (lambda c, I: c.reset(position=(np.nan, 0, np.nan)), "position"),
    (lambda c, I: c.queue(["walk"]), "queue"),
    (lambda c, I: c.step(5), "input"),
    (lambda c, I: c.crowd.update(1 / 60, np.full((1, 2), 1e7), np.zeros(1, bool)), "move"),
    (lambda c, I: c.crowd.reset(0, heading=10 ** 400), "heading"),
])
def test_api_types_are_locomotion_errors(ctrl, call, field):
    from locomotion import Input
    with pytest.raises(LocomotionError) as e:
        call(ctrl, Input)
    assert e.value.where == field, e.value
    ctrl.reset()


def test_api_rates_refuse_bools_and_take_numpy_scalars(builtin_library, ctrl):
    from locomotion import Controller, Crowd
    for bad in (True, np.bool_(True), 0, 1001, "60"):
        with pytest.raises(LocomotionError) as e:
            Crowd(builtin_library, 1, hz=bad)
        assert e.value.where == "hz"
    with pytest.raises(LocomotionError, match="footlock"):
        Controller(builtin_library, footlock="no")
    assert ctrl.hz == 60.0
    ctrl.update(np.float32(1 / 30))
    assert ctrl.steps == 2
    ctrl.reset()


def test_foot_lock_switched_back_on_starts_from_the_current_pose(builtin_library):
    from locomotion import Controller, Input
    c = Controller(builtin_library, hz=60)
    feet = list(c.store.feet)
    go = Input(move=(0.0, 1.0))
    for _ in range(60):
        c.step(go)
    c.footlock = False
    for _ in range(120):     # two seconds off: the old locks are 2.8 m behind
        c.step(go)
    c.footlock = True
    assert c.crowd.footlock
    last = c.pose.positions[feet].copy()
    worst = 0.0
    for _ in range(60):
        c.step(go)
        now = c.pose.positions[feet]
        worst = max(worst, float(np.linalg.norm(now - last, axis=1).max()))
        last = now.copy()
    # a swinging foot moves up to ~ 9 cm a step at a walk; stale locks pulled one 1.07 m
    assert worst < 0.2, worst


# ---------------------------------------------------------------- numba cache
def test_numba_cache_is_keyed_by_the_kernel_sources(tmp_path):
    from locomotion.kernels import cache, spring
    assert cache.FOLDER is not None and os.path.basename(cache.FOLDER).endswith(
        cache.source_hash())
    spring.smoothstep(0.5)
    assert spring.smoothstep._cache._cache_path.startswith(cache.FOLDER)
    copy = tmp_path / "kernels"
    shutil.copytree(cache.KERNELS, copy, ignore=shutil.ignore_patterns(".*", "__pycache__"))
    assert cache.source_hash(copy) == cache.source_hash()
    (copy / "quat.py").write_text((copy / "quat.py").read_text() + "\n# changed\n")
    assert cache.source_hash(copy) != cache.source_hash()


def test_numba_cache_falls_back_then_runs_without(tmp_path):
    from locomotion.kernels import cache
    blocker = tmp_path / "file"
    blocker.write_text("")
    good = tmp_path / "good"
    # a path under a regular file cannot be made, whoever runs it (root too)
    assert cache.choose([str(blocker / "a"), str(good)]) == str(good)
    assert cache.choose([str(blocker / "a"), str(blocker / "b")]) is None
    env = {"XDG_CACHE_HOME": str(tmp_path / "xdg")}
    assert cache.candidates("abc", env)[1] == str(tmp_path / "xdg" / "locomotion" / "numba-abc")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(blocker / "numba"))
    r = subprocess.run([sys.executable, "-c", "from locomotion.kernels import spring; "
                        "print(spring.smoothstep(0.5))"], capture_output=True, text=True,
                       cwd=ROOT, env=env, timeout=300)
    assert r.returncode == 0 and r.stdout.strip() == "0.5", r.stderr
    assert r.stderr.startswith("warning: numba cache: no writable folder") and \
        r.stderr.count("\n") == 1, r.stderr

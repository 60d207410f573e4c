"""Issue 11: the library.json manifest (role pins, exclusions, units, sets), --set on the
commands, and the analysis cache (the second load of a folder hits it)."""
import json
import os

import pytest

import variants as V
from conftest import mocap_files, needs_mocap
from locomotion import library_cache, synth
from locomotion.cli import main
from locomotion.errors import LocomotionError
from locomotion.library import ClipLibrary


@pytest.fixture(scope="module")
def clips():
    return {"walk": V.gait("walk", 2), "walk_slow": V.gait("walk", 2, speed=1.0),
            "run": V.gait("run", 2), "idle": synth.generate("idle")}


@pytest.fixture
def folder(tmp_path, clips):
    for name, c in clips.items():
        V.save(c, tmp_path, name)
    return tmp_path


def _manifest(folder, obj):
    (folder / "library.json").write_text(json.dumps(obj))


def test_role_pins_exclusions_and_units(folder):
    _manifest(folder, {"roles": {"walk": "walk_slow.bvh"}, "exclude": ["idle*"]})
    lib = ClipLibrary.load(folder, cache=False)
    assert lib.roles["walk"] == "walk_slow" and "idle" not in lib.clips
    assert lib.clips[lib.roles["idle"]].synthesized          # excluded: the idle is made
    _manifest(folder, {"roles": {"run": "walk"}})             # a stem works too
    lib = ClipLibrary.load(folder, cache=False)
    assert lib.roles["run"] == "walk" and lib.clips["walk"].role == "run"
    _manifest(folder, {"units": "cm"})
    lib = ClipLibrary.load(folder, cache=False)
    assert lib.clips["walk"].ann.body_height == pytest.approx(0.0168, rel=0.05)
    assert not any(w["code"] == "units" for w in lib.warnings)
    _manifest(folder, {"scale_to_m": 2.0})
    assert ClipLibrary.load(folder, cache=False).clips["walk"].ann.speed == pytest.approx(2.8, rel=0.02)


def test_a_sidecar_units_beat_the_manifest(folder):
    _manifest(folder, {"units": "cm"})
    (folder / "walk.bvh.clip.json").write_text(json.dumps({"units": "m"}))
    lib = ClipLibrary.load(folder, cache=False)
    assert lib.clips["walk"].ann.body_height == pytest.approx(1.68, rel=0.05)
    assert lib.clips["run"].ann.body_height < 0.1


def test_sets_load_a_subset(folder, capsys):
    _manifest(folder, {"sets": {"fast": ["run*", "idle*"], "walks": ["walk*"]}})
    lib = ClipLibrary.load(folder, set="fast", cache=False)
    assert set(lib.clips) == {"run", "idle"}
    assert main(["library", str(folder), "--set", "walks", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {c["name"] for c in out["clips"] if not c["synthesized"]} == {"walk", "walk_slow"}
    script = folder / "s.json"
    script.write_text(json.dumps({"duration": 1, "events": [{"t": 0, "move": [0, 1]}]}))
    trace = folder / "t.npz"
    assert main(["simulate", "--clips", str(folder), "--set", "fast", "--script", str(script),
                 "--out", str(trace)]) == 0 and trace.exists()
    capsys.readouterr()
    assert main(["library", str(folder), "--set", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "library.json" in err and "'nope'" in err


@pytest.mark.parametrize("obj,field", [
    ([1, 2], "(top level)"),
    ({"role": {}}, "role"),
    ({"roles": []}, "roles"),
    ({"roles": {"moonwalk": "walk.bvh"}}, "roles.moonwalk"),
    ({"roles": {"walk": "missing.bvh"}}, "roles.walk"),
    ({"roles": {"walk": 3}}, "roles.walk"),
    ({"exclude": "idle*"}, "exclude"),
    ({"units": "furlong"}, "units"),
    ({"scale_to_m": -1}, "scale_to_m"),
    ({"scale_to_m": "big"}, "scale_to_m"),
    ({"units": "cm", "scale_to_m": 0.01}, "scale_to_m"),
    ({"sets": ["a"]}, "sets"),
    ({"sets": {"a": "walk*"}}, "sets.a"),
    ({"sets": {"a": []}}, "sets.a"),
])
def test_each_bad_manifest_field_is_named(folder, capsys, obj, field):
    _manifest(folder, obj)
    with pytest.raises(LocomotionError) as e:
        ClipLibrary.load(folder, cache=False)
    assert e.value.where == str(folder / "library.json") and f"'{field}'" in e.value.what
    assert main(["library", str(folder), "--json"]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and cap.err.count("\n") == 1 and cap.err.startswith("error: ")
    assert f"'{field}'" in cap.err and "Traceback" not in cap.err


def test_a_manifest_that_is_not_json_names_its_line(folder):
    (folder / "library.json").write_text('{"roles":\n  {"walk": }\n}')
    with pytest.raises(LocomotionError) as e:
        ClipLibrary.load(folder, cache=False)
    assert e.value.where == f"{folder / 'library.json'}:2"


def test_excluding_everything_is_an_error(folder):
    _manifest(folder, {"exclude": ["*.bvh"]})
    with pytest.raises(LocomotionError, match="excludes every clip"):
        ClipLibrary.load(folder, cache=False)


# ---------------------------------------------------------------- the analysis cache
@pytest.fixture
def cache_home(tmp_path_factory, monkeypatch):
    home = tmp_path_factory.mktemp("cache")
    monkeypatch.setenv("XDG_CACHE_HOME", str(home))
    return home


def test_the_second_load_hits_the_cache(folder, cache_home, monkeypatch):
    first = ClipLibrary.load(folder)
    entries = list((cache_home / "locomotion").glob("*.pickle"))
    assert len(entries) == 4
    from locomotion.io import bvh

    def no_parse(*a, **k):
        raise AssertionError("parsed a file the cache holds")
    monkeypatch.setattr(bvh, "load", no_parse)
    second = ClipLibrary.load(folder)
    assert second.roles == first.roles and list(second.clips) == list(first.clips)
    for name, c in first.clips.items():
        d = second.clips[name]
        assert (d.ann.contacts == c.ann.contacts).all() and d.ann.speed == c.ann.speed
        assert (d.clip.rotations == c.clip.rotations).all()
        assert not d.clip.rotations.flags.writeable and not d.traj_pos.flags.writeable


def test_the_cache_key_follows_content_sidecar_and_manifest(folder, cache_home):
    f = folder / "walk.bvh"
    k0 = library_cache.key(f, "")
    assert library_cache.key(f, "") == k0 and library_cache.key(f, '{"units": "cm"}') != k0
    (folder / "walk.bvh.clip.json").write_text(json.dumps({"speed": 2.0}))
    k1 = library_cache.key(f, "")
    assert k1 != k0
    lib = ClipLibrary.load(folder)
    assert lib.clips["walk"].ann.speed == 2.0
    (folder / "walk.bvh.clip.json").write_text(json.dumps({"speed": 3.0}))
    assert ClipLibrary.load(folder).clips["walk"].ann.speed == 3.0
    assert str(cache_home) in str(library_cache.folder())
    assert not any(p.suffix == ".pickle" for p in folder.rglob("*"))   # never beside the data


def test_a_damaged_cache_entry_is_a_miss(folder, cache_home):
    ClipLibrary.load(folder)
    for p in (cache_home / "locomotion").glob("*.pickle"):
        p.write_bytes(b"not a pickle")
    lib = ClipLibrary.load(folder)
    assert lib.roles["walk"] in lib.clips


def test_the_cache_folder_defaults_to_the_temp_folder(monkeypatch):
    import tempfile
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    assert library_cache.folder().parent == __import__("pathlib").Path(tempfile.gettempdir())
    assert str(os.getuid()) in library_cache.folder().name


def test_a_cache_folder_open_to_others_is_never_read(folder, cache_home):
    ClipLibrary.load(folder)
    d = cache_home / "locomotion"
    assert (d.stat().st_mode & 0o777) == 0o700
    k = library_cache.key(folder / "walk.bvh", "")
    assert library_cache.get(k) is not None
    d.chmod(0o777)
    assert library_cache.get(k) is None


@needs_mocap
def test_mocap_sets_by_style(tmp_path):
    for f in mocap_files("*_00[1].bvh"):
        os.symlink(f, tmp_path / f.name)
    _manifest(tmp_path, {"sets": {"masculine": ["*_masculine_*.bvh"]}})
    lib = ClipLibrary.load(tmp_path, set="masculine", cache=False)
    read = [c for c in lib if not c.synthesized and not c.mirrored_from]
    assert len(read) == 4 and all("masculine" in c.name for c in read)
    assert {"walk", "run", "turn_left", "turn_right"} <= set(lib.roles)


def test_run_demo_clips_take_a_set(folder):
    from locomotion.app import launch
    _manifest(folder, {"sets": {"fast": ["run*"]}})
    args = launch.build_parser().parse_args(["--clips", str(folder), "--set", "fast"])
    lib = launch._library(args)
    assert {c.name for c in lib if not c.synthesized} == {"run"}

"""Issue 11: `library DIR --audit` runs every transition of the machine between the roles
present and ranks them, worst first; a folder built with a bad transition shows it on top."""
import json

import numpy as np
import pytest

import variants as V
from locomotion import quat, synth
from locomotion.audit import LIMITS, MEASURES, audit, machine_pairs
from locomotion.cli import main
from locomotion.control.machine import Machine
from locomotion.library import ClipLibrary
from locomotion.model import Clip

KEYS = ("from", "to", "peak_accel_ratio", "skate_cm_s", "heading_settle_s", "speed_settle_s")


def _audit_json(capsys, *args):
    assert main(["library", *map(str, args), "--audit", "--json"]) == 0
    cap = capsys.readouterr()
    assert cap.out.count("\n") == 1
    return json.loads(cap.out)


def _check_every_pair(result, library):
    want = set(machine_pairs(Machine.load(), library))
    got = {(p["from"], p["to"]) for p in result["pairs"]}
    assert got == want and len(result["pairs"]) == len(want)
    for p in result["pairs"]:
        assert all(k in p for k in KEYS)
        assert all(np.isfinite(p[m]) and p[m] >= 0 for m in MEASURES)
    bad = [p["badness"] for p in result["pairs"]]
    assert bad == sorted(bad, reverse=True)
    assert all({"clip", "code", "message"} <= set(w) for w in result["warnings"])


def test_audit_of_the_built_in_clips(capsys, builtin_library):
    from locomotion.library import ASSETS
    result = _audit_json(capsys, ASSETS)
    _check_every_pair(result, builtin_library)
    assert len(result["pairs"]) > 30
    got = {(p["from"], p["to"]) for p in result["pairs"]}    # starts and stops too
    assert {("idle", "start_walk"), ("start_walk", "walk"), ("start_run", "run"),
            ("walk", "stop_walk"), ("stop_walk", "idle"), ("stop_walk", "walk"),
            ("run", "stop_run"), ("stop_run", "idle")} <= got
    flagged = {w["message"].split(":")[0] for w in result["warnings"]
               if w["code"] == "bad_transition"}
    assert flagged == {f"{p['from']} -> {p['to']}" for p in result["pairs"] if p["badness"] >= 1}


def test_audit_of_the_shared_mocap(capsys, mocap_dir, mocap_library):
    result = _audit_json(capsys, mocap_dir)
    _check_every_pair(result, mocap_library)
    assert ("walk", "idle") in {(p["from"], p["to"]) for p in result["pairs"]}


@pytest.fixture(scope="module")
def bad_folder(tmp_path_factory):
    """A run whose arms are held up, far from every other clip's pose: switching into it
    without a crossfade (inertialized) jerks the arms."""
    d = tmp_path_factory.mktemp("bad")
    V.save(synth.generate("idle"), d, "idle")
    V.save(V.gait("walk", 2), d, "walk")
    run = V.gait("run", 3)
    rot, sk = run.rotations.copy(), run.skeleton
    for name, sign in (("LeftArm", 1), ("RightArm", -1)):
        j = sk.index(name)
        rot[:, j] = quat.mul(quat.from_axis_angle((0.0, 0.0, 1.0), sign * np.radians(150)),
                             rot[:, j])
    V.save(Clip(sk, rot, run.translations, run.frame_time, "run"), d, "run_arms_up")
    return d


def test_a_bad_transition_comes_first(bad_folder, capsys):
    assert main(["library", str(bad_folder), "--audit", "--json",
                 "--transition", "inertialize"]) == 0
    result = json.loads(capsys.readouterr().out)
    top = result["pairs"][0]
    assert top["to"] == "run" and top["peak_accel_ratio"] > LIMITS["peak_accel_ratio"]
    assert any(w["code"] == "bad_transition" and w["message"].startswith(
        f"{top['from']} -> run") for w in result["warnings"])
    lib = ClipLibrary.load(bad_folder, cache=False)
    plain = audit(lib, Machine.load().with_mode("inertialize"), phases=(0.0,))
    assert plain["pairs"][0]["to"] == "run"


def test_plot_and_text(bad_folder, tmp_path, capsys):
    pytest.importorskip("matplotlib", reason="--plot needs the optional matplotlib")
    out = tmp_path / "audit.png"
    assert main(["library", str(bad_folder), "--audit", "--plot", str(out)]) == 0
    text = capsys.readouterr().out
    assert "from" in text and "run" in text and out.stat().st_size > 10000
    from PIL import Image
    assert min(Image.open(out).size) > 600


def test_audit_flags_need_audit(bad_folder, capsys):
    for flag in (["--plot", "x.png"], ["--transition", "endpose"]):
        assert main(["library", str(bad_folder), *flag]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "needs --audit" in err


def test_audit_plays_blend_space_states(builtin_library):
    from locomotion.control.machine import BLEND_PATH
    machine = Machine.load(BLEND_PATH)
    result = audit(builtin_library, machine, phases=(0.0,))
    pairs = {(p["from"], p["to"]) for p in result["pairs"]}
    assert {("idle", "locomote"), ("locomote", "idle"), ("locomote", "strafe_left")} <= pairs
    shadowed = {w["message"].split(":")[0] for w in result["warnings"]
                if w["code"] == "transition_not_taken"}
    assert "idle -> walk" in shadowed         # `idle -> locomote` always wins first

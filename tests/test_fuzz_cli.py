"""Fuzz: seeded malformed scripts, machines and sidecars through the CLI. Every one must fail
by the error contract: exit 2, exactly one `error:` line on stderr (`warning:` lines may come
before it), nothing else, no traceback. Most run in-process through `cli.main(argv)`; a
sample runs as real subprocesses (the module's entry point, signal handling, stderr)."""
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from conftest import ASSETS, ROOT
from locomotion import cli

SEED = 12
SCRIPT = {"duration": 1.0, "events": [{"t": 0.0, "move": [0.0, 1.0], "run": False},
                                      {"t": 0.5, "move": [1.0, 0.0], "run": True,
                                       "facing": 0.5}]}
HUGE = 10 ** 400      # written as 401 digits
BAD_ANY = ([], {}, "x", None, True, [[1]], HUGE, -HUGE)

# (path in the document, values that are always wrong there)
SCRIPT_CASES = [
    (("duration",), (0, -1, "1", True, None, [], {}, HUGE, 1e-9, 1e9, [1.0])),
    (("events",), ("x", 5, {}, [1], [[]], True)),
    (("events", 0), (5, "x", [], {"move": [0, 1]}, None)),
    (("events", 0, "t"), (-1, "0", None, True, 2.0, [], HUGE)),
    (("events", 1, "t"), (-0.5, 9.0, "0.5")),
    (("events", 0, "move"), ([1], [1, 2, 3], "ab", [1e7, 0], [None, 0], [True, 0], {},
                              [[0], [0]], [HUGE, 0], [0, -HUGE], 5)),
    (("events", 0, "run"), ("no", 1, 0, None, [], {}, "true")),
    (("events", 1, "facing"), ("x", True, [], {}, HUGE, [0.5])),
    (("events", 0, "queue"), (5, "", [], {}, ["walk"], True)),
    (("events", 0, "speed"), (1.0,)),       # an unknown field
    (("extra",), (1,)),
]
MACHINE_CASES = [
    (("initial",), ([], {}, 5, "nope", "queue", None, ["idle"], True)),
    (("states",), ([], {}, "x", 5, None)),
    (("states", "queue"), ({"role": "idle"},)),
    (("states", "*"), ({"role": "idle"},)),
    (("states", " walk"), ({"role": "walk"},)),
    (("states", "walk"), ("x", [], {}, {"role": "nope"}, {"role": "walk", "clip": "x"},
                          {"role": ["walk"]}, {"clip": ""}, {"clip": 5}, {"role": "walk", "x": 1},
                          {"role": "walk", "steer": "up"}, {"blend_space": "x"},
                          {"blend_space": {"clips": ["walk"]}},
                          {"blend_space": {"clips": ["walk", "walk"]}},
                          {"blend_space": {"clips": ["walk", "run"], "halflife": 0}},
                          {"blend_space": {"clips": ["walk", "run"], "params": ["height"]}})),
    (("transitions",), ("x", {}, 5, None)),
    (("transitions", 0), ("x", [], 5, {}, {"from": "*"})),
    (("transitions", 0, "from"), ([["idle"]], [], 5, "nope", ["*", "idle"], None, {}, [5])),
    (("transitions", 0, "to"), (["idle"], "nope", None, 5, {}, "queue", "*")),
    (("transitions", 0, "when"), ("moving", [5], [["x"]], ["nope"], ["!"], [None], {})),
    (("transitions", 1, "min_time"), (-1, "0.2", True, HUGE, [], None)),
    (("transitions", 1, "mode"), ("fast", 5, [], None)),
    (("transitions", 1, "duration"), ("soon", -1, [], HUGE, True)),
    (("transitions", 1, "curve"), ("cubic", 1)),
    (("transitions", 1, "sync"), ("later", [])),
    (("transitions", 1, "halflife"), (0, -1, "x", HUGE)),
    (("transitions", 1, "speed"), (1,)),
    (("steering", "max_turn_rate_deg"), (0, -1, "x", True, HUGE)),
    (("steering", "turn_halflife"), (0, "x", [])),
    (("steering", "deadzone"), (-0.1, 1.0, 2, "x")),
    (("steering", "turn_exit_deg"), (90.0, -1)),
    (("steering", "wobble"), (1,)),
    (("defaults",), ("x", [], {"mode": "x"}, {"foo": 1}, {"halflife": 0})),
    (("loop",), ("x", {"curve": 2})),
    (("version",), (2,)),
]
SIDECAR_CASES = [
    (("frames",), ("65", 64, 0, -1, True, 1.5, HUGE, None)),
    (("frame_time",), ("x", 0, -1, True, None, [])),
    (("file",), (5, [], True)),
    (("feet",), ("x", [], {}, {"left": ["LeftFoot", "LeftToeBase"]})),
    (("feet", "left"), (["LeftFoot", "LeftFoot"], ["LeftFoot"], ["Nope", "LeftToeBase"],
                        ["LeftToeBase", "LeftFoot"], ["Neck", "Head"], ["RightFoot", "RightToeBase"],
                        [16, 16], [99, 17], ["Hips", "LeftUpLeg"], "LeftFoot", [True, 17])),
    (("contacts",), ("x", [], {"left": []})),
    (("contacts", "left"), ("x", [[5, 2]], [[0, 99]], [[-1, 3]], [[0.5, 3]], [[1, 2, 3]], [1])),
    (("key_times",), ("x", [1], [[0.1, 0.2]], [[0.5, 0.4, 0.3, 0.2, 0.1]], [[0, 0, 0, 0, 9]])),
    (("cycle", "begin"), (1.5, -1, "x", 5.0, HUGE)),
    (("cycle", "end"), (0.0, 9.0, "x", None)),
    (("cycle", "seam_error"), (-1.0, "x", None, HUGE)),
    (("cycle",), ("x", [], {"begin": 0.1})),
    (("blend", "blend_end"), (1.05, -1, "x")),
    (("blend", "end"), (0.0, 99.0)),
    (("blend",), ({"begin": 0.5, "blend_end": 0.5, "blend_begin": 0.5, "end": 0.5}, "x")),
    (("speed",), (-1.0, "x", HUGE, True, None, [])),
    (("cadence",), (-1.0, "fast")),
    (("stride_length",), (-0.1,)),
    (("turn_rate",), ("x", HUGE)),
    (("flight",), (2.0, -0.5, "x")),
    (("body_height",), (0, -1.7, "tall")),
    (("ground",), (1e9, "x")),
    (("locomotion",), ("yes", 1, None)),
    (("role",), ("nope", 5, [])),
    (("units",), ("parsecs", 5)),
    (("scale_to_m",), (0, -1, "x")),
    (("nonsense",), (1,)),
]


def _set(doc, path, value):
    doc = json.loads(json.dumps(doc))
    obj = doc
    for k in path[:-1]:
        obj = obj[k]
    obj[path[-1]] = value
    return doc


def _dump(doc):
    return json.dumps(doc).encode()   # HUGE is written out as its 401 digits


def _corruptions(rng, text, n):
    """n whole-file corruptions of a valid JSON text: cut short, a byte that is not UTF-8,
    nesting past the limit, trailing garbage, not an object."""
    out = []
    for k in range(n):
        kind = k % 6
        if kind == 0:
            cut = int(rng.integers(1, len(text) - 1))
            out.append(text[:cut])
        elif kind == 1:
            at = int(rng.integers(0, len(text)))
            out.append(text[:at] + bytes([int(rng.integers(0x80, 0x100))]) + text[at:])
        elif kind == 2:
            d = int(rng.integers(65, 100_000))
            out.append(b"[" * d + b"]" * (d if k % 4 else 0))
        elif kind == 3:
            out.append(text + b" " + bytes(rng.choice(list(b"x}]1,"), 3)))
        elif kind == 4:
            out.append(bytes(rng.choice([b"[]", b"5", b'"x"', b"null", b"true", b""])))
        else:
            out.append(b"\xef\xbb\xbf" + text.replace(b":", b"=", 1))
    return out


def cases():
    """[(id, kind, bytes)]: every listed bad value once, then seeded corruptions."""
    rng = np.random.default_rng(SEED)
    machine = json.loads((ROOT / "locomotion/control/default_machine.json").read_text())
    docs = []
    for kind, table in (("script", SCRIPT_CASES), ("machine", MACHINE_CASES),
                        ("sidecar", SIDECAR_CASES)):
        for path, values in table:
            for v in values:
                docs.append((f"{kind}:{'.'.join(map(str, path))}={str(v)[:20]}", kind, (path, v)))
    for kind, base in (("script", SCRIPT), ("machine", machine)):
        for k, raw in enumerate(_corruptions(rng, _dump(base), 24)):
            docs.append((f"{kind}:corrupt{k}", kind, raw))
    return docs


CASES = cases()


@pytest.fixture(scope="module")
def clip_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz")
    shutil.copy(ASSETS / "walk.bvh", d / "walk.bvh")
    (d / "s.json").write_bytes(_dump(SCRIPT))
    return d


@pytest.fixture(scope="module")
def sidecar(clip_dir):
    """The clip's own annotation: a valid sidecar for it to break field by field."""
    import contextlib
    import io
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert cli.main(["annotate", str(clip_dir / "walk.bvh"), "--json"]) == 0
    return json.loads(buf.getvalue())


def _materialise(kind, spec, sidecar):
    if isinstance(spec, bytes):
        return spec
    path, v = spec
    return _dump(_set({"script": SCRIPT, "sidecar": sidecar}.get(kind) or json.loads(
        (ROOT / "locomotion/control/default_machine.json").read_text()), path, v))


def _argv(kind, folder):
    if kind == "script":
        return ["simulate", "--script", str(folder / "case.json"), "--out", str(folder / "t.npz")]
    if kind == "machine":
        return ["simulate", "--script", str(folder / "s.json"), "--machine",
                str(folder / "case.json"), "--out", str(folder / "t.npz")]
    return ["annotate", str(folder / "walk.bvh"), "--json"]


def _target(kind, folder):
    return folder / ("walk.bvh.clip.json" if kind == "sidecar" else "case.json")


def _breaks_contract(code, out, err):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith("error: ")]
    if code != 2:
        return f"exit {code}"
    if "Traceback" in err or len(errors) != 1 or lines[-1] != errors[0]:
        return f"stderr {err[:300]!r}"
    if any(not ln.startswith("warning: ") for ln in lines[:-1]):
        return f"stderr {err[:300]!r}"
    if out:
        return f"stdout {out[:100]!r}"
    return None


def test_at_least_200_generated_cases():
    kinds = {k for _, k, _ in CASES}
    assert len(CASES) >= 200 and kinds == {"script", "machine", "sidecar"}


def test_every_malformed_input_is_one_error_line(clip_dir, sidecar, capsys):
    failures = []
    for name, kind, spec in CASES:
        target = _target(kind, clip_dir)
        target.write_bytes(_materialise(kind, spec, sidecar))
        code = cli.main(_argv(kind, clip_dir))
        out, err = capsys.readouterr()
        why = _breaks_contract(code, out, err)
        if why:
            failures.append(f"{name}: {why}")
        target.unlink()
    assert not failures, f"{len(failures)} of {len(CASES)}:\n" + "\n".join(failures[:20])
    assert sorted(p.name for p in clip_dir.iterdir()) == ["s.json", "walk.bvh"]


def test_a_sample_as_real_processes(clip_dir, sidecar, tmp_path):
    from concurrent.futures import ThreadPoolExecutor
    rng = np.random.default_rng(SEED)
    picks = [CASES[int(k)] for k in rng.choice(len(CASES), 10, replace=False)]
    jobs = []
    for k, (name, kind, spec) in enumerate(picks):
        folder = tmp_path / str(k)
        shutil.copytree(clip_dir, folder)
        _target(kind, folder).write_bytes(_materialise(kind, spec, sidecar))
        jobs.append((name, [sys.executable, "-m", "locomotion", *_argv(kind, folder)]))

    def one(job):
        name, argv = job
        r = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=600)
        why = _breaks_contract(r.returncode, r.stdout, r.stderr)
        return f"{name}: {why}" if why else None

    with ThreadPoolExecutor(max_workers=4) as pool:   # a few at a time on a shared machine
        failures = [f for f in pool.map(one, jobs) if f]
    assert not failures, "\n".join(failures)

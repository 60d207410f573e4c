"""`python -m locomotion profile`: the JSON contract and its values' consistency, argument
errors, --plot; and the timer of Python -> numba calls it measures Python time with."""
import json
import math
import time

import numba
import numpy as np
import pytest

from locomotion import Crowd
from locomotion.bench.kernel_calls import KernelCalls, wrapper_overhead
from locomotion.bench import KEYS, RandomInput
from locomotion.bench.profile import numpy_n, scaling_exponent
from locomotion.cli import main
from locomotion.kernels import pipeline as P

STAGE_KEYS = {"input_machine", "sample", "blend", "inertialize", "connect", "layers", "fk", "foot_lock",
              "total"}


def _run(capsys, *argv):
    code = main(list(map(str, argv)))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def profiled(builtin_library):
    from locomotion.bench.profile import profile
    return profile(builtin_library, [1, 50], 20, threads=None)


def test_json_is_one_object_with_the_contract_keys(capsys):
    code, out, err = _run(capsys, "profile", "--characters", "1,50", "--frames", "12",
                          "--threads", "1", "--json")
    assert code == 0, err
    obj = json.loads(out)
    assert {"joints", "results", "scaling_exponent", "numpy_ratio"} <= set(obj)
    assert obj["joints"] == 22
    assert [r["characters"] for r in obj["results"]] == [1, 50]
    for r in obj["results"]:
        assert r["threads"] == 1
        assert set(r["frame_ms"]) >= {"p50", "p95", "p99", "max"}
        assert set(r["per_character_frame_us"]) >= {"p50", "p99"}
        assert set(r["stages_us"]) == STAGE_KEYS
        assert isinstance(r["sustainable_at_60hz"], int) and isinstance(r["bytes_per_character"], int)


def test_values_are_consistent(profiled):
    res = profiled["results"]
    assert profiled["joints"] == 22
    for r in res:
        n = r["characters"]
        assert r["threads"] == numba.get_num_threads()
        f, c = r["frame_ms"], r["per_character_frame_us"]
        assert 0 < f["p50"] <= f["p95"] <= f["p99"] <= f["max"]
        assert 0 < c["p50"] <= c["p95"] <= c["p99"] <= c["max"]
        assert c["p50"] == pytest.approx(f["p50"] * 1e3 / n, rel=1e-9)
        # the stages partition the step: their means add up to the total's, p50s roughly
        mean = r["stages_mean_us"]
        assert sum(mean[s] for s in KEYS[:-1]) == pytest.approx(mean["total"], rel=1e-6)
        p50 = r["stages_us"]
        assert 0.3 * p50["total"] <= sum(p50[s] for s in KEYS[:-1]) <= 1.5 * p50["total"]
        assert p50["total"] == pytest.approx(f["p50"] * 1e3, rel=1e-9)
        for s in KEYS:
            st = r["stages"][s]
            assert 0 <= st["frame_us"]["p50"] <= st["frame_us"]["p99"] <= st["frame_us"]["max"]
            assert st["per_character_frame_us"]["p50"] == pytest.approx(st["frame_us"]["p50"] / n)
        assert r["sustainable_at_60hz"] == int((1e6 / 60) / c["p50"])
        assert 0 < r["bytes_per_character"] <= 64 * 1024
        assert r["outside_kernels_ms"]["p50"] > 0
        assert r["kernel_calls_per_step"] >= len(KEYS) - 1   # every stage calls a kernel
    x = np.log([r["characters"] for r in res])
    y = np.log([r["frame_ms"]["p50"] for r in res])
    assert profiled["scaling_exponent"] == pytest.approx((y[1] - y[0]) / (x[1] - x[0]))
    assert profiled["numpy_ratio_characters"] == 50
    assert math.isfinite(profiled["numpy_ratio"]) and profiled["numpy_ratio"] > 0
    at50 = res[1]
    assert profiled["numpy_ratio"] == pytest.approx(at50["numpy_pipeline_ms"] / at50["numba_pipeline_ms"])
    assert at50["numba_pipeline_ms"] == pytest.approx(
        sum(at50["stages_us"][s] for s in ("sample", "blend", "inertialize", "connect", "fk")) / 1e3)
    assert at50["numpy_pipeline_ms"] == pytest.approx(sum(at50["numpy_stages_us"].values()) / 1e3)


def test_text_output_is_a_table(capsys):
    code, out, err = _run(capsys, "profile", "--characters", "3", "--frames", "5")
    assert code == 0, err
    lines = out.splitlines()
    row = next(line for line in lines if line.split()[:1] == ["3"])
    assert len(row.split()) == 10          # N, 4 frame ms, 2 us/char, fit, bytes, python ms
    assert any("numpy_ratio at N=3" in line for line in lines)
    assert any(line.split()[:2] == ["foot", "lock"] for line in lines)
    assert err == ""                      # no progress bar when stderr is not a terminal


def test_scaling_exponent_uses_large_crowds_when_two_are_there():
    def r(n, ms):
        return {"characters": n, "frame_ms": {"p50": ms}}
    # 1 and 100 are ignored once 1000 and 10000 are in the run: slope 1 from those two
    assert scaling_exponent([r(1, 5.0), r(100, 0.1), r(1000, 1.0), r(10000, 10.0)]) == pytest.approx(1.0)
    assert scaling_exponent([r(1, 1.0), r(100, 10.0), r(10000, 100.0)]) == pytest.approx(0.5)
    assert scaling_exponent([r(10, 1.0)]) is None
    assert numpy_n([1, 100, 1000, 10000]) == 1000
    assert numpy_n([1, 100, 5000]) == 100
    assert numpy_n([5000, 2000]) == 2000


@pytest.mark.parametrize("argv, field", [
    (["--characters", "0"], "--characters"), (["--characters", "x"], "--characters"),
    (["--characters", "1,,2"], "--characters"), (["--characters", "1,1"], "--characters"),
    (["--characters", "-5"], "--characters"), (["--characters", "2.5"], "--characters"),
    (["--frames", "0"], "--frames"), (["--frames", "ten"], "--frames"),
    (["--threads", "0"], "--threads"), (["--threads", "9999"], "--threads"),
])
def test_bad_arguments_are_one_error_line(capsys, argv, field):
    code, out, err = _run(capsys, "profile", "--frames", "5", *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith(f"error: {field}: ")


def test_plot_writes_a_png(capsys, tmp_path):
    pytest.importorskip("matplotlib", reason="--plot needs matplotlib (the plot extra)")
    out_png = tmp_path / "profile.png"
    code, out, err = _run(capsys, "profile", "--characters", "1,20", "--frames", "5",
                          "--plot", out_png)
    assert code == 0, err
    assert out_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from PIL import Image
    with Image.open(out_png) as im:
        assert im.size[0] > im.size[1] > 200
    missing = tmp_path / "no" / "such" / "folder" / "p.png"
    code, out, err = _run(capsys, "profile", "--characters", "1", "--frames", "5", "--plot", missing)
    assert code == 2 and err.startswith(f"error: {missing}: ") and err.count("\n") == 1
    assert not missing.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["profile.png"]


def test_random_input_changes_piecewise_and_covers_every_kind():
    inp = RandomInput(200, 1 / 60, seed=3)
    moves, runs = [], []
    for _ in range(600):
        m, r = inp()
        moves.append(m.copy())
        runs.append(r.copy())
    moves, runs = np.array(moves), np.array(runs)
    changes = (np.abs(np.diff(moves, axis=0)).sum(-1) > 0).sum(0)   # per character in 10 s
    assert changes.min() >= 4 and changes.max() <= 10 / 0.3 + 1
    mag = np.hypot(moves[..., 0], moves[..., 1])
    assert (mag == 0).any() and (mag > 0.5).any() and runs.any() and (~runs & (mag > 0)).any()
    again = RandomInput(200, 1 / 60, seed=3)
    assert np.array_equal(again()[0], moves[0])


def test_kernel_calls_time_every_kernel_a_crowd_step_calls(builtin_library):
    crowd = Crowd(builtin_library, 8)
    inp = RandomInput(8, crowd.dt, seed=1)
    for _ in range(30):
        crowd.step(*inp())
    real = P.sample_slots_into
    with KernelCalls(crowd.k) as kc:
        assert kc.wrapped > 10
        t0 = time.perf_counter()
        for _ in range(5):
            crowd.step(*inp())
        wall = time.perf_counter() - t0
    assert P.sample_slots_into is real and kc.wrapped == 0      # everything restored
    names = set(kc.by_name)
    every_step = {"sample_slots_into", "blend_slots_into", "inertialize_apply_into",
                  "connect_into", "fk_into", "foot_lock_into", "publish_into"}
    assert every_step <= names
    assert names & {"decide_into", "decide_switch_bound"}    # serially in one call
    # (some kernels run only on the steps that need them: a switch's, a footstep's)
    assert 0 < kc.seconds < wall and kc.count >= 5 * len(every_step)
    assert wrapper_overhead(2000) >= 0

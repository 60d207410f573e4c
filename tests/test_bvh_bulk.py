"""Issue 11: the BVH motion block is parsed in bulk (`kernels.text`), to exactly the values
float() gives, and anything unusual still goes to the line-exact reader."""
import json
import subprocess
import sys

import numpy as np
import pytest

from locomotion.io import bvh
from locomotion.kernels.text import BAD_NUMBER, BAD_ROW, OK, SHORT, parse_rows


@pytest.mark.parametrize("fmt", ["%.6f", "%.8f", "%.10g", "%.15g", "%.3e", "%g", "%.0f"])
def test_numbers_are_exactly_what_float_reads(fmt):
    rng = np.random.default_rng(7)
    vals = np.concatenate([rng.normal(0, 100, 3000), rng.normal(0, 1e-4, 1000),
                           rng.uniform(-180, 180, 3000), [0.0, -0.0, 180.0, -180.0, 1e-20]])
    toks = [fmt % v for v in vals]
    width = 7
    toks = toks[:len(toks) // width * width]
    text = "\n".join(" ".join(toks[i:i + width]) for i in range(0, len(toks), width))
    data, status = parse_rows(text.encode(), len(toks) // width, width)
    ref = np.array(toks, float).reshape(-1, width)
    assert status[0] == OK and data.tobytes() == ref.tobytes()     # bit for bit, signs too


@pytest.mark.parametrize("text,rows,code,line", [
    (b"1 2 x\n", 1, BAD_NUMBER, 0), (b"1 2\n3 4 5\n", 2, BAD_ROW, 0),
    (b"1 nan 3\n", 1, BAD_NUMBER, 0), (b"1 2 3 4\n", 1, BAD_ROW, 0),
    (b"1.2.3 1 1\n", 1, BAD_NUMBER, 0), (b"- 1 1\n", 1, BAD_NUMBER, 0),
    (b"1e 1 1\n", 1, BAD_NUMBER, 0), (b"12345678901234567 1 1\n", 1, BAD_NUMBER, 0),
    (b"\n\n1 2 3\n\n4 5\n", 2, BAD_ROW, 4), (b"1 2 3\n", 2, SHORT, 1),
])
def test_the_fast_reader_stops_at_what_it_does_not_take(text, rows, code, line):
    data, status = parse_rows(text, rows, 3)
    assert data is None and status[0] == code
    if code != SHORT:
        assert status[1] == line


def test_blank_lines_and_trailing_rows(tmp_path):
    data, status = parse_rows(b"\n\n1 2 3\r\n\n4 5 6\n7 x", 2, 3)
    assert status[0] == OK and data.tolist() == [[1, 2, 3], [4, 5, 6]]


def test_unusual_numbers_take_the_slow_path_and_load_the_same(tmp_path, monkeypatch):
    """17 significant digits: the fast reader declines, the line reader parses them."""
    from test_bvh import humanoid_lines, write
    lines = humanoid_lines(1.0, "Y")
    lines = lines[:-1] + [" ".join(f"{float(t) + 1e-13:.17g}" for t in lines[-1].split())]
    path = write(tmp_path, lines, "long.bvh")
    slow_calls = []
    real = bvh._rows_one_by_one
    monkeypatch.setattr(bvh, "_rows_one_by_one", lambda *a: slow_calls.append(1) or real(*a))
    clip = bvh.load(path)
    assert slow_calls and np.isfinite(clip.translations).all()


def test_bench_io_reports_the_figures():
    r = subprocess.run([sys.executable, "-m", "locomotion.bench", "io", "--json", "--quick"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    obj = json.loads(r.stdout)
    for k in ("load_ms", "loadtxt_ms", "loadtxt_over_load", "folder_first_s",
              "folder_second_s", "folder_speedup"):
        assert obj[k] > 0
    assert obj["file_frames"] == 10000

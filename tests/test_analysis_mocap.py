"""Acceptance on the real mocap: every walk and run take (straight and turning)."""
import numpy as np
import pytest

from conftest import mocap_files, needs_mocap
from locomotion.analysis import annotate
from locomotion.analysis.contacts import runs
from locomotion.analysis.key_times import RUN_ORDER, WALK_ORDER, order
from locomotion.io import bvh

FILES = mocap_files("*walk*.bvh") + mocap_files("*run*.bvh")
pytestmark = needs_mocap


@pytest.fixture(scope="module", params=FILES, ids=lambda p: p.stem.replace("dataset-2_", ""))
def take(request):
    clip = bvh.load(request.param)
    return request.param.stem, clip, annotate(clip)


def _footfalls(contacts):
    """(frame, side) of every contact start after frame 0, in time order."""
    ev = [(int(s), side) for side in (0, 1) for s, _ in runs(contacts[:, side]) if s > 0]
    return sorted(ev)


def test_contacts_alternate_left_right(take):
    name, clip, ann = take
    falls = _footfalls(ann.contacts)
    assert len(falls) >= 3, name
    sides = [s for _, s in falls]
    assert all(a != b for a, b in zip(sides, sides[1:])), (name, falls)


def test_five_key_times_in_order_per_stride(take):
    """Walk strides: R lift < R down < L lift < L down < R lift. A stride with a flight phase
    has its strikes after the other foot's lift: R lift < L down < L lift < R down < R lift."""
    name, clip, ann = take
    assert len(ann.key_times) >= 1, name
    dt = clip.frame_time
    for row in ann.key_times:
        a, b = int(round(row[0] / dt)), int(round(row[4] / dt))
        flight = (~ann.contacts[a:b].any(axis=1)).any()
        assert order(row) == (RUN_ORDER if flight else WALK_ORDER), (name, row)
        assert len(set(np.round(row / dt).astype(int))) == 5, (name, row)
        if "walk" in name:
            assert not flight and np.all(np.diff(row) > 0), (name, row)


def _foot_height_period(clip):
    """Period (s) of the left ankle's height: first autocorrelation peak past 0.4 s."""
    y = clip.global_positions()[:, clip.skeleton.index("Foot_L"), 1]
    y = y - y.mean()
    ac = np.correlate(y, y, mode="full")[len(y) - 1:]
    lo = int(0.4 / clip.frame_time)
    peaks = [k for k in range(lo, len(ac) - 1) if ac[k] >= ac[k - 1] and ac[k] >= ac[k + 1]]
    return peaks[0] * clip.frame_time


def test_cycle_length_matches_foot_height_period(take):
    name, clip, ann = take
    cycle = ann.cycle[1] - ann.cycle[0]
    period = _foot_height_period(clip)
    assert abs(cycle - period) <= 0.1 * period, (name, cycle, period)


def test_speed_matches_root_travel(take):
    name, clip, ann = take
    hips = clip.global_positions()[:, clip.skeleton.index("Hips")] * clip.scale_to_metres
    travel = np.linalg.norm(np.diff(hips[:, [0, 2]], axis=0), axis=1).sum()
    assert ann.speed == pytest.approx(travel / clip.duration, rel=0.05), name


def test_turn_rate_sign_and_forward_travel(take):
    name, clip, ann = take
    if "turn-left" in name:
        assert ann.turn_rate > 0.15, name
    elif "turn-right" in name:
        assert ann.turn_rate < -0.15, name
    else:
        assert abs(ann.turn_rate) < 0.08, name
    assert abs(ann.direction) < 0.3, name   # all takes travel forward
    assert ann.locomotion


def test_blend_windows_inside_the_cycle(take):
    name, clip, ann = take
    b = ann.blend
    assert b["begin"] == ann.cycle[0] and b["end"] == ann.cycle[1]
    assert b["begin"] < b["blend_end"] < b["blend_begin"] < b["end"], (name, b)

"""DTW: recovers known warps, subsequences, slope limits; aligns real walks to their key times."""
import dataclasses

import numpy as np
import pytest

from locomotion.blend import dtw
from locomotion.blend.interp import BlendSet
from locomotion.errors import LocomotionError
from conftest import mocap_files, needs_mocap

FT = 1.0 / 30.0


def signal(t):
    """A smooth 3-channel 'pose' signal without repeats inside [0, 1]."""
    return np.stack([np.sin(2 * np.pi * t), np.cos(2 * np.pi * t), t], -1)[:, None, :]


def test_recovers_a_known_warp():
    t = np.linspace(0.0, 1.0, 41)
    phi = t + 0.08 * np.sin(2 * np.pi * t)  # monotone, slope in [0.5, 1.5]
    a, b = signal(t), signal(phi)          # b[i] shows a's pose at time phi[i]
    rows, cols, total = dtw.dtw_path(dtw.pose_cost(a, b))
    assert rows[0] == cols[0] == 0 and rows[-1] == cols[-1] == 40
    assert (np.diff(rows) >= 0).all() and (np.diff(cols) >= 0).all()
    matched = dtw.warp(rows, cols, 41)     # column of b matched to each row of a
    want = np.interp(t, phi, np.arange(41))
    assert np.abs(matched - want).max() <= 1.0
    assert (np.diff(matched) > 0).all()


def test_subsequence_alignment_finds_the_piece():
    t = np.linspace(0.0, 2.0, 81)
    b = signal(t / 2.0)
    a = b[20:61]
    rows, cols, total = dtw.dtw_path(dtw.pose_cost(a, b), open_begin=True, open_end=True)
    assert cols[0] == 20 and cols[-1] == 60 and total < 1e-12


def test_slope_limit():
    a, b = signal(np.linspace(0, 1, 10)), signal(np.linspace(0, 1, 30))
    with pytest.raises(LocomotionError, match="slope"):
        dtw.dtw_path(dtw.pose_cost(a, b))  # 30 columns cannot fit 10 rows at slope <= 2


@pytest.fixture(scope="module")
def walks():
    from locomotion.io import bvh
    from locomotion.library import make_clip
    if not mocap_files():
        pytest.skip("../shared/mocap is absent")
    names = ["walk_normal_001", "walk_normal_002", "walk_active_001", "walk_youthful_001"]
    return [make_clip(n, n, bvh.load(mocap_files(f"dataset-2_{n}.bvh")[0]).to_metres_y_up())
            for n in names]


def frames_off(a, b, period):
    return np.abs(np.mod(a - b + period / 2, period) - period / 2).max() / FT


@needs_mocap
def test_dtw_matches_key_times_of_real_walks(walks):
    ref = walks[0]
    for lc in walks[1:]:
        keys = BlendSet.from_library([ref, lc])
        warped = BlendSet.from_library([ref, lc], align=["keys", "dtw"])
        period = keys.cycles[1].period
        assert warped.cycles[1].span == keys.cycles[1].span  # its own cycle, one period long
        assert warped.knot_t.shape[1] == 4 * dtw.REFINE + 1
        assert frames_off(warped.knot_t[1, ::dtw.REFINE], keys.knot_t[1], period) <= 3.0
        assert (np.diff(warped.knot_t[1]) > 0).all()
        # the reference keeps its key-time timing on the refined grid
        assert np.allclose(warped.knot_t[0, ::dtw.REFINE], keys.knot_t[0])


@needs_mocap
def test_dtw_finds_a_cycle_without_key_times(walks):
    ref = walks[0]
    for lc in walks[1:]:
        keys = BlendSet.from_library([ref, lc])
        blind = dataclasses.replace(lc, ann=dataclasses.replace(lc.ann, key_times=np.zeros((0, 5))))
        with pytest.raises(LocomotionError, match="key times"):
            BlendSet.from_library([ref, blind])  # keys alone cannot place it
        warped = BlendSet.from_library([ref, blind], align=["keys", "dtw"])
        period = keys.cycles[1].period
        assert abs(warped.cycles[1].period - period) < 0.1 * period
        assert frames_off(warped.knot_t[1, ::dtw.REFINE], keys.knot_t[1], period) <= 4.0


@needs_mocap
def test_dtw_needs_a_key_time_reference(walks):
    with pytest.raises(LocomotionError, match="reference"):
        BlendSet.from_library(walks[:2], align="dtw")

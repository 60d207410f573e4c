"""GIF and contact-sheet writers (Pillow only: synthetic frames, no GL needed)."""
import os

import numpy as np
import pytest
from PIL import Image

from locomotion.errors import LocomotionError
from locomotion.render.offscreen import (_centiseconds, contact_indices, write_contact_sheet,
                                         write_gif)


def frames(n=10, size=(64, 48)):
    """Frame i: a white square at x = 4 i on a dark blue background."""
    w, h = size
    out = []
    for i in range(n):
        f = np.zeros((h, w, 3), np.uint8)
        f[...] = (20, 30, 80)
        f[10:20, 4 * i:4 * i + 10] = 255
        out.append(f)
    return out


def test_gif_has_every_frame_in_order_at_the_requested_rate(tmp_path):
    path = tmp_path / "out.gif"
    src = frames(10)
    write_gif(src, path, fps=30)
    with Image.open(path) as gif:
        assert gif.n_frames == 10 and gif.size == (64, 48)
        durations = []
        for i in range(10):
            gif.seek(i)
            rgb = np.asarray(gif.convert("RGB")).astype(int)
            assert np.abs(rgb - src[i]).max() <= 8           # one shared, accurate palette
            assert rgb[15, 4 * i + 5].min() > 240               # the square moved
            durations.append(gif.info["duration"])
        assert gif.info.get("loop") == 0
    assert np.mean(durations) == pytest.approx(1000 / 30, abs=1.0)
    assert oct(os.stat(path).st_mode & 0o777) != oct(0o600)     # not owner-only


def test_gif_delays_keep_the_average_rate():
    d = _centiseconds(300, 30)
    assert set(d) <= {30, 40} and sum(d) == 10000
    assert _centiseconds(4, 25) == [40, 40, 40, 40]


def test_contact_sheet_grid_of_evenly_spaced_frames(tmp_path):
    path = tmp_path / "sheet.png"
    src = frames(10)
    idx = write_contact_sheet(src, path, n=4, columns=2)
    assert list(idx) == [0, 3, 6, 9]
    with Image.open(path) as im:
        sheet = np.asarray(im.convert("RGB")).astype(int)
    gap = 4
    assert sheet.shape == (2 * 48 + 3 * gap, 2 * 64 + 3 * gap, 3)
    for k, i in enumerate(idx):
        x, y = gap + (k % 2) * (64 + gap), gap + (k // 2) * (48 + gap)
        cell = sheet[y:y + 48, x:x + 64]
        assert np.abs(cell[:30] - src[i][:30]).max() <= 2     # above the label strip
        assert (cell[-15:] == 0).any()                        # the label's black box


def test_contact_sheet_scales_down_to_max_width(tmp_path):
    path = tmp_path / "sheet.png"
    write_contact_sheet(frames(12, (400, 300)), path, n=12, max_width=800)
    with Image.open(path) as im:
        assert im.size[0] <= 800 + 5 * 4


def test_contact_indices():
    assert list(contact_indices(100, 5)) == [0, 25, 50, 74, 99]
    assert list(contact_indices(3, 12)) == [0, 1, 2]
    assert list(contact_indices(7, 1)) == [0]


def test_writers_reject_bad_input_and_leave_nothing_behind(tmp_path):
    with pytest.raises(ValueError, match="no frames"):
        write_gif([], tmp_path / "a.gif")
    with pytest.raises(ValueError, match="fps"):
        write_gif(frames(2), tmp_path / "a.gif", fps=0)
    with pytest.raises(ValueError, match="no frames"):
        write_contact_sheet([], tmp_path / "a.png")
    bad = frames(3) + [np.zeros((5, 5), np.float64)]   # Pillow cannot make a GIF frame of this
    with pytest.raises(Exception):
        write_gif(bad, tmp_path / "b.gif")
    assert os.listdir(tmp_path) == []                  # no partial output, no temp files
    # a target that is a folder is refused before anything is written
    (tmp_path / "c.gif").mkdir()
    (tmp_path / "c.png").mkdir()
    with pytest.raises(LocomotionError, match="not a regular file"):
        write_gif(frames(2), tmp_path / "c.gif")
    with pytest.raises(LocomotionError, match="not a regular file"):
        write_contact_sheet(frames(2), tmp_path / "c.png")
    assert sorted(os.listdir(tmp_path)) == ["c.gif", "c.png"]

"""The analysis recovers what the built-in clips were generated with (locomotion.synth.specs):
speed and cadence within 5%, contacts and key times within 2 frames; builtin() gives every
clip its role."""
import json

import numpy as np
import pytest

from conftest import ASSETS
from locomotion import synth
from locomotion.analysis import annotate, sidecar
from locomotion.analysis.contacts import from_ranges
from locomotion.analysis.features import STATIONARY_SPEED
from locomotion.analysis.roles import classify
from locomotion.io import bvh
from locomotion.library import ClipLibrary

SPECS = synth.specs()
ROLE_OF = {"idle": "idle", "walk": "walk", "run": "run", "walk_turn_left": "turn_left",
           "walk_turn_right": "turn_right", "walk_back": "walk_back",
           "strafe_left": "strafe_left", "strafe_right": "strafe_right"}
pytestmark = pytest.mark.skipif(not all((ASSETS / f"{n}.bvh").exists() for n in SPECS),
                                reason="assets/*.bvh not generated")


@pytest.fixture(scope="module", params=sorted(SPECS))
def clip(request):
    name = request.param
    c = bvh.load(ASSETS / f"{name}.bvh")
    return name, c, annotate(c), SPECS[name]


def _boundaries(ranges, period):
    return np.array(sorted({x % period for r in ranges for x in r}))


def _cyclic_distance(frames, marks, period):
    d = np.abs(frames[:, None] - marks[None, :]) % period
    return np.minimum(d, period - d).min(axis=1)


def test_speed_direction_turn(clip):
    name, c, ann, spec = clip
    if spec["locomotion"] or name == "jump":   # a jump travels, once
        assert ann.speed == pytest.approx(spec["speed"], rel=0.05), name
        d = np.angle(np.exp(1j * (ann.direction - spec["direction"])))
        assert abs(d) < 0.1, (name, ann.direction)
    elif name in synth.TURNS:   # the hips sway over the feet, the body stays on the spot
        assert ann.speed < STATIONARY_SPEED * ann.body_height
        assert classify(ann, c.num_frames) == ("turn_in_place_left" if spec["turn_rate"] > 0
                                               else "turn_in_place_right")
    else:
        assert ann.speed < 0.05 and not ann.locomotion
    assert ann.turn_rate == pytest.approx(spec["turn_rate"], abs=0.05 * max(abs(spec["turn_rate"]), 0.2))


def test_cadence_and_stride(clip):
    name, c, ann, spec = clip
    if name in synth.TURNS:     # it steps, but takes no stride anywhere: its sidecar says so
        return
    if not spec["locomotion"]:
        assert ann.cadence == 0.0 and len(ann.key_times) == 0
        return
    assert ann.cadence == pytest.approx(spec["cadence"], rel=0.05), name
    assert ann.stride_length == pytest.approx(spec["stride_length"], rel=0.05), name


def test_contacts_within_two_frames(clip):
    """Every frame labelled differently from the generator lies within 2 frames of one of the
    generator's contact boundaries (cyclically: the clips loop)."""
    name, c, ann, spec = clip
    want = from_ranges(spec["contacts"], c.num_frames)
    P = c.num_frames - 1
    for i, side in enumerate(("left", "right")):
        wrong = np.flatnonzero(want[:, i] != ann.contacts[:, i])
        if len(wrong) == 0:
            continue
        marks = _boundaries(spec["contacts"][side], P)
        assert len(marks), (name, side, wrong)
        assert _cyclic_distance(wrong, marks, P).max() <= 2, (name, side, wrong)


def test_key_times_within_two_frames(clip):
    name, c, ann, spec = clip
    if not spec["key_times"]:
        return
    P = c.num_frames - 1
    assert len(ann.key_times) == 1, name                     # one stride per loop
    got = ann.key_times[0] / c.frame_time
    want = np.asarray(spec["key_times"]) / c.frame_time
    d = np.abs(got - want) % P
    assert np.minimum(d, P - d).max() <= 2, (name, got, want)


def test_builtin_assigns_every_role():
    lib = ClipLibrary.builtin()
    for name, role in ROLE_OF.items():
        assert lib.clips[name].role == role, (name, lib.clips[name].role)
        assert lib.roles[role] == name
    assert all(c.mirrored_from is None for c in lib)


def test_sidecar_round_trip_on_a_loop(clip, tmp_path):
    """A loop's stride crosses the seam (times past the duration); a sidecar keeps it."""
    name, c, ann, spec = clip
    path = tmp_path / f"{name}.bvh.clip.json"
    path.write_text(json.dumps(sidecar.to_json(ann, c)))
    again = annotate(c, sidecar.read(path, c))
    assert np.array_equal(again.contacts, ann.contacts)
    assert np.array_equal(again.key_times, ann.key_times)
    assert again.cycle == ann.cycle and again.blend == ann.blend
    for f in ("speed", "turn_rate", "direction", "cadence", "stride_length", "ground"):
        assert getattr(again, f) == getattr(ann, f), f


def _footfalls(contact_ranges, frames):
    """(strike frames, lift frames) of [start, end) ranges over a loop of `frames` frames; a
    range cut by the seam (starting at 0 or ending at the last frame) has no event there."""
    strikes = sorted(s for s, _ in contact_ranges if s != 0)
    lifts = sorted(e for _, e in contact_ranges if e != frames)
    return strikes, lifts


def test_contact_starts_and_ends_match_the_generators_footfalls_to_one_frame(clip):
    """Each strike (contact start) and lift (contact end) the generator made is detected
    within one frame, and nothing else is."""
    name, c, ann, spec = clip
    if not spec["locomotion"]:
        return
    from locomotion.analysis.contacts import ranges
    got = ranges(ann.contacts)
    P = c.num_frames - 1
    for side in ("left", "right"):
        for want, have in zip(_footfalls(spec["contacts"][side], c.num_frames),
                              _footfalls(got[side], c.num_frames)):
            assert len(want) == len(have), (name, side, spec["contacts"][side], got[side])
            d = np.abs(np.array(want) - np.array(have)) % P
            assert np.minimum(d, P - d).max(initial=0) <= 1, (name, side, want, have)

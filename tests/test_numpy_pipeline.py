"""The profiler's plain-numpy pose pipeline computes what the numba kernels compute, stage by
stage, on a real crowd state (mid-fade slots, decaying offsets, moving characters)."""
from dataclasses import replace

import numpy as np
import pytest

from locomotion import Crowd
from locomotion.bench import numpy_pipeline as NP
from locomotion.bench import RandomInput
from locomotion.control.machine import Machine
from locomotion.kernels import pipeline as P
from locomotion.kernels.fk import fk_into
from locomotion.kernels.spring import SNAP

TOL = 1e-9


def _kernels_snap():
    """Whether the inertialization kernel snaps settled offsets to 0 (numpy follows it)."""
    off = np.full((1, 1, 3), SNAP * 1e-3)
    rot, pos = np.zeros((1, 1, 4)), np.zeros((1, 1, 3))
    rot[..., 0] = 1.0
    P.inertialize_apply_into(rot.copy(), pos.copy(), off, np.zeros_like(off), off.copy() * 0,
                             np.zeros_like(off), rot, pos, np.full(1, 0.1), 1 / 60)
    return bool((off == 0).all())


def _numba(x, store, parents, dt):
    """The kernels the crowd's step calls for these stages, in its order, on copies."""
    x = {k: v.copy() for k, v in x.items()}
    n, J = x["slot_rot"].shape[0], x["slot_rot"].shape[2]
    out = {k: np.empty((n, J, 4 if k.endswith("rot") else 3))
           for k in ("blend_rot", "blend_pos", "rel_rot", "rel_pos", "local_rot", "local_pos",
                     "world_rot", "world_pos")}
    P.sample_slots_into(x["slot_rot"], x["slot_pos"], out["blend_rot"], out["blend_pos"],
                        store.rel_rot, store.rel_pos, store.rel_arc, store.clip_start,
                        store.clip_frames, store.clip_dt, x["slot_clip"], x["slot_time"])
    P.blend_slots_into(out["blend_rot"], out["blend_pos"], x["slot_rot"], x["slot_pos"],
                       x["slot_clip"], x["weight"])
    P.inertialize_apply_into(out["rel_rot"], out["rel_pos"], x["off_rot"], x["off_rot_vel"],
                             x["off_pos"], x["off_pos_vel"], out["blend_rot"], out["blend_pos"],
                             x["halflife"], dt)
    P.connect_into(out["local_rot"], out["local_pos"], out["rel_rot"], out["rel_pos"],
                   x["root_pos"], x["root_yaw"])
    fk_into(out["world_rot"], out["world_pos"], out["local_rot"], out["local_pos"], parents)
    return dict(out, slot_rot=x["slot_rot"], slot_pos=x["slot_pos"], off_rot=x["off_rot"],
                off_pos=x["off_pos"])


@pytest.fixture(scope="module")
def crowd_state(builtin_library):
    """A crowd of 48 after a few seconds of random input, at a step where some characters
    are mid-fade (two slots), some play one slot, and inertialization offsets are live."""
    # what the crowd adds after connect (the lean into turns, slowed strides' leg warp) is
    # not the numpy pipeline's: no lean, and every move at full magnitude
    crowd = Crowd(builtin_library, 48, machine=replace(Machine.default(), lean=None),
                  footlock=False)
    inp = RandomInput(48, crowd.dt, seed=7)
    for k in range(2000):
        move, run = inp()
        mag = np.hypot(move[:, 0], move[:, 1])[:, None]
        crowd.step(np.divide(move, mag, out=np.zeros_like(move), where=mag > 0), run)
        s = crowd.s
        two = s.slot_clip[:, 1] >= 0
        live = np.abs(s.off_rot).max(axis=(1, 2)) > 1e-3
        if k > 180 and two.sum() >= 3 and (~two).sum() >= 3 and live.sum() >= 3:
            return crowd
    pytest.fail("no step with fades and live offsets in 2000 steps")


def test_numpy_pipeline_matches_the_kernels(crowd_state, monkeypatch):
    crowd = crowd_state
    if not _kernels_snap():
        monkeypatch.setattr(NP, "SNAP", 0.0)
    x = NP.inputs_of(crowd)
    want = _numba(x, crowd.store, crowd.skeleton.parents, crowd.dt)
    got, seconds = NP.run({k: v.copy() for k, v in x.items()}, crowd.store,
                          crowd.skeleton.parents, crowd.dt)
    assert set(seconds) == set(NP.STAGES) and all(v >= 0 for v in seconds.values())
    # the kernels sample a character playing slot 0 alone straight into its blend
    two = x["slot_clip"][:, 1] != -1
    for key in ("slot_rot", "slot_pos", "blend_rot", "blend_pos", "rel_rot", "rel_pos",
                "local_rot", "local_pos", "world_rot", "world_pos"):
        rows = two if key.startswith("slot") else slice(None)
        err = np.abs(np.asarray(got[key])[rows] - want[key][rows]).max()
        assert err < TOL, f"{key}: numpy differs from numba by {err:.2e}"
    # the state was worth testing on: moving characters, a real crossfade, real offsets
    assert np.ptp(x["root_pos"][:, [0, 2]]) > 1.0
    w = x["weight"][x["slot_clip"][:, 1] >= 0]
    assert ((w > 0.01) & (w < 0.99)).any()
    assert np.abs(want["rel_rot"] - want["blend_rot"]).max() > 1e-4


def test_connect_and_fk_reproduce_the_crowds_own_step(crowd_state):
    """Against the crowd's buffers of its last step (no foot lock): its world-placed posture
    from its inertialized one, its world pose from that."""
    s = crowd_state.s
    rot, pos = NP.connect(s.rel_rot, s.rel_pos, s.root_pos, s.root_yaw)
    assert np.abs(rot - s.local_rot).max() < TOL and np.abs(pos - s.local_pos).max() < TOL
    wr, wp = NP.fk_numpy(s.local_rot, s.local_pos, crowd_state.skeleton.parents)
    assert np.abs(wr - crowd_state.rotations).max() < TOL
    assert np.abs(wp - crowd_state.positions).max() < TOL

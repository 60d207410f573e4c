"""Pipeline kernels skip what adds zero: decayed offsets snap to exactly 0 (no subnormal
tails), a character with no rotation offset left skips the exp, a character playing one
slot is sampled straight into its blend, the slerp between a clip's frames reads the bank's
precomputed arcs. Each shortcut gives the same bits as the work it skips."""
import numpy as np
import pytest

from locomotion.control.store import ClipStore
from locomotion.control.state import CrowdState
from locomotion.ik.foot_lock import FootLock
from locomotion.kernels import pipeline as P
from locomotion.kernels.fk import fk_into
from locomotion.kernels.spring import SNAP
from locomotion.library import ClipLibrary

DT = 1 / 60


@pytest.fixture(scope="module")
def library():
    return ClipLibrary.builtin()


@pytest.fixture(scope="module")
def bank(library):
    return ClipStore.of(library)


def _bits(a):
    return np.ascontiguousarray(a).view(np.uint64)


def _sampled(bank, n, seed):
    """Crowd state of n characters with both slots sampled from random clips at random times."""
    rng = np.random.default_rng(seed)
    b = CrowdState(n, bank.skeleton.num_joints)
    b.slot_clip[:] = rng.integers(0, len(bank.infos), (n, 2))
    b.slot_time[:] = rng.uniform(0.0, 0.6, (n, 2))
    P.sample_slots_into(b.slot_rot, b.slot_pos, b.blend_rot, b.blend_pos, bank.rel_rot,
                        bank.rel_pos, bank.rel_arc, bank.clip_start, bank.clip_frames,
                        bank.clip_dt, b.slot_clip, b.slot_time)
    return b


def _no_subnormal_and_snapped(arrays, snapped):
    for name, a in arrays.items():
        nz = np.abs(a[a != 0])
        assert nz.size == 0 or nz.min() >= np.finfo(np.float64).tiny, name
        if snapped:
            assert nz.size == 0 or nz.min() >= SNAP, (name, nz.min())


def test_a_character_with_no_offset_gets_the_bits_of_the_full_decay(bank):
    """Character 0 has no offset (the skip); character 1 has the same posture and an offset
    on one joint only, so its other joints go through the decay and exp of zero offsets.
    The posture has +0.0 and -0.0 components, where a plain copy would differ."""
    b = _sampled(bank, 2, seed=1)
    pose_rot, pose_pos = b.slot_rot[:, 0].copy(), b.slot_pos[:, 0].copy()
    pose_rot[:, 3:6, 1:] = [[0.0, -0.0, 0.0], [-0.0, -0.0, 0.0], [0.0, 0.0, -0.0]]
    pose_pos[:, 3:6] = [[0.0, -0.0, 0.0], [-0.0, -0.0, 0.0], [0.0, 0.0, -0.0]]
    pose_rot[1], pose_pos[1] = pose_rot[0], pose_pos[0]
    b.off_rot[1, 9], b.off_pos_vel[1, 9] = 0.1, 0.2
    P.inertialize_apply_into(b.rel_rot, b.rel_pos, b.off_rot, b.off_rot_vel, b.off_pos,
                             b.off_pos_vel, pose_rot, pose_pos, b.halflife, DT)
    others = np.arange(b.rel_rot.shape[1]) != 9
    assert np.array_equal(_bits(b.rel_rot[0, others]), _bits(b.rel_rot[1, others]))
    assert np.array_equal(_bits(b.rel_pos[0, others]), _bits(b.rel_pos[1, others]))
    assert not np.array_equal(b.rel_pos[0, 9], b.rel_pos[1, 9])   # the offset joint moved
    assert (b.off_rot[0] == 0).all() and (b.off_pos[0] == 0).all()


def test_decayed_offsets_snap_to_exactly_zero(bank, library):
    """60 s after a switch every inertialization, root and foot-lock offset and its rate is
    exactly 0 (and on the way none is ever subnormal)."""
    n = 8
    b = _sampled(bank, n, seed=2)
    src_rot, src_pos = b.slot_rot[:, 0].copy(), b.slot_pos[:, 0].copy()
    dst_rot, dst_pos = b.slot_rot[:, 1].copy(), b.slot_pos[:, 1].copy()
    P.inertialize_record_into(b.off_rot, b.off_rot_vel, b.off_pos, b.off_pos_vel, src_rot,
                              src_pos, dst_rot, dst_pos, dst_rot, dst_pos, src_rot, src_pos,
                              np.arange(n), DT)
    assert np.abs(b.off_pos).max() > 0.01
    b.root_off[:] = np.random.default_rng(3).normal(0, 0.3, (n, 2))
    b.delta[:] = 0.0
    walk = library.by_role("walk").clip
    rot, pos = np.repeat(walk.rotations[:1], n, 0), np.repeat(walk.translations[:1], n, 0)
    lock = FootLock.from_library(library, num_characters=n)
    no_contact = np.zeros((n, 2), np.bool_)

    def still_pose():
        np.copyto(b.local_rot, rot)
        np.copyto(b.local_pos, pos)
        fk_into(b.world_rot, b.world_pos, b.local_rot, b.local_pos, lock.parents)
        np.copyto(b.prev_world_pos, b.world_pos)
    still_pose()
    lock(b, no_contact, DT)   # binds the buffers (and resets the lock), then offsets to decay
    lock.corr[:] = np.random.default_rng(4).normal(0, 0.05, lock.corr.shape)
    lock.drop[:], lock.body_off[:] = 0.02, 0.1
    offsets = {"off_rot": b.off_rot, "off_rot_vel": b.off_rot_vel, "off_pos": b.off_pos,
               "off_pos_vel": b.off_pos_vel, "root_off": b.root_off,
               "root_off_vel": b.root_off_vel, "corr": lock.corr, "corr_vel": lock.corr_vel,
               "drop": lock.drop, "drop_vel": lock.drop_vel, "body_off": lock.body_off,
               "body_off_vel": lock.body_off_vel}   # updated in place by the kernels
    for k in range(60 * 60):   # 60 s at 60 Hz
        P.integrate_root_into(b.root_pos, b.root_yaw, b.root_off, b.root_off_vel, b.delta,
                              b.heading_step, b.halflife, DT)
        P.inertialize_apply_into(b.rel_rot, b.rel_pos, b.off_rot, b.off_rot_vel, b.off_pos,
                                 b.off_pos_vel, dst_rot, dst_pos, b.halflife, DT)
        still_pose()
        lock(b, no_contact, DT)
        if k % 60 == 0:
            _no_subnormal_and_snapped(offsets, snapped=False)
    _no_subnormal_and_snapped(offsets, snapped=True)
    assert all((a == 0).all() for a in offsets.values())
    # and the posture is then the new motion's, to the bit
    assert np.array_equal(b.rel_pos, dst_pos + 0.0)


def test_one_slot_is_sampled_straight_into_the_blend_whatever_slot_1_holds(bank):
    """One slot: the blend is slot 0's clip posture to the bit (the slerp at weight 0 it
    replaces renormalised it: ~7 % of the components moved, by at most 2.2e-16), sampled
    there directly and left by the blend, and an empty slot 1 is never read, even when it
    holds NaN."""
    b = _sampled(bank, 6, seed=5)
    alone = _sampled(bank, 6, seed=5)
    alone.slot_clip[::2, 1] = -1
    alone.slot_rot[::2, 1], alone.slot_pos[::2, 1] = np.nan, np.nan
    alone.blend_rot[:], alone.blend_pos[:] = np.nan, np.nan
    P.sample_slots_into(alone.slot_rot, alone.slot_pos, alone.blend_rot, alone.blend_pos,
                        bank.rel_rot, bank.rel_pos, bank.rel_arc, bank.clip_start,
                        bank.clip_frames, bank.clip_dt, alone.slot_clip, alone.slot_time)
    alone.weight[:] = 0.7
    P.blend_slots_into(alone.blend_rot, alone.blend_pos, alone.slot_rot, alone.slot_pos,
                       alone.slot_clip, alone.weight)
    # b sampled both slots of every character: its slot 0 is the clip's posture
    assert np.array_equal(_bits(alone.blend_rot[::2]), _bits(b.slot_rot[::2, 0]))
    assert np.array_equal(_bits(alone.blend_pos[::2]), _bits(b.slot_pos[::2, 0]))
    assert np.isfinite(alone.blend_rot).all()
    two = alone.blend_pos[1::2]   # both slots: the crossfade
    assert np.allclose(two, 0.3 * alone.slot_pos[1::2, 0] + 0.7 * alone.slot_pos[1::2, 1])


def test_a_blend_source_alone_is_copied(bank):
    """A slot 0 the kernels do not sample (a blend source, code <= -2, posed by the caller
    into slot 0) with slot 1 empty: the blend is that posture to the bit."""
    b = _sampled(bank, 4, seed=6)
    b.slot_clip[:, 0], b.slot_clip[:, 1] = -2, -1
    b.slot_rot[:, 1] = np.nan
    P.blend_slots_into(b.blend_rot, b.blend_pos, b.slot_rot, b.slot_pos, b.slot_clip, b.weight)
    assert np.array_equal(_bits(b.blend_rot), _bits(b.slot_rot[:, 0]))
    assert np.array_equal(_bits(b.blend_pos), _bits(b.slot_pos[:, 0]))


def test_the_bank_arcs_give_the_bits_of_the_slerp(bank):
    """Sampling with the precomputed frame-to-frame arcs is q_slerp between the two frames
    to the bit: at every frame of every clip, at fractions 0, 1 and between, nlerp and slerp
    joints alike."""
    from locomotion.kernels.quat import slerp_into
    from locomotion.kernels.sample import frame_and_alpha
    rng = np.random.default_rng(8)
    n = 400
    c = rng.integers(0, len(bank.infos), n)
    dur = (bank.clip_frames[c] - 1) * bank.clip_dt[c]
    t = np.where(rng.uniform(size=n) < 0.2, np.round(rng.uniform(0, 1, n) * (bank.clip_frames[c] - 1))
                 * bank.clip_dt[c], rng.uniform(0, 1, n) * dur)
    b = CrowdState(n, bank.skeleton.num_joints)
    b.slot_clip[:, 0], b.slot_clip[:, 1] = c, c
    b.slot_time[:, 0], b.slot_time[:, 1] = t, t
    P.sample_slots_into(b.slot_rot, b.slot_pos, b.blend_rot, b.blend_pos, bank.rel_rot,
                        bank.rel_pos, bank.rel_arc, bank.clip_start, bank.clip_frames,
                        bank.clip_dt, b.slot_clip, b.slot_time)
    J = bank.skeleton.num_joints
    k_a = [frame_and_alpha.py_func(ti, bank.clip_dt[ci], bank.clip_frames[ci], False)
           for ci, ti in zip(c, t)]
    r0 = bank.clip_start[c] + np.array([k for k, _ in k_a])
    r1 = bank.clip_start[c] + np.minimum(np.array([k for k, _ in k_a]) + 1, bank.clip_frames[c] - 1)
    alpha = np.repeat(np.array([a for _, a in k_a]), J)
    want = np.empty((n * J, 4))
    slerp_into(want, bank.rel_rot[r0].reshape(-1, 4), bank.rel_rot[r1].reshape(-1, 4), alpha)
    assert np.array_equal(_bits(b.slot_rot[:, 0].reshape(-1, 4)), _bits(want))
    d = np.abs((bank.rel_rot[r0] * bank.rel_rot[r1]).sum(-1))
    assert (d < 0.999).any() and (d > 0.9999).any()     # both of q_slerp's branches


@pytest.mark.parametrize("halflives", [1, 2])
def test_offsets_decay_as_the_closed_form_critically_damped_spring(halflives):
    """An offset x0 at rest decays as x0 (1 + y t) exp(-y t), y = 2 ln 2 / halflife (an exact
    critically damped spring): at one halflife 0.597 x0, at two 0.236 x0, for the posture
    and the rotation offsets alike, whatever the step."""
    h, dt = 0.2, 1 / 60
    n, J = 1, 4
    b = CrowdState(n, J)
    b.halflife[:] = h
    b.off_pos[0, 2] = (0.1, -0.05, 0.02)
    b.off_rot[0, 1] = (0.3, 0.0, -0.1)
    x0, r0 = b.off_pos[0, 2].copy(), b.off_rot[0, 1].copy()
    pose_rot = np.zeros((n, J, 4))
    pose_rot[..., 0] = 1.0
    pose_pos = np.zeros((n, J, 3))
    steps = int(round(halflives * h / dt))
    for _ in range(steps):
        P.inertialize_apply_into(b.rel_rot, b.rel_pos, b.off_rot, b.off_rot_vel, b.off_pos,
                                 b.off_pos_vel, pose_rot, pose_pos, b.halflife, dt)
    t = steps * dt
    y = 2.0 * np.log(2.0) / h
    share = (1.0 + y * t) * np.exp(-y * t)
    assert share == pytest.approx({1: 0.5966, 2: 0.2358}[halflives], abs=1e-4)
    assert np.allclose(b.off_pos[0, 2], share * x0, rtol=1e-12, atol=1e-15)
    assert np.allclose(b.off_rot[0, 1], share * r0, rtol=1e-12, atol=1e-15)
    assert np.allclose(b.rel_pos[0, 2], share * x0)          # added to the posture

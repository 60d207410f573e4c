"""The pose pipeline is batch-first: the same kernels over a leading character axis give each
character exactly what it gets alone (the crowd issue reuses them unchanged)."""
import numpy as np
import pytest

from locomotion.control.bank import ClipBank
from locomotion.control.playback import Buffers, step_batch
from locomotion.kernels import pipeline as P
from locomotion.library import ClipLibrary


@pytest.fixture(scope="module")
def bank():
    return ClipBank(ClipLibrary.builtin())


def _setup(bank, n, seed):
    rng = np.random.default_rng(seed)
    b = Buffers(n, bank.skeleton.num_joints)
    C = len(bank.infos)
    b.slot_clip[:] = rng.integers(0, C, (n, 2))
    b.slot_clip[::2, 1] = -1
    b.slot_time[:] = rng.uniform(0.0, 0.6, (n, 2))
    b.slot_rate[:, 0] = rng.integers(0, 2, n)        # some hold their posture (end-pose)
    b.slot_loop[:] = 1
    b.weight[:] = rng.uniform(0.0, 1.0, n)
    b.root_pos[:, [0, 2]] = rng.normal(size=(n, 2))
    b.root_yaw[:] = rng.uniform(-3, 3, n)
    b.heading_step[:] = np.where(rng.uniform(size=n) < 0.5, np.nan, 0.01)
    b.off_rot[:] = rng.normal(0, 0.05, b.off_rot.shape)
    b.off_pos[:] = rng.normal(0, 0.01, b.off_pos.shape)
    b.root_off[:] = rng.normal(0, 0.2, (n, 2))
    return b


def _steps(bank, b, steps, dt=1 / 60):
    for _ in range(steps):
        step_batch(bank, b, dt)


def _one(b, i):
    """Character i of a batch as a batch of one (copies of every per-character array)."""
    one = Buffers(1, b.rel_rot.shape[1])
    for name, arr in vars(b).items():
        if isinstance(arr, np.ndarray):
            getattr(one, name)[:] = arr[i:i + 1]
    return one


def test_each_character_of_a_batch_matches_itself_alone(bank):
    crowd = _setup(bank, 7, seed=3)
    alone = [_one(crowd, i) for i in range(7)]
    _steps(bank, crowd, 90)
    for i, b in enumerate(alone):
        _steps(bank, b, 90)
        for name in ("world_pos", "world_rot", "root_pos", "root_yaw", "slot_time", "off_pos"):
            assert np.array_equal(getattr(crowd, name)[i], getattr(b, name)[0]), (i, name)
    assert np.isfinite(crowd.world_pos).all()
    # different characters really did different things
    assert np.abs(np.diff(crowd.world_pos[:, 0], axis=0)).max() > 0.1


def test_wrapping_a_seamless_loop_is_the_clip_connected_to_itself(bank):
    """Root motion across the seam equals the clip's motion to its end composed with the
    motion from its begin: M = M_end . M_begin^-1 (one step over the seam vs two pieces)."""
    walk = bank.index["walk_turn_left"]
    info = bank.infos[walk]
    b, e = info.cycle
    one = Buffers(1, bank.skeleton.num_joints)
    one.slot_clip[0] = (walk, -1)
    one.slot_loop[0] = 1
    t0, dt = e - 0.004, 0.01
    one.slot_time[0, 0] = t0
    P.root_motion_into(one.delta, one.slot_time, one.slot_time, one.slot_clip, one.slot_rate,
                       one.slot_loop, one.weight, bank.traj, bank.clip_start, bank.clip_frames,
                       bank.clip_dt, bank.clip_wrap, dt)
    assert one.slot_time[0, 0] == pytest.approx(b + 0.006)
    # the same two pieces from the stored trajectory, composed by hand
    s, dt_f = bank.clip_start[walk], bank.clip_dt[walk]
    traj = bank.traj[s:s + bank.clip_frames[walk]]
    at = lambda t: np.array([np.interp(t / dt_f, np.arange(len(traj)), traj[:, c]) for c in range(3)])

    def seg(ta, tb):
        a, c = at(ta), at(tb)
        d = c[:2] - a[:2]
        co, si = np.cos(-a[2]), np.sin(-a[2])
        return np.array([co * d[0] + si * d[1], -si * d[0] + co * d[1], c[2] - a[2]])
    p1, p2 = seg(t0, e), seg(b, b + 0.006)
    co, si = np.cos(p1[2]), np.sin(p1[2])
    expect = np.array([p1[0] + co * p2[0] + si * p2[1], p1[1] - si * p2[0] + co * p2[1], p1[2] + p2[2]])
    assert np.allclose(one.delta[0], expect, atol=1e-12)
    # and it is the clip's own advance: a turning loop keeps turning at its rate
    assert one.delta[0, 2] == pytest.approx(info.turn_rate * dt, rel=0.05)

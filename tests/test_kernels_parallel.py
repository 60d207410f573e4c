"""Each heavy batch kernel's `_par` twin (prange over characters) gives the serial kernel's
bits, with 1 thread and with 2, on a batch in the middle of play: both slots, switches,
offsets, held and swinging feet."""
import copy
import inspect

import numba
import numpy as np
import pytest

from locomotion.control.store import ClipStore
from locomotion.control.state import CrowdState
from locomotion.ik.foot_lock import FootLock
from locomotion.kernels import fk as F
from locomotion.kernels.chunks import CHUNK
from locomotion.kernels import foot_lock as K
from locomotion.kernels import pipeline as P
from locomotion.library import ClipLibrary

N, DT = 200, 1 / 60   # several chunks of kernels/chunks.py, the last one partial
PIPELINE = ("root_motion_into", "integrate_root_into", "sample_slots_into", "blend_slots_into",
            "inertialize_record_into", "inertialize_apply_into", "connect_into")


class Batch:
    """A batch of characters and its foot lock, and each stage's arguments on them."""

    def __init__(self, bank, lock, seed):
        rng = np.random.default_rng(seed)
        self.bank, self.lock, self.rng = bank, lock, rng
        b = self.b = CrowdState(N, bank.skeleton.num_joints)
        b.slot_clip[:] = rng.integers(0, len(bank.infos), (N, 2))
        b.slot_clip[::3, 1] = -1
        b.slot_time[:] = rng.uniform(0.0, 0.6, (N, 2))
        b.slot_rate[:, 0] = rng.integers(0, 2, N)
        b.slot_loop[:] = 1
        b.weight[:] = rng.uniform(0.0, 1.0, N)
        b.root_pos[:, [0, 2]] = rng.normal(size=(N, 2))
        b.root_yaw[:] = rng.uniform(-3, 3, N)
        b.root_off[:] = rng.normal(0, 0.2, (N, 2))
        self.mask = np.zeros(N, np.uint8)
        self.t = 0.0

    def contacts(self):
        b, infos = self.b, self.bank.infos
        return np.array([infos[c].contacts_at(t) for c, t in zip(b.slot_clip[:, 0], b.slot_time[:, 0])])

    def args(self, name):
        b, k, lock = self.b, self.bank, self.lock
        rows = np.flatnonzero(self.mask)   # the characters that switch
        return {
            "root_motion_into": (b.delta, b.slot_time, b.slot_time, b.slot_clip, b.slot_rate,
                                 b.slot_loop, b.weight, k.traj, k.clip_start, k.clip_frames,
                                 k.clip_dt, k.clip_wrap, DT),
            "integrate_root_into": (b.root_pos, b.root_yaw, b.root_off, b.root_off_vel, b.delta,
                                    b.heading_step, b.halflife, DT),
            "sample_slots_into": (b.slot_rot, b.slot_pos, b.blend_rot, b.blend_pos, k.rel_rot,
                                  k.rel_pos, k.rel_arc, k.clip_start, k.clip_frames, k.clip_dt,
                                  b.slot_clip, b.slot_time),
            "blend_slots_into": (b.blend_rot, b.blend_pos, b.slot_rot, b.slot_pos, b.slot_clip,
                                 b.weight),
            "inertialize_record_into": (b.off_rot, b.off_rot_vel, b.off_pos, b.off_pos_vel,
                                        b.rel_rot, b.rel_pos, b.prev_rel_rot, b.prev_rel_pos,
                                        b.blend_rot[rows], b.blend_pos[rows],
                                        b.blend_rot[rows], b.blend_pos[rows], rows, DT),
            "inertialize_apply_into": (b.rel_rot, b.rel_pos, b.off_rot, b.off_rot_vel, b.off_pos,
                                       b.off_pos_vel, b.blend_rot, b.blend_pos, b.halflife, DT),
            "connect_into": (b.local_rot, b.local_pos, b.rel_rot, b.rel_pos, b.root_pos,
                             b.root_yaw),
            "fk_into": (b.world_rot, b.world_pos, b.local_rot, b.local_pos, k.skeleton.parents),
            "pivot_body_into": (b.local_pos, b.world_pos, lock.body_off, lock.body_off_vel,
                                b.root_pos, b.heading_step, b.delta, b.prev_world_pos, lock.keep,
                                lock.pin_point, lock.leg_joints, lock.toes, lock.pivot,
                                lock.pivot_halflife, DT),
        }[name]

    def step(self, parallel=False):
        """One step of the whole chain, the controller's order, the twins if `parallel`."""
        b, rng = self.b, self.rng
        self.mask[:] = rng.uniform(size=N) < 0.05   # a few characters switch
        b.heading_step[:] = np.where(rng.uniform(size=N) < 0.5, np.nan, rng.normal(0, 0.03, N))
        np.copyto(b.prev_rel_rot, b.rel_rot)
        np.copyto(b.prev_rel_pos, b.rel_pos)
        np.copyto(b.prev_world_pos, b.world_pos)
        for name in PIPELINE + ("fk_into",):
            kernel(name, parallel)(*self.args(name))
        self.lock(b, self.contacts(), DT, parallel=parallel)

    def arrays(self):
        return {**{"b." + k: v for k, v in vars(self.b).items() if isinstance(v, np.ndarray)},
                **{"lock." + k: v for k, v in vars(self.lock).items() if isinstance(v, np.ndarray)}}


def kernel(name, parallel):
    module = F if name == "fk_into" else K if name == "pivot_body_into" else P
    return getattr(module, name + "_par" if parallel else name)


@pytest.fixture(scope="module")
def played():
    """A batch after 40 steps of play (serial kernels)."""
    lib = ClipLibrary.builtin()
    lock = FootLock.from_library(lib, num_characters=N)
    lock.warm_up(parallel=True)
    batch = Batch(ClipStore.of(lib), lock, seed=7)
    for _ in range(40):
        batch.step()
    return batch


@pytest.fixture(params=[1, 2], ids=["1 thread", "2 threads"])
def threads(request):
    if request.param > numba.config.NUMBA_NUM_THREADS:
        pytest.skip(f"numba has {numba.config.NUMBA_NUM_THREADS} thread(s) here")
    before = numba.get_num_threads()
    numba.set_num_threads(request.param)
    yield request.param
    numba.set_num_threads(before)


def fork(batch):
    """A deep copy that shares the frozen arrays (the store's, the lock's skeleton): copied,
    they would be writeable, a second signature every kernel compiles for again (a minute)."""
    frozen = [batch.bank] + [a for a in vars(batch.lock).values()
                             if isinstance(a, np.ndarray) and not a.flags.writeable]
    return copy.deepcopy(batch, {id(x): x for x in frozen})


def _same_bits(a, b):
    assert a.keys() == b.keys()
    for name in a:
        assert a[name].tobytes() == b[name].tobytes(), name


def test_twins_have_the_serial_signatures():
    assert N > 2 * CHUNK and N % CHUNK
    for name in PIPELINE + ("fk_into", "pivot_body_into", "foot_lock_into"):
        for module in (P, F, K):
            if hasattr(module, name):
                serial, par = getattr(module, name), getattr(module, name + "_par")
                assert (inspect.signature(serial.py_func) == inspect.signature(par.py_func)), name


@pytest.mark.parametrize("name", PIPELINE + ("fk_into", "pivot_body_into"))
def test_each_twin_gives_the_serial_bits(played, threads, name):
    serial, par = fork(played), fork(played)
    serial.mask[::4] = 1
    par.mask[::4] = 1
    kernel(name, False)(*serial.args(name))
    kernel(name, True)(*par.args(name))
    _same_bits(serial.arrays(), par.arrays())


def test_foot_lock_twin_gives_the_serial_bits(played, threads):
    serial, par = fork(played), fork(played)
    for batch, parallel in ((serial, False), (par, True)):
        b = batch.b
        batch.lock.run(b.local_rot, b.local_pos, b.world_rot, b.world_pos, batch.contacts(), DT,
                       parallel=parallel)
    _same_bits(serial.arrays(), par.arrays())
    assert serial.lock.locked.any() and not serial.lock.locked.all()


def test_a_chain_of_twins_stays_on_the_serial_bits(played, threads):
    serial, par = fork(played), fork(played)
    for _ in range(30):
        serial.step(parallel=False)
        par.step(parallel=True)
    _same_bits(serial.arrays(), par.arrays())
    assert np.isfinite(serial.b.world_pos).all()

"""Save and restore: a compact, versioned snapshot of everything that changes per character
(for save games and rollback netcode), not the library, the machine or the callbacks.

The snapshot is one list of named per-character arrays (`layout`): the crowd state's
(control/state.py, less its SCRATCH), the foot lock's (ik/foot_lock.py, less its SCRATCH) and
each blend source's rows (control/blend_state.py). A later feature extends it by adding
arrays to those objects; nothing here names them. Bytes:

    header  (HEADER, little-endian): MAGIC, VERSION, byte order of the arrays, whether it is
            the whole crowd, which way round the swapped pairs are, the fingerprint (16
            bytes: the library's clips, the compiled machine, step rate, foot locking, the
            layout of names, dtypes and row shapes), rows R, the clock (steps, time,
            accumulator)
    arrays  in layout order, each as R rows of raw numpy bytes (native byte order), padded
            to ALIGN bytes

A snapshot of another library, machine, step rate or layout (a different build) is refused
with a LocomotionError, as is one in the other byte order; restoring continues bit for bit.
No pickle: nothing in a snapshot is executed.
"""
import hashlib
import struct
import sys

import numpy as np

from ..errors import LocomotionError
from ..ik import foot_lock as FL
from . import state as ST

MAGIC = b"LOCOSNAP"
VERSION = 1
HEADER = struct.Struct("<8sHBBB16sIqdd")
LITTLE = 1 if sys.byteorder == "little" else 0
WHOLE, RATED, WALLED = 1, 2, 4   # header flags: a whole crowd; some play rate not 1; a wall
ALIGN = 8              # every array's block starts on this many bytes


def _padded(n):
    return -(-n // ALIGN) * ALIGN


class Layout:
    """The named per-character arrays of one crowd, in one buffer: each array is re-homed
    into a block of `buffer` (the arrays the crowd and its kernels use are views of it), so
    a whole crowd saves and restores as one copy. The crowd swaps some pairs of arrays
    between their names each step (state.SWAPPED, no copy): a snapshot records which way
    round each pair was. Built once, when the crowd is made."""

    def __init__(self, crowd):
        self.items = []     # (name, owner, attribute, bytes per row)
        self._add("state", crowd.s, crowd.s.arrays(), ST.SCRATCH)
        if crowd.foot_lock is not None:
            self._add("foot_lock", crowd.foot_lock, crowd.foot_lock.state_arrays(), FL.SCRATCH)
        if crowd.ground_follow is not None:
            self._add("ground", crowd.ground_follow, crowd.ground_follow.state_arrays(), ())
        for src, rows in zip(crowd.sources, crowd.rows):
            self._add(f"source.{src.name}", rows, rows.own_arrays(), ())
            self._add(f"source.{src.name}.state", rows.state, rows.state_arrays(), ())
        self.row_bytes = sum(b for *_, b in self.items)
        spec = ";".join(f"{name}:{getattr(o, a).dtype.str}:{getattr(o, a).shape[1:]}"
                        for name, o, a, _ in self.items)
        self.fingerprint = _fingerprint(crowd, hashlib.blake2b(spec.encode(), digest_size=16))
        self.state = crowd.s
        self.whole_bytes, self.n = self.nbytes(crowd.n), crowd.n
        self.buffer = self._rehome(crowd.n)
        self.home = {attr: getattr(crowd.s, attr) for pair in ST.SWAPPED for attr in pair}
        # (bit, name, its home array) of each pair's first array, read by swapped() at
        # every save and restore (a rollback per frame)
        self._firsts = tuple((1 << k, a, self.home[a]) for k, (a, _) in enumerate(ST.SWAPPED))

    def _add(self, prefix, owner, named, scratch):
        for attr, a in named:
            if attr not in scratch:
                # interned: every crowd on a library names the same arrays
                self.items.append((sys.intern(f"{prefix}.{attr}"), owner, attr,
                                   a.nbytes // a.shape[0]))

    def _rehome(self, n):
        buffer = np.zeros(self.nbytes(n), np.uint8)
        off = 0
        for _, owner, attr, b in self.items:
            a = getattr(owner, attr)
            view = buffer[off:off + n * b].view(a.dtype).reshape(a.shape)
            view[...] = a
            setattr(owner, attr, view)
            off += _padded(n * b)
        return buffer

    def nbytes(self, R):
        """Bytes of R characters' arrays (each block padded to ALIGN)."""
        if R == getattr(self, "n", None):
            return self.whole_bytes
        return sum(_padded(R * b) for *_, b in self.items)

    def swapped(self):
        """Bit k: the state's k-th SWAPPED pair is the other way round from its home."""
        s, bits = self.state, 0
        for bit, a, home in self._firsts:
            if getattr(s, a) is not home:
                bits |= bit
        return bits

    def turn(self, bits):
        """Swap the pairs whose way round differs from `bits` (after a whole restore)."""
        if bits == self.swapped():
            return
        for k, (a, b) in enumerate(ST.SWAPPED):
            if bool(bits >> k & 1) != (getattr(self.state, a) is not self.home[a]):
                s = self.state
                va, vb = getattr(s, a), getattr(s, b)
                setattr(s, a, vb)
                setattr(s, b, va)


def _fingerprint(crowd, h):
    """16 bytes that differ between crowds whose states mean different things."""
    store, t = crowd.store, crowd.tables
    for a in (store.rel_rot, store.rel_pos, store.traj, store.clip_start, store.clip_frames,
              store.clip_dt, store.clip_wrap, store.table, store.contact_rows, t.settings,
              t.tr, t.tr_from, t.tr_min, t.state_clip, t.state_steer, t.steering, t.param,
              t.cmp, t.state_loop, crowd.src_f, crowd.src_seg, crowd.src_period):
        h.update(np.ascontiguousarray(a).tobytes())
    for a in (crowd.layer_masks, crowd.layer_modes):
        h.update(np.ascontiguousarray(a).tobytes())
    # the lean's settings: a lean offset saved under one gain or halflife means another roll
    h.update(repr((crowd.skeleton.names, t.state_names, crowd.hz, crowd.footlock,
                   [s.name for s in crowd.sources], crowd.layer_names,
                   crowd.machine.lean)).encode())
    return h.digest()


def save(crowd, rows, clock):
    """Bytes of the rows (None: the whole crowd) with clock (steps, time, accumulator)."""
    lay = crowd.layout
    whole = rows is None
    R = crowd.n if whole else len(rows)
    flags = WHOLE * whole | RATED * crowd._rated | WALLED * crowd._walled
    head = HEADER.pack(MAGIC, VERSION, LITTLE, flags, lay.swapped() if whole else 0,
                       lay.fingerprint, R, *clock)
    if whole:
        return b"".join((head, lay.buffer.data))      # one copy
    parts = [head]
    for _, owner, attr, b in lay.items:
        parts.append(getattr(owner, attr)[rows].tobytes())
        parts.append(bytes(_padded(R * b) - R * b))
    return b"".join(parts)


def read_header(crowd, data):
    """(flags, swapped, rows R, (steps, time, accumulator)) of a snapshot this crowd can
    restore (LocomotionError for any other)."""
    lay = crowd.layout
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise LocomotionError("snapshot", f"must be bytes from save(), got {type(data).__name__}")
    if len(data) < HEADER.size or bytes(data[:len(MAGIC)]) != MAGIC:
        raise LocomotionError("snapshot", "not a locomotion snapshot")
    _, version, order, flags, swapped, fp, R, steps, time, acc = HEADER.unpack_from(data)
    if version != VERSION:
        raise LocomotionError("snapshot", f"version {version}; this build reads version "
                              f"{VERSION}")
    if order != LITTLE:
        raise LocomotionError("snapshot", "taken on a machine of the other byte order")
    if fp != lay.fingerprint:
        raise LocomotionError("snapshot", "taken on another library, state machine, step rate "
                              "or build (its fingerprint differs)")
    if len(data) != HEADER.size + lay.nbytes(R):
        raise LocomotionError("snapshot", f"{len(data)} bytes, expected "
                              f"{HEADER.size + lay.nbytes(R)} for {R} characters: truncated?")
    return flags, swapped, R, (steps, time, acc)


def restore(crowd, data, rows):
    """Write a snapshot's R rows into the crowd's `rows` (None: all of a whole crowd's;
    one snapshot row may fill many rows). Returns (flags, clock)."""
    lay = crowd.layout
    flags, swapped, R, clock = read_header(crowd, data)
    whole = flags & WHOLE
    if rows is None:
        if not whole or R != crowd.n:
            raise LocomotionError("snapshot", "holds selected characters: pass the rows (i) "
                                  "to restore them into" if not whole else
                                  f"holds {R} characters, the crowd has {crowd.n}")
        lay.buffer[:] = np.frombuffer(data, np.uint8, offset=HEADER.size)
        lay.turn(swapped)
        return flags, clock
    if R != len(rows) and R != 1:
        raise LocomotionError("snapshot", f"holds {R} characters, {len(rows)} rows to fill")
    off = HEADER.size
    for _, owner, attr, b in lay.items:
        a = getattr(owner, attr)
        a[rows] = np.frombuffer(data, a.dtype, R * a[0].size, off).reshape((R,) + a.shape[1:])
        off += _padded(R * b)
    return flags, clock

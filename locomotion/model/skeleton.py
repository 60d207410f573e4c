"""Skeleton: joint names, parents and rest offsets; no motion (that is Clip / Pose)."""
from dataclasses import dataclass

import numpy as np

from .arrays import frozen


@dataclass(frozen=True, eq=False)
class Skeleton:
    """Immutable joint hierarchy, parent before child.

    names        (J,) joint names, unique
    parents      (J,) int32, -1 for the root (joint 0)
    offsets      (J, 3) float64 rest offset from the parent, in the source's units
    channels     per joint, the BVH channel names in file order (kept so `save` writes the
                 file's own layout); () for a joint without channels
    site_parents (E,) int32 joint index of each End Site, in file order
    site_offsets (E, 3) float64
    """
    names: tuple
    parents: np.ndarray
    offsets: np.ndarray
    channels: tuple = ()
    site_parents: np.ndarray = None
    site_offsets: np.ndarray = None

    def __post_init__(self):
        J = len(self.names)
        parents = frozen(self.parents, np.int32)
        offsets = frozen(self.offsets, np.float64)
        if parents.shape != (J,) or offsets.shape != (J, 3):
            raise ValueError(f"skeleton: {J} names, parents {parents.shape}, offsets {offsets.shape}")
        if J == 0 or parents[0] != -1 or any(not (-1 < parents[j] < j) for j in range(1, J)):
            raise ValueError("skeleton: parents must be topologically ordered with one root at 0")
        if len(set(self.names)) != J:
            raise ValueError("skeleton: joint names must be unique")
        channels = tuple(tuple(c) for c in self.channels) or tuple(() for _ in range(J))
        if len(channels) != J:
            raise ValueError("skeleton: one channel list per joint")
        sp = np.zeros(0, np.int32) if self.site_parents is None else self.site_parents
        so = np.zeros((0, 3)) if self.site_offsets is None else self.site_offsets
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "parents", parents)
        object.__setattr__(self, "offsets", offsets)
        object.__setattr__(self, "channels", channels)
        object.__setattr__(self, "site_parents", frozen(sp, np.int32))
        object.__setattr__(self, "site_offsets", frozen(np.reshape(so, (-1, 3)), np.float64))

    @property
    def num_joints(self):
        return len(self.names)

    @property
    def num_end_sites(self):
        return len(self.site_parents)

    @property
    def has_translation(self):
        """(J,) bool: which joints carry position channels (the root always moves)."""
        t = np.array([any(c.endswith("position") for c in ch) for ch in self.channels])
        t[0] = True
        return t

    def index(self, name):
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"no joint named {name!r}") from None

    def children(self, j):
        return [int(c) for c in np.nonzero(self.parents == j)[0]]

    def chain(self, joint, ancestor=0):
        """Joint indices from `ancestor` down to `joint` (both included)."""
        path = [joint]
        while path[-1] != ancestor:
            p = int(self.parents[path[-1]])
            if p < 0:
                raise ValueError(f"{self.names[ancestor]} is not an ancestor of {self.names[joint]}")
            path.append(p)
        return path[::-1]

    def scaled(self, s):
        return Skeleton(self.names, self.parents, self.offsets * s, self.channels,
                        self.site_parents, self.site_offsets * s)

    def same_topology(self, other):
        """None when both have the same joints and parents, else a sentence saying how they differ."""
        if self.names != other.names:
            extra = sorted(set(self.names) ^ set(other.names))
            return f"joint names differ ({', '.join(extra[:5]) or 'same names, different order'})"
        if not np.array_equal(self.parents, other.parents):
            j = int(np.nonzero(self.parents != other.parents)[0][0])
            return f"joint {self.names[j]} has a different parent"
        return None


def body_root(skeleton):
    """First joint with two or more children (the hips): joints above it are dummy roots
    (a `joint_Root` left at the origin) that would stretch the character's extent."""
    for j in range(skeleton.num_joints):
        if len(skeleton.children(j)) >= 2:
            return j
    return 0

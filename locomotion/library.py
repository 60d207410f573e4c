"""ClipLibrary: a folder of BVH clips (or the built-in assets) in metres and Y up, each
annotated (sidecar FILE.clip.json overrides detection field by field), with roles assigned from
the features, and missing mirror roles (turn_right from turn_left, strafe_right from
strafe_left) filled with mirror images.
"""
import pathlib
import sys
from dataclasses import dataclass

import numpy as np

from .analysis import Annotation, analyse, mirror
from .analysis import sidecar
from .analysis.roles import MIRROR_ROLE, ROLES, classify, representatives
from .errors import LocomotionError
from .io import bvh
from .model import Clip

ASSETS = pathlib.Path(__file__).resolve().parent.parent / "assets"
MIRROR_SUFFIX = ".mirror"


@dataclass(frozen=True, eq=False)
class LibraryClip:
    name: str
    file: str
    role: object          # str | None
    mirrored_from: object  # str | None
    clip: Clip            # metres, Y-up
    ann: Annotation
    traj_pos: np.ndarray  # (F, 3) hips projected to y = 0
    traj_yaw: np.ndarray  # (F,) facing yaw, unwrapped (radians), from hips/shoulders


def _bvh_files(folder):
    folder = pathlib.Path(folder)
    if not folder.is_dir():
        raise LocomotionError(folder, "not a folder")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() == ".bvh" and p.is_file())
    if not files:
        raise LocomotionError(folder, "no .bvh files in this folder")
    return files


def _check_skeletons(clips, files):
    """One skeleton for all: same joint names and parents (proportions may differ per actor)."""
    first = clips[0].skeleton
    bad = [f"{f.name} ({why})" for c, f in zip(clips, files)
           if (why := first.same_topology(c.skeleton))]
    if bad:
        raise LocomotionError(files[0].parent, f"clips do not share {files[0].name}'s skeleton: "
                              + "; ".join(bad[:5]) + (" ..." if len(bad) > 5 else ""))


def make_clip(name, file, clip, overrides=None, mirrored_from=None):
    """Annotate one metres, Y-up clip into a LibraryClip (role from features unless given)."""
    o = dict(overrides or {})
    a = analyse(clip, o)
    role = o["role"] if "role" in o else classify(a.ann)
    return LibraryClip(name, str(file), role, mirrored_from, clip, a.ann, a.traj_pos, a.traj_yaw)


class ClipLibrary:
    """Clips by name (sorted), roles -> clip name, and the skeleton they share."""

    def __init__(self, skeleton, clips):
        self.skeleton = skeleton
        self.clips = {c.name: c for c in sorted(clips, key=lambda c: c.name)}
        self.roles = representatives(
            [(c.name, c.role, c.ann.speed) for c in self.clips.values() if not c.mirrored_from])
        self._fill_mirrors()

    def _fill_mirrors(self):
        for role, source_role in MIRROR_ROLE.items():
            if role in self.roles or source_role not in self.roles:
                continue
            src = self.clips[self.roles[source_role]]
            name = src.name + MIRROR_SUFFIX
            lc = make_clip(name, src.file, mirror(src.clip), mirrored_from=src.name)
            self.clips[name] = lc
            if lc.role == role:
                self.roles[role] = name
        self.clips = dict(sorted(self.clips.items()))
        self.roles = {r: self.roles[r] for r in ROLES if r in self.roles}

    @classmethod
    def load(cls, folder, progress=False):
        files = _bvh_files(folder)
        raw, clips = [], []
        for i, f in enumerate(files):
            if progress:
                print(f"library: {i + 1}/{len(files)} {f.name}", file=sys.stderr, flush=True)
            c = bvh.load(f)
            raw.append(c)
            if raw[0].skeleton.same_topology(c.skeleton) is None:
                m = c.to_metres_y_up()
                clips.append(make_clip(f.stem, f, m, sidecar.read_beside(f, m)))
        _check_skeletons(raw, files)
        return cls(clips[0].clip.skeleton, clips)

    @classmethod
    def builtin(cls):
        if not ASSETS.is_dir() or not any(ASSETS.glob("*.bvh")):
            raise LocomotionError(ASSETS, "no built-in clips: run `python -m locomotion.synth "
                                  "--out assets/`")
        return cls.load(ASSETS)

    def get(self, name_or_role):
        if name_or_role in self.clips:
            return self.clips[name_or_role]
        if name_or_role in self.roles:
            return self.clips[self.roles[name_or_role]]
        raise LocomotionError(name_or_role, f"no clip or role by that name (roles: "
                              f"{', '.join(self.roles) or 'none'}; {len(self.clips)} clips)")

    def by_role(self, role):
        name = self.roles.get(role)
        return self.clips[name] if name else None

    def __len__(self):
        return len(self.clips)

    def __iter__(self):
        return iter(self.clips.values())


__all__ = ["ClipLibrary", "LibraryClip"]

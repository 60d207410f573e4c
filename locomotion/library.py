"""ClipLibrary: a folder of BVH clips (or the built-in assets) in metres and Y up, each
annotated (sidecar FILE.clip.json overrides detection field by field), with roles assigned from
the features, missing mirror roles (turn_right from turn_left, strafe_right from strafe_left,
...) filled with mirror images, and a synthesized idle when the folder has none.

An optional `library.json` manifest (see `manifest.py`) pins roles, excludes clips, sets units
and names subsets (`load(DIR, set="proud")`). Gaits recorded in place get root motion from
their planted feet (`in_place`). The analysis of each file is cached (`library_cache.py`), so
loading a folder again is quick. `warnings` lists what a user should know, each
{"clip": name or None, "code": str, "message": str}; the codes:
    too_short          under MIN_ROLE_FRAMES frames: no role
    no_role            fits no role (a sidecar set role null)
    not_loopable       no full stride: a one-shot, loops only where nothing else can
    role_not_loopable  a role whose best clip cannot loop (a looping state plays it with an
                       inertialized seam)
    tie                two clips fit a role equally; the file name chose
    missing_roles      roles the default machine plays that no clip has
    units              no length unit makes the body human-sized: a plain scale was used
    synthesized_idle   no idle clip: one was made from a gait's double support
(the audit adds transition_not_taken and bad_transition).
"""
import pathlib
from dataclasses import dataclass

import numpy as np

from . import library_cache, manifest as manifest_mod
from .analysis import Annotation, analyse, mirror
from .analysis import sidecar
from .analysis.feet import lateral_pairs
from .analysis.idle import synthesize_idle
from .analysis.in_place import is_in_place, with_root_motion
from .analysis.roles import (MIN_ROLE_FRAMES, MIRROR_ROLE, ROLES, classify, direction_class,
                             representatives)
from .errors import LocomotionError
from .progress import Progress
from .io import bvh
from .model import Clip
from .model.clip import SCALED
from .model.skeleton import body_root
from .validation import input_file

# the built-in clips: inside the package when it is installed from a wheel or sdist (setup.py
# copies them in), else the checkout's assets/, where the generator writes them
_PACKAGED = pathlib.Path(__file__).resolve().parent / "assets"
ASSETS = _PACKAGED if _PACKAGED.is_dir() else _PACKAGED.parent.parent / "assets"
MIRROR_SUFFIX = ".mirror"
SYNTH_IDLE = "idle.synth"
MACHINE_ROLES = ("idle", "walk", "run", "turn_left", "turn_right", "walk_back", "strafe_left",
                 "strafe_right")   # the roles the default state machine plays
LOOPABLE_STILL_S = 1.0   # a stationary clip this long loops (blended at the seam)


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
    direction_class: str = "forward"
    loopable: bool = True      # a full stride (or a loop, or a long still clip) to cycle
    in_place: bool = False     # recorded in place: root motion comes from the planted feet
    synthesized: bool = False  # made by the library (the idle), not read from a file
    pinned: bool = False       # its role was set by a sidecar or the manifest
    notifies: tuple = ()       # ((clip time s, name), ...) from the sidecar, sorted
    additive_reference: float = 0.0   # s: the frame an additive layer measures from


def _bvh_files(folder):
    folder = pathlib.Path(folder)
    if not folder.is_dir():
        raise LocomotionError(folder, "not a folder")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() == ".bvh" and not p.is_dir())
    for p in files:   # a FIFO or a device named *.bvh: refused, not read (it would hang)
        input_file(p)
    if not files:
        raise LocomotionError(folder, "no .bvh files in this folder")
    seen = {}
    for p in files:   # clips are named by stem: walk.BVH and walk.bvh would be one clip
        other = seen.setdefault(p.stem.lower(), p)
        if other is not p:
            raise LocomotionError(folder, f"{other.name} and {p.name} differ only in case: "
                                  "rename one (clips are named by the file name)")
    return files


def _check_skeletons(clips, files):
    """One skeleton for all: same joint names and parents (proportions may differ per actor)."""
    first = clips[0].skeleton
    bad = [f"{f.name} ({why})" for c, f in zip(clips, files)
           if (why := first.same_topology(c.skeleton))]
    if bad:
        raise LocomotionError(files[0].parent, f"clips do not share {files[0].name}'s skeleton: "
                              + "; ".join(bad[:5]) + (" ..." if len(bad) > 5 else ""))


def prepare(clip, overrides=None):
    """(clip, Analysis, in_place) of one metres, Y-up clip: a gait recorded in place gets its
    root motion from the planted feet first."""
    o = dict(overrides or {})
    a = analyse(clip, o)
    if "speed" in o or clip.num_frames < MIN_ROLE_FRAMES:
        return clip, a, False
    pos = clip.global_positions()
    if is_in_place(pos, body_root(clip.skeleton), a.ann.feet, clip.frame_time,
                   a.ann.body_height):
        moved = with_root_motion(clip, pos, a.ann.feet)
        return moved, analyse(moved, o), True
    return clip, a, False


def loopable(clip, ann):
    if ann.loop or len(ann.key_times):
        return True
    still = ann.speed < 0.1 * ann.body_height and not ann.locomotion
    return bool(still and clip.duration >= LOOPABLE_STILL_S)


def make_clip(name, file, clip, overrides=None, mirrored_from=None, prepared=None,
              synthesized=False):
    """Annotate one metres, Y-up clip into a LibraryClip (role from features unless given)."""
    o = dict(overrides or {})
    clip, a, in_place = prepared or prepare(clip, o)
    short = clip.num_frames < MIN_ROLE_FRAMES   # no role, whatever a sidecar or pin says
    role = None if short else o["role"] if "role" in o else classify(a.ann, clip.num_frames)
    traj_pos, traj_yaw = (a.traj_pos, a.traj_yaw) if role != "idle" else _still(a)
    return LibraryClip(name, str(file), role, mirrored_from, clip, a.ann, traj_pos, traj_yaw,
                       direction_class(a.ann.direction), loopable(clip, a.ann), in_place,
                       synthesized, "role" in o and not short, tuple(o.get("notifies", ())),
                       o.get("additive_reference", 0.0))


def _still(a):
    """An idle's trajectory is one point, facing one way: its mean ground point and facing.
    The body's sway on the spot stays in the pose, so the idle never moves the character."""
    pos = np.repeat(a.traj_pos.mean(axis=0, keepdims=True), len(a.traj_pos), axis=0)
    yaw = float(np.arctan2(np.sin(a.traj_yaw).mean(), np.cos(a.traj_yaw).mean()))
    yaw = np.full(len(a.traj_yaw), yaw)
    for x in (pos, yaw):
        x.flags.writeable = False
    return pos, yaw


def _warning(clip, code, message):
    return {"clip": clip, "code": code, "message": message}


class ClipLibrary:
    """Clips by name (sorted), roles -> clip name, the skeleton they share, and warnings."""

    def __init__(self, skeleton, clips, pins=None, warnings=()):
        self.skeleton = skeleton
        self.clips = {c.name: c for c in sorted(clips, key=lambda c: c.name)}
        self.warnings = list(warnings)
        self._clip_warnings()
        items = [{"name": c.name, "role": c.role, "speed": c.ann.speed,
                  "direction": c.ann.direction, "loopable": c.loopable,
                  "seam": c.ann.cycle[2] / max(c.ann.body_height, 1e-9)}
                 for c in self.clips.values() if not c.mirrored_from]
        self.roles, rep_warnings = representatives(items)
        for c in self.clips.values():   # a pinned clip represents its role
            if c.pinned and c.role is not None:
                self.roles[c.role] = c.name
        for role, name in (pins or {}).items():
            if self.clips[name].clip.num_frames >= MIN_ROLE_FRAMES:
                self.roles[role] = name
        self.warnings += [w for role, w in rep_warnings if self.roles.get(role) == w["clip"]]
        self._fill_mirrors()
        self._add_idle()
        self.roles = {r: self.roles[r] for r in ROLES if r in self.roles}
        missing = [r for r in MACHINE_ROLES if r not in self.roles]
        if missing:
            self.warnings.append(_warning(None, "missing_roles", "no clip for "
                                          + ", ".join(missing)))

    def _clip_warnings(self):
        for c in self.clips.values():
            if c.clip.num_frames < MIN_ROLE_FRAMES:
                self.warnings.append(_warning(c.name, "too_short", f"{c.clip.num_frames} frames "
                                              f"(under {MIN_ROLE_FRAMES}): no role"))
            elif c.role is None:
                self.warnings.append(_warning(c.name, "no_role", "fits no role"))
            elif not c.loopable:
                self.warnings.append(_warning(c.name, "not_loopable", "no full stride: plays as "
                                              "a one-shot, loops only where nothing else can"))

    def _fill_mirrors(self):
        for role, source_role in MIRROR_ROLE.items():
            if role in self.roles or source_role not in self.roles:
                continue
            src = self.clips[self.roles[source_role]]
            name = src.name + MIRROR_SUFFIX
            lc = make_clip(name, src.file, mirror(src.clip), mirrored_from=src.name)
            lc = _with(lc, in_place=src.in_place)
            self.clips[name] = lc
            if lc.role == role:
                self.roles[role] = name
        self.clips = dict(sorted(self.clips.items()))

    def _add_idle(self):
        """No idle clip: a synthesized looping one from a gait's double-support posture."""
        if "idle" in self.roles:
            return
        src = next((self.clips[self.roles[r]] for r in ("walk", "run", "walk_back",
                                                         "turn_left", "turn_right")
                    if r in self.roles), None)
        if src is None:
            return
        pairs = lateral_pairs(src.clip.skeleton, src.ann.feet, src.clip.global_positions())
        idle = synthesize_idle(src.clip, src.ann, pairs, SYNTH_IDLE)
        if idle is None:
            return
        lc = make_clip(SYNTH_IDLE, src.file, idle, {"role": "idle"}, synthesized=True)
        self.clips[SYNTH_IDLE] = _with(lc, pinned=False)
        self.clips = dict(sorted(self.clips.items()))
        self.roles["idle"] = SYNTH_IDLE
        self.warnings.append(_warning(SYNTH_IDLE, "synthesized_idle", "no idle clip: a "
                                      f"looping idle was made from {src.name}'s double support"))

    @classmethod
    def load(cls, folder, progress=None, set=None, cache=True):
        """The clips of a folder (those of manifest set `set` only, when given). `progress`:
        a bar on stderr (None: only when stderr is a terminal)."""
        files = _bvh_files(folder)
        man = manifest_mod.read(folder, files)
        files = man.select(files, set)
        if not files:
            raise LocomotionError(man.path or folder, f"set {set!r} selects no .bvh files"
                                  if set else "the manifest excludes every clip")
        bar = Progress(len(files), "library", enabled=progress)
        raw, clips, warnings = [], [], []
        with bar:
            for f in files:
                bar.tick(0, f.name)
                c, units, lc = _load_one(f, man, cache, raw[0].skeleton if raw else None)
                raw.append(c)
                if lc is not None:
                    clips.append(lc)
                    if units == SCALED:
                        warnings.append(_warning(lc.name, "units", "no length unit makes this "
                                                 "body human-sized: scaled to 1.55 m ankle to "
                                                 "head; set units in a sidecar or the manifest"))
                bar.tick()
        _check_skeletons(raw, files)
        pins = {r: _stem(f) for r, f in man.roles.items() if _stem(f) in {c.name for c in clips}}
        return cls(clips[0].clip.skeleton, clips, pins, warnings)

    @classmethod
    def builtin(cls):
        if not ASSETS.is_dir() or not any(ASSETS.glob("*.bvh")):
            raise LocomotionError(ASSETS, "no built-in clips: run `python -m locomotion.synth "
                                  "--out assets/`")
        return cls.load(ASSETS, progress=False)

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


def _stem(f):
    return pathlib.Path(f).stem if f.lower().endswith(".bvh") else f


def _with(lc, **changes):
    from dataclasses import replace
    return replace(lc, **changes)


def _load_one(f, man, cache, first_skeleton):
    """(raw clip, the units it is read in, LibraryClip or None when its skeleton differs from
    the first one's)."""
    key = library_cache.key(f, man.text) if cache else None
    hit = library_cache.get(key) if key else None
    if hit is not None:
        raw_skeleton, units, overrides, prepared, notes = hit
        raw = _SkeletonOnly(raw_skeleton)
    else:
        raw, notes = bvh.read(f)
        overrides = sidecar.read_beside(f, raw)
        read_as = sidecar.apply_units(raw, overrides, man)
        units = read_as.units
        prepared = prepare(read_as.to_metres_y_up(), overrides)
        if key:
            library_cache.put(key, (raw.skeleton, units, overrides, prepared, notes))
    bvh.warn_notes(f, notes)   # on a cache hit too: every load says so
    if first_skeleton is not None and first_skeleton.same_topology(raw.skeleton) is not None:
        return raw, units, None
    o = dict(overrides)
    pinned = man.pinned(f.name)
    if pinned and "role" not in o:
        o["role"] = pinned[0]
    units = units if read_as_detected(overrides, man) else None
    return raw, units, make_clip(f.stem, f, prepared[0], o, prepared=prepared)


def read_as_detected(overrides, man):
    """Whether a clip's units came from detection (no sidecar or manifest sets them)."""
    return not ({"units", "scale_to_m"} & set(overrides)) and man.units is None \
        and man.scale_to_m is None


class _SkeletonOnly:
    """Stands in for a raw clip on a cache hit: the skeleton checks need nothing else."""

    def __init__(self, skeleton):
        self.skeleton = skeleton


__all__ = ["ClipLibrary", "LibraryClip"]

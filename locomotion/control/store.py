"""ClipStore: a library's clips packed for the pipeline kernels, plus what the controller needs
to know about each one (cycle, blend windows, gait phase, foot plants, travel), as objects for
Python readers (`infos`) and as frozen tables for the playback kernels (`table`, `downs`).

Built once per library (`ClipStore.of(library)`) and shared, frozen, by every controller and
crowd on it: memory per character does not depend on the number of clips. Each clip is stored against its
motion root (`connection.motion_root`), so the kernels place any clip anywhere with one
horizontal transform. (A library without an idle clip has a synthesized one, library.py.)
"""
import weakref
from dataclasses import dataclass

import numpy as np

from ..errors import LocomotionError
from ..analysis.roles import TURN_IN_PLACE_ROLES
from ..io.bvh import body_root
from ..model import frozen
from ..validation import text
from ..kernels import playback as KP
from ..kernels.sample import frame_arcs_into
from . import connection

SEAMLESS_M = 0.02        # a cycle whose seam error is below this wraps without blending
# roles whose clips play by the distance travelled (kernels/travel.py): starts (1), stops (2)
DISTANCE_MATCHED = {"start_walk": 1, "start_run": 1, "stop_walk": 2, "stop_run": 2}


@dataclass(frozen=True, eq=False)
class ClipInfo:
    """One clip as the controller sees it (times in the clip's seconds)."""
    index: int
    name: str
    role: object
    frame_time: float
    num_frames: int
    cycle: tuple          # (begin, end) seconds of the stride that loops
    seamless: bool        # the cycle wraps by itself (M = M_end . M_begin^-1, no blend)
    blend: dict           # {"begin", "blend_end", "blend_begin", "end"}
    phase_keys: object    # (R lift, L lift, next R lift) of the cycle, or None
    downs: np.ndarray     # times a foot is planted (contact starts), sorted
    contacts: np.ndarray  # (F, 2) bool, (left, right)
    speed: float          # m/s of the motion root over the cycle
    turn_rate: float      # rad/s of the motion root over the cycle
    direction: float      # travel direction relative to facing (0 forward, +pi/2 left)
    locomotion: bool
    loopable: bool = True  # a full stride: loops by crossfade; else by an inertialized seam

    @property
    def duration(self):
        return (self.num_frames - 1) * self.frame_time

    def contacts_at(self, t):
        f = int(round(min(max(t, 0.0), self.duration) / self.frame_time))
        return bool(self.contacts[f, 0]), bool(self.contacts[f, 1])


def _travel(root, b, e, frame_time):
    """Speed, turn rate and direction of travel of a motion root over frames [b, e]."""
    steps = [connection.compose(connection.inverse(tuple(root[f])), tuple(root[f + 1]))
             for f in range(b, e)]
    if not steps:
        return 0.0, 0.0, 0.0
    d = np.array(steps)
    span = (e - b) * frame_time
    speed = float(np.hypot(d[:, 0], d[:, 1]).sum() / span)
    direction = float(np.arctan2(d[:, 0].sum(), d[:, 1].sum())) if speed > 1e-3 else 0.0
    return speed, float((root[e, 2] - root[b, 2]) / span), direction


def _downs(contacts, frame_time):
    starts = []
    for side in (0, 1):
        c = contacts[:, side].astype(np.int8)
        starts.extend(np.nonzero(np.diff(c) == 1)[0] + 1)
    return np.sort(np.asarray(starts, float)) * frame_time


def _phase_keys(ann):
    """(R lift, L lift, next R lift) of the cycle's stride (the first stride otherwise)."""
    keys = ann.key_times
    if len(keys) == 0:
        return None
    rows = keys[np.isclose(keys[:, 0], ann.cycle[0])]
    r = rows[0] if len(rows) else keys[0]
    if not (r[0] < r[2] < r[4]):
        return None
    return (float(r[0]), float(r[2]), float(r[4]))


def _whole_clip_loop(lc):
    """Whether the clip is one seamless loop: its last frame repeats the first up to the
    root's advance (joints compared relative to the ground path and facing)."""
    clip = lc.clip
    if clip.num_frames < 3:
        return False
    pos = clip.global_positions()[[0, -1]]
    local = []
    for k, f in enumerate((0, clip.num_frames - 1)):
        m = (lc.traj_pos[f, 0], lc.traj_pos[f, 2], lc.traj_yaw[f])
        local.append(connection.apply(connection.inverse(m), pos[k]))
    return float(np.linalg.norm(local[1] - local[0], axis=1).mean()) < SEAMLESS_M


class ClipStore:
    """Packed arrays (see `kernels.pipeline`) and per-clip `ClipInfo`, in library name order."""

    _stores = weakref.WeakKeyDictionary()

    @classmethod
    def of(cls, library):
        """The library's one shared store (built on first use)."""
        store = cls._stores.get(library)
        if store is None:
            store = cls._stores[library] = cls(library)
        return store

    def __init__(self, library):
        self.library_ref = weakref.ref(library)
        self.skeleton = library.skeleton
        J = self.skeleton.num_joints
        rots, poss, trajs, infos = [], [], [], []
        for lc in library.clips.values():
            info, rot, pos, root = self._entry(len(infos), lc)
            infos.append(info)
            rots.append(rot)
            poss.append(pos)
            trajs.append(root)
        self.roles = dict(library.roles)
        self.infos = tuple(infos)
        self.index = {c.name: c.index for c in infos}
        counts = np.array([c.num_frames for c in infos], np.int64)
        self.clip_start = frozen(np.concatenate([[0], np.cumsum(counts)[:-1]]), np.int64)
        self.clip_frames = frozen(counts, np.int64)
        self.clip_dt = frozen([c.frame_time for c in infos])
        # the frame additive layers measure from (analysis/sidecar.py additive_reference)
        self.clip_ref = frozen([min(int(round(getattr(library.clips[c.name], "additive_reference",
                                                          0.0) / c.frame_time)), c.num_frames - 1)
                                for c in infos], np.int64)
        self.clip_wrap = frozen([c.cycle if c.seamless else (0.0, 0.0) for c in infos])
        self.rel_rot = frozen(np.concatenate(rots).reshape(-1, J, 4))
        self.rel_pos = frozen(np.concatenate(poss).reshape(-1, J, 3))
        arc = np.empty(self.rel_rot.shape)
        frame_arcs_into(arc, self.rel_rot, self.clip_start, self.clip_frames)
        self.rel_arc = frozen(arc)   # each frame's slerp terms to the next (kernels/sample.py)
        self.traj = frozen(np.concatenate(trajs).reshape(-1, 3))
        # each clip's whole turn (root yaw, last frame less first): a state steered by its
        # clip scales it to the turn asked for
        self.clip_turn = frozen([r[-1, 2] - r[0, 2] for r in trajs])
        # per frame, the motion root's path length from its clip's first frame
        self.travel = frozen(np.concatenate([np.concatenate([[0.0], np.cumsum(np.hypot(
            *np.diff(r[:, :2], axis=0).T))]) for r in trajs]))
        self.matched = frozen([DISTANCE_MATCHED.get(c.role, 0) for c in infos], np.uint8)
        ref = library.by_role("walk") or library.by_role("idle") or next(iter(library.clips.values()))
        self.feet = self.feet_of(ref)
        self.height = float(ref.ann.body_height or ref.clip.height())
        self.table, self.downs_packed = self._tables()
        self.contact_rows = frozen(np.concatenate([c.contacts for c in infos]), np.uint8)
        self.notify_clip, self.notify_t, self.notify_name = self._notifies(library)
        self._sources = {}

    def _notifies(self, library):
        """The clips' notifies flattened: clip index (M,), clip time (M,), names (M,)."""
        rows = [(c.index, t, name) for c in self.infos
                for t, name in getattr(library.clips.get(c.name), "notifies", ())]
        return (frozen([r[0] for r in rows], np.int64), frozen([r[1] for r in rows]),
                tuple(r[2] for r in rows))

    def _tables(self):
        """Per clip, the numbers the playback kernels read (columns `kernels.playback.C_*`),
        and every clip's foot plants in one array (C_DOWNS_AT .. + C_DOWNS_N)."""
        table = np.zeros((len(self.infos), KP.C_COLUMNS))
        downs, at = [], 0
        for c in self.infos:
            row = table[c.index]
            row[KP.C_FRAME_TIME], row[KP.C_DURATION] = c.frame_time, c.duration
            row[KP.C_CYCLE_BEGIN], row[KP.C_CYCLE_END] = c.cycle
            row[KP.C_SEAMLESS], row[KP.C_LOCOMOTION] = c.seamless, c.locomotion
            row[KP.C_LOOPABLE] = c.loopable
            for k, mark in enumerate(KP.MARKS):
                row[KP.C_BEGIN + k] = c.blend[mark]
            if c.phase_keys is not None:
                row[KP.C_HAS_PHASE] = 1.0
                row[KP.C_R0:KP.C_R1 + 1] = c.phase_keys
            row[KP.C_DIRECTION] = c.direction
            row[KP.C_DOWNS_AT], row[KP.C_DOWNS_N] = at, len(c.downs)
            downs.extend(c.downs)
            at += len(c.downs)
        return frozen(table), frozen(np.asarray(downs, np.float64).reshape(-1))

    def sources(self, machine):
        """{state name: BlendSource} of a machine's blend-space states that this library can
        play, built once per distinct set of blend states and shared."""
        from .blend_state import build_sources
        key = tuple((n, s.blend) for n, s in machine.states.items() if s.blend is not None)
        if key not in self._sources:
            self._sources[key] = build_sources(machine, self, self.library_ref())
        return self._sources[key]

    @staticmethod
    def _entry(index, lc):
        clip, ann = lc.clip, lc.ann
        dt, F = clip.frame_time, clip.num_frames
        duration = clip.duration
        if _whole_clip_loop(lc):
            b, e, seamless, whole = 0.0, duration, True, True
        else:
            b, e = (min(max(float(t), 0.0), duration) for t in ann.cycle[:2])
            # a start or stop plays once through its stride: its entry is never folded into it
            seamless = bool(ann.cycle[2] < SEAMLESS_M and e > b and lc.role not in DISTANCE_MATCHED)
            whole = False
        fb, fe = int(round(b / dt)), int(round(e / dt))
        # a turn on the spot keeps its own (smooth) facing: the heading turns with the body
        period = (e - b) if (ann.locomotion and e > b) else dt if \
            lc.role in TURN_IN_PLACE_ROLES else 1.0
        root = connection.motion_root(lc.traj_pos, lc.traj_yaw, dt, period, whole)
        rot, pos = connection.relative_postures(clip, root, body_root(clip.skeleton))
        speed, turn, direction = _travel(root, fb, fe, dt)
        direction = direction if speed > 0.2 else 0.0   # a shuffle on the spot has none
        blend = {k: min(max(float(v), 0.0), duration) for k, v in ann.blend.items()}
        info = ClipInfo(index, lc.name, lc.role, dt, F, (b, e), seamless, blend,
                        _phase_keys(ann), frozen(_downs(ann.contacts, dt)),
                        frozen(ann.contacts, bool), speed, turn, direction, bool(ann.locomotion),
                        bool(getattr(lc, "loopable", True)))
        return info, rot, pos, root

    @staticmethod
    def feet_of(lc):
        return lc.ann.feet["left"][0], lc.ann.feet["right"][0]

    # ---------------------------------------------------------------- lookups
    def find(self, name_or_role, field="clip"):
        """Clip index of a clip name or a role; LocomotionError naming `field` otherwise."""
        text(name_or_role, field, "a clip name or role")
        if name_or_role in self.index:
            return self.index[name_or_role]
        if name_or_role in self.roles:
            return self.index[self.roles[name_or_role]]
        raise LocomotionError(field, f"no clip or role {name_or_role!r} in the library (roles: "
                              f"{', '.join(self.roles) or 'none'})")

    def by_role(self, role):
        name = self.roles.get(role)
        return None if name is None else self.index[name]

    @property
    def fastest_speed(self):
        return max(c.speed for c in self.infos)

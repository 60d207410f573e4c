"""Synchronised motion interpolation: K cycles played on one shared phase, postures blended
N-way, the root integrated from the blended per-step motion.

Per step and character (all of it jitted over N characters, see kernels/blend.py):
1. the phase advances by dt of the *blended* timing (each segment lasts the weighted mean of
   the clips' durations of it), so the blended key times are the weighted key times;
2. each clip's local time is the phase mapped through its knots (key times or DTW warp);
3. the ground root moves by the weighted mean of the clips' per-step displacement and yaw
   change, each taken in that clip's own facing frame: weights may change every step and the
   root never jumps (absolute positions are never blended);
4. each clip is sampled at its local time, its hips expressed against its own ground
   trajectory (height and tilt relative to the facing frame); the postures blend by the
   log-map mean; the blended hips are placed on the integrated root.

`BlendSet` is shared and immutable (the packed cycles); `BlendState` is per-character buffers.
"""
import numpy as np

from ..errors import LocomotionError
from ..io.bvh import body_root
from ..kernels.blend import advance_into, clip_times_into, pose_into
from ..model import frozen
from .blend_space import BlendSpace
from .cycles import (close_seam, free_cycle, key_cycle, relative_frames, stance_phases, stride_row,
                     sync_events, unrolled)


class BlendState:
    """Per-character buffers for N characters blending K clips of J joints.

    phase (N,), times (N, K) local clip times, root_pos (N, 3) ground root, root_yaw (N,),
    rot (N, J, 4) / pos (N, J, 3) the blended local pose with the root placed in the world
    (joint 0 carries the ground root when the skeleton has dummy joints above the hips),
    contacts (N, 2) bool (left, right)."""

    def __init__(self, n, K, J):
        self.phase = np.zeros(n)
        self.times = np.zeros((n, K))
        self.prev_times = np.zeros((n, K))
        self.wrap = np.zeros((n, K), dtype=np.bool_)
        self.root_pos = np.zeros((n, 3))
        self.root_yaw = np.zeros(n)
        self.rot = np.zeros((n, J, 4))
        self.pos = np.zeros((n, J, 3))
        self.contacts = np.zeros((n, 2), dtype=np.bool_)
        self.clip_rot = np.zeros((n, K, J, 4))
        self.clip_pos = np.zeros((n, K, J, 3))
        self.clip_rot[..., 0] = 1.0


class BlendSet:
    """K cycles packed for synchronised playback (see `from_library` to build one)."""

    def __init__(self, cycles):
        if not cycles:
            raise LocomotionError("clips", "a blend needs at least one clip")
        self.cycles = tuple(cycles)
        self.names = tuple(c.name for c in cycles)
        self.skeleton = cycles[0].source.clip.skeleton
        for c in cycles[1:]:
            why = self.skeleton.same_topology(c.source.clip.skeleton)
            if why:
                raise LocomotionError(c.name, f"does not share {self.names[0]}'s skeleton: {why}")
        self.body_root = body_root(self.skeleton)
        lengths = {len(c.knots) for c in cycles if c.knots is not None}
        if len(lengths) > 1:
            raise LocomotionError("clips", "synchronised cycles need the same number of knots")
        M = lengths.pop() - 1 if lengths else 1
        self.knot_u = frozen(np.arange(M + 1, dtype=np.float64))
        self.knot_t = frozen([c.knots if c.knots is not None else np.zeros(M + 1) for c in cycles])
        self.synced = frozen([c.knots is not None for c in cycles], np.bool_)
        self.span_begin = frozen([c.span[0] for c in cycles])
        self.span_end = frozen([c.span[1] for c in cycles])
        self.stance = frozen(self._stances(M))
        left, right = cycles[0].source.ann.feet["left"][0], cycles[0].source.ann.feet["right"][0]
        self.feet = (int(left), int(right))
        self._pack()

    def _stances(self, M):
        """Stance intervals (K, 2, 2) in phase, starts unwrapped to the nearest of the first
        known one's, so that weighted means of them never average across the wrap."""
        st = np.array([stance_phases(c) for c in self.cycles])
        known = st[:, 0, 1] >= 0
        if known.any():
            ref = st[np.argmax(known), :, 0]
            st[known, :, 0] = ref + np.mod(st[known, :, 0] - ref + 0.5 * M, M) - 0.5 * M
        return st

    def _pack(self):
        """All cycles' frames in one array each (rows first[k] .. first[k] + count[k] - 1)."""
        rots, poss, trajs, labels, first, count, t0, ft = [], [], [], [], [], [], [], []
        row = 0
        for c in self.cycles:
            lc = c.source
            dt = lc.clip.frame_time
            f0 = max(int(np.floor(c.span[0] / dt + 1e-9)), 0)
            f1 = min(int(np.ceil(c.span[1] / dt - 1e-9)), lc.clip.num_frames - 1)
            n = max(f1 - f0 + 1, 2)
            rot, pos = relative_frames(lc, f0, n)
            times = (f0 + np.arange(n)) * dt
            if c.period > dt:
                close_seam(rot, pos, times, c.span[0], c.span[1])
            rows = np.clip(np.arange(f0, f0 + n), 0, lc.clip.num_frames - 1)
            trajs.append(np.column_stack([lc.traj_pos[rows, 0], lc.traj_pos[rows, 2],
                                          lc.traj_yaw[rows]]))
            labels.append(np.asarray(lc.ann.contacts, dtype=np.float64)[rows])
            rots.append(rot)
            poss.append(pos)
            first.append(row)
            count.append(n)
            t0.append(f0 * dt)
            ft.append(dt)
            row += n
        self.frames_rot, self.frames_pos = frozen(np.concatenate(rots)), frozen(np.concatenate(poss))
        self.traj, self.labels = frozen(np.concatenate(trajs)), frozen(np.concatenate(labels))
        self.first, self.count = frozen(first, np.int64), frozen(count, np.int64)
        self.t0, self.frame_time = frozen(t0), frozen(ft)

    @classmethod
    def from_library(cls, clips, sync="auto", align="keys", free_idle=True):
        """Cycles of LibraryClips (a sequence, or a {name: LibraryClip} mapping).

        sync: "auto" | "all" | "downs", which key events to synchronise (cycles.py).
        align: "keys" (piecewise-linear through the key times) or "dtw", or one of those per
        clip: DTW aligns a clip to the first clip aligned by keys (dtw.py). free_idle: a
        stationary clip without strides (idle) plays free-running instead of being an error."""
        items = list(clips.items()) if hasattr(clips, "items") else [(c.name, c) for c in clips]
        modes = [align] * len(items) if isinstance(align, str) else list(align)
        if len(modes) != len(items) or any(m not in ("keys", "dtw") for m in modes):
            raise LocomotionError("align", "want 'keys' or 'dtw', or one of those per clip")
        keyed = [(n, c) for (n, c), m in zip(items, modes) if m == "keys" and stride_row(c) is not None]
        events = sync_events([stride_row(c) for _, c in keyed], sync)
        cycles, sources = [], []
        for (name, lc), mode in zip(items, modes):
            src = unrolled(lc) if getattr(lc.ann, "loop", False) else lc
            sources.append((name, src))
            if mode == "dtw":
                cycles.append(None)
            elif stride_row(lc) is None and free_idle and not lc.ann.locomotion:
                cycles.append(free_cycle(name, src, lc.clip.duration))
            else:
                cycles.append(key_cycle(name, src, events))
        if "dtw" in modes:
            from .dtw import align_cycles
            cycles = align_cycles(cycles, sources)
        return cls(cycles)

    # ------------------------------------------------------------ per-character playback
    def new_state(self, n=1, weights=None, root_pos=None, root_yaw=None):
        """Buffers for n characters at phase 0 (free clips at their span start), posed."""
        K, J = len(self.cycles), self.skeleton.num_joints
        s = BlendState(n, K, J)
        s.times[:] = self.span_begin
        if root_pos is not None:
            s.root_pos[:] = root_pos
        if root_yaw is not None:
            s.root_yaw[:] = root_yaw
        w = self.check_weights(np.ones((n, K)) if weights is None else weights, n)
        clip_times_into(s.times, s.wrap, s.phase, self.knot_u, self.knot_t, self.synced,
                        self.span_begin, self.span_end, 0.0)
        self.pose_checked(s, w)
        return s

    def check_weights(self, weights, n):
        """Weights as a contiguous (n, K) float64 array (a (K,) row serves every character)."""
        w = np.asarray(weights, np.float64)
        if w.shape not in ((len(self.names),), (n, len(self.names))):
            raise LocomotionError("weights", f"shape {w.shape}, want ({len(self.names)},) or "
                                             f"({n}, {len(self.names)}) for {', '.join(self.names)}")
        # a writeable copy, as the runtime's weights are: the kernels compile for one flag
        w = np.broadcast_to(w, (n, len(self.names))).copy()
        if not np.isfinite(w).all() or (w < 0).any():
            raise LocomotionError("weights", "weights must be finite and >= 0")
        return w

    def step(self, state, weights, dt):
        """Advance every character of `state` by dt seconds with weights (N, K) (or (K,) for
        all), which may differ from the previous step's; poses, root and contacts update."""
        w = self.check_weights(weights, state.phase.shape[0])
        self.advance_checked(state, w, float(dt))
        self.pose_checked(state, w)

    def advance(self, state, weights, dt):
        """Only the timing and root part of `step`: phase, clip times, root_pos / root_yaw.
        A caller that places the root itself overwrites those, then calls `pose`."""
        self.advance_checked(state, self.check_weights(weights, state.phase.shape[0]), float(dt))

    def pose(self, state, weights):
        """Only the posture part of `step`: sample, blend, place on state.root_*, contacts."""
        self.pose_checked(state, self.check_weights(weights, state.phase.shape[0]))

    def warm_up(self):
        """Compile (or load from the cache) every kernel once, so none compiles mid-frame."""
        s = self.new_state(1)
        self.step(s, np.ones(len(self.names)), 1.0 / 60.0)

    def advance_checked(self, state, w, dt, from_zero=False):
        """`advance` with weights already checked: (n, K) contiguous float64, finite, >= 0
        (what `check_weights` returns); for callers that step every frame. from_zero: the
        root starts at the origin (root_pos / root_yaw then hold the step alone)."""
        advance_into(state.phase, state.times, state.prev_times, state.wrap, state.root_pos,
                     state.root_yaw, w, self.knot_u, self.knot_t, self.synced, self.span_begin,
                     self.span_end, self.traj, self.first, self.count, self.t0, self.frame_time,
                     dt, from_zero)

    def pose_checked(self, s, w, from_zero=False):
        """`pose` with weights already checked (see `advance_checked`); from_zero: placed on
        the origin (root_pos / root_yaw zeroed first), motion-root relative."""
        pose_into(s.rot, s.pos, s.clip_rot, s.clip_pos, s.contacts, s.root_pos, s.root_yaw,
                  s.phase, s.times, w, self.frames_rot, self.frames_pos, self.first, self.count,
                  self.t0, self.frame_time, self.body_root, self.knot_u, self.stance,
                  self.labels, from_zero)

    # ------------------------------------------------------------ what a blend produces
    def knot_times(self, weights):
        """(M + 1,) seconds from phase 0 at which a blend with these constant weights reaches
        each knot: the weighted mean of the synchronised clips' segment durations, summed."""
        w = np.where(self.synced, self.check_weights(weights, 1)[0], 0.0)
        if w.sum() <= 0:
            raise LocomotionError("weights", "no weight on a synchronised clip")
        seg = (w / w.sum()) @ np.diff(np.asarray(self.knot_t), axis=1)
        return np.concatenate([[0.0], np.cumsum(seg)])

    def cycle_summary(self):
        """Per cycle: duration (K,) s, displacement (K, 2) (left, forward) m in the facing frame
        at the span start, turn (K,) rad, synchronised (K,) — what a BlendSpace needs."""
        disp, turn = [], []
        for c in self.cycles:
            lc, dt = c.source, c.source.clip.frame_time
            f = np.arange(lc.clip.num_frames) * dt
            x0, z0, y0 = (np.interp(c.span[0], f, a) for a in (lc.traj_pos[:, 0], lc.traj_pos[:, 2], lc.traj_yaw))
            x1, z1, y1 = (np.interp(c.span[1], f, a) for a in (lc.traj_pos[:, 0], lc.traj_pos[:, 2], lc.traj_yaw))
            dx, dz = x1 - x0, z1 - z0
            disp.append((dx * np.cos(y0) - dz * np.sin(y0), dx * np.sin(y0) + dz * np.cos(y0)))
            turn.append(y1 - y0)
        return (self.span_end - self.span_begin, np.array(disp), np.array(turn),
                np.asarray(self.synced))

    def blend_space(self, axes=("speed",)):
        """A BlendSpace over these cycles: weights for a target speed / turn rate / velocity."""
        return BlendSpace(self.names, *self.cycle_summary(), axes=axes)

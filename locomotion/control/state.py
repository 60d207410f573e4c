"""Per-character runtime state of a crowd, as structure of arrays: one row per character, no
per-character Python objects. Everything shared (clips, machine, blend sources) lives in the
ClipStore and the compiled machine; everything here changes per character.

Pose pipeline buffers (leading axis N; J joints): the two slots (clip, time, rate, loop, their
sampled postures), the crossfade weight, the motion root (ground position, yaw, inertialized
ground-velocity offset), the root step, the inertialization offsets, and the posture at each
stage (blend -> rel (offsets added) -> local (placed in the world) -> world (FK)), with the
previous step's rel and world (velocities for inertialization, render interpolation).

Playback columns (see kernels/playback.py): state id and its clock, the user parameters, the pending request
(pend: active, state, clip, settings row, loop; pend_armed), the running fade (fade: active,
duration, elapsed, start weight, loop; fade_curve), the clip queue as a ring per character,
the slot times at the step's start and end (last_times), this step's switch decisions.
"""
import numpy as np

QUEUE_SIZE = 16    # clips a character can have queued at once
# arrays every step writes before it reads them (a snapshot leaves them out): the sampled
# and blended postures
SCRATCH = ("slot_rot", "slot_pos", "blend_rot", "blend_pos")
# pairs of arrays that trade names each step (swap_rel, swap_world)
SWAPPED = (("rel_rot", "prev_rel_rot"), ("rel_pos", "prev_rel_pos"),
           ("world_rot", "prev_world_rot"), ("world_pos", "prev_world_pos"))


def identity(shape):
    """Identity quaternions (..., 4), w x y z."""
    q = np.zeros(shape + (4,))
    q[..., 0] = 1.0
    return q


class CrowdState:
    """Every per-character array of the runtime for n characters of J joints; S blend sources
    of at most K members each (S = 0: one unused column); P user parameters (at least 1); L
    pose layers (L = 0: one unused column)."""

    def __init__(self, n, J, S=0, K=1, P=1, L=0):
        self.n = n
        # slots and root
        self.slot_clip = np.full((n, 2), -1, np.int64)
        self.slot_time = np.zeros((n, 2))
        self.slot_rate = np.ones((n, 2))
        self.slot_loop = np.zeros((n, 2), np.uint8)
        self.weight = np.zeros(n)
        self.weight_mid = np.zeros(n)
        self.root_pos = np.zeros((n, 3))
        self.root_yaw = np.zeros(n)
        self.prev_root_pos = np.zeros((n, 3))       # where the last step started
        self.prev_root_yaw = np.zeros(n)
        self.hidden_step = np.zeros((n, 2))         # the last step (x, z) a teleport cleared
        self.play_rate = np.ones(n)                 # scales clip time and root motion
        # analog speed (kernels/stride.py): the magnitude and run springs (columns A_*; the
        # magnitude starts at 1), this step's slot rate factors (cadence x play rate) and
        # stride factor
        self.analog = np.zeros((n, 5))
        self.analog[:, 0] = 1.0
        self.cadence = np.ones((n, 2))
        self.stride = np.ones(n)
        self.wall = np.zeros((n, 4))                # a correction's normal (x, z; 0: none), point
        self.root_off = np.zeros((n, 2))
        self.root_off_vel = np.zeros((n, 2))
        self.halflife = np.full(n, 0.08)
        self.heading_step = np.full(n, np.nan)
        self.heading_rate = np.zeros(n)
        self.warp, self.warp_vel = np.zeros(n), np.zeros(n)   # orientation warp (rad), rate
        self.turn_scale = np.ones(n)        # a clip-steered state's share of its clip's turn
        self.delta = np.zeros((n, 3))
        self.last_delta = np.zeros((n, 3))
        # postures
        self.slot_rot, self.slot_pos = identity((n, 2, J)), np.zeros((n, 2, J, 3))
        self.blend_rot, self.blend_pos = identity((n, J)), np.zeros((n, J, 3))
        self.off_rot, self.off_rot_vel = np.zeros((n, J, 3)), np.zeros((n, J, 3))
        self.off_pos, self.off_pos_vel = np.zeros((n, J, 3)), np.zeros((n, J, 3))
        self.rel_rot, self.rel_pos = identity((n, J)), np.zeros((n, J, 3))
        self.prev_rel_rot, self.prev_rel_pos = identity((n, J)), np.zeros((n, J, 3))
        self.local_rot, self.local_pos = identity((n, J)), np.zeros((n, J, 3))
        self.world_rot, self.world_pos = identity((n, J)), np.zeros((n, J, 3))
        self.prev_world_rot, self.prev_world_pos = identity((n, J)), np.zeros((n, J, 3))
        # playback
        self.state = np.zeros(n, np.int64)
        self.time_in_state = np.zeros(n)
        self.resume = np.zeros(n, np.int64)
        self.pend = np.zeros((n, 5), np.int64)
        self.pend_armed = np.zeros(n, np.int64)
        self.queue = np.zeros((n, QUEUE_SIZE), np.int64)
        self.queue_head = np.zeros(n, np.int64)
        self.queue_len = np.zeros(n, np.int64)
        self.fade = np.zeros((n, 5))
        self.fade_curve = np.zeros(n, np.int64)
        self.last_times = np.zeros((n, 2, 2))
        # distance matching (kernels/travel.py): per slot, the clip path travelled, the clip
        # it counts for (-1: none) and the slot time it was left at
        self.slot_travel = np.zeros((n, 2))
        self.travel_clip = np.full((n, 2), -1, np.int64)
        self.travel_time = np.zeros((n, 2))
        self.conds = np.zeros(n, np.int64)
        # the game's parameters (machine "parameters", as floats; triggers 1 until consumed)
        self.params = np.zeros((n, P))
        self.latch = np.zeros(n, np.int64)       # a trigger's request waits for its sync
        self.cut = np.zeros(n, np.int64)         # play: the queued clip starts next step
        self.cancel = np.zeros(n, np.int64)      # cancel: asked for, done next step
        self.play_fade = np.zeros(n)             # seconds of the last play's fade
        # this step's decisions and events
        self.go = np.zeros(n, np.int64)
        self.go_late = np.zeros(n)
        self.go_entry = np.zeros(n)
        self.prep = np.full(n, -1, np.int64)
        self.rec = np.zeros(n, np.int64)
        self.enter_src = np.full(n, -1, np.int64)
        self.changed = np.zeros(n, np.uint8)
        self.prev_state = np.zeros(n, np.int64)
        # the transition running (events): active, from state, to state, mode
        self.transition = np.zeros((n, 4), np.int64)
        # blend sources: weights per character (rows of members), blended contact labels
        self.src_w = np.zeros((n, max(S, 1), K))
        self.src_contacts = np.zeros((n, max(S, 1), 2), np.bool_)
        # pose layers (kernels/layers.py): clip (-1 off), time, fade, fade rate, weight, loop
        L = max(L, 1)
        self.layer_clip = np.full((n, L), -1, np.int64)
        self.layer_time = np.zeros((n, L))
        self.layer_fade = np.zeros((n, L))
        self.layer_fade_rate = np.zeros((n, L))
        self.layer_weight = np.ones((n, L))
        self.layer_loop = np.ones((n, L), np.uint8)
        # look-at (kernels/layers.py): target, wanted and eased weight, eased gaze angles
        self.look_target = np.zeros((n, 3))
        self.look_goal = np.zeros(n)
        self.look_w = np.zeros(n)
        self.look_w_vel = np.zeros(n)
        self.look_ang = np.zeros((n, 2))
        self.look_ang_vel = np.zeros((n, 2))
        self.look_raw = np.zeros(n)
        # lean into turns (kernels/lean.py): roll (rad, + to the left) and its rate
        self.lean = np.zeros(n)
        self.lean_vel = np.zeros(n)
        # input of the step and contacts
        self.move = np.zeros((n, 2))
        self.run = np.zeros(n, np.bool_)
        self.facing = np.full(n, np.nan)
        self.labels = np.zeros((n, 2), np.bool_)       # contact labels of the clip shown most
        self.contacts = np.zeros((n, 2), np.bool_)     # reported: the locked feet, or labels
        self.planted = np.zeros((n, 2), np.bool_)      # newly in contact this step

    def arrays(self):
        """(name, array) of every per-character array."""
        return [(k, v) for k, v in vars(self).items() if isinstance(v, np.ndarray)]

    @property
    def nbytes(self):
        return sum(a.nbytes for _, a in self.arrays())

    def swap_rel(self):
        """This step's rel posture becomes the previous one (no copy: the next stage writes
        every row of the other buffer)."""
        self.prev_rel_rot, self.rel_rot = self.rel_rot, self.prev_rel_rot
        self.prev_rel_pos, self.rel_pos = self.rel_pos, self.prev_rel_pos

    def swap_world(self):
        self.prev_world_rot, self.world_rot = self.world_rot, self.prev_world_rot
        self.prev_world_pos, self.world_pos = self.world_pos, self.prev_world_pos

"""What every demo mode shares: the Mode interface the App drives, the Scene a mode hands the
renderer, render interpolation of joint positions between fixed steps, the debug overlays
(root trail, foot contacts, velocity and heading arrows), the looping clip clock of the two
playback modes (ClipPlayer), a Controller's character (ControllerMode), and small helpers
(postures placed at the origin, a weight slider driven by keys or a left-drag).

A mode is driven by the App in this order: `enter()` when it becomes active,
`handle_event(e)` for each pygame event the App does not consume itself, `update(dt)` once per
fixed 60 Hz step, `end_frame(n)` once per frame after its n steps, `scene(alpha)` once per
rendered frame (alpha in [0, 1] is how far the frame lies between the last two steps),
`hud_lines()` for its HUD block, and `leave()` when another mode takes over. `state` and `clips` feed
the common HUD lines (state, active clips and weights).
"""
from collections import deque
from dataclasses import dataclass

import numpy as np
import pygame

from ... import quat
from ...kernels.fk import fk_into
from ...model.pose import Pose
from ...render import Bodies
from ..input import LeftDrag

TRAIL_POINTS = 240        # root trail length: 4 s at 60 Hz
FRONT_VIEW_YAW = np.pi - 0.5   # camera in front of a +Z-facing character, a little to its right


@dataclass
class Scene:
    """What one frame shows: bodies (render.Bodies), the ground point the camera follows, the
    heading it eases behind (None: keep the user's orbit), `markers(draw)` drawn always
    (interaction handles), `debug(draw)` drawn with the F1 overlays."""
    bodies: list
    focus: np.ndarray
    heading: object = None
    markers: object = None
    debug: object = None


class Mode:
    name = "mode"
    keys = ()            # help lines for this mode's own controls
    view_yaw = None      # the camera yaw set on entering (None: the camera keeps its own)

    def __init__(self, app):
        self.app = app
        self.skeleton = app.skeleton
        self.figure = app.figure
        self._prev = self._curr = None
        self.trail = deque(maxlen=TRAIL_POINTS)
        self.velocity = np.zeros(3)

    # -- the interface the App drives ------------------------------------------------------
    def enter(self):
        if self.view_yaw is not None:
            self.app.camera.yaw = self.view_yaw

    def leave(self):
        """Undo what `enter` changed outside the mode (the camera, the renderer)."""

    def handle_event(self, event):
        """True when the event was used."""
        return False

    def update(self, dt):
        pass

    def end_frame(self, steps):
        """The frame's fixed steps are done (`steps` of them, 0 when the display is faster
        than the simulation): per-frame bookkeeping such as profiler sums."""

    def scene(self, alpha):
        raise NotImplementedError

    def hud_lines(self):
        """Lines of this mode's HUD block (bottom-left)."""
        return []

    def panel_lines(self):
        """Lines of a top-right panel (e.g. a clip list to click on); App.panel_row hit-tests it."""
        return []

    @property
    def state(self):
        return "-"

    @property
    def clips(self):
        """[(clip name, weight)] shown in the HUD."""
        return []

    def body(self, positions, colour=None):
        """One character of this skeleton at world joint positions (J, 3)."""
        return Bodies(self.figure, positions, colour)

    # -- render interpolation --------------------------------------------------------------
    def publish(self, positions, root=None, dt=None, jump=False):
        """Record one step's world joint positions (J, 3); `root` (3,) is the ground point
        for the trail and velocity (default: the hips projected to the floor). After a jump
        (a new clip, a scrub) the frame is not interpolated from the old posture."""
        positions = np.array(positions, np.float64)
        self._prev = positions if (self._curr is None or jump) else self._curr
        self._curr = positions
        ground = self.ground_point(positions) if root is None else np.asarray(root, np.float64)
        if self.trail and dt and not jump:
            self.velocity = (ground - self.trail[-1]) / dt
        self.trail.append(ground.copy())

    def reset_motion(self):
        """Forget the previous step, the trail and the velocity (after a jump or restart)."""
        self._prev = self._curr
        self.trail.clear()
        self.velocity = np.zeros(3)

    def positions(self, alpha):
        """Joint positions between the last two steps (the App renders between steps)."""
        if self._prev is None:
            return self._curr
        return self._prev + (self._curr - self._prev) * float(alpha)

    def ground_point(self, positions):
        return positions[self.app.body_root] * (1.0, 0.0, 1.0)

    # -- debug overlays --------------------------------------------------------------------
    def contact_flags(self):
        """(left, right) feet in contact now, or None; modes that know contacts override."""
        return None

    def contact_points(self, positions):
        """World positions (K, 3) of the feet in contact now."""
        on = self.contact_flags()
        if on is None:
            return np.zeros((0, 3))
        return positions[np.asarray(self.app.feet)[np.asarray(on, bool)]]

    def draw_debug(self, draw, positions, heading=None):
        draw.root_trail(list(self.trail))
        draw.contacts(self.contact_points(positions))
        ground = self.ground_point(positions)
        draw.velocity(ground, self.velocity)
        if heading is not None:
            draw.heading(ground, heading)


class ClipPlayer(Mode):
    """A mode that plays one library clip at a time on a looping clock: `names` (the
    library's clips; the walk shows first), `index`, `time`, `paused`. A subclass poses the
    clip at `time` in `_pose(dt, jump)`, publishing the world joint positions."""

    def __init__(self, app):
        super().__init__(app)
        self.names = list(app.library.clips)
        walk = app.library.roles.get("walk")
        self.index = self.names.index(walk) if walk in self.names else 0
        self.time, self.paused = 0.0, False

    @property
    def library_clip(self):
        return self.app.library.clips[self.names[self.index]]

    @property
    def clip(self):
        return self.library_clip.clip

    @property
    def duration(self):
        return (self.clip.num_frames - 1) * self.clip.frame_time

    def next_clip(self, step):
        """The clip `step` places on in the list (wrapping round), from its start."""
        self.index = (self.index + step) % len(self.names)
        self.time = 0.0

    def _pose(self, dt=None, jump=False):
        raise NotImplementedError

    def update(self, dt):
        if self.paused:
            return
        self.time += dt
        if self.time > self.duration:       # loop: start over where the clip starts
            self.time = 0.0
            self.reset_motion()
            self._pose(jump=True)
            return
        self._pose(dt)

    @property
    def state(self):
        return "paused" if self.paused else "playing"

    @property
    def clips(self):
        return [(self.names[self.index], 1.0)]


class ControllerMode(Mode):
    """A mode whose character is a locomotion Controller's (`self.controller`, made by the
    subclass): each step publishes its pose, frames show its render pose between steps, and
    the HUD its state and active clips. `ground` is the floor it walks on (None: flat);
    `set_ground` changes it (the subclass's `make_controller` builds a controller on it)."""
    ground = None

    def make_controller(self):
        raise NotImplementedError

    def set_ground(self, fn):
        """Walk on another floor (a ground function, None: flat): the controller is made
        anew on it and carries on from where the character stands."""
        old = self.controller
        self.ground = fn
        self.controller = self.make_controller()
        self.controller.reset(old.root_position, old.heading)
        self.reset_motion()
        self.publish_step(jump=True)

    def ground_point(self, positions):
        """The hips over the ground: at the controller's followed ground height."""
        return positions[self.app.body_root] * (1.0, 0.0, 1.0) + (
            0.0, float(self.controller.root_position[1]), 0.0)

    def publish_step(self, dt=None, jump=False):
        c = self.controller
        self.publish(c.pose.positions, c.root_position, dt, jump)

    def restart(self):
        """The controller starts over at the origin."""
        self.controller.reset()
        self.reset_motion()
        self.publish_step(jump=True)

    def scene(self, alpha):
        c = self.controller
        pos = c.render_pose(alpha).positions
        debug = lambda draw: self.draw_debug(draw, pos, c.heading)  # noqa: E731
        return Scene([self.body(pos)], self.ground_point(pos), c.heading, None, debug)

    def contact_flags(self):
        return self.controller.contacts

    @property
    def state(self):
        return self.controller.state

    @property
    def clips(self):
        return [(name, w) for name, _, w in self.controller.active_clips]


def placed_pose(library_clip, t, heading=0.0, at=(0.0, 0.0, 0.0)):
    """The clip's posture at time t moved on the floor so its ground trajectory point stands at
    `at` facing `heading` (a rigid horizontal move of joint 0, which carries the whole body)."""
    clip = library_clip.clip
    pose = Pose.from_clip(clip, t)
    f = np.clip(t / clip.frame_time, 0, clip.num_frames - 1)
    frames = np.arange(clip.num_frames)
    ground = np.array([np.interp(f, frames, library_clip.traj_pos[:, k]) for k in range(3)])
    ground[1] = 0.0
    yaw = float(np.interp(f, frames, library_clip.traj_yaw))
    turn = quat.from_yaw(heading - yaw)
    pose.rotations[0] = quat.mul(turn, pose.rotations[0])
    pose.translations[0] = quat.rotate(turn, pose.translations[0] - ground) + np.asarray(at, float)
    return pose


class WorldFK:
    """World joint positions of local poses with preallocated buffers (one character)."""

    def __init__(self, skeleton):
        J = skeleton.num_joints
        self.parents = np.ascontiguousarray(skeleton.parents)
        self.rot, self.pos = np.empty((1, J, 4)), np.empty((1, J, 3))

    def __call__(self, rot_ls, pos_ls):
        fk_into(self.rot, self.pos, np.ascontiguousarray(rot_ls).reshape(1, -1, 4),
                np.ascontiguousarray(pos_ls).reshape(1, -1, 3), self.parents)
        return self.pos[0].copy()


class Slider:
    """A weight in [0, 1] set by a left-drag across the window (the weight is the mouse's x
    fraction of the width) or nudged by holding ←/→ (half the range per second)."""

    def __init__(self, value=0.5, rate=0.5):
        self.value, self.rate = float(value), float(rate)
        self.drag = LeftDrag()

    def handle_event(self, event, width):
        phase = self.drag.phase(event)
        if phase in ("press", "move"):
            self._set_from(event.pos, width)
        return phase is not None

    def _set_from(self, pos, width):
        self.value = float(np.clip(pos[0] / max(width - 1, 1), 0.0, 1.0))

    def update(self, held, dt):
        step = ((pygame.K_RIGHT in held) - (pygame.K_LEFT in held)) * self.rate * dt
        self.value = float(np.clip(self.value + step, 0.0, 1.0))

    def bar(self, left, right, width=20):
        k = int(round(self.value * width))
        return f"{left} [{'#' * k}{'-' * (width - k)}] {right}  w = {self.value:.2f}"


def ghost_colour(k):
    """Greyish colours for reference figures drawn next to the main one."""
    return np.array([[0.62, 0.64, 0.70], [0.55, 0.60, 0.52]][k % 2])

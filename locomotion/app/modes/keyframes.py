"""Keyframe playback: a clip reduced to keys every `spacing` seconds and played back by
interpolation (linear slerp/lerp, or the C1 Catmull-Rom spline), with the full clip as a grey
ghost beside it so the interpolation error shows. Markers on the floor are the keys."""
import numpy as np
import pygame

from ...model.keyframes import Keyframes
from ...model.pose import Pose
from .base import FRONT_VIEW_YAW, ClipPlayer, Scene, WorldFK, ghost_colour

SPACINGS = (0.1, 0.2, 0.3, 0.5, 0.8, 1.2)
KEY_COLOUR = (0.95, 0.75, 0.20)
GHOST_OFFSET = np.array([1.0, 0.0, 0.0])   # the ghost walks on the keyed figure's left


class KeyframePlayback(ClipPlayer):
    name = "keyframes"
    keys = ("Left/Right  previous / next clip    Up/Down  more / fewer keys",
            "K  linear / smooth (Catmull-Rom) interpolation",
            "G  ghost of the full clip    Space  pause")
    view_yaw = FRONT_VIEW_YAW   # from the front: the ghost shows beside the figure

    def __init__(self, app):
        super().__init__(app)
        self.spacing_index, self.smooth, self.ghost = 2, False, True
        self._fk = WorldFK(self.skeleton)
        self._ghost_fk = WorldFK(self.skeleton)
        self.build()

    @property
    def spacing(self):
        return SPACINGS[self.spacing_index]

    def key_times(self):
        """Keys every `spacing` seconds from 0, the clip's last frame always a key."""
        times = np.arange(0.0, self.duration - 1e-6, self.spacing)
        return np.append(times, self.duration)

    def build(self):
        times = self.key_times()
        self.keyframes = Keyframes.from_poses([(t, Pose.from_clip(self.clip, t)) for t in times],
                                              smooth=self.smooth)
        kf, hips = self.keyframes, self.app.body_root
        self.key_ground = np.array([self._fk(kf.rotations[k], kf.translations[k])[hips]
                                    for k in range(len(times))]) * (1, 0, 1)
        self.time = min(self.time, self.duration)
        self.reset_motion()
        self._pose(jump=True)

    def _pose(self, dt=None, jump=False):
        pose = self.keyframes.sample(self.time)
        self.publish(self._fk(pose.rotations, pose.translations), dt=dt, jump=jump)
        raw = Pose.from_clip(self.clip, self.time)
        self.ghost_positions = self._ghost_fk(raw.rotations, raw.translations) + GHOST_OFFSET

    def handle_event(self, event):
        if event.type != pygame.KEYDOWN:
            return False
        k = event.key
        if k in (pygame.K_LEFT, pygame.K_RIGHT):
            self.next_clip(1 if k == pygame.K_RIGHT else -1)
        elif k in (pygame.K_UP, pygame.K_DOWN):
            step = -1 if k == pygame.K_UP else 1      # up: more keys (a shorter spacing)
            self.spacing_index = int(np.clip(self.spacing_index + step, 0, len(SPACINGS) - 1))
        elif k == pygame.K_k:
            self.smooth = not self.smooth
        elif k == pygame.K_g:
            self.ghost = not self.ghost
            return True
        elif k == pygame.K_SPACE:
            self.paused = not self.paused
            return True
        else:
            return False
        self.build()
        return True

    def scene(self, alpha):
        pos = self.positions(alpha)
        bodies = [self.body(pos)]
        if self.ghost:
            bodies.append(self.body(self.ghost_positions, ghost_colour(0)))
        keys = self.key_ground + (0, 0.02, 0)
        markers = lambda draw: draw.spheres(keys, KEY_COLOUR, 0.03)  # noqa: E731
        debug = lambda draw: self.draw_debug(draw, pos)  # noqa: E731
        return Scene(bodies, self.ground_point(pos), None, markers, debug)

    def current_key(self):
        return int(np.searchsorted(self.keyframes.times, self.time, side="right")) - 1

    def hud_lines(self):
        return [f"{self.keyframes.num_keys} keys every {self.spacing:.1f} s   "
                f"{'smooth (Catmull-Rom)' if self.smooth else 'linear'}   key {self.current_key()}",
                f"t {self.time:.2f} / {self.duration:.2f} s"
                + ("   ghost: full clip" if self.ghost else "")]

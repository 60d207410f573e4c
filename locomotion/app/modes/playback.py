"""Playback of a library clip as recorded (its own root motion): pick the clip with ←/→,
pause with Space, step frames with , and . and scrub by dragging with the left mouse button."""
import numpy as np
import pygame

from ...model.pose import Pose
from ..input import LeftDrag
from .base import ClipPlayer, Scene, WorldFK


class Playback(ClipPlayer):
    name = "playback"
    keys = ("Left/Right  previous / next clip    Space  pause / play",
            ", / .  one frame back / forward    Home  restart",
            "left-drag  scrub (the window's width is the whole clip)")

    def __init__(self, app):
        super().__init__(app)
        self.scrub = LeftDrag()
        self._scrub_from = (0, 0.0)  # (mouse x, clip time) when the scrub began
        self._fk = WorldFK(self.skeleton)
        self._pose(jump=True)

    @property
    def frame(self):
        return int(round(self.time / self.clip.frame_time))

    def _pose(self, dt=None, jump=False):
        pose = Pose.from_clip(self.clip, self.time)
        self.publish(self._fk(pose.rotations, pose.translations), dt=dt, jump=jump)

    def pick(self, step):
        self.next_clip(step)
        self.reset_motion()
        self._pose(jump=True)

    def seek(self, t):
        self.time = float(np.clip(t, 0.0, self.duration))
        self._pose(jump=True)

    def handle_event(self, event):
        if event.type == pygame.KEYDOWN:
            k = event.key
            if k in (pygame.K_LEFT, pygame.K_RIGHT):
                self.pick(1 if k == pygame.K_RIGHT else -1)
            elif k == pygame.K_SPACE:
                self.paused = not self.paused
            elif k in (pygame.K_COMMA, pygame.K_PERIOD):
                self.paused = True
                self.seek((self.frame + (1 if k == pygame.K_PERIOD else -1)) * self.clip.frame_time)
            elif k == pygame.K_HOME:
                self.seek(0.0)
            else:
                return False
            return True
        phase = self.scrub.phase(event)
        if phase == "press":
            self._scrub_from = (event.pos[0], self.time)
        elif phase == "move":
            x0, t0 = self._scrub_from
            self.seek(t0 + (event.pos[0] - x0) / self.app.size[0] * self.duration)
        return phase is not None

    def update(self, dt):
        if not self.scrub.active:           # while scrubbing the mouse sets the time
            super().update(dt)

    def _heading(self):
        lc = self.library_clip
        f = min(self.time / self.clip.frame_time, self.clip.num_frames - 1)
        return float(np.interp(f, np.arange(self.clip.num_frames), lc.traj_yaw))

    def scene(self, alpha):
        pos = self.positions(alpha)
        heading = self._heading()
        debug = lambda draw: self.draw_debug(draw, pos, heading)  # noqa: E731
        return Scene([self.body(pos)], self.ground_point(pos), heading, None, debug)

    def contact_flags(self):
        return self.library_clip.ann.contacts[min(self.frame, self.clip.num_frames - 1)]

    def hud_lines(self):
        lc = self.library_clip
        return [f"clip {self.index + 1}/{len(self.names)}: {lc.name}   role {lc.role or '-'}",
                f"frame {self.frame}/{self.clip.num_frames - 1}   t {self.time:.2f} / "
                f"{self.duration:.2f} s"]

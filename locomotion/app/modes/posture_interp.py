"""Posture interpolation: one posture blended between two others (per joint shortest-arc
slerp, translations lerp) by a weight slider: drag with the left mouse button across the window
or hold ←/→. The two source postures stand beside it in grey."""
import numpy as np
import pygame

from ...model.pose import blend
from .base import FRONT_VIEW_YAW, Mode, Scene, Slider, WorldFK, ghost_colour, placed_pose

SIDE = np.array([1.2, 0.0, 0.0])   # B stands on the blend's left (+X), A on its right


def posture_choices(library):
    """(label, library clip, time) postures: each clip's cycle start and half-cycle."""
    out = []
    for lc in library:
        b, e = lc.ann.cycle[0], lc.ann.cycle[1]
        out.append((f"{lc.name} @ {b:.2f} s", lc, b))
        if e - b > 0.2:
            out.append((f"{lc.name} @ {(b + e) / 2:.2f} s", lc, 0.5 * (b + e)))
    return out


class PostureInterpolation(Mode):
    name = "posture_interp"
    keys = ("left-drag across the window or hold Left/Right  the weight (A at 0, B at 1)",
            "1 / 2  next posture A / B")
    view_yaw = FRONT_VIEW_YAW

    def __init__(self, app):
        super().__init__(app)
        self.choices = posture_choices(app.library)
        labels = [c[0] for c in self.choices]
        walk, run = app.library.roles.get("walk"), app.library.roles.get("run")
        self.a = next((i for i, l in enumerate(labels) if walk and l.startswith(walk + " ")), 0)
        self.b = next((i for i, l in enumerate(labels) if run and l.startswith(run + " ")),
                      min(1, len(labels) - 1))
        if self.b == self.a:
            self.b = (self.a + 1) % len(self.choices)
        self.slider = Slider(0.5)
        self._fk = WorldFK(self.skeleton)
        self.choose()

    def _posture(self, k):
        _, lc, t = self.choices[k]
        return placed_pose(lc, t)

    def choose(self):
        self.pose_a, self.pose_b = self._posture(self.a), self._posture(self.b)
        self.ghost_a = self._fk(self.pose_a.rotations, self.pose_a.translations) - SIDE
        self.ghost_b = self._fk(self.pose_b.rotations, self.pose_b.translations) + SIDE
        self._pose(jump=True)

    def _pose(self, dt=None, jump=False):
        self.pose = blend(self.pose_a, self.pose_b, self.slider.value)
        self.publish(self._fk(self.pose.rotations, self.pose.translations), dt=dt, jump=jump)

    def handle_event(self, event):
        if event.type == pygame.KEYDOWN and event.key in (pygame.K_1, pygame.K_2):
            if event.key == pygame.K_1:
                self.a = (self.a + 1) % len(self.choices)
            else:
                self.b = (self.b + 1) % len(self.choices)
            self.choose()
            return True
        return self.slider.handle_event(event, self.app.size[0])

    def update(self, dt):
        self.slider.update(self.app.input.held, dt)
        self._pose(dt)

    def scene(self, alpha):
        pos = self.positions(alpha)
        bodies = [self.body(pos), self.body(self.ghost_a, ghost_colour(0)),
                  self.body(self.ghost_b, ghost_colour(1))]
        return Scene(bodies, self.ground_point(pos), None, None,
                     lambda draw: self.draw_debug(draw, pos))

    @property
    def state(self):
        return f"w = {self.slider.value:.2f}"

    @property
    def clips(self):
        w = self.slider.value
        return [(self.choices[self.a][1].name, 1.0 - w), (self.choices[self.b][1].name, w)]

    def hud_lines(self):
        return [self.slider.bar("A", "B"),
                f"A: {self.choices[self.a][0]}   B: {self.choices[self.b][0]}"]

"""Motion interpolation: two cycles played on one synchronised phase and blended by a weight
that changes while it plays (left-drag across the window, or hold ←/→); the root follows the
blended step motion, so the speed or the turn changes smoothly with the weight."""
import numpy as np
import pygame

from ...blend.interp import BlendSet
from .base import Mode, Scene, Slider, WorldFK

# pairs of roles worth blending, the first whose clips exist is the default
PAIRS = (("walk", "run"), ("walk", "turn_left"), ("turn_left", "turn_right"),
         ("strafe_left", "strafe_right"), ("walk", "walk_back"))


def available_pairs(library):
    pairs = [(library.roles[a], library.roles[b]) for a, b in PAIRS
             if a in library.roles and b in library.roles]
    if not pairs:
        moving = [lc.name for lc in library if lc.ann.locomotion]
        pairs = [(moving[0], moving[1])] if len(moving) > 1 else [(moving[0], moving[0])]
    return pairs


class MotionInterpolation(Mode):
    name = "motion_interp"
    keys = ("left-drag across the window or hold Left/Right  the weight, while it plays",
            "Up/Down  previous / next pair of clips    Space  pause    R  back to the origin")

    def __init__(self, app):
        super().__init__(app)
        self.pairs = available_pairs(app.library)
        self.pair, self.paused = 0, False
        self.slider = Slider(0.0, rate=0.35)
        self._sets = {}
        self._fk = WorldFK(self.skeleton)
        self.start()

    def blend_set(self):
        if self.pair not in self._sets:
            a, b = self.pairs[self.pair]
            lib = self.app.library
            self._sets[self.pair] = BlendSet.from_library([lib.get(a), lib.get(b)])
        return self._sets[self.pair]

    @property
    def weights(self):
        w = self.slider.value
        return np.array([1.0 - w, w])

    def start(self, root_pos=None, root_yaw=None):
        self.set = self.blend_set()
        self.blend = self.set.new_state(1, self.weights, root_pos, root_yaw)
        self.reset_motion()
        self._pose(jump=True)

    def _pose(self, dt=None, jump=False):
        s = self.blend
        self.publish(self._fk(s.rot[0], s.pos[0]), s.root_pos[0], dt, jump)

    def handle_event(self, event):
        if event.type == pygame.KEYDOWN:
            if event.key in (pygame.K_UP, pygame.K_DOWN):
                step = 1 if event.key == pygame.K_DOWN else -1
                self.pair = (self.pair + step) % len(self.pairs)
                self.start(self.blend.root_pos[0].copy(), float(self.blend.root_yaw[0]))
            elif event.key == pygame.K_SPACE:
                self.paused = not self.paused
            elif event.key == pygame.K_r:
                self.start()
            else:
                return False
            return True
        return self.slider.handle_event(event, self.app.size[0])

    def update(self, dt):
        self.slider.update(self.app.input.held, dt)
        if not self.paused:
            self.set.step(self.blend, self.weights, dt)
            self._pose(dt)

    def scene(self, alpha):
        pos = self.positions(alpha)
        yaw = float(self.blend.root_yaw[0])
        debug = lambda draw: self.draw_debug(draw, pos, yaw)  # noqa: E731
        return Scene([self.body(pos)], self.ground_point(pos), yaw, None, debug)

    def contact_flags(self):
        return self.blend.contacts[0]

    @property
    def state(self):
        # the blend's phase counts key-time segments (0 .. knot_u[-1]): shown as cycle fraction
        cycle = float(self.blend.phase[0]) / float(self.set.knot_u[-1])
        return "paused" if self.paused else f"phase {cycle:.2f} of the cycle"

    @property
    def clips(self):
        return list(zip(self.set.names, self.weights.tolist()))

    def hud_lines(self):
        a, b = self.set.names
        speed = float(np.hypot(self.velocity[0], self.velocity[2]))
        return [self.slider.bar(a, b),
                f"pair {self.pair + 1}/{len(self.pairs)}   speed {speed:.2f} m/s"]

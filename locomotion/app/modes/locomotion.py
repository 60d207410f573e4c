"""The default mode: the locomotion controller driven by the keyboard (WASD / arrows relative
to the camera, Shift runs, Ctrl keeps the facing to strafe or walk back, Space jumps, C toggles
crouching: the default machine's `jump` trigger and `crouch` parameter), or by a script in
headless runs (`source`)."""
import numpy as np
import pygame

from ...control.controller import Controller, Input
from ..input import move_direction, screen_ray
from .base import ControllerMode


class Locomotion(ControllerMode):
    name = "locomotion"
    keys = ("WASD / arrows  move relative to the camera    Shift  run",
            "Ctrl (held)  keep the facing: strafe / walk back",
            "Space  jump    C  crouch on / off",
            "E  wave (the upper-body layer)    L (held)  look at the mouse on the floor",
            "R  back to the origin")

    def __init__(self, app, transition=None):
        super().__init__(app)
        self.transition = transition
        self.controller = self.make_controller()
        # source(controller, t) -> Input replaces the keyboard (headless scripted runs)
        self.source = None
        self._facing = None
        self._looking = False
        self.input = Input()
        self.publish_step()

    def make_controller(self):
        return Controller(self.app.library, hz=self.app.hz, transition=self.transition,
                          ground=self.ground)

    def handle_event(self, event):
        if event.type != pygame.KEYDOWN:
            return False
        c = self.controller
        params = c.crowd.machine.parameters
        if event.key == pygame.K_r:
            self.restart()
        elif event.key == pygame.K_SPACE and "jump" in params:
            c.trigger("jump")
        elif event.key == pygame.K_c and "crouch" in params:
            c.set("crouch", not c.parameter("crouch"))
        elif event.key == pygame.K_e and "upper" in c.crowd.layer_names:
            c.play_layer("upper", "wave", loop=False)
        else:
            return False
        return True

    def look_at_mouse(self):
        """While L is held the head follows the floor point under the mouse."""
        looking = pygame.K_l in self.app.input.held
        if looking:
            origin, d = screen_ray(self.app.view, self.app.size, self.app.input.mouse)
            if d[1] < -1e-6:
                self.controller.look_at(origin - origin[1] / d[1] * d)
        elif self._looking:
            self.controller.look_at(None)
        self._looking = looking

    def restart(self):
        """The controller starts over at the origin, standing."""
        self.input = Input()
        super().restart()

    def keyboard_input(self):
        state = self.app.input
        move = move_direction(state.held, self.app.camera.ground_forward)
        if state.keep_facing:
            if self._facing is None:
                self._facing = self.controller.heading  # locked when Ctrl goes down
        else:
            self._facing = None
        return Input(move, state.run, self._facing)

    def update(self, dt):
        c = self.controller
        self.input = self.source(c, c.time) if self.source is not None else self.keyboard_input()
        if self.source is None:
            self.look_at_mouse()
        c.step(self.input)
        self.publish_step(dt)

    def hud_lines(self):
        c = self.controller
        speed = float(np.hypot(self.velocity[0], self.velocity[2]))
        x, _, z = c.root_position
        mx, mz = self.input.move
        crouch = "crouch" in c.crowd.machine.parameters and c.parameter("crouch")
        return [f"speed {speed:.2f} m/s   heading {_fixed(np.degrees(c.heading), 0)} deg",
                f"position ({_fixed(x)}, {_fixed(z)}) m   move ({_fixed(mx)}, {_fixed(mz)})"
                + ("  run" if self.input.run else "") + ("  crouch" if crouch else "")]


def _fixed(x, digits=2):
    """x to `digits` decimals, with no "-0.00" for a value that rounds to zero from below."""
    return f"{round(float(x), digits) + 0.0:.{digits}f}"

"""Motion connection and transition: clips played one after another, each connected onto the
end of the last (horizontal alignment) and blended in with the chosen transition mode. A click
picks the next clip: on a name in the clip list that one, elsewhere the highlighted one (the
highlight then moves on, so clicking again walks through the list). T cycles the mode:
the machine's own settings, overlap, end-pose or inertialization."""
import pygame

from ...control.controller import Controller, Input
from ...control.machine import MODES as TRANSITION_MODES
from .base import ControllerMode

MODES = (None,) + tuple(TRANSITION_MODES)   # None: each transition's own settings
LIST_TITLE = "next clip (click):"


class Transition(ControllerMode):
    name = "transition"
    keys = ("click  play a clip next (a listed name: that one; elsewhere: the highlighted one)",
            "Up/Down  highlight    Enter  queue the highlighted clip    1-9  queue clip N",
            "T  transition mode (machine / overlap / endpose / inertialize)    R  reset")

    def __init__(self, app):
        super().__init__(app)
        self.names = list(app.library.clips)
        self.highlight = 0
        self.mode_index = 0
        self._controllers = {}
        self.controller = self._controller()
        self.publish_step(jump=True)

    def _controller(self):
        mode = MODES[self.mode_index]
        if mode not in self._controllers:
            self._controllers[mode] = Controller(self.app.library, hz=self.app.hz, transition=mode,
                                                 ground=self.ground)
        return self._controllers[mode]

    def make_controller(self):
        self._controllers.clear()    # made on the old floor
        return self._controller()

    @property
    def transition_mode(self):
        return MODES[self.mode_index] or "machine"

    def cycle_mode(self):
        """Next transition mode; the character carries on from where it stands."""
        old = self.controller
        self.mode_index = (self.mode_index + 1) % len(MODES)
        self.controller = self._controller()
        self.controller.reset(old.root_position, old.heading)
        self.publish_step(jump=True)

    def queue(self, index):
        self.controller.queue(self.names[index])

    def waiting(self):
        """Clips queued but not started yet: the one waiting for the current clip's blend
        window, then the rest."""
        return self.controller.queued

    def handle_event(self, event):
        if event.type == pygame.KEYDOWN:
            k = event.key
            if k in (pygame.K_UP, pygame.K_DOWN):
                step = 1 if k == pygame.K_DOWN else -1
                self.highlight = (self.highlight + step) % len(self.names)
            elif k in (pygame.K_RETURN, pygame.K_KP_ENTER):
                self.queue(self.highlight)
            elif pygame.K_1 <= k <= pygame.K_9 and k - pygame.K_1 < len(self.names):
                self.queue(k - pygame.K_1)
            elif k == pygame.K_t:
                self.cycle_mode()
            elif k == pygame.K_r:
                self.restart()
            else:
                return False
            return True
        if event.type == pygame.MOUSEBUTTONDOWN and event.button == 1:
            row = self.app.panel_row(event.pos)
            if row is not None and row >= 1:        # row 0 is the title
                self.highlight = row - 1
                self.queue(self.highlight)
            else:
                self.queue(self.highlight)
                self.highlight = (self.highlight + 1) % len(self.names)
            return True
        return False

    def update(self, dt):
        self.controller.step(Input())
        self.publish_step(dt)

    def panel_lines(self):
        return [LIST_TITLE] + [f"{'>' if i == self.highlight else ' '} {i + 1}. {n}"
                               for i, n in enumerate(self.names)]

    def hud_lines(self):
        return [f"transition mode: {self.transition_mode} (T)",
                "queued: " + (", ".join(self.waiting()) or "-")]

"""CCD IK: drag the target with the left mouse button (it moves in the plane facing the
camera) and the chosen end effector follows. B toggles the base: the root (the hips keep their
place, the chain from them rotates) or a planted foot (pinned: the foot keeps its world
position and rotation and the body swings about it). Tab picks the end effector."""
import numpy as np
import pygame

from ...ik.ccd import CCDChain
from ..input import LeftDrag, drag_on_view_plane
from .base import FRONT_VIEW_YAW, Mode, Scene, WorldFK, placed_pose

BASE_MODES = ("root", "pinned foot")
START_OFFSET = np.array([0.0, 0.15, 0.3])   # the first target: a reach up and forward
# the base joint is inside the body (hips) or on it (ankle), so a sphere there is hidden or
# lost in the figure's orange: a magenta ring around it shows through
BASE_COLOUR = (0.90, 0.25, 0.85)
BASE_RING = 0.14


def effectors(skeleton, feet):
    """(label, joint, opposite foot) for the hands (by name) and the feet (ankles)."""
    names = [n.lower() for n in skeleton.names]
    left, right = feet
    out = []
    for side, foot in (("right", left), ("left", right)):
        hand = [j for j, n in enumerate(names) if "hand" in n and side in n
                and not any(f in n for f in ("thumb", "index", "middle", "ring", "pinky"))]
        if hand:
            out.append((f"{side} hand", hand[0], foot))
    out.append(("right foot", right, left))
    out.append(("left foot", left, right))
    return out


class CCDIK(Mode):
    name = "ccd"
    keys = ("left-drag  move the IK target (in the plane facing the camera)",
            "Tab  next end effector    B  base: root / planted foot (pinned)",
            "R  target back to the start")
    view_yaw = FRONT_VIEW_YAW

    def __init__(self, app):
        super().__init__(app)
        self.source = app.library.by_role("idle") or next(iter(app.library))
        self.rest = placed_pose(self.source, self.source.ann.cycle[0])
        self.choices = effectors(self.skeleton, app.feet)
        self.effector, self.base_mode = 0, 0
        self._chains = {}
        self._fk = WorldFK(self.skeleton)
        self.rest_world = self._fk(self.rest.rotations, self.rest.translations)
        self.drag = LeftDrag()
        self.reset_target()

    @property
    def joint(self):
        return self.choices[self.effector][1]

    @property
    def base(self):
        return self.app.body_root if self.base_mode == 0 else self.choices[self.effector][2]

    def chain(self):
        key = (self.effector, self.base_mode)
        if key not in self._chains:
            self._chains[key] = CCDChain(self.skeleton.parents, self.joint, self.base,
                                         pinned=self.base_mode == 1)
        return self._chains[key]

    def reset_target(self):
        self.target = self.rest_world[self.joint] + START_OFFSET
        self.solve(jump=True)

    def solve(self, dt=None, jump=False):
        """Solves from the rest posture every step (no drift from accumulated solves)."""
        rot, pos = self.rest.rotations.copy(), self.rest.translations.copy()
        self.result = self.chain().solve(rot, pos, self.target, tol=1e-3, max_iter=20)
        self.publish(self._fk(rot, pos), dt=dt, jump=jump)

    def handle_event(self, event):
        if event.type == pygame.KEYDOWN:
            if event.key == pygame.K_TAB:
                self.effector = (self.effector + 1) % len(self.choices)
                self.reset_target()
            elif event.key == pygame.K_b:
                self.base_mode = 1 - self.base_mode
                self.solve(jump=True)
            elif event.key == pygame.K_r:
                self.reset_target()
            else:
                return False
            return True
        phase = self.drag.phase(event)
        if phase in ("press", "move"):
            self.drag_to(event.pos)
        return phase is not None

    def drag_to(self, pixel):
        self.target = drag_on_view_plane(self.app.view, self.app.size, pixel, self.target)

    def update(self, dt):
        self.solve(dt)

    def scene(self, alpha):
        pos = self.positions(alpha)

        def markers(draw):
            draw.ik_targets(self.target)
            draw.rings(pos[self.base], BASE_RING, BASE_COLOUR, thickness=0.008)

        debug = lambda draw: self.draw_debug(draw, pos)  # noqa: E731
        return Scene([self.body(pos)], self.ground_point(self.rest_world), None, markers, debug)

    @property
    def state(self):
        return "reached" if self.result.reached else "out of reach"

    def hud_lines(self):
        label, j, _ = self.choices[self.effector]
        r = self.result
        return [f"effector {label} ({self.skeleton.names[j]})   base {BASE_MODES[self.base_mode]} "
                f"({self.skeleton.names[self.base]})",
                f"error {100 * r.error:.1f} cm after {r.iterations} sweeps"]

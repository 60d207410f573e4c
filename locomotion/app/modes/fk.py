"""Forward kinematics: pick a joint (click near it, or ↑/↓), rotate it about a world axis
(X / Y / Z, hold ←/→) or with a left-drag (about the camera's up and right axes); everything
below it follows through FK, everything above stays."""
import numpy as np
import pygame

from ... import quat
from ..input import LeftDrag
from .base import FRONT_VIEW_YAW, Mode, Scene, WorldFK, placed_pose

AXES = {pygame.K_x: 0, pygame.K_y: 1, pygame.K_z: 2}
AXIS_COLOURS = ((0.95, 0.3, 0.3), (0.3, 0.9, 0.3), (0.35, 0.5, 1.0))
TURN_RATE = np.radians(90.0)     # rad/s while ←/→ is held
DRAG_RATE = 0.01                 # rad per pixel of left-drag
PICK_RADIUS_PX = 40.0
PICKED = (1.0, 0.95, 0.3)


def rotate_in_world(pose, world_rot, parents, joint, axis_ws, angle):
    """Turns `joint` by `angle` about a world axis: local' = P^-1 R P local, P being the
    parent's world rotation (identity for the root)."""
    r = quat.from_axis_angle(np.asarray(axis_ws, np.float64), angle)
    p = parents[joint]
    parent = world_rot[p] if p >= 0 else np.array([1.0, 0.0, 0.0, 0.0])
    local = quat.mul(quat.mul(quat.inv(parent), quat.mul(r, parent)), pose.rotations[joint])
    pose.rotations[joint] = quat.normalize(local)


class ForwardKinematics(Mode):
    name = "fk"
    keys = ("click a joint or Up/Down  pick a joint",
            "X / Y / Z  world rotation axis    hold Left/Right  rotate about it",
            "left-drag  rotate the joint about the camera's axes    R  reset")
    view_yaw = FRONT_VIEW_YAW

    def __init__(self, app):
        super().__init__(app)
        self.source = app.library.by_role("idle") or next(iter(app.library))
        self.pickable = [int(j) for j in self.figure.spheres]
        names = self.skeleton.names
        arm = [j for j in self.pickable
               if "arm" in names[j].lower() and "fore" not in names[j].lower()]
        self.joint = arm[0] if arm else self.pickable[len(self.pickable) // 2]
        self.axis = 0
        self.drag = LeftDrag()
        self._fk = WorldFK(self.skeleton)
        self.reset()

    def reset(self):
        self.pose = placed_pose(self.source, self.source.ann.cycle[0])
        self.start_rotations = self.pose.rotations.copy()
        self._pose(jump=True)

    def _pose(self, dt=None, jump=False):
        self.world = self._fk(self.pose.rotations, self.pose.translations)
        self.world_rot = self._fk.rot[0].copy()
        self.publish(self.world, dt=dt, jump=jump)

    def rotate(self, axis_ws, angle):
        rotate_in_world(self.pose, self.world_rot, self.skeleton.parents, self.joint, axis_ws,
                        angle)
        self._pose(jump=True)

    def pick_at(self, pixel):
        """Selects the drawn joint nearest the pixel (within PICK_RADIUS_PX); True if one was."""
        px, front = self.app.view.world_to_screen(self.world[self.pickable], self.app.size)
        d = np.where(front, np.hypot(*(px - np.asarray(pixel, float)).T), np.inf)
        k = int(np.argmin(d))
        if d[k] > PICK_RADIUS_PX:
            return False
        self.joint = self.pickable[k]
        return True

    def handle_event(self, event):
        if event.type == pygame.KEYDOWN:
            if event.key in AXES:
                self.axis = AXES[event.key]
            elif event.key in (pygame.K_UP, pygame.K_DOWN):
                i = self.pickable.index(self.joint) + (1 if event.key == pygame.K_DOWN else -1)
                self.joint = self.pickable[i % len(self.pickable)]
            elif event.key == pygame.K_r:
                self.reset()
            else:
                return False
            return True
        phase = self.drag.phase(event)
        if phase == "press":
            self.pick_at(event.pos)
        elif phase == "move":
            self.turn_by_drag(event.rel if hasattr(event, "rel") else (0, 0))
        return phase is not None

    def turn_by_drag(self, rel):
        """Horizontal drag turns about the camera's up axis, vertical about its right axis."""
        cam = self.app.view
        view = cam.view()
        right, up = view[0, :3], view[1, :3]
        dx, dy = rel
        if dx:
            self.rotate(up, dx * DRAG_RATE)
        if dy:
            self.rotate(right, dy * DRAG_RATE)

    def update(self, dt):
        held = self.app.input.held
        turn = (pygame.K_RIGHT in held) - (pygame.K_LEFT in held)
        if turn:
            self.rotate(np.eye(3)[self.axis], turn * TURN_RATE * dt)

    def scene(self, alpha):
        pos = self.positions(alpha)

        def markers(draw):
            draw.spheres(pos[self.joint], PICKED, 0.045)
            draw.arrows(pos[self.joint], np.eye(3)[self.axis] * 0.3, AXIS_COLOURS[self.axis], 0.008)

        debug = lambda draw: self.draw_debug(draw, pos)  # noqa: E731
        return Scene([self.body(pos)], self.ground_point(pos), None, markers, debug)

    @property
    def state(self):
        return f"joint {self.skeleton.names[self.joint]}"

    def hud_lines(self):
        j = self.joint
        return [f"joint {self.skeleton.names[j]} ({j})   axis {'XYZ'[self.axis]} (world)",
                f"turned {self.turned(j):.0f} deg from the {self.source.name} posture"]

    def turned(self, j):
        """Degrees between the joint's local rotation now and in the starting posture."""
        dot = abs(float(self.pose.rotations[j] @ self.start_rotations[j]))
        return 2.0 * np.degrees(np.arccos(min(dot, 1.0)))

"""Cameras: a plain look-at camera with projection helpers, and a follow camera that eases
behind a character and can be orbited and zoomed. Matrices are row-major float64 numpy for
column vectors (clip = projection @ view @ p); gl.set_uniforms transposes for GL.

Screen coordinates are pixels with the origin at the top-left corner and y down, the order
of the image arrays `RenderTarget.read()` returns."""
from dataclasses import dataclass

import numpy as np

from ..kernels.spring import wrap_angle


def perspective(fov_y_deg, aspect, near, far):
    f = 1.0 / np.tan(np.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = f / aspect, f
    m[2, 2], m[2, 3] = (far + near) / (near - far), 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def look_at(eye, target, up=(0.0, 1.0, 0.0)):
    eye, target, up = (np.asarray(v, np.float64) for v in (eye, target, up))
    back = eye - target
    back /= np.linalg.norm(back)
    right = np.cross(up, back)
    n = np.linalg.norm(right)
    # looking straight down: any horizontal right vector will do
    right = right / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])
    true_up = np.cross(back, right)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = right, true_up, back
    m[:3, 3] = -m[:3, :3] @ eye
    return m


@dataclass
class Camera:
    eye: np.ndarray
    target: np.ndarray
    fov_y: float = 45.0
    near: float = 0.05
    far: float = 150.0

    def view(self):
        return look_at(self.eye, self.target)

    def projection(self, size):
        return perspective(self.fov_y, size[0] / size[1], self.near, self.far)

    def view_projection(self, size):
        return self.projection(size) @ self.view()

    def world_to_screen(self, points, size):
        """Pixel coordinates (M, 2) of world points (M, 3) in a `size` (w, h) frame, and a
        (M,) bool mask of the points in front of the camera."""
        p = np.atleast_2d(np.asarray(points, np.float64))
        clip = np.c_[p, np.ones(len(p))] @ self.view_projection(size).T
        w = clip[:, 3]
        in_front = w > 1e-9
        ndc = clip[:, :2] / np.where(in_front, w, 1.0)[:, None]
        px = np.empty((len(p), 2))
        px[:, 0] = (ndc[:, 0] + 1.0) * 0.5 * size[0]
        px[:, 1] = (1.0 - ndc[:, 1]) * 0.5 * size[1]
        return px, in_front


    def screen_to_ray(self, pixels, size):
        """World rays through pixel coordinates (M, 2): origins (M, 3) (the eye) and unit
        directions (M, 3). For mouse picking and dragging (e.g. an IK target on a plane)."""
        px = np.atleast_2d(np.asarray(pixels, np.float64))
        ndc = np.c_[px[:, 0] / size[0] * 2.0 - 1.0, 1.0 - px[:, 1] / size[1] * 2.0]
        inv = np.linalg.inv(self.view_projection(size))
        far = np.c_[ndc, np.ones(len(px)), np.ones(len(px))] @ inv.T
        d = far[:, :3] / far[:, 3:4] - self.eye
        return np.broadcast_to(self.eye, d.shape).copy(), d / np.linalg.norm(d, axis=1, keepdims=True)


def _ease(halflife, dt):
    """Fraction of the remaining gap closed in dt by exponential decay with this half-life."""
    return 1.0 if halflife <= 0 else 1.0 - 0.5 ** (dt / halflife)


class FollowCamera:
    """Orbits a focus point above the character at (yaw, pitch, distance). yaw uses the
    character convention, so yaw == heading puts the camera behind the character looking
    along its facing (sin yaw, 0, cos yaw). The focus follows the target with a short
    half-life; the yaw eases behind the heading unless the user orbited in the last
    `hold` seconds (so orbiting is not fought)."""

    def __init__(self, distance=4.0, pitch=0.3, focus_height=0.9, fov_y=45.0,
                 follow_halflife=0.12, yaw_halflife=0.8, hold=2.0):
        self.distance, self.pitch, self.yaw = float(distance), float(pitch), 0.0
        self.focus_height, self.fov_y = float(focus_height), float(fov_y)
        self.follow_halflife, self.yaw_halflife, self.hold = follow_halflife, yaw_halflife, hold
        self.auto_behind = True
        self.min_distance, self.max_distance = 1.0, 60.0   # the zoom's range
        self.focus = np.array([0.0, focus_height, 0.0])
        self._hold_left = 0.0

    def snap(self, target, heading_yaw=None):
        """Jumps to the target (and behind the heading) with no easing: for the first frame."""
        self.focus = np.asarray(target, np.float64) + (0.0, self.focus_height, 0.0)
        if heading_yaw is not None:
            self.yaw = float(heading_yaw)

    def orbit(self, d_yaw, d_pitch):
        self.yaw = wrap_angle.py_func(self.yaw + d_yaw)
        self.pitch = float(np.clip(self.pitch + d_pitch, -0.2, 1.45))
        self._hold_left = self.hold

    def zoom(self, factor):
        self.distance = float(np.clip(self.distance * factor, self.min_distance,
                                      self.max_distance))

    def update(self, target, heading_yaw=None, dt=1.0 / 60.0):
        goal = np.asarray(target, np.float64) + (0.0, self.focus_height, 0.0)
        self.focus = self.focus + (goal - self.focus) * _ease(self.follow_halflife, dt)
        self._hold_left = max(0.0, self._hold_left - dt)
        if heading_yaw is not None and self.auto_behind and self._hold_left == 0.0:
            gap = wrap_angle.py_func(float(heading_yaw) - self.yaw)
            self.yaw = wrap_angle.py_func(self.yaw + gap * _ease(self.yaw_halflife, dt))

    @property
    def ground_forward(self):
        """The camera's view direction on the ground (unit, y = 0): 'forward' for WASD input."""
        return np.array([np.sin(self.yaw), 0.0, np.cos(self.yaw)])

    @property
    def camera(self):
        cp = np.cos(self.pitch)
        offset = np.array([np.sin(self.yaw) * cp, -np.sin(self.pitch), np.cos(self.yaw) * cp])
        # the far plane reaches well past the focus however far out the camera is zoomed
        far = max(Camera.far, 3.0 * self.distance)
        return Camera(self.focus - self.distance * offset, self.focus.copy(), self.fov_y,
                      far=far)

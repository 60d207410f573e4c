"""Keyboard and mouse mapping of the demo: which keys are held (from events, so injected
events count exactly like real ones), camera-relative movement, the camera's mouse controls
(right-drag orbits, the wheel zooms), left-drags as press / move / release, and
screen-to-world rays for picking and dragging.

Held keys are tracked from KEYDOWN/KEYUP rather than pygame.key.get_pressed(): the latter only
reflects the OS keyboard, so posted events (tests, scripted runs) would not move anyone.
"""
import numpy as np
import pygame

FORWARD_KEYS = (pygame.K_w, pygame.K_UP)
BACK_KEYS = (pygame.K_s, pygame.K_DOWN)
LEFT_KEYS = (pygame.K_a, pygame.K_LEFT)
RIGHT_KEYS = (pygame.K_d, pygame.K_RIGHT)
RUN_KEYS = (pygame.K_LSHIFT, pygame.K_RSHIFT)
FACING_KEYS = (pygame.K_LCTRL, pygame.K_RCTRL)

ORBIT_PER_PIXEL = 0.008   # radians of camera yaw / pitch per pixel of right-drag
ZOOM_PER_NOTCH = 0.9      # distance factor per wheel notch (towards the character)

# keys that work in every mode (each mode lists its own in Mode.keys); key names in ASCII:
# the HUD's default pygame font has no arrow glyphs
GLOBAL_HELP = (
    "right-drag  orbit camera    wheel  zoom",
    "M / middle mouse  next mode    Shift+M  previous mode",
    "H  help    F1  debug overlays    Esc  quit",
    "G  floor: flat / slope / stairs (where a controller runs)",
)


def _any(held, keys):
    return any(k in held for k in keys)


def move_direction(held, camera_forward):
    """Desired ground movement (x, z), length <= 1, from the held WASD/arrow keys: W goes
    where the camera looks, A to the camera's left (left = up x forward)."""
    fx, fz = float(camera_forward[0]), float(camera_forward[2])
    ahead = _any(held, FORWARD_KEYS) - _any(held, BACK_KEYS)
    left = _any(held, LEFT_KEYS) - _any(held, RIGHT_KEYS)
    x = ahead * fx + left * fz
    z = ahead * fz - left * fx
    n = np.hypot(x, z)
    return (x / n, z / n) if n > 1.0 else (x, z)


class InputState:
    """Held keys and mouse buttons, the mouse position, and the camera's mouse controls."""

    def __init__(self):
        self.held = set()
        self.buttons = set()
        self.mouse = (0, 0)

    @property
    def run(self):
        return _any(self.held, RUN_KEYS)

    @property
    def keep_facing(self):
        return _any(self.held, FACING_KEYS)

    def track(self, event):
        """Updates held keys / buttons / mouse position; returns the mouse motion (dx, dy)
        in pixels for a MOUSEMOTION event, else (0, 0)."""
        t = event.type
        if t == pygame.KEYDOWN:
            self.held.add(event.key)
        elif t == pygame.KEYUP:
            self.held.discard(event.key)
        elif t == pygame.MOUSEBUTTONDOWN:
            self.buttons.add(event.button)
            self.mouse = tuple(event.pos)
        elif t == pygame.MOUSEBUTTONUP:
            self.buttons.discard(event.button)
            self.mouse = tuple(event.pos)
        elif t == pygame.MOUSEMOTION:
            last, self.mouse = self.mouse, tuple(event.pos)
            return self.mouse[0] - last[0], self.mouse[1] - last[1]
        elif t == pygame.WINDOWFOCUSLOST:
            self.held.clear()      # keys released in another window never send KEYUP here
            self.buttons.clear()
        return 0, 0

    def camera_control(self, event, motion, camera):
        """Right-drag orbits, the wheel zooms; True when the event was one of those."""
        if event.type == pygame.MOUSEMOTION and 3 in self.buttons:
            dx, dy = motion
            camera.orbit(-dx * ORBIT_PER_PIXEL, dy * ORBIT_PER_PIXEL)
            return True
        if event.type == pygame.MOUSEWHEEL:
            camera.zoom(ZOOM_PER_NOTCH ** event.y)
            return True
        return event.type in (pygame.MOUSEBUTTONDOWN, pygame.MOUSEBUTTONUP) and event.button == 3


class LeftDrag:
    """A drag with the left mouse button: `phase(event)` is "press", "move" (motion while the
    button is held) or "release" for the events of a drag, None for any other event."""

    def __init__(self):
        self.active = False

    def phase(self, event):
        if event.type == pygame.MOUSEBUTTONDOWN and event.button == 1:
            self.active = True
            return "press"
        if event.type == pygame.MOUSEBUTTONUP and event.button == 1:
            self.active = False
            return "release"
        if event.type == pygame.MOUSEMOTION and self.active:
            return "move"
        return None


def screen_ray(camera, size, pixel):
    """World ray (origin, unit direction) through pixel (x, y) (origin top-left, y down)."""
    w, h = size
    ndc_x = 2.0 * (pixel[0] + 0.5) / w - 1.0
    ndc_y = 1.0 - 2.0 * (pixel[1] + 0.5) / h
    inv = np.linalg.inv(camera.view_projection(size))
    near = inv @ np.array([ndc_x, ndc_y, -1.0, 1.0])
    far = inv @ np.array([ndc_x, ndc_y, 1.0, 1.0])
    near, far = near[:3] / near[3], far[:3] / far[3]
    d = far - near
    return near, d / np.linalg.norm(d)


def drag_on_view_plane(camera, size, pixel, through):
    """Where the ray through `pixel` meets the plane through `through` facing the camera:
    dragging a handle with the mouse keeps its depth from the viewer."""
    origin, d = screen_ray(camera, size, pixel)
    normal = camera.target - camera.eye
    normal = normal / np.linalg.norm(normal)
    denom = float(d @ normal)
    if abs(denom) < 1e-9:
        return np.asarray(through, np.float64).copy()
    s = float((np.asarray(through) - origin) @ normal) / denom
    return origin + s * d

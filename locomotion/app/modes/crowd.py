"""A crowd: a field of characters, one locomotion `Crowd` stepped as a batch, wandering with
seeded random input and drawn in one instanced batch; the HUD shows the runtime's per-stage
milliseconds (`Crowd.stage_seconds`) summed over each frame's steps, and the render time.

Each character's input is piecewise constant: every 1-3 s it picks stop, walk or run and a new
direction (a turn of up to ~115 degrees from its heading). A character that strays near the
edge of the field (a disc whose area grows with the count) while heading out is sent back
towards the centre at once. `+` / `-` rebuild the crowd with the next or previous count; the
same seed gives the same wandering. G (the App's key) puts the crowd on the next floor (flat,
slope, stairs), each character carrying on from where it stands. Character 0 is drawn orange (the palette's first colour)
and followed by the F1 trail; the others take the palette's cooler colours."""
import time

import numpy as np
import pygame

from ...control.crowd import STAGES, Crowd
from ...render import palette
from .base import Mode, Scene

COUNTS = (1, 10, 100, 300, 1000, 2000)
DEFAULT_COUNT = 100
SEED = 2026
HOLD = (1.0, 3.0)                    # seconds an input holds before the next is drawn
CHOICE = (0.2, 0.5, 0.3)             # chances of stop, walk, run
MAX_TURN = 2.0                       # radians: a new direction within +- this of the heading
HOME_SPREAD = 0.6                    # radians of jitter on the way back to the centre
MARGIN = 4.0                         # metres inside the edge where strays turn back (a run
                                     # stopping or pivoting carries on up to ~3.5 m)
COOL = (1, 2, 5, 6, 7)               # palette rows for everyone but character 0
OVERVIEW_PITCH = 0.8                 # radians down from the horizon
MORE_KEYS = (pygame.K_PLUS, pygame.K_EQUALS, pygame.K_KP_PLUS)
FEWER_KEYS = (pygame.K_MINUS, pygame.K_KP_MINUS)
EDGE = (0.92, 0.93, 0.97)             # the field's edge (F1)
SMOOTHING = 0.1                      # the HUD's exponential average over frames


def field_radius(n):
    """Metres: the field's area grows with the count (about 4.5 m^2 a character for big
    crowds), and even one character has room to walk about."""
    return 4.0 + 1.2 * np.sqrt(n)


class Wander:
    """Seeded random input for n characters inside a disc of `radius` round the origin:
    `(move (n, 2), run (n,))` for the characters' ground positions and headings each step."""

    def __init__(self, n, radius, seed=SEED):
        self.rng = np.random.default_rng(seed)
        self.radius, self.margin = float(radius), min(MARGIN, 0.4 * float(radius))
        self.move, self.run = np.zeros((n, 2)), np.zeros(n, bool)
        self.left = np.zeros(n)              # seconds until each character's next choice

    def start(self):
        """Ground positions (n, 3) spread evenly over the inner field (a sunflower spiral,
        character 0 at the centre) and random headings (n,)."""
        n = len(self.left)
        k = np.arange(n)
        r = (self.radius - self.margin) * np.sqrt(k / max(n, 1))
        a = k * np.pi * (3.0 - np.sqrt(5.0))
        pos = np.stack([r * np.sin(a), np.zeros(n), r * np.cos(a)], axis=1)
        return pos, self.rng.uniform(-np.pi, np.pi, n)

    def __call__(self, root_position, heading, dt):
        self.left -= dt
        due = np.flatnonzero(self.left <= 0.0)
        if due.size:
            self._choose(due, heading[due])
        ground = root_position[:, [0, 2]]
        out = np.hypot(ground[:, 0], ground[:, 1]) > self.radius - self.margin
        stray = np.flatnonzero(out & (np.einsum("ij,ij->i", self.move, ground) > 0.0))
        if stray.size:
            self._home(stray, ground[stray])
        return self.move, self.run

    def _choose(self, rows, heading):
        rng, R = self.rng, len(rows)
        kind = rng.choice(3, size=R, p=CHOICE)
        yaw = heading + rng.uniform(-MAX_TURN, MAX_TURN, R)
        going = (kind > 0)[:, None]
        self.move[rows] = np.where(going, np.stack([np.sin(yaw), np.cos(yaw)], axis=1), 0.0)
        self.run[rows] = kind == 2
        self.left[rows] = rng.uniform(*HOLD, R)

    def _home(self, rows, ground):
        """Towards the centre (facing (sin yaw, cos yaw) on the ground), a little off line."""
        yaw = np.arctan2(-ground[:, 0], -ground[:, 1])
        yaw += self.rng.uniform(-HOME_SPREAD, HOME_SPREAD, len(rows))
        self.move[rows] = np.stack([np.sin(yaw), np.cos(yaw)], axis=1)
        self.left[rows] = self.rng.uniform(*HOLD, len(rows))


class FrameProfile:
    """Crowd stage seconds summed over a frame's steps: `last` (ms of the last frame, keys
    STAGES + "total", plus "input" for the wander and "render" for the App's draw) and
    `smooth` (an exponential average over frames, what the HUD shows)."""

    KEYS = STAGES + ("total", "input", "render")

    def __init__(self):
        self.sum = dict.fromkeys(self.KEYS, 0.0)
        self.last = dict.fromkeys(self.KEYS, 0.0)
        self.smooth = None
        self.steps = 0

    def add_step(self, stage_seconds, input_seconds):
        for k in STAGES + ("total",):
            self.sum[k] += 1e3 * stage_seconds[k]
        self.sum["input"] += 1e3 * input_seconds

    def end_frame(self, steps, render_seconds):
        self.sum["render"] = 1e3 * render_seconds
        self.last, self.sum = self.sum, dict.fromkeys(self.KEYS, 0.0)
        self.steps = steps
        if self.smooth is None:
            self.smooth = dict(self.last)
        else:
            for k, v in self.last.items():
                self.smooth[k] += SMOOTHING * (v - self.smooth[k])


class CrowdMode(Mode):
    name = "crowd"
    ground = None      # the floor (a ground function, None: flat); `set_ground` changes it
    keys = (f"+ / -  more / fewer characters ({', '.join(map(str, COUNTS))})",
            "R  start the field over (same seed)",
            "F1  the field's edge, every planted foot, character 0's trail")

    def __init__(self, app):
        super().__init__(app)
        self.count = DEFAULT_COUNT
        self._saved = None
        self.build(self.count)

    # -- the crowd ---------------------------------------------------------------------------
    def build(self, n):
        """A new crowd of n characters at their start positions (the same for a given n)."""
        self.count = int(n)
        self.crowd = Crowd(self.app.library, self.count, hz=self.app.hz, ground=self.ground)
        self.radius = field_radius(self.count)
        self.wander = Wander(self.count, self.radius)
        position, heading = self.wander.start()
        self.crowd.reset(slice(None), position, heading)
        colours = palette(8)[list(COOL)]
        self.colours = colours[np.arange(self.count) % len(colours)]
        self.colours[0] = palette(1)[0]
        self.profile = FrameProfile()
        self.reset_motion()
        self.publish_leader(jump=True)

    def set_ground(self, fn):
        """Walk on another floor (G): the crowd is made anew on it, every character at its
        place and heading (standing on the new floor there)."""
        old = self.crowd
        self.ground = fn
        self.crowd = Crowd(self.app.library, self.count, hz=self.app.hz, ground=fn)
        self.crowd.reset(slice(None), old.root_position, old.heading)
        self.profile = FrameProfile()
        self.reset_motion()
        self.publish_leader(jump=True)

    def change_count(self, step):
        """The next count of COUNTS up (step > 0) or down; the crowd is rebuilt and framed."""
        if step > 0:
            n = next((c for c in COUNTS if c > self.count), self.count)
        else:
            n = next((c for c in reversed(COUNTS) if c < self.count), self.count)
        if n != self.count:
            self.build(n)
            self.frame_field()

    def publish_leader(self, dt=None, jump=False):
        c = self.crowd
        self.publish(c.positions[0], c.root_position[0], dt, jump)

    # -- the camera ----------------------------------------------------------------------------
    def frame_field(self):
        """The overview: the camera looks down on the field's centre from far enough out to
        see all of it, with fog pushed out past its far side."""
        cam = self.app.camera
        cam.max_distance = max(self._saved[2] if self._saved else cam.max_distance,
                               4.0 * self.radius)
        cam.distance = 1.8 * self.radius + 3.0     # the disc fills most of a 16:9 frame
        cam.pitch = OVERVIEW_PITCH
        reach = cam.distance * np.cos(cam.pitch) + self.radius
        self.app.renderer.fog = np.array([reach + 5.0, 2.0 * reach + 20.0])
        self.app.snap_camera()

    def enter(self):
        super().enter()
        cam, renderer = self.app.camera, self.app.renderer
        if self._saved is None:
            self._saved = (cam.distance, cam.pitch, cam.max_distance, renderer.fog.copy())
        self.frame_field()

    def leave(self):
        if self._saved is not None:
            cam = self.app.camera
            cam.distance, cam.pitch, cam.max_distance, self.app.renderer.fog = self._saved
            self._saved = None

    # -- the interface the App drives ----------------------------------------------------------
    def handle_event(self, event):
        if event.type != pygame.KEYDOWN:
            return False
        if event.key in MORE_KEYS:
            self.change_count(+1)
        elif event.key in FEWER_KEYS:
            self.change_count(-1)
        elif event.key == pygame.K_r:
            self.build(self.count)
        else:
            return False
        return True

    def update(self, dt):
        c = self.crowd
        t0 = time.perf_counter()
        move, run = self.wander(c.root_position, c.heading, dt)
        t1 = time.perf_counter()
        c.step(move, run)
        self.profile.add_step(c.stage_seconds, t1 - t0)
        self.publish_leader(dt)

    def end_frame(self, steps):
        self.profile.end_frame(steps, self.app.render_seconds)

    def scene(self, alpha):
        c = self.crowd
        pos = c.positions if alpha >= 1.0 else c.render_pose(alpha).positions
        leader = pos[0]
        debug = lambda draw: self.draw_debug(draw, leader, c.heading[0])  # noqa: E731
        return Scene([self.body(pos, self.colours)], np.zeros(3), None, None, debug)

    def draw_debug(self, draw, positions, heading=None):
        super().draw_debug(draw, positions, heading)
        ring = np.array([[self.radius * np.sin(a), 0.0, self.radius * np.cos(a)]
                         for a in np.linspace(0.0, 2.0 * np.pi, 97)])
        draw.polyline(ring + (0.0, 0.01, 0.0), EDGE, radius=0.04)

    def contact_points(self, positions):
        """Every character's planted feet (the F1 overlay)."""
        c = self.crowd
        who, foot = np.nonzero(c.contacts)
        return c.positions[who, np.asarray(self.app.feet)[foot]]

    def hud_lines(self):
        p = self.profile.smooth or self.profile.last
        stages = "  ".join(f"{k} {p[k]:.2f}" for k in STAGES)
        steps = self.profile.steps
        return [f"{self.count} characters (+/- to change)   field radius {self.radius:.0f} m",
                f"ms per frame: {stages}",
                f"crowd total {p['total']:.2f} ms ({steps} step{'' if steps == 1 else 's'})   "
                f"input {p['input']:.2f} ms   render {p['render']:.2f} ms"]

    @property
    def state(self):
        """How many characters are in each state, e.g. "idle 20  walk 50  run 30"."""
        names = self.crowd.state_names
        n = np.bincount(self.crowd.state, minlength=len(names))
        return "  ".join(f"{names[k]} {n[k]}" for k in np.flatnonzero(n))

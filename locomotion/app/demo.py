"""The playable demo: an App (modes, fixed-step clock, camera, HUD; draws into any framebuffer)
and a Window (the pygame + moderngl window loop around it).

The simulation runs at a fixed 60 Hz whatever the display does: `App.tick(frame_dt)` runs
the whole steps that fit in the elapsed time (at most MAX_STEPS_PER_FRAME: a very slow frame
loses time instead of spiralling) and the frame is drawn `alpha` = leftover / step of the way
from the last step to the next, so a slow or fast display never changes the motion. The follow
camera steps with the simulation too (WASD is relative to it, so its easing must not depend on
the display rate either) and is interpolated the same way.

    python run_demo.py                     # a window (see locomotion/app/input.py for keys)
    App.headless((320, 240)).image()       # the same app offscreen (tests, headless runs)
"""
import copy
import time

import numpy as np
import pygame

from .. import ground
from ..io.bvh import body_root
from ..kernels.spring import wrap_angle
from ..library import ClipLibrary
from ..render import DebugDraw, Figure, FollowCamera, Renderer, RenderTarget, create_context
from ..render.gl import use
from .input import GLOBAL_HELP, InputState
from .modes import MODES

STEP_HZ = 60
MAX_STEPS_PER_FRAME = 8
DEFAULT_MODE = "locomotion"
PANEL_ANCHOR = "topright"
HUD_MIN_SIZE = (320, 180)   # smaller frames (thumbnails, tiny GIFs) are all character, no HUD
# the floors G cycles through where a controller runs
FLOORS = (("flat", None), ("slope 10 deg", ground.slope(10.0)),
          ("stairs 15 x 30 cm", ground.stairs(0.15, 0.3)))


class Timing:
    """Smoothed frame rate and update / render milliseconds for the HUD (wall clock: display
    only, never fed to the simulation)."""

    def __init__(self, smoothing=0.1):
        self.k = smoothing
        self.fps = self.update_ms = self.render_ms = 0.0

    def note(self, frame_s, update_s, render_s):
        if frame_s > 0:
            self.fps = self._ema(self.fps, 1.0 / frame_s)
        self.update_ms = self._ema(self.update_ms, 1000.0 * update_s)
        self.render_ms = self._ema(self.render_ms, 1000.0 * render_s)

    def _ema(self, old, new):
        """Exponential moving average; the first figure is taken as it is."""
        return new if old == 0.0 else old + self.k * (new - old)


class App:
    """Everything of the demo but the window: the clip library, the modes (built on first
    use), input state, follow camera, fixed-step clock, renderer and HUD.

    size (w, h) is the framebuffer size (mouse coordinates are in it); `timing=False` shows
    simulated time instead of wall-clock figures (headless output stays deterministic)."""

    def __init__(self, ctx, size, library=None, mode=None, timing=True):
        self.ctx, self.size = ctx, (int(size[0]), int(size[1]))
        self.library = library if library is not None else ClipLibrary.builtin()
        self.skeleton = self.library.skeleton
        self.body_root = body_root(self.skeleton)
        self.figure = Figure.from_skeleton(self.skeleton)
        feet = next(iter(self.library)).ann.feet
        self.feet = (int(feet["left"][0]), int(feet["right"][0]))
        self.renderer = Renderer(ctx)
        self.camera = FollowCamera()
        self.input = InputState()
        self.hz, self.step_dt = STEP_HZ, 1.0 / STEP_HZ
        self.accumulator, self.steps = 0.0, 0
        self.show_help = self.show_debug = False
        self.running = True
        self.timing = Timing() if timing else None
        self.target = None
        self.render_seconds = 0.0   # the last draw's wall time (the crowd mode shows it)
        self.mode_names = [m.name for m in MODES]
        self._modes = {}
        self.scene = self.view = None
        self._camera_before = None   # (focus, yaw) before the last step, for interpolation
        self.switch(mode or DEFAULT_MODE)

    @classmethod
    def headless(cls, size, library=None, mode=None, samples=0, timing=False):
        """An App on a standalone EGL context with an offscreen target: `image()` renders."""
        ctx = create_context(headless=True)
        app = cls(ctx, size, library, mode, timing)
        app.target = RenderTarget(ctx, app.size, samples)
        return app

    # ------------------------------------------------------------------ modes
    @property
    def mode(self):
        return self._modes[self.mode_name]

    def switch(self, name):
        if name not in self.mode_names:
            raise ValueError(f"unknown mode {name!r} (modes: {', '.join(self.mode_names)})")
        if getattr(self, "mode_name", None) in self._modes:
            self.mode.leave()
        self.mode_name = name
        if name not in self._modes:
            self._modes[name] = MODES[self.mode_names.index(name)](self)
        self.mode.enter()
        ground = getattr(self.mode, "ground", None)
        self.renderer.set_ground(ground)
        self.floor_name = next((n for n, fn in FLOORS if fn is ground), "flat")
        self.snap_camera()

    def cycle_ground(self):
        """G: the next floor (flat, slope, stairs) for a mode whose character is a
        controller; the renderer draws it."""
        if not hasattr(self.mode, "set_ground"):
            return
        names = [name for name, _ in FLOORS]
        current = next((k for k, (_, fn) in enumerate(FLOORS) if fn is self.mode.ground), 0)
        name, fn = FLOORS[(current + 1) % len(names)]
        self.mode.set_ground(fn)
        self.renderer.set_ground(fn)
        self.floor_name = name

    def snap_camera(self):
        """The camera jumps onto the mode's character (after a switch or a restart)."""
        self.scene = self.mode.scene(1.0)
        self.camera.snap(self.scene.focus, self.scene.heading)
        self._camera_before = None
        self.view = self.camera.camera

    def next_mode(self, step=1):
        i = self.mode_names.index(self.mode_name)
        self.switch(self.mode_names[(i + step) % len(self.mode_names)])

    @property
    def time(self):
        """Simulated seconds (whole fixed steps)."""
        return self.steps * self.step_dt

    # ------------------------------------------------------------------ events and steps
    def handle_event(self, event):
        motion = self.input.track(event)
        if event.type == pygame.QUIT:
            self.running = False
        elif event.type == pygame.KEYDOWN and event.key == pygame.K_ESCAPE:
            self.running = False
        elif event.type == pygame.KEYDOWN and event.key == pygame.K_h:
            self.show_help = not self.show_help
        elif event.type == pygame.KEYDOWN and event.key == pygame.K_g:
            self.cycle_ground()
        elif event.type == pygame.KEYDOWN and event.key == pygame.K_F1:
            self.show_debug = not self.show_debug
        elif event.type == pygame.KEYDOWN and event.key == pygame.K_m:
            self.next_mode(-1 if getattr(event, "mod", 0) & pygame.KMOD_SHIFT else 1)
        elif event.type == pygame.MOUSEBUTTONDOWN and event.button == 2:
            self.next_mode()
        elif self.input.camera_control(event, motion, self.camera):
            self._camera_before = None      # the user's orbit shows at once, not eased in
            self.view = self.camera.camera
        else:
            self.mode.handle_event(event)

    def tick(self, frame_dt):
        """Advance the wall-clock frame_dt in fixed steps, then pose the frame in between."""
        self.accumulator += max(0.0, float(frame_dt))
        n = 0
        # the epsilon absorbs rounding when frame_dt is a multiple of the step (1/30 s)
        while self.accumulator >= self.step_dt - 1e-9 and n < MAX_STEPS_PER_FRAME:
            self.step()
            self.accumulator -= self.step_dt
            n += 1
        if n == MAX_STEPS_PER_FRAME:
            self.accumulator = min(self.accumulator, self.step_dt)
        self.accumulator = max(self.accumulator, 0.0)
        self.mode.end_frame(n)
        alpha = min(1.0, self.accumulator / self.step_dt)
        self.scene = self.mode.scene(alpha)
        self.view = self.camera_between(alpha)
        return n

    def step(self):
        """One fixed step of the mode, then of the follow camera."""
        self._camera_before = (self.camera.focus.copy(), self.camera.yaw)
        self.mode.update(self.step_dt)
        now = self.mode.scene(1.0)
        self.camera.update(now.focus, now.heading, self.step_dt)
        self.steps += 1

    def camera_between(self, alpha):
        """The follow camera `alpha` of the way from its state before the last step to now."""
        if self._camera_before is None:
            return self.camera.camera
        focus, yaw = self._camera_before
        cam = copy.copy(self.camera)
        cam.focus = focus + (self.camera.focus - focus) * alpha
        gap = wrap_angle.py_func(self.camera.yaw - yaw)
        cam.yaw = yaw + gap * alpha
        return cam.camera

    # ------------------------------------------------------------------ drawing
    def overlay(self):
        s = self.scene
        if s.markers is None and not (self.show_debug and s.debug is not None):
            return None
        draw = DebugDraw()
        if s.markers is not None:
            s.markers(draw)
        if self.show_debug and s.debug is not None:
            s.debug(draw)
        return draw

    def status_lines(self):
        m = self.mode
        clips = ", ".join(f"{name} {w:.2f}" for name, w in m.clips) or "-"
        i = self.mode_names.index(self.mode_name) + 1
        lines = [f"mode {i}/{len(self.mode_names)}: {self.mode_name}   (M next, H help, F1 debug)",
                 f"state: {m.state}   floor: {self.floor_name}", f"clips: {clips}"]
        if self.timing is not None:
            t = self.timing
            lines.append(f"{t.fps:.0f} fps   update {t.update_ms:.2f} ms   "
                         f"render {t.render_ms:.2f} ms")
        else:
            lines.append(f"offscreen {self.size[0]}x{self.size[1]}   t = {self.time:.2f} s")
        return lines

    def hud_blocks(self):
        if self.size[0] < HUD_MIN_SIZE[0] or self.size[1] < HUD_MIN_SIZE[1]:
            return []
        blocks = [(self.status_lines(), "topleft"), (self.mode.hud_lines(), "bottomleft"),
                  (self.mode.panel_lines(), PANEL_ANCHOR)]
        if self.show_help:
            blocks.append((["controls"] + list(GLOBAL_HELP) + ["", f"{self.mode_name}:"]
                           + list(self.mode.keys), "center"))
        return blocks

    def draw(self, fbo=None):
        """Renders the frame into `fbo` (default: the offscreen target) and waits for the GL
        to finish it, so `render_seconds` is what the frame cost (HUD included)."""
        fbo = fbo if fbo is not None else self.target.fbo
        t0 = time.perf_counter()
        self.renderer.render(fbo, self.view, self.scene.bodies, self.overlay(), self.hud_blocks())
        self.ctx.finish()
        self.render_seconds = time.perf_counter() - t0

    def image(self):
        """Renders into the offscreen target: (h, w, 3) uint8 RGB, top row first. The
        context is made current first: another App's standalone context may be (through
        the renderer's `use`, which tracks the current one: `with ctx:` would hand the
        previous one back behind its back, and the next GL object made, e.g. G's ground
        mesh, would land in no context)."""
        use(self.ctx)
        self.draw(self.target.fbo)
        return self.target.read()

    def panel_row(self, pixel):
        """Which line of the mode's panel (top-right HUD block) the pixel is on, or None."""
        lines = [str(s) for s in self.mode.panel_lines()]
        if not lines:
            return None
        hud = self.renderer.hud
        line_h = hud.font.get_linesize()
        w = max(hud.font.size(s)[0] for s in lines) + 2 * hud.padding
        x0, y0 = self.size[0] - w - hud.margin, hud.margin + hud.padding
        row = int((pixel[1] - y0) // line_h)
        if not (x0 <= pixel[0] < x0 + w) or not 0 <= row < len(lines):
            return None
        return row

    def release(self):
        with self.ctx:
            if self.target is not None:
                self.target.release()
            self.renderer.release()


def _gl_attributes():
    pygame.display.gl_set_attribute(pygame.GL_CONTEXT_MAJOR_VERSION, 3)
    pygame.display.gl_set_attribute(pygame.GL_CONTEXT_MINOR_VERSION, 3)
    pygame.display.gl_set_attribute(pygame.GL_CONTEXT_PROFILE_MASK,
                                    pygame.GL_CONTEXT_PROFILE_CORE)
    pygame.display.gl_set_attribute(pygame.GL_DEPTH_SIZE, 24)


class Window:
    """A pygame OPENGL | DOUBLEBUF window running an App; `frame()` is one loop iteration
    (events, fixed steps, draw, flip), `run()` loops until Esc or the window closes."""

    def __init__(self, size=(1280, 720), library=None, mode=None, max_fps=240):
        import moderngl
        pygame.display.init()
        pygame.font.init()
        _gl_attributes()
        self.surface = pygame.display.set_mode(tuple(size), pygame.OPENGL | pygame.DOUBLEBUF)
        pygame.display.set_caption("locomotion demo")
        self.ctx = moderngl.create_context()
        self.app = App(self.ctx, size, library, mode)
        self.clock = pygame.time.Clock()
        self.max_fps = max_fps
        self._last = time.perf_counter()

    def frame(self, capture=False):
        """One iteration; with capture, returns the frame read back from the window's back
        buffer (h, w, 3) uint8 before the flip, else None."""
        for event in pygame.event.get():
            self.app.handle_event(event)
        now = time.perf_counter()
        frame_dt, self._last = now - self._last, now
        t0 = time.perf_counter()
        self.app.tick(frame_dt)
        t1 = time.perf_counter()
        self.app.draw(self.ctx.screen)
        image = self.screenshot() if capture else None
        self.ctx.finish()
        t2 = time.perf_counter()
        pygame.display.flip()
        self.app.timing.note(frame_dt, t1 - t0, t2 - t1)
        if self.max_fps:
            self.clock.tick(self.max_fps)
        return image

    def screenshot(self):
        w, h = self.ctx.screen.size
        data = self.ctx.screen.read(components=3, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(h, w, 3)[::-1].copy()

    def run(self):
        try:
            while self.app.running:
                self.frame()
        finally:
            self.close()

    def close(self):
        self.app.release()
        pygame.display.quit()

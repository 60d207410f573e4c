"""Renderer: one call draws a frame (shadow mask, floor, characters, debug overlay, HUD)
into any framebuffer: a window's `ctx.screen` or an offscreen `RenderTarget.fbo`.

    ctx = create_context(headless=True)
    renderer = Renderer(ctx)
    figure = Figure.from_skeleton(skeleton)
    renderer.render(target.fbo, camera, [Bodies(figure, world_positions)], overlay, hud)

It knows skeletons (through Figure) and world joint positions, never the controller."""
from dataclasses import dataclass

import numpy as np

from .character import InstanceSet, Shapes
from .figure import Figure, as_batch, as_colours, pack_bones
from .floor import Floor
from .ground import GroundSurface
from .gl import use
from .shadow import ShadowMask

SKY = np.array([0.70, 0.76, 0.84])


@dataclass
class Bodies:
    """N characters sharing one figure: world joint positions (N, J, 3) or (J, 3) in metres,
    colours (N, 3) RGB in 0..1 (None: the palette)."""
    figure: Figure
    positions: np.ndarray
    colours: np.ndarray = None


@dataclass
class Frame:
    """Everything one rendered frame shows: what Renderer.render takes, as one value (the
    headless pipeline renders a sequence of these)."""
    camera: object
    bodies: list = ()
    overlay: object = None
    hud: list = None


class Renderer:
    def __init__(self, ctx, shadow_resolution=192, light_dir=(0.35, 1.0, 0.25),
                 fog=(25.0, 70.0), shadows=True):
        self.ctx = ctx
        self.light_dir = np.asarray(light_dir, np.float64) / np.linalg.norm(light_dir)
        self.fog = np.asarray(fog, np.float64)
        self.sky = SKY.copy()
        self.shadows = shadows
        self._hud = None
        use(ctx)
        self.shapes = Shapes(ctx)
        self.capsules = InstanceSet(self.shapes)
        self.spheres = InstanceSet(self.shapes)
        self.debug_capsules = InstanceSet(self.shapes)
        self.debug_cones = InstanceSet(self.shapes, "cone")
        self.floor = Floor(ctx)
        self.shadow = ShadowMask(ctx, shadow_resolution)
        self.ground = None   # a GroundSurface (set_ground): drawn instead of the flat floor

    @property
    def hud(self):
        """The HUD is created on first use: it is the only part that needs pygame."""
        if self._hud is None:
            from .hud import Hud
            self._hud = Hud(self.ctx)
        return self._hud

    def set_ground(self, fn):
        """The floor drawn from now on: a ground function fn(x, z) (locomotion/ground.py) as
        a mesh, or None for the flat floor at y = 0."""
        if self.ground is not None and self.ground.fn is fn:
            return
        use(self.ctx)
        if self.ground is not None:
            self.ground.release()
        self.ground = None if fn is None else GroundSurface(self.ctx, fn, self.fog[1] + 5.0)

    def upload(self, bodies):
        """Packs and uploads every character's capsules and spheres (one buffer per kind);
        returns the (K, 3) points used to fit the shadow region."""
        caps, sphs, points = [], [], []
        for b in bodies:
            pos = as_batch(b.positions, b.figure.num_joints)
            c, s = pack_bones(b.figure, pos, as_colours(b.colours, len(pos)))
            caps.append(c)
            sphs.append(s)
            points.append(pos.reshape(-1, 3))
        empty = np.zeros((0, 12), np.float32)
        self.capsules.set(np.concatenate(caps) if caps else empty)
        self.spheres.set(np.concatenate(sphs) if sphs else empty)
        return np.concatenate(points) if points else np.zeros((0, 3))

    def render(self, fbo, camera, bodies=(), overlay=None, hud=None, clear=True, size=None):
        """Draws one frame into `fbo`. overlay: a DebugDraw or None; hud: [(lines, anchor),
        ...] or None; size (w, h): the viewport, by default the framebuffer's size (pass the
        window's size after a resize: `ctx.screen` keeps the size it was created with)."""
        use(self.ctx)  # another context may have been made current since (gl.use)
        ctx = self.ctx
        size = tuple(int(v) for v in (size or fbo.size))
        view_proj = camera.view_projection(size)
        points = self.upload(bodies)
        if self.shadows:
            self.shadow.fit(points, camera.target, self.light_dir)
            # bones only: the joint spheres sit inside the bones' blurred shadow anyway,
            # and skipping them halves the mask's vertex work for a crowd
            self.shadow.render((self.capsules,), self.light_dir)
        fbo.use()
        ctx.viewport = (0, 0, *size)
        if clear:
            fbo.clear(*self.sky, 1.0, depth=1.0)
        ctx.enable(ctx.DEPTH_TEST)
        ctx.disable(ctx.CULL_FACE | ctx.BLEND)
        if self.ground is None:
            self.floor.draw(view_proj, camera.eye, camera.target, self.light_dir, self.sky,
                            self.fog)
            if self.shadows:
                self.shadow.draw_on_floor(view_proj, camera.eye, self.light_dir, self.fog)
        else:
            self.ground.draw(view_proj, camera.eye, camera.target, self.light_dir, self.sky,
                             self.fog)
            if self.shadows:
                low = points[:, 1].min() if len(points) else float(camera.target[1])
                self.ground.draw_shadow(self.shadow, view_proj, camera.eye, self.light_dir,
                                        self.fog, low)
        ctx.enable(ctx.DEPTH_TEST | ctx.CULL_FACE)
        lit = dict(camera=camera, size=size, light_dir=self.light_dir, sky=self.sky, fog=self.fog)
        self.capsules.draw_lit(**lit)
        self.spheres.draw_lit(**lit)
        if overlay is not None:
            # debug capsules and spheres are one impostor batch: they are drawn alike
            self.debug_capsules.set(np.concatenate([overlay.capsule_instances(),
                                                    overlay.sphere_instances()]))
            self.debug_cones.set(overlay.cone_instances())
            self.debug_capsules.draw_lit(**lit)
            self.debug_cones.draw_lit(**lit)
        if hud:
            self.hud.draw(size, hud)
        ctx.disable(ctx.DEPTH_TEST | ctx.CULL_FACE)

    def render_frame(self, fbo, frame):
        self.render(fbo, frame.camera, frame.bodies, frame.overlay, frame.hud)

    def release(self):
        use(self.ctx)
        for obj in (self.capsules, self.spheres, self.debug_capsules, self.debug_cones,
                    self.floor, self.shadow, self.shapes, self._hud, self.ground):
            if obj is not None:
                obj.release()

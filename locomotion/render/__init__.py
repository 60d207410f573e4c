"""moderngl renderer: skeletons as lit instanced capsules and spheres on a checkered floor
with a soft shadow, a follow camera, debug overlays, a HUD, and headless GIF/PNG output.
It draws world joint positions of skeletons and knows nothing of the controller.

    from locomotion.render import Renderer, Figure, Bodies, FollowCamera, DebugDraw
    renderer = Renderer(ctx)                    # ctx: window's or create_context(headless=True)
    renderer.render(ctx.screen, camera.camera, [Bodies(figure, positions)], overlay, hud)
"""
from .camera import Camera, FollowCamera, look_at, perspective
from .debug_draw import DebugDraw
from .figure import Figure, palette
from .gl import RenderTarget, create_context
from .renderer import Bodies, Frame, Renderer

__all__ = ["Bodies", "Camera", "DebugDraw", "Figure", "FollowCamera", "Frame", "Renderer",
           "RenderTarget", "create_context", "look_at", "palette", "perspective"]

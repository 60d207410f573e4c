"""moderngl renderer: skeletons as lit instanced capsules and spheres on a checkered floor
with a soft shadow, a follow camera, debug overlays, a HUD, and headless GIF/PNG output.
It draws world joint positions of skeletons and knows nothing of the controller.

    ctx = create_context()                      # the pygame window's; headless=True for EGL
    renderer = Renderer(ctx)
    figure = Figure.from_skeleton(skeleton)     # once per skeleton (metres, Y up)
    cam = FollowCamera(); cam.snap(root, yaw)
    each frame:
        cam.update(root_on_floor, heading_yaw, dt)          # orbit(d_yaw, d_pitch), zoom(f)
        overlay = DebugDraw(); overlay.root_trail(path)     # contacts, ik_targets, velocity...
        renderer.render(ctx.screen, cam.camera, [Bodies(figure, positions)], overlay,
                        hud=[(["line", ...], "topleft")])
    cam.camera.world_to_screen(points, size) / screen_to_ray(pixels, size)   # picking

Headless output: locomotion.render.offscreen (Offscreen, render_frames, follow_frames,
write_gif, write_contact_sheet).
"""
from .camera import Camera, FollowCamera, look_at, perspective
from .debug_draw import DebugDraw
from .figure import Figure, palette
from .gl import RenderTarget, create_context
from .renderer import Bodies, Frame, Renderer

__all__ = ["Bodies", "Camera", "DebugDraw", "Figure", "FollowCamera", "Frame", "Renderer",
           "RenderTarget", "create_context", "look_at", "palette", "perspective"]

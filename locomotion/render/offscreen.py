"""Headless output: render a sequence of frames offscreen (EGL, no display) into RGB arrays,
and write them as an animated GIF or a PNG contact sheet with Pillow, or an H.264 MP4 through
imageio-ffmpeg (the `video` extra, which ships its own ffmpeg), atomically.

    frames = render_frames(follow_frames(figure, positions, yaws, dt), size=(640, 360))
    write_gif(frames, "out.gif", fps=30)
    write_mp4(frames, "out.mp4", fps=30)
    write_contact_sheet(frames, "out.png", n=12)
"""
import numpy as np
from PIL import Image, ImageDraw

from ..fileio import atomic_path
from .camera import FollowCamera
from .gl import RenderTarget, create_context
from .renderer import Bodies, Frame, Renderer


class Offscreen:
    """A headless context, a renderer and a render target of `size` (w, h); `samples`
    multisampling (anti-aliasing) for output quality. `render(frame)` -> (h, w, 3) uint8."""

    def __init__(self, size=(640, 360), samples=4, ctx=None, **renderer_options):
        self.ctx = ctx or create_context(headless=True)
        self.renderer = Renderer(self.ctx, **renderer_options)
        self.target = RenderTarget(self.ctx, size, samples)

    @property
    def size(self):
        return self.target.size

    def render(self, frame):
        self.renderer.render_frame(self.target.fbo, frame)
        return self.target.read()

    def release(self):
        self.target.release()
        self.renderer.release()


def render_frames(frames, size=(640, 360), samples=4, offscreen=None):
    """Renders an iterable of Frame into a list of (h, w, 3) uint8 RGB arrays. Pass an
    Offscreen to reuse its context (its size wins); otherwise one is made and released."""
    own = offscreen is None
    off = Offscreen(size, samples) if own else offscreen
    try:
        return [off.render(f) for f in frames]
    finally:
        if own:
            off.release()


def follow_frames(figure, positions, yaws=None, dt=1.0 / 30.0, camera=None, root=None,
                  colours=None, overlay=None, hud=None):
    """Frames of one character's world positions (F, J, 3) watched by a follow camera that
    eases behind yaws (F,) when given. `root` is the joint the camera follows (default:
    the figure's first drawn joint, i.e. the hips); overlay(i) / hud(i), when given, are
    called per frame for that frame's DebugDraw and HUD blocks."""
    positions = np.asarray(positions, np.float64)
    cam = camera or FollowCamera()
    j = int(figure.spheres[0]) if root is None else int(root)
    ground = positions[:, j] * (1.0, 0.0, 1.0)
    cam.snap(ground[0], None if yaws is None else yaws[0])
    for i in range(len(positions)):
        cam.update(ground[i], None if yaws is None else yaws[i], dt)
        yield Frame(cam.camera, [Bodies(figure, positions[i], colours)],
                    overlay(i) if overlay else None, hud(i) if hud else None)


def _centiseconds(n, fps):
    """Per-frame GIF delays in ms: GIF counts in 1/100 s, so the delays alternate (e.g.
    30, 40, 30 ms at 30 fps) to keep the average rate exact."""
    ticks = np.round(np.arange(n + 1) * 100.0 / fps).astype(int)
    return [int(max(d, 1)) * 10 for d in np.diff(ticks)]


def write_gif(frames, path, fps=30):
    """An animated, looping GIF of RGB frames, one shared palette (no frame-to-frame
    colour flicker), written atomically."""
    if not len(frames):
        raise ValueError("write_gif: no frames")
    if fps <= 0:
        raise ValueError(f"write_gif: fps {fps} must be positive")
    # the shared palette comes from a strip of a few frames spread over the clip
    picks = np.linspace(0, len(frames) - 1, min(len(frames), 6)).round().astype(int)
    strip = Image.fromarray(np.concatenate([frames[i] for i in picks], axis=0))
    palette = strip.quantize(colors=255, method=Image.Quantize.MEDIANCUT)
    images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE)
              for f in frames]
    with atomic_path(path, suffix=".gif") as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=_centiseconds(len(images), fps), loop=0, optimize=False)
    return path


VIDEO_EXTRA = "pip install -e '.[video]'"


def mp4_available():
    """Whether MP4 can be written: the `video` extra (imageio-ffmpeg) is installed."""
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        return False
    return True


def even_frame(frame):
    """The frame with its last row / column repeated where the height / width is odd:
    yuv420p subsamples colour 2x2, so H.264 in it needs even sizes."""
    h, w = frame.shape[:2]
    return np.pad(frame, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge") if h % 2 or w % 2 \
        else frame


def write_mp4(frames, path, fps=30):
    """An H.264 MP4 (yuv420p, plays in browsers, players and editors) of RGB frames, piped
    to the ffmpeg that imageio-ffmpeg ships, written atomically. Odd sizes gain one row /
    column (even_frame)."""
    if not len(frames):
        raise ValueError("write_mp4: no frames")
    if fps <= 0:
        raise ValueError(f"write_mp4: fps {fps} must be positive")
    try:
        import imageio_ffmpeg
    except ImportError:
        raise RuntimeError(f"MP4 output needs the video extra: {VIDEO_EXTRA}") from None
    h, w = even_frame(frames[0]).shape[:2]
    with atomic_path(path, suffix=".mp4") as tmp:
        writer = imageio_ffmpeg.write_frames(tmp, (w, h), fps=float(fps), pix_fmt_in="rgb24",
                                             pix_fmt_out="yuv420p", macro_block_size=2,
                                             output_params=["-movflags", "+faststart"])
        writer.send(None)
        try:
            for f in frames:
                writer.send(np.ascontiguousarray(even_frame(f), dtype=np.uint8))
        finally:
            writer.close()
    return path


def contact_indices(count, n):
    """n frame indices evenly spaced over count frames, first and last included."""
    n = max(1, min(int(n), count))
    return np.linspace(0, count - 1, n).round().astype(int)


def write_contact_sheet(frames, path, n=12, columns=None, max_width=1920, labels=None):
    """A PNG grid of n evenly spaced frames (scaled so the sheet is at most max_width
    pixels wide), each labelled with its frame index or labels[i]. Returns the indices."""
    if not len(frames):
        raise ValueError("write_contact_sheet: no frames")
    idx = contact_indices(len(frames), n)
    cols = int(columns or int(np.ceil(np.sqrt(len(idx)))))
    rows = int(np.ceil(len(idx) / cols))
    h, w = frames[0].shape[:2]
    scale = min(1.0, max_width / (cols * w))
    tw, th = max(1, int(w * scale)), max(1, int(h * scale))
    gap = 4
    sheet = Image.new("RGB", (cols * tw + (cols + 1) * gap, rows * th + (rows + 1) * gap),
                      (24, 26, 30))
    draw = ImageDraw.Draw(sheet)
    for k, i in enumerate(idx):
        x, y = gap + (k % cols) * (tw + gap), gap + (k // cols) * (th + gap)
        sheet.paste(Image.fromarray(frames[i]).resize((tw, th), Image.Resampling.LANCZOS), (x, y))
        text = str(labels[i]) if labels is not None else f"frame {i}"
        ty = y + th - 15  # bottom-right: the demo's HUD uses the other corners
        tx = x + tw - (7 * len(text) + 6)
        draw.rectangle([tx, ty, x + tw, ty + 15], fill=(0, 0, 0))
        draw.text((tx + 3, ty + 2), text, fill=(255, 255, 255))
    with atomic_path(path, suffix=".png") as tmp:
        sheet.save(tmp, format="PNG")
    return idx

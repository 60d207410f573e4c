"""Render benchmark (`python -m locomotion.bench render [--json] [--quick]`): milliseconds per
frame at 1280x720 for 1 and 100 walking characters, offscreen on this machine's OpenGL
(Mesa llvmpipe when there is no GPU), plus the readback and GIF-frame costs of headless
output. Each frame is finished (glFinish) before the clock stops, as a window's buffer swap
would; readback is timed separately because a window never reads pixels."""
import os
import time

import numpy as np

from . import MOCAP_WALK, REPO

SIZE = (1280, 720)


def walk_positions():
    """(label, skeleton, world positions (F, J, 3) in metres) of a walk: the built-in clip,
    else the mocap take."""
    from ..io import bvh
    path = REPO / "assets" / "walk.bvh"
    if not path.is_file():
        path = MOCAP_WALK
    clip = bvh.load(path).to_metres_y_up()
    return path.name, clip.skeleton, clip.global_positions()


def crowd(positions, frame, n, root, spacing=2.0):
    """n characters on a square grid, each at its own phase of the walk, with the root's
    ground motion removed so the grid keeps its shape: (n, J, 3)."""
    F = len(positions)
    side = int(np.ceil(np.sqrt(n)))
    out = np.empty((n,) + positions.shape[1:])
    for k in range(n):
        p = positions[(frame + 7 * k) % F]
        cell = np.array([(k % side - (side - 1) / 2), 0.0, (k // side - (side - 1) / 2)]) * spacing
        out[k] = p - p[root] * (1.0, 0.0, 1.0) + cell
    return out


def _time_frames(cases, ctx, frames, blocks=5):
    """Per-frame wall times (ms) of each case's draw(i) + glFinish, {name: (frames,)}.
    Every case is warmed up first (llvmpipe compiles shader variants on first use), then
    the cases take turns in blocks, so a load change on a shared machine hits them alike."""
    for draw, _ in cases.values():
        for i in range(10):
            draw(i)
            ctx.finish()
    ms = {name: [] for name in cases}
    for b in range(blocks):
        for name, (draw, n) in cases.items():
            for i in range(b * n // blocks, (b + 1) * n // blocks):
                t0 = time.perf_counter()
                draw(i)
                ctx.finish()
                ms[name].append((time.perf_counter() - t0) * 1e3)
    return {name: np.array(v) for name, v in ms.items()}


def _summary(ms):
    return {"median_ms": float(np.median(ms)), "p90_ms": float(np.percentile(ms, 90)),
            "fps": float(1e3 / np.median(ms))}


class _Scene:
    """The benchmark's character, renderer and framebuffers; draw_* render frame i."""

    def __init__(self):
        from ..render.figure import Figure
        from ..render.gl import RenderTarget, create_context
        from ..render.renderer import Renderer
        self.label, self.skeleton, self.positions = walk_positions()
        self.figure = Figure.from_skeleton(self.skeleton)
        self.hips = int(self.figure.spheres[0])
        self.ctx = create_context(headless=True)
        self.renderer = Renderer(self.ctx)
        self.target = RenderTarget(self.ctx, SIZE)
        self.gif_target = RenderTarget(self.ctx, (640, 360), samples=4)

    def draw_one(self, i, extras=False, fbo=None):
        from ..render.camera import FollowCamera
        from ..render.debug_draw import DebugDraw
        from ..render.renderer import Bodies
        k = i % len(self.positions)
        p = self.positions[k]
        cam = FollowCamera()
        cam.snap(p[self.hips] * (1, 0, 1), 0.4)
        overlay = hud = None
        if extras:  # what the demo draws with F1 on: trail, heading, a 3-line HUD
            overlay = DebugDraw()
            overlay.root_trail(self.positions[max(0, k - 60):k + 1, self.hips])
            overlay.heading(p[self.hips], 0.0)
            hud = [([f"frame {i}", "mode: locomotion", "fps 60.0 update 1.00 ms render 9.99 ms"],
                    "topleft")]
        self.renderer.render(fbo or self.target.fbo, cam.camera, [Bodies(self.figure, p)],
                             overlay, hud)

    def draw_crowd(self, i, n=100):
        from ..render.camera import FollowCamera
        from ..render.renderer import Bodies
        cam = FollowCamera(distance=26.0, pitch=0.55)
        cam.snap(np.zeros(3), 0.3)
        bodies = [Bodies(self.figure, crowd(self.positions, i, n, self.hips))]
        self.renderer.render(self.target.fbo, cam.camera, bodies)

    def gif_frame(self, i):
        self.draw_one(i, fbo=self.gif_target.fbo)
        self.gif_target.read()

    def release(self):
        for res in (self.renderer, self.target, self.gif_target):
            res.release()


def run(quick=False):
    scene = _Scene()
    ctx, frames = scene.ctx, 30 if quick else 150
    ms = _time_frames({"1": (scene.draw_one, frames),
                       "1+overlay+hud": (lambda i: scene.draw_one(i, True), frames),
                       "100": (scene.draw_crowd, max(10, frames // 3)),
                       "read": (lambda i: scene.target.read(), frames // 3),
                       "gif": (scene.gif_frame, frames // 3)}, ctx, frames)
    obj = {"size": list(SIZE), "renderer": ctx.info.get("GL_RENDERER", "?"),
           "cpus": os.cpu_count(), "skeleton": scene.label, "joints": scene.skeleton.num_joints,
           "bones": len(scene.figure.bones),
           "characters": {k: _summary(ms[k]) for k in ("1", "1+overlay+hud", "100")},
           "readback_ms": float(np.median(ms["read"])),
           "gif_frame_640x360_msaa4_ms": float(np.median(ms["gif"]))}
    scene.release()
    return obj, _lines(obj)


def _lines(obj):
    w, h = obj["size"]
    lines = [f"render: {w}x{h} offscreen, {obj['renderer']}, {obj['cpus']} CPUs; "
             f"{obj['skeleton']} ({obj['joints']} joints, {obj['bones']} capsules per character)"]
    names = {"1": "1 character", "1+overlay+hud": "1 character + overlays + HUD",
             "100": "100 characters"}
    for key, r in obj["characters"].items():
        target = "   [target >= 60 fps]" if key == "1" else ""
        lines.append(f"{names[key]:>30}: {r['median_ms']:6.2f} ms/frame median, "
                     f"p90 {r['p90_ms']:6.2f} ms  ({r['fps']:5.1f} fps){target}")
    lines.append(f"{'readback ' + f'{w}x{h}':>30}: {obj['readback_ms']:6.2f} ms (headless output only)")
    lines.append(f"{'GIF frame 640x360 4xMSAA':>30}: {obj['gif_frame_640x360_msaa4_ms']:6.2f} ms "
                 "(render + readback)")
    return lines

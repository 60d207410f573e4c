"""HUD text: lines rendered with pygame.font (which needs no window) into an RGBA texture and
drawn as a screen-space quad over a translucent panel. Each block keeps its texture and
re-renders only when its text changes. The only module of render/ that imports pygame."""
import os

import numpy as np

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # its banner would go to stdout (--json)
import pygame  # noqa: E402

from .gl import program, set_uniforms

HUD_VS = """
uniform vec4 rect;        // x, y, w, h in pixels, origin top-left
uniform vec2 screen;
uniform vec2 used;        // the part of the texture the text fills (0..1)
in vec2 in_pos;           // 0..1
out vec2 v_uv;
void main() {
    vec2 px = rect.xy + in_pos * rect.zw;
    v_uv = in_pos * used;
    gl_Position = vec4(px.x / screen.x * 2.0 - 1.0, 1.0 - px.y / screen.y * 2.0, 0.0, 1.0);
}
"""

HUD_FS = """
uniform sampler2D text;
uniform vec4 panel;       // rgb, alpha behind the text
in vec2 v_uv;
out vec4 frag;
void main() {
    vec4 t = texture(text, v_uv);
    frag = vec4(mix(panel.rgb, t.rgb, t.a), t.a + panel.a * (1.0 - t.a));
}
"""

ANCHORS = ("topleft", "topright", "bottomleft", "bottomright", "center")


class _Block:
    """One text block's texture: allocated with spare room (sizes rounded up to 64 pixels)
    so text that changes every frame (fps, timings) re-uploads pixels, not textures."""

    def __init__(self):
        self.key, self.texture, self.size = None, None, (0, 0)


def _room(n):
    return max(64, -(-n // 64) * 64)


class Hud:
    """`draw(fbo_size, blocks)` with blocks = [(lines, anchor), ...]; anchor one of ANCHORS."""

    def __init__(self, ctx, font_size=18, margin=10, padding=6):
        if not pygame.font.get_init():
            pygame.font.init()
        self.ctx, self.margin, self.padding = ctx, margin, padding
        self.font = pygame.font.Font(None, font_size)
        self.prog = program(ctx, HUD_VS, HUD_FS)
        quad = np.array([0, 0, 1, 0, 0, 1, 1, 1], np.float32)
        self._vbo = ctx.buffer(quad.tobytes())
        self.vao = ctx.vertex_array(self.prog, [(self._vbo, "2f", "in_pos")])
        self._blocks = {}

    def _texture(self, slot, lines):
        block = self._blocks.setdefault(slot, _Block())
        key = tuple(lines)
        if key == block.key:
            return block
        surfaces = [self.font.render(line, True, (240, 240, 240)) for line in lines]
        gap = self.font.get_linesize()
        w = max([s.get_width() for s in surfaces] + [1]) + 2 * self.padding
        h = gap * len(lines) + 2 * self.padding
        canvas = pygame.Surface((w, h), pygame.SRCALPHA)
        for i, s in enumerate(surfaces):
            canvas.blit(s, (self.padding, self.padding + i * gap))
        data = pygame.image.tobytes(canvas, "RGBA")  # row 0 = top, as the quad's v = 0
        tex = block.texture
        if tex is None or tex.size[0] < w or tex.size[1] < h:
            if tex is not None:
                tex.release()
            tex = block.texture = self.ctx.texture((_room(w), _room(h)), 4)
            tex.filter = (self.ctx.NEAREST, self.ctx.NEAREST)  # pixel-aligned text
        tex.write(data, viewport=(0, 0, w, h))
        block.key, block.size = key, (w, h)
        return block

    def _place(self, anchor, size, screen):
        w, h = size
        m = self.margin
        x = {"topleft": m, "bottomleft": m, "topright": screen[0] - w - m,
             "bottomright": screen[0] - w - m, "center": (screen[0] - w) // 2}[anchor]
        y = {"topleft": m, "topright": m, "bottomleft": screen[1] - h - m,
             "bottomright": screen[1] - h - m, "center": (screen[1] - h) // 2}[anchor]
        return x, y

    def draw(self, screen_size, blocks):
        ctx = self.ctx
        ctx.disable(ctx.DEPTH_TEST | ctx.CULL_FACE)
        ctx.enable(ctx.BLEND)
        ctx.blend_func = ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA
        for slot, (lines, anchor) in enumerate(blocks):
            if anchor not in ANCHORS:
                raise ValueError(f"hud anchor {anchor!r}: expected one of {', '.join(ANCHORS)}")
            if not lines:
                continue
            block = self._texture(slot, [str(s) for s in lines])
            x, y = self._place(anchor, block.size, screen_size)
            block.texture.use(location=0)
            set_uniforms(self.prog, text=0, screen=np.array(screen_size, float),
                         rect=np.array([x, y, *block.size], float),
                         used=np.array(block.size, float) / block.texture.size,
                         panel=np.array([0.05, 0.06, 0.08, 0.55]))
            self.vao.render(mode=ctx.TRIANGLE_STRIP)
        ctx.disable(ctx.BLEND)

    def release(self):
        for b in self._blocks.values():
            if b.texture is not None:
                b.texture.release()
        self.vao.release()
        self._vbo.release()
        self.prog.release()

"""The floor: one large quad at y = 0 that moves with the camera focus (so it never ends),
shaded procedurally: a box-filtered 1 m checkerboard, anti-aliased grid lines every metre
(stronger every 5 m) that fade out with distance, the projected soft shadow, and fog into
the horizon colour. The shadow is multiplied in afterwards over its own region only
(shadow.py), which is much cheaper on a software rasteriser than a texture fetch for
every floor pixel."""
import numpy as np

from .gl import program, set_uniforms

FLOOR_VS = """
uniform mat4 view_proj;
uniform vec3 placement;   // centre x, centre z, half size
in vec2 in_pos;
out vec3 v_world;
void main() {
    v_world = vec3(placement.x + in_pos.x * placement.z, 0.0, placement.y + in_pos.y * placement.z);
    gl_Position = view_proj * vec4(v_world, 1.0);
}
"""

AMBIENT, DIRECT = 0.42, 0.72  # floor lighting; shadow.py dims the DIRECT part

FLOOR_FS = """
uniform vec3 eye;
uniform vec3 light_dir;
uniform vec3 sky;
uniform vec2 fog;          // start, end distance
uniform vec2 grid_fade;    // grid lines vanish between these distances
in vec3 v_world;
out vec4 frag;

// 1 where the pixel covers a line at integer multiples of `period`, anti-aliased by the
// pixel's footprint so far-away lines blend instead of flickering
float grid(vec2 xz, float period, float width) {
    vec2 p = xz / period;
    vec2 fw = max(fwidth(p), 1e-5);
    vec2 d = abs(fract(p - 0.5) - 0.5) / fw;
    return 1.0 - clamp(min(d.x, d.y) - width, 0.0, 1.0);
}

// box-filtered checker (analytic integral over the pixel footprint): no moire at grazing angles
float checker(vec2 p) {
    vec2 w = max(fwidth(p), 1e-5);
    vec2 i = 2.0 * (abs(fract((p - 0.5 * w) * 0.5) - 0.5) - abs(fract((p + 0.5 * w) * 0.5) - 0.5)) / w;
    return 0.5 - 0.5 * i.x * i.y;
}

void main() {
    vec2 xz = v_world.xz;
    float dist = distance(eye.xz, xz);
    vec3 base = mix(vec3(0.56, 0.57, 0.58), vec3(0.47, 0.48, 0.50), checker(xz));
    float fade = 1.0 - smoothstep(grid_fade.x, grid_fade.y, dist);
    float lines = max(grid(xz, 1.0, 0.0) * 0.75, grid(xz, 5.0, 0.5));
    base = mix(base, vec3(0.30, 0.32, 0.35), lines * fade * 0.8);
    vec3 c = base * (AMBIENT + DIRECT * max(light_dir.y, 0.0));
    frag = vec4(mix(c, sky, smoothstep(fog.x, fog.y, dist)), 1.0);
}
"""


class Floor:
    def __init__(self, ctx):
        self.ctx = ctx
        self.prog = program(ctx, FLOOR_VS, FLOOR_FS, {"AMBIENT": AMBIENT, "DIRECT": DIRECT})
        quad = np.array([-1, -1, 1, -1, -1, 1, 1, 1], np.float32)
        self._vbo = ctx.buffer(quad.tobytes())
        self.vao = ctx.vertex_array(self.prog, [(self._vbo, "2f", "in_pos")])

    def draw(self, view_proj, eye, focus, light_dir, sky, fog, grid_fade=(12.0, 45.0)):
        # the quad follows the focus on whole 5 m steps; its half size reaches the fog's end
        step = 5.0
        centre = np.round(np.asarray(focus)[[0, 2]] / step) * step
        set_uniforms(self.prog, view_proj=view_proj, eye=eye, light_dir=light_dir, sky=sky,
                     fog=np.asarray(fog), grid_fade=np.asarray(grid_fade),
                     placement=np.array([centre[0], centre[1], fog[1] + step]))
        self.vao.render(mode=self.ctx.TRIANGLE_STRIP)

    def release(self):
        self.vao.release()
        self._vbo.release()
        self.prog.release()

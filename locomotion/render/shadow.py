"""Soft projected shadow: the casters are flattened onto the floor along the light into a
coverage mask in floor coordinates (a square region around the characters: each capsule's
bounding box is projected, and every texel it covers casts a ray towards the light at the
exact capsule), blurred separably, and multiplied onto the floor. The floor is a plane
under every caster, so no depth comparison is needed: no acne, no peter-panning, and the
cost is one small render plus two blur passes whatever the screen size."""
import numpy as np

from .character import BOUNDS_GLSL, RAY_GLSL
from .floor import AMBIENT, DIRECT
from .gl import program, set_uniforms

MASK_VS = BOUNDS_GLSL + """
uniform mat4 flatten;     // world -> mask coordinates: along the light onto y = 0, then the region
uniform vec3 region;      // centre x, centre z, half size (metres)
out vec2 v_ground;
flat out vec4 v_a;
flat out vec4 v_b;
void main() {
    vec2 q = impostor_corner(flatten);
    v_ground = region.xy + q * region.z;
    v_a = in_a; v_b = in_b;
    gl_Position = vec4(q, 0.0, 1.0);
}
"""

# a floor point is in shadow when its ray towards the light hits the capsule
MASK_FS = RAY_GLSL + """
uniform vec3 light_dir;
in vec2 v_ground;
flat in vec4 v_a;
flat in vec4 v_b;
out vec4 coverage;
void main() {
    vec3 ro = vec3(v_ground.x, 0.0, v_ground.y);
    if (ray_capsule(ro, light_dir, v_a.xyz, v_b.xyz, v_a.w) < 0.0) discard;
    coverage = vec4(1.0);
}
"""

BLUR_VS = """
in vec2 in_pos;
out vec2 v_uv;
void main() { v_uv = in_pos * 0.5 + 0.5; gl_Position = vec4(in_pos, 0.0, 1.0); }
"""

# a 17-texel Gaussian (sigma 3 texels) folded into 9 bilinear fetches: each pair of
# neighbouring taps becomes one fetch between them, weighted by their sum
BLUR_FS = """
uniform sampler2D source;
uniform vec2 step;        // one texel along the blur direction, times the spread
in vec2 v_uv;
out vec4 value;
void main() {
    const float w[5] = float[](0.13357, 0.23331, 0.13593, 0.05138, 0.01259);
    const float o[5] = float[](0.0, 1.45843, 3.40398, 5.35181, 7.30294);
    float s = texture(source, v_uv).r * w[0];
    for (int i = 1; i < 5; ++i) {
        s += texture(source, v_uv + step * o[i]).r * w[i];
        s += texture(source, v_uv - step * o[i]).r * w[i];
    }
    value = vec4(s);
}
"""

# Multiplies the already drawn floor over the mask's region: the floor colour is
# base * (AMBIENT + DIRECT * Ly); in shadow the direct part shrinks by `strength * mask`.
# Fog (applied by the floor) fades the darkening out with distance.
DECAL_VS = """
uniform mat4 view_proj;
uniform vec3 region;
in vec2 in_pos;
out vec2 v_uv;
out vec2 v_xz;
void main() {
    v_uv = in_pos * 0.5 + 0.5;
    v_xz = region.xy + in_pos * region.z;
    gl_Position = view_proj * vec4(v_xz.x, 0.0, v_xz.y, 1.0);
}
"""

DECAL_FS = """
uniform sampler2D mask;
uniform vec3 eye;
uniform vec3 light_dir;
uniform vec2 fog;
uniform float strength;
in vec2 v_uv;
in vec2 v_xz;
out vec4 factor;
void main() {
    float direct = DIRECT * max(light_dir.y, 0.0);
    float s = texture(mask, v_uv).r * strength;
    float f = (AMBIENT + direct * (1.0 - s)) / (AMBIENT + direct);
    f = mix(f, 1.0, smoothstep(fog.x, fog.y, distance(eye.xz, v_xz)));
    factor = vec4(vec3(f), 1.0);
}
"""


class ShadowMask:
    """Renders and blurs the mask; `texture` and `region` are what the floor decal samples.
    `region` (cx, cz, half) is a square fitted around the casters' shadow footprint, so the
    mask's texels are spent where the shadow is and the decal covers few pixels; past
    `max_half` metres (a spread-out crowd) it centres on the camera focus instead.
    `penumbra` is the blur's standard deviation in metres."""

    STEP = 0.25      # region half sizes are multiples of this, so texels rarely change size
    MARGIN = 0.35    # metres around the footprint: bone radii plus the blur's reach

    def __init__(self, ctx, resolution=192, max_half=30.0, penumbra=0.045):
        self.ctx, self.resolution = ctx, int(resolution)
        self.max_half, self.penumbra = float(max_half), float(penumbra)
        size = (self.resolution, self.resolution)
        # RGBA8 although one channel is used: llvmpipe samples it twice as fast as R8
        self.textures = [ctx.texture(size, 4, dtype="f1") for _ in range(2)]
        for t in self.textures:
            t.repeat_x = t.repeat_y = False  # clamp: the border texels are 0 (margin)
        self.fbos = [ctx.framebuffer(color_attachments=[t]) for t in self.textures]
        self.mask_prog = program(ctx, MASK_VS, MASK_FS)
        self.blur_prog = program(ctx, BLUR_VS, BLUR_FS)
        quad = np.array([-1, -1, 3, -1, -1, 3], np.float32)  # one full-screen triangle
        self._quad = ctx.buffer(quad.tobytes())
        self.blur_vao = ctx.vertex_array(self.blur_prog, [(self._quad, "2f", "in_pos")])
        self.decal_prog = program(ctx, DECAL_VS, DECAL_FS, {"AMBIENT": AMBIENT, "DIRECT": DIRECT})
        square = np.array([-1, -1, 1, -1, -1, 1, 1, 1], np.float32)
        self._square = ctx.buffer(square.tobytes())
        self.decal_vao = ctx.vertex_array(self.decal_prog, [(self._square, "2f", "in_pos")])
        self.region = np.array([0.0, 0.0, self.STEP])

    @property
    def texture(self):
        return self.textures[0]

    def fit(self, casters, focus, light_dir):
        """Chooses the region from the casters' joint positions (K, 3), the camera focus
        (3,) and the direction towards the light."""
        if len(casters) == 0:
            self.region = np.array([focus[0], focus[2], self.STEP])
            return
        ground = casters - np.outer(casters[:, 1] / light_dir[1], light_dir)
        xz = np.concatenate([casters[:, [0, 2]], ground[:, [0, 2]]])
        lo, hi = xz.min(0), xz.max(0)
        half = 0.5 * float(np.max(hi - lo)) + self.MARGIN
        half = np.ceil(half / self.STEP) * self.STEP
        centre = 0.5 * (lo + hi)
        if half > self.max_half:
            half, centre = self.max_half, np.array([focus[0], focus[2]])
        # snap to whole texels so a walking character's shadow does not shimmer
        texel = 2.0 * half / self.resolution
        self.region = np.array([*(np.round(centre / texel) * texel), half])

    def flatten(self, light_dir):
        """(4, 4) affine map of a world point to mask coordinates (-1..1 over the region):
        slide along the light to the floor (x - y Lx/Ly, z - y Lz/Ly), then scale."""
        cx, cz, half = self.region
        m = np.zeros((4, 4))
        m[0, :] = (1.0, -light_dir[0] / light_dir[1], 0.0, -cx)
        m[1, :] = (0.0, -light_dir[2] / light_dir[1], 1.0, -cz)
        m[:2] /= half
        m[3, 3] = 1.0
        return m

    def render(self, instance_sets, light_dir):
        """Leaves the mask framebuffer bound: the caller binds its own target next."""
        ctx = self.ctx
        ctx.viewport = (0, 0, self.resolution, self.resolution)
        ctx.disable(ctx.DEPTH_TEST | ctx.CULL_FACE)  # flattened triangles may face either way
        self.fbos[0].use()
        self.fbos[0].clear(0.0)
        set_uniforms(self.mask_prog, light_dir=light_dir, region=self.region,
                     flatten=self.flatten(light_dir))
        for s in instance_sets:
            s.draw(self.mask_prog)
        # the kernel has sigma 3 texels at spread 1: scale it to `penumbra` metres, within
        # what 9 bilinear fetches cover without gaps
        texel = 2.0 * self.region[2] / self.resolution
        spread = float(np.clip(self.penumbra / (3.0 * texel), 0.0, 1.5))
        for src, dst, axis in ((0, 1, (1.0, 0.0)), (1, 0, (0.0, 1.0))):
            self.fbos[dst].use()
            self.textures[src].use(location=0)
            set_uniforms(self.blur_prog, source=0,
                         step=np.array(axis) * spread / self.resolution)
            self.blur_vao.render()

    def draw_on_floor(self, view_proj, eye, light_dir, fog, strength=0.75):
        """Darkens the floor drawn in the bound framebuffer. Call after the floor and before
        anything standing on it: it is drawn without depth test (it lies in the floor's
        plane, so a depth test would z-fight) and would darken what is already there."""
        ctx = self.ctx
        ctx.disable(ctx.DEPTH_TEST | ctx.CULL_FACE)
        ctx.enable(ctx.BLEND)
        ctx.blend_func = ctx.ZERO, ctx.SRC_COLOR
        self.texture.use(location=0)
        set_uniforms(self.decal_prog, view_proj=view_proj, region=self.region, mask=0, eye=eye,
                     light_dir=light_dir, fog=np.asarray(fog), strength=float(strength))
        self.decal_vao.render(mode=ctx.TRIANGLE_STRIP)
        ctx.disable(ctx.BLEND)
        ctx.blend_func = ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA

    def release(self):
        for obj in (*self.fbos, *self.textures, self.mask_prog, self.blur_prog, self.blur_vao,
                    self._quad, self.decal_prog, self.decal_vao, self._square):
            obj.release()

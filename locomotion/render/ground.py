"""Uneven ground (a `ground=fn` surface, locomotion/ground.py) drawn as a mesh of its
heights around the camera focus, shaded as the flat floor is (checkers, grid lines, fog;
lit by its normals), and the shadow mask multiplied onto it.

The mesh is a grid, fine near the focus (stairs and slopes read clearly) and coarser with
distance out to the fog; it is rebuilt when the focus moves to another grid step. A surface
point's shadow is the mask's texel at the point slid along the light onto y = 0, which is
where the mask (shadow.py) is rendered, so the flat floor's mask serves any surface."""
import numpy as np

from ..ground import Sampler
from .floor import AMBIENT, DIRECT, FLOOR_FS
from .gl import program, set_uniforms
from .shadow import DECAL_FS

FINE_M = 0.1         # cell size near the focus
FINE_HALF_M = 3.0    # ... out to this far from the grid's centre
GROWTH = 1.2         # beyond, each cell this x larger than the last
SNAP_M = 2.0         # the grid's centre moves in steps of this
DEPTH_BIAS = 1e-4    # the shadow pass is drawn this much nearer (a fraction of w)
SHADOW_REACH_M = 1.0 # shadows fall on the ground within this of the casters' feet's

GROUND_VS = """
uniform mat4 view_proj;
in vec3 in_pos;
in vec3 in_normal;
out vec3 v_world;
out vec3 v_normal;
void main() {
    v_world = in_pos;
    v_normal = in_normal;
    gl_Position = view_proj * vec4(in_pos, 1.0);
}
"""

LIT = "max(dot(normalize(v_normal), light_dir), 0.0)"
GROUND_FS = FLOOR_FS.replace("in vec3 v_world;", "in vec3 v_world;\nin vec3 v_normal;").replace(
    "max(light_dir.y, 0.0)", LIT)

DECAL_VS = """
uniform mat4 view_proj;
uniform vec3 region;
uniform vec3 light_dir;
in vec3 in_pos;
in vec3 in_normal;
out vec2 v_uv;
out vec2 v_xz;
out vec3 v_normal;
void main() {
    vec2 flat_xz = in_pos.xz - in_pos.y * light_dir.xz / light_dir.y;
    v_uv = (flat_xz - region.xy) / region.z * 0.5 + 0.5;
    v_xz = in_pos.xz;
    v_normal = in_normal;
    gl_Position = view_proj * vec4(in_pos, 1.0);
    gl_Position.z -= DEPTH_BIAS * gl_Position.w;
}
"""

GROUND_DECAL_FS = DECAL_FS.replace("in vec2 v_xz;", "in vec2 v_xz;\nin vec3 v_normal;").replace(
    "max(light_dir.y, 0.0)", LIT)


def grid_offsets(reach):
    """Sorted offsets from the grid's centre: FINE_M apart out to FINE_HALF_M, then growing
    by GROWTH per cell out to `reach` metres."""
    d = list(np.arange(0.0, FINE_HALF_M + 1e-9, FINE_M))
    step = FINE_M
    while d[-1] < reach:
        step *= GROWTH
        d.append(d[-1] + step)
    d = np.array(d)
    return np.concatenate([-d[:0:-1], d])


def _cells(n, i0, i1, k0, k1):
    """Triangle indices (int32) of the grid cells [i0, i1) x [k0, k1) of an n x n grid
    (vertex i * n + k at offsets i along x, k along z)."""
    i, k = np.arange(i0, i1), np.arange(k0, k1)
    a = (i[:, None] * n + k[None, :]).ravel()
    return np.stack([a, a + n, a + 1, a + 1, a + n, a + n + 1], -1).astype(np.int32)


class GroundSurface:
    """The mesh of one ground function; `draw` it where the flat floor would be drawn and
    `draw_shadow` the mask onto it afterwards."""

    def __init__(self, ctx, fn, reach=75.0):
        self.ctx, self.fn = ctx, fn
        self.sampler = Sampler(fn, "ground")
        self.offsets = grid_offsets(reach)
        defines = {"AMBIENT": AMBIENT, "DIRECT": DIRECT}
        self.prog = program(ctx, GROUND_VS, GROUND_FS, defines)
        self.decal_prog = program(ctx, DECAL_VS, GROUND_DECAL_FS,
                                  dict(defines, DEPTH_BIAS=DEPTH_BIAS))
        n = len(self.offsets)
        self._ibo = ctx.buffer(_cells(n, 0, n - 1, 0, n - 1).tobytes())
        self._decal_ibo = ctx.buffer(reserve=self._ibo.size)
        self._vbo = ctx.buffer(reserve=n * n * 6 * 4)
        layout = [(self._vbo, "3f 3f", "in_pos", "in_normal")]
        self.vao = ctx.vertex_array(self.prog, layout, self._ibo)
        self.decal_vao = ctx.vertex_array(self.decal_prog, layout, self._decal_ibo)
        self.centre, self.heights = None, None

    def _build(self, centre):
        x = centre[0] + self.offsets
        z = centre[1] + self.offsets
        X, Z = np.meshgrid(x, z, indexing="ij")
        h, _ = self.sampler(X, Z)
        # the mesh's own normals (not the function's): a riser between two grid points is
        # a steep face and shades as one
        gx, gz = np.gradient(h, x, z)
        normal = np.stack([-gx, np.ones_like(h), -gz], -1)
        normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
        v = np.concatenate([np.stack([X, h, Z], -1), normal], -1)
        self._vbo.write(v.astype(np.float32).tobytes())
        self.centre, self.heights = centre, h

    def draw(self, view_proj, eye, focus, light_dir, sky, fog, grid_fade=(12.0, 45.0)):
        centre = tuple(np.round(np.asarray(focus, float)[[0, 2]] / SNAP_M) * SNAP_M)
        if centre != self.centre:
            self._build(centre)
        set_uniforms(self.prog, view_proj=view_proj, eye=eye, light_dir=light_dir, sky=sky,
                     fog=np.asarray(fog), grid_fade=np.asarray(grid_fade))
        self.vao.render()

    def draw_shadow(self, shadow, view_proj, eye, light_dir, fog, low, strength=0.75):
        """Darkens the drawn surface by the shadow mask (after `draw`, before anything on
        it): the mesh again, depth-tested against itself, blended multiplicatively; `low`
        is the casters' lowest height (their feet), where their shadows fall."""
        ctx = self.ctx
        # only the cells near the casters whose points slide along the light into the
        # mask's region (far, higher ground would slide there too: not the casters' shadow)
        cx, cz, half = shadow.region
        half += self.offsets[1] - self.offsets[0]
        x = (self.centre[0] + self.offsets)[:, None]
        z = (self.centre[1] + self.offsets)[None, :]
        fx = x - self.heights * light_dir[0] / light_dir[1]
        fz = z - self.heights * light_dir[2] / light_dir[1]
        wx, wz = cx + low * light_dir[0] / light_dir[1], cz + low * light_dir[2] / light_dir[1]
        near = (np.abs(x - wx) <= half + SHADOW_REACH_M) & (np.abs(z - wz) <= half + SHADOW_REACH_M)
        ix, iz = np.nonzero((np.abs(fx - cx) <= half) & (np.abs(fz - cz) <= half) & near)
        if not len(ix):
            return
        n = len(self.offsets)
        cells = _cells(n, max(ix.min() - 1, 0), min(ix.max() + 1, n - 1),
                       max(iz.min() - 1, 0), min(iz.max() + 1, n - 1))
        self._decal_ibo.write(cells.tobytes())
        ctx.enable(ctx.DEPTH_TEST | ctx.BLEND)
        ctx.disable(ctx.CULL_FACE)
        ctx.depth_func = "<="
        ctx.blend_func = ctx.ZERO, ctx.SRC_COLOR
        shadow.texture.use(location=0)
        set_uniforms(self.decal_prog, view_proj=view_proj, region=shadow.region, mask=0,
                     eye=eye, light_dir=light_dir, fog=np.asarray(fog), strength=float(strength))
        self.decal_vao.render(vertices=cells.size)
        ctx.disable(ctx.BLEND)
        ctx.depth_func = "<"
        ctx.blend_func = ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA

    def release(self):
        for obj in (self.vao, self.decal_vao, self._vbo, self._ibo, self._decal_ibo, self.prog,
                    self.decal_prog):
            obj.release()

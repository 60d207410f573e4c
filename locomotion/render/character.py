"""Instanced, lit capsules and spheres: one small mesh uploaded once, one instance buffer per
batch rewritten each frame, one draw call per kind.

Capsules (and spheres: a == b) are ray-cast impostors: each instance is one quad covering
the screen-space bounds of its capsule's bounding box, and the fragment shader intersects
the eye ray with the exact capsule (shading its true normal, writing its true depth).
Mesa's llvmpipe runs vertex work and triangle setup on one thread, so two triangles per
bone instead of a tessellated capsule's ~200 is what lets a crowd render at interactive
rates; the surfaces are also perfectly round up close. Tapered capsules (arrow heads of
debug_draw) are few and use a swept unit-sphere mesh instead. The shadow pass
(shadow.py) draws the same instances with the same bounds and ray code."""
import numpy as np

from .gl import DynamicBuffer, program, set_uniforms
from .figure import INSTANCE_FLOATS

INSTANCE_GLSL = """
in vec3 in_offset;  // mesh vertex: unit-sphere offset (y along the segment), or quad corner
in float in_t;      // which end the vertex follows (swept meshes)
in vec4 in_a;       // end a, radius at a
in vec4 in_b;       // end b, radius at b
in vec4 in_colour;  // rgb, unlit amount

// an orthonormal frame with y along the segment a -> b (any frame for a sphere)
mat3 segment_frame() {
    vec3 axis = in_b.xyz - in_a.xyz;
    float len = length(axis);
    vec3 y = len > 1e-6 ? axis / len : vec3(0.0, 1.0, 0.0);
    vec3 h = abs(y.y) < 0.99 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 x = normalize(cross(h, y));
    return mat3(x, y, cross(x, y));
}
"""

# Swept mesh: a unit-sphere vertex lands on the (tapered) capsule's surface.
SWEEP_GLSL = INSTANCE_GLSL + """
vec3 sweep(out vec3 normal) {
    normal = segment_frame() * in_offset;
    return mix(in_a.xyz, in_b.xyz, in_t) + mix(in_a.w, in_b.w, in_t) * normal;
}
"""

# Impostor quad: the corner in_offset.xy (0 or 1) of the rectangle bounding, after the
# projection m, the 8 corners of the capsule's bounding box. A box corner behind the eye
# (w near 0) makes the bounds the whole viewport, which is rare and always correct; a box
# wholly behind the eye (a root trail under the follow camera) is invisible and gets a
# zero-area quad, else every such segment would ray-cast the whole screen.
BOUNDS_GLSL = INSTANCE_GLSL + """
vec2 impostor_corner(mat4 m) {
    mat3 f = segment_frame();
    float r = in_a.w;
    vec2 lo = vec2(1e9), hi = vec2(-1e9);
    bool behind = false, ahead = false;
    for (int i = 0; i < 8; ++i) {
        vec3 p = ((i & 2) != 0 ? in_b.xyz + r * f[1] : in_a.xyz - r * f[1])
               + ((i & 1) != 0 ? r : -r) * f[0] + ((i & 4) != 0 ? r : -r) * f[2];
        vec4 c = m * vec4(p, 1.0);
        behind = behind || c.w < 1e-4;
        ahead = ahead || c.w >= 1e-4;
        vec2 q = c.xy / max(c.w, 1e-4);
        lo = min(lo, q);
        hi = max(hi, q);
    }
    if (!ahead) return vec2(2.0);
    if (behind) { lo = vec2(-1.0); hi = vec2(1.0); }
    return mix(max(lo, vec2(-1.0)), min(hi, vec2(1.0)), in_offset.xy);
}
"""

# Ray against the capsule of segment a-b and radius r: the nearest hit distance along the
# unit direction rd, or -1. The body (an infinite cylinder clipped to the segment) and
# both end spheres are tested separately, which also covers a == b and rays along the axis.
RAY_GLSL = """
float ray_sphere(vec3 ro, vec3 rd, vec3 c, float r) {
    vec3 oc = ro - c;
    float b = dot(oc, rd);
    float k = dot(oc, oc) - r * r;
    if (k < 0.0) return 0.0;                       // starts inside
    float h = b * b - k;
    return (h < 0.0 || b > 0.0) ? -1.0 : -b - sqrt(h);
}

float ray_capsule(vec3 ro, vec3 rd, vec3 a, vec3 b, float r) {
    float best = 1e30;
    vec3 ba = b - a;
    float baba = dot(ba, ba);
    if (baba > 1e-10) {
        vec3 oa = ro - a;
        float bard = dot(ba, rd), baoa = dot(ba, oa);
        float k2 = baba - bard * bard;
        float k1 = baba * dot(oa, rd) - baoa * bard;
        float k0 = baba * dot(oa, oa) - baoa * baoa - r * r * baba;
        float h = k1 * k1 - k2 * k0;
        if (k0 < 0.0 && baoa > 0.0 && baoa < baba) return 0.0;   // starts inside the body
        if (k2 > 1e-10 && h >= 0.0) {
            float t = (-k1 - sqrt(h)) / k2;
            float y = baoa + t * bard;
            if (t >= 0.0 && y > 0.0 && y < baba) best = t;
        }
    }
    float ta = ray_sphere(ro, rd, a, r), tb = ray_sphere(ro, rd, b, r);
    if (ta >= 0.0) best = min(best, ta);
    if (tb >= 0.0) best = min(best, tb);
    return best < 1e30 ? best : -1.0;
}

vec3 capsule_normal(vec3 p, vec3 a, vec3 b) {
    vec3 ba = b - a, pa = p - a;
    float h = clamp(dot(pa, ba) / max(dot(ba, ba), 1e-12), 0.0, 1.0);
    return normalize(pa - h * ba);
}
"""

SHADE_GLSL = """
uniform vec3 light_dir;   // towards the light, unit
uniform vec3 eye;
uniform vec3 sky;         // fog / horizon colour
uniform vec2 fog;         // start, end distance

vec3 shade(vec3 n, vec3 p, vec4 colour) {
    vec3 v = normalize(eye - p);
    // half-Lambert ("wrapped") diffuse: the side away from the sun is dim, never black,
    // which matters for a camera that usually looks at the character's back
    float wrap = 0.5 + 0.5 * dot(n, light_dir);
    float diffuse = wrap * wrap;
    // hemisphere ambient: sky-lit from above, floor bounce from below
    vec3 ambient = mix(vec3(0.16, 0.15, 0.14), vec3(0.34, 0.38, 0.44), 0.5 + 0.5 * n.y);
    float rim = pow(1.0 - max(dot(n, v), 0.0), 3.0);
    vec3 lit = colour.rgb * (ambient + 0.95 * diffuse) + 0.2 * rim * vec3(0.85, 0.9, 1.0);
    vec3 c = mix(lit, colour.rgb, colour.a);
    return mix(c, sky, smoothstep(fog.x, fog.y, distance(eye.xz, p.xz)));
}
"""

IMPOSTOR_VS = BOUNDS_GLSL + """
uniform mat4 view_proj;
uniform mat3 eye_basis;   // camera right, up, back in world space
uniform vec2 lens;        // projection scale x, y (1 / tan of the half angles)
out vec3 v_ray;
flat out vec4 v_a;
flat out vec4 v_b;
flat out vec4 v_colour;
void main() {
    vec2 ndc = impostor_corner(view_proj);
    // the eye ray through this corner, linear in screen space so it interpolates exactly
    v_ray = eye_basis * vec3(ndc / lens, -1.0);
    v_a = in_a; v_b = in_b; v_colour = in_colour;
    gl_Position = vec4(ndc, 0.0, 1.0);
}
"""

IMPOSTOR_FS = RAY_GLSL + SHADE_GLSL + """
uniform mat4 view_proj;
in vec3 v_ray;
flat in vec4 v_a;
flat in vec4 v_b;
flat in vec4 v_colour;
out vec4 frag;
void main() {
    vec3 rd = normalize(v_ray);
    float t = ray_capsule(eye, rd, v_a.xyz, v_b.xyz, v_a.w);
    if (t < 0.0) discard;
    vec3 p = eye + t * rd;
    vec4 clip = view_proj * vec4(p, 1.0);
    gl_FragDepth = clamp(clip.z / clip.w * 0.5 + 0.5, 0.0, 1.0);
    frag = vec4(shade(capsule_normal(p, v_a.xyz, v_b.xyz), p, v_colour), 1.0);
}
"""

MESH_VS = SWEEP_GLSL + """
uniform mat4 view_proj;
out vec3 v_normal;
out vec3 v_world;
out vec4 v_colour;
void main() {
    vec3 n;
    v_world = sweep(n);
    v_normal = n;
    v_colour = in_colour;
    gl_Position = view_proj * vec4(v_world, 1.0);
}
"""

MESH_FS = SHADE_GLSL + """
in vec3 v_normal;
in vec3 v_world;
in vec4 v_colour;
out vec4 frag;
void main() { frag = vec4(shade(normalize(v_normal), v_world, v_colour), 1.0); }
"""


def quad_mesh():
    """The impostor quad: corners (0|1, 0|1) as (4, 4) float32 vertices (offset xy, 0, t 0)
    and 2 triangles."""
    verts = np.array([[0, 0, 0, 0], [1, 0, 0, 0], [0, 1, 0, 0], [1, 1, 0, 0]], np.float32)
    return verts, np.array([[0, 1, 2], [2, 1, 3]], np.int32)


def unit_mesh(segments, rings, capsule):
    """Vertices (V, 4) float32 (offset xyz on the unit sphere, t) and triangles (T, 3)
    int32, closed and counter-clockwise seen from outside. A capsule has two hemispheres
    (t = 0 below the equator, t = 1 above) joined by the cylinder band; a sphere has t = 0
    throughout. Each pole is one vertex with a triangle fan."""
    lats = np.linspace(-np.pi / 2, 0.0, rings + 1)[1:]
    if capsule:
        rows = [(lat, 0.0) for lat in lats] + [(-lat, 1.0) for lat in lats[::-1]]
    else:
        rows = [(lat, 0.0) for lat in np.linspace(-np.pi / 2, np.pi / 2, 2 * rings + 1)[1:-1]]
    lon = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    top_t = rows[-1][1]
    verts = np.array([[0.0, -1.0, 0.0, 0.0]]
                     + [[np.cos(lat) * np.cos(a), np.sin(lat), np.cos(lat) * np.sin(a), t]
                        for lat, t in rows for a in lon]
                     + [[0.0, 1.0, 0.0, top_t]], np.float32)
    ring = lambda i, j: 1 + i * segments + j % segments  # noqa: E731 (vertex j of row i)
    top = len(verts) - 1
    tris = [(0, ring(0, j), ring(0, j + 1)) for j in range(segments)]
    for i in range(len(rows) - 1):
        for j in range(segments):
            a, b, c, d = ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1)
            tris += [(a, c, b), (b, c, d)]
    tris += [(ring(len(rows) - 1, j), top, ring(len(rows) - 1, j + 1)) for j in range(segments)]
    return verts, np.array(tris, np.int32)


class Shapes:
    """The programs and meshes every InstanceSet shares (compiled and uploaded once):
    'quad' for ray-cast capsules and spheres, 'cone' for tapered capsules."""

    def __init__(self, ctx):
        self.ctx = ctx
        self.programs = {"quad": program(ctx, IMPOSTOR_VS, IMPOSTOR_FS),
                         "cone": program(ctx, MESH_VS, MESH_FS)}
        self.meshes = {}
        for name, (v, t) in (("quad", quad_mesh()), ("cone", unit_mesh(12, 3, True))):
            self.meshes[name] = (ctx.buffer(v.tobytes()), ctx.buffer(t.tobytes()))

    def release(self):
        for prog in self.programs.values():
            prog.release()
        for vbo, ibo in self.meshes.values():
            vbo.release()
            ibo.release()


def _binding(prog, buffer, attributes, divisor):
    """A vertex_array content tuple that skips (padding "Nx") the attributes a program's
    compiler optimised away, so one buffer layout serves every pass."""
    fmt, names = [], []
    for name, n in attributes:
        if name in prog:
            fmt.append(f"{n}f")
            names.append(name)
        else:
            fmt.append(f"{4 * n}x")
    return (buffer, " ".join(fmt) + divisor, *names)


class InstanceSet:
    """One batch of instances (12 floats each, see figure.py) drawn with one mesh: upload
    once per frame with set(), draw with the lit program or any program declaring the
    INSTANCE_GLSL inputs (the shadow mask)."""

    def __init__(self, shapes, mesh="quad"):
        self.shapes, self.mesh = shapes, mesh
        self.instances = DynamicBuffer(shapes.ctx, 64 * INSTANCE_FLOATS * 4)
        self.count = 0
        self._vaos = {}

    def set(self, instances):
        """instances (K, 12) float32."""
        if self.instances.write(np.asarray(instances, np.float32)):
            self._release_vaos()
        self.count = len(instances)

    def vao(self, prog):
        if prog.glo not in self._vaos:
            vbo, ibo = self.shapes.meshes[self.mesh]
            content = [_binding(prog, vbo, [("in_offset", 3), ("in_t", 1)], ""),
                       _binding(prog, self.instances.buffer,
                                [("in_a", 4), ("in_b", 4), ("in_colour", 4)], "/i")]
            self._vaos[prog.glo] = self.shapes.ctx.vertex_array(prog, content, ibo)
        return self._vaos[prog.glo]

    def draw(self, prog):
        if self.count:
            self.vao(prog).render(instances=self.count)

    def draw_lit(self, camera, size, light_dir, sky, fog):
        """Depth-tested and lit, seen by `camera` in a `size` viewport."""
        ctx = self.shapes.ctx
        prog = self.shapes.programs[self.mesh]
        view, proj = camera.view(), camera.projection(size)
        set_uniforms(prog, view_proj=proj @ view, eye=camera.eye, light_dir=light_dir, sky=sky,
                     fog=fog, lens=np.array([proj[0, 0], proj[1, 1]]))
        if "eye_basis" in prog:
            # rows of the view rotation are the camera axes; GL takes mat3 column by column
            prog["eye_basis"].write(np.ascontiguousarray(view[:3, :3], np.float32).tobytes())
        ctx.enable(ctx.DEPTH_TEST)
        if self.mesh == "quad":
            ctx.disable(ctx.CULL_FACE)  # bounds may come out mirrored; both faces are the quad
        else:
            ctx.enable(ctx.CULL_FACE)
        self.draw(prog)

    def _release_vaos(self):
        for vao in self._vaos.values():
            vao.release()
        self._vaos = {}

    def release(self):
        self._release_vaos()
        self.instances.release()

"""Instanced, lit capsules and spheres: one small mesh uploaded once, one instance buffer per
batch rewritten each frame, one draw call per kind.

Capsules (and spheres: a == b) are ray-cast impostors: each instance draws the 12 triangles
of a box around its capsule, and the fragment shader intersects the eye ray with the exact
capsule (shading its true normal, writing its true depth). Mesa's llvmpipe runs vertex
work on one thread, so 12 triangles per bone instead of a tessellated capsule's ~200 is what
lets a crowd render at interactive rates; the surfaces are also perfectly round up close.
Tapered capsules (arrow heads of debug_draw) use a swept unit-sphere mesh instead, since
they are few. The shadow pass (shadow.py) reuses the same instances and GLSL."""
import numpy as np

from .gl import DynamicBuffer, program, set_uniforms
from .figure import INSTANCE_FLOATS

# Sweeps a unit-mesh vertex (offset xyz, y along the segment; t picks the end) along one
# instance: a box vertex (+-1, +-1, +-1) lands on the capsule's bounding box, a unit-sphere
# vertex on the (tapered) capsule's surface.
SWEEP_GLSL = """
in vec3 in_offset;
in float in_t;
in vec4 in_a;       // end a, radius at a
in vec4 in_b;       // end b, radius at b
in vec4 in_colour;  // rgb, unlit amount

vec3 sweep(out vec3 normal) {
    vec3 axis = in_b.xyz - in_a.xyz;
    float len = length(axis);
    vec3 y = len > 1e-6 ? axis / len : vec3(0.0, 1.0, 0.0);
    vec3 h = abs(y.y) < 0.99 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 x = normalize(cross(h, y));
    vec3 z = cross(x, y);
    normal = x * in_offset.x + y * in_offset.y + z * in_offset.z;
    return mix(in_a.xyz, in_b.xyz, in_t) + mix(in_a.w, in_b.w, in_t) * normal;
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

IMPOSTOR_VS = SWEEP_GLSL + """
uniform mat4 view_proj;
out vec3 v_world;
flat out vec4 v_a;
flat out vec4 v_b;
flat out vec4 v_colour;
void main() {
    vec3 n;
    v_world = sweep(n);
    v_a = in_a; v_b = in_b; v_colour = in_colour;
    gl_Position = view_proj * vec4(v_world, 1.0);
}
"""

IMPOSTOR_FS = RAY_GLSL + SHADE_GLSL + """
uniform mat4 view_proj;
in vec3 v_world;
flat in vec4 v_a;
flat in vec4 v_b;
flat in vec4 v_colour;
out vec4 frag;
void main() {
    vec3 rd = normalize(v_world - eye);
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


def box_mesh():
    """The unit box (+-1)^3 as (8, 4) float32 vertices (offset, t = end b for y = +1) and
    12 triangles, counter-clockwise seen from outside."""
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], np.float32)
    verts = np.c_[corners, (corners[:, 1] + 1) / 2].astype(np.float32)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))]
    return verts, np.array(tris, np.int32)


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
    'box' for ray-cast capsules and spheres, 'cone' for tapered capsules."""

    def __init__(self, ctx):
        self.ctx = ctx
        self.programs = {"box": program(ctx, IMPOSTOR_VS, IMPOSTOR_FS),
                         "cone": program(ctx, MESH_VS, MESH_FS)}
        self.meshes = {}
        for name, (v, t) in (("box", box_mesh()), ("cone", unit_mesh(12, 3, True))):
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
    once per frame with set(), draw with the lit program or any program using SWEEP_GLSL
    (the shadow mask)."""

    def __init__(self, shapes, mesh="box"):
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

    def draw_lit(self, view_proj, eye, light_dir, sky, fog):
        """Depth-tested, lit. Impostor boxes draw their back faces (front faces culled) so
        a camera inside a bone's box still sees the bone."""
        ctx = self.shapes.ctx
        prog = self.shapes.programs[self.mesh]
        set_uniforms(prog, view_proj=view_proj, eye=eye, light_dir=light_dir, sky=sky, fog=fog)
        ctx.enable(ctx.DEPTH_TEST | ctx.CULL_FACE)
        ctx.cull_face = "front" if self.mesh == "box" else "back"
        self.draw(prog)
        ctx.cull_face = "back"

    def _release_vaos(self):
        for vao in self._vaos.values():
            vao.release()
        self._vaos = {}

    def release(self):
        self._release_vaos()
        self.instances.release()

"""Instanced, lit capsules and spheres: one unit mesh uploaded once, one instance buffer per
batch rewritten each frame, one draw call per kind. The vertex shader sweeps the unit mesh
along each instance's segment a -> b (a tapered capsule when the radii differ; a sphere
when a == b), so bones, joints, trails and arrows all share this code.

The same instances also feed the shadow pass (shadow.py) through `CAPSULE_GLSL`."""
import numpy as np

from .gl import DynamicBuffer, program, set_uniforms
from .figure import INSTANCE_FLOATS

# Expands a unit-mesh vertex (offset on the unit sphere, y along the segment; t picks the
# end) for one instance. Shared by the lit pass and the shadow pass.
CAPSULE_GLSL = """
in vec3 in_offset;
in float in_t;
in vec4 in_a;       // end a, radius at a
in vec4 in_b;       // end b, radius at b
in vec4 in_colour;  // rgb, unlit amount

vec3 capsule_world(out vec3 normal) {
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

LIT_VS = CAPSULE_GLSL + """
uniform mat4 view_proj;
out vec3 v_normal;
out vec3 v_world;
out vec4 v_colour;
void main() {
    vec3 n;
    v_world = capsule_world(n);
    v_normal = n;
    v_colour = in_colour;
    gl_Position = view_proj * vec4(v_world, 1.0);
}
"""

LIT_FS = """
uniform vec3 light_dir;   // towards the light, unit
uniform vec3 eye;
uniform vec3 sky;         // fog / horizon colour
uniform vec2 fog;         // start, end distance
in vec3 v_normal;
in vec3 v_world;
in vec4 v_colour;
out vec4 frag;
void main() {
    vec3 n = normalize(v_normal);
    vec3 v = normalize(eye - v_world);
    float lambert = max(dot(n, light_dir), 0.0);
    // hemisphere ambient: sky-lit from above, floor bounce from below
    vec3 ambient = mix(vec3(0.22, 0.20, 0.19), vec3(0.50, 0.55, 0.62), 0.5 + 0.5 * n.y);
    float rim = pow(1.0 - max(dot(n, v), 0.0), 3.0);
    vec3 base = v_colour.rgb;
    vec3 lit = base * (ambient + 0.85 * lambert) + 0.22 * rim * vec3(0.85, 0.9, 1.0);
    vec3 c = mix(lit, base, v_colour.a);
    float f = smoothstep(fog.x, fog.y, distance(eye.xz, v_world.xz));
    frag = vec4(mix(c, sky, f), 1.0);
}
"""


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
    """The programs and unit meshes every InstanceSet shares (compiled and uploaded once).
    Two detail levels: crowds switch to the coarse mesh to keep vertex work bounded."""

    def __init__(self, ctx):
        self.ctx = ctx
        self.lit = program(ctx, LIT_VS, LIT_FS)
        self.meshes = {}
        for kind, capsule in (("capsule", True), ("sphere", False)):
            for detail, (seg, rings) in (("fine", (14, 4)), ("coarse", (8, 2))):
                v, t = unit_mesh(seg, rings, capsule)
                self.meshes[kind, detail] = (ctx.buffer(v.tobytes()), ctx.buffer(t.tobytes()))

    def release(self):
        self.lit.release()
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
    """One batch of capsule or sphere instances: upload once per frame, draw with any
    program that includes CAPSULE_GLSL (lit here, the shadow mask in shadow.py)."""

    COARSE_ABOVE = 1500  # instances; above this the coarse mesh is used

    def __init__(self, shapes, kind):
        self.shapes, self.kind = shapes, kind
        self.instances = DynamicBuffer(shapes.ctx, 64 * INSTANCE_FLOATS * 4)
        self.count = 0
        self._vaos = {}

    def set(self, instances):
        """instances (K, 12) float32."""
        if self.instances.write(np.asarray(instances, np.float32)):
            self._release_vaos()
        self.count = len(instances)

    @property
    def detail(self):
        return "coarse" if self.count > self.COARSE_ABOVE else "fine"

    def vao(self, prog, detail=None):
        key = (prog.glo, detail or self.detail)
        if key not in self._vaos:
            vbo, ibo = self.shapes.meshes[self.kind, key[1]]
            content = [_binding(prog, vbo, [("in_offset", 3), ("in_t", 1)], ""),
                       _binding(prog, self.instances.buffer,
                                [("in_a", 4), ("in_b", 4), ("in_colour", 4)], "/i")]
            self._vaos[key] = self.shapes.ctx.vertex_array(prog, content, ibo)
        return self._vaos[key]

    def draw(self, prog, detail=None):
        if self.count:
            self.vao(prog, detail).render(instances=self.count)

    def draw_lit(self, view_proj, eye, light_dir, sky, fog):
        set_uniforms(self.shapes.lit, view_proj=view_proj, eye=eye, light_dir=light_dir,
                     sky=sky, fog=fog)
        self.draw(self.shapes.lit)

    def _release_vaos(self):
        for vao in self._vaos.values():
            vao.release()
        self._vaos = {}

    def release(self):
        self._release_vaos()
        self.instances.release()

"""moderngl plumbing shared by the render modules: contexts, render targets, growable buffers,
programs and uniform upload. Nothing here knows what is drawn."""
import weakref

import numpy as np
import moderngl

_current = [None]  # weak reference to the context this module last made current


def create_context(headless=False):
    """The current window's context, or a standalone EGL context (no display needed; Mesa's
    llvmpipe when there is no GPU). Creating a context makes it current."""
    if headless:
        ctx = moderngl.create_standalone_context(backend="egl")
    else:
        ctx = moderngl.create_context()
    _current[0] = weakref.ref(ctx)
    return ctx


def use(ctx):
    """Makes `ctx` current unless it already is. Several contexts may live in one process
    (tests, tools); GL object names resolve in the current one, so every entry point of
    the renderer calls this first. Switching is rare and costs a flush; staying is free.
    (A context made current behind this module's back, e.g. `with other_ctx:`, is not
    seen: create contexts with create_context.)"""
    ref = _current[0]
    if ref is None or ref() is not ctx:
        ctx.__enter__()
        _current[0] = weakref.ref(ctx)


class RenderTarget:
    """An offscreen colour+depth framebuffer of `size` (w, h). With samples > 1 it renders
    multisampled and `read()` resolves into a single-sample copy first."""

    def __init__(self, ctx, size, samples=0):
        self.ctx, self.size = ctx, (int(size[0]), int(size[1]))
        samples = min(int(samples), ctx.max_samples) if samples > 1 else 0
        self.samples = samples
        use(ctx)
        colour = ctx.renderbuffer(self.size, 4, samples=samples)
        depth = ctx.depth_renderbuffer(self.size, samples=samples)
        self.fbo = ctx.framebuffer(colour, depth)
        self._resolve = None
        if samples:
            self._resolve = ctx.framebuffer(ctx.renderbuffer(self.size, 4))

    def read(self):
        """(h, w, 3) uint8 RGB, top row first (image order): the only readback of the renderer."""
        use(self.ctx)
        src = self.fbo
        if self._resolve is not None:
            self.ctx.copy_framebuffer(self._resolve, self.fbo)
            src = self._resolve
        data = np.frombuffer(src.read(components=3, alignment=1), np.uint8)
        w, h = self.size
        return data.reshape(h, w, 3)[::-1].copy()

    def release(self):
        use(self.ctx)
        for fb in (self.fbo, self._resolve):
            if fb is not None:
                for att in fb.color_attachments:
                    att.release()
                if fb.depth_attachment is not None:
                    fb.depth_attachment.release()
                fb.release()


class DynamicBuffer:
    """A vertex buffer rewritten every frame; grows (doubling) when the data outgrows it.
    `grew` tells the owner to rebuild its vertex arrays, which bind the old buffer."""

    def __init__(self, ctx, initial_bytes=4096):
        self.ctx = ctx
        self.capacity = int(initial_bytes)
        self.buffer = ctx.buffer(reserve=self.capacity, dynamic=True)

    def write(self, data):
        """Uploads `data` (a contiguous array); returns True when the buffer was replaced."""
        data = np.ascontiguousarray(data)
        grew = False
        if data.nbytes > self.capacity:
            while self.capacity < data.nbytes:
                self.capacity *= 2
            self.buffer.release()
            self.buffer = self.ctx.buffer(reserve=self.capacity, dynamic=True)
            grew = True
        if data.nbytes:
            self.buffer.write(data)
        return grew

    def release(self):
        self.buffer.release()


def program(ctx, vertex, fragment, defines=None):
    """Compiles a program; `defines` become #define lines after the #version line, so one
    source can serve several passes."""
    head = "#version 330 core\n" + "".join(f"#define {k} {v}\n" for k, v in (defines or {}).items())
    return ctx.program(vertex_shader=head + vertex, fragment_shader=head + fragment)


def set_uniforms(prog, **values):
    """Sets uniforms by name; matrices are (4, 4) row-major numpy (transposed to GL's column
    order here). Names the compiler optimised away are skipped: a pass may not use them all."""
    for name, value in values.items():
        if name not in prog:
            continue
        u = prog[name]
        if isinstance(value, np.ndarray) and value.shape == (4, 4):
            u.write(np.ascontiguousarray(value.T, dtype=np.float32).tobytes())
        elif isinstance(value, np.ndarray):
            u.value = tuple(float(v) for v in value.ravel())
        else:
            u.value = value

"""Drawing a deformed surface: the shading pass, the cage overlay, and offscreen images.

A *surface* is anything with the three buffers the shading pass reads, one vertex per
point: ``position_buffer`` (vec4), ``normal_buffer`` (vec3) and ``index_buffer`` (int32
triangle corners), plus ``n_faces``. ``viewer.deformer.Deformer`` is one (deformed on the
GPU); ``StaticSurface`` is another (geometry given by the CPU). ``Renderer.draw`` draws
into whatever framebuffer is bound, so a window uses it as is; ``Offscreen`` is the
headless target that reads the image back, top row first.
"""
import numpy as np

from precompute.deform import vertex_normals
from precompute.errors import InputError

from . import colormap, context, shaders
from .camera import gl_bytes

SURFACE_COLOR = (0.80, 0.78, 0.74)
BACKGROUND = (1.0, 1.0, 1.0, 1.0)
CAGE_LINE_COLOR = (0.85, 0.35, 0.10, 1.0)
CAGE_POINT_COLOR = (0.60, 0.15, 0.05, 1.0)
CAGE_POINT_SIZE = 5.0
SAMPLES = 4


class StaticSurface(context.Releasable):
    """A surface with fixed geometry, e.g. a mesh deformed on the CPU.

    Parameters
    ----------
    ctx : moderngl.Context
    vertices : (N, 3) float
    faces : (F, 3) int
    normals : (N, 3) float, optional; area-weighted vertex normals when omitted
    """

    def __init__(self, ctx, vertices, faces, normals=None):
        vertices = np.asarray(vertices, dtype=np.float64)
        faces = np.asarray(faces, dtype=np.int64)
        if normals is None:
            normals = vertex_normals(vertices, faces)
        points = np.ones((len(vertices), 4), dtype=np.float32)
        points[:, :3] = vertices
        self.n_points, self.n_faces = len(vertices), len(faces)
        self.position_buffer = ctx.buffer(points)
        self.normal_buffer = ctx.buffer(np.ascontiguousarray(normals, dtype=np.float32))
        self.index_buffer = ctx.buffer(faces.astype(np.int32))

    def release(self):
        for buffer in (self.index_buffer, self.normal_buffer, self.position_buffer):
            buffer.release()


class CageOverlay(context.Releasable):
    """The cage drawn over the surface: its edges as lines and its vertices as points.

    Parameters
    ----------
    ctx : moderngl.Context
    vertices : (M, 3) float
    faces : (K, 3) int, the cage's triangles (each edge is drawn once)
    """

    def __init__(self, ctx, vertices, faces):
        faces = np.asarray(faces, dtype=np.int64)
        edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        edges = np.unique(edges, axis=0)
        self.n_vertices = len(vertices)
        self.n_edge_corners = edges.size
        self.vertex_buffer = ctx.buffer(reserve=12 * max(self.n_vertices, 1))
        self.edge_buffer = ctx.buffer(edges.astype(np.int32))
        self.set_vertices(vertices)

    def set_vertices(self, vertices):
        """Move the overlay with the cage: (M, 3) float."""
        self.vertex_buffer.write(np.ascontiguousarray(vertices, dtype=np.float32))

    def release(self):
        self.edge_buffer.release()
        self.vertex_buffer.release()


class ValueField(context.Releasable):
    """A scalar per surface vertex (e.g. one cage vertex's weights), coloured by colormap.

    Parameters
    ----------
    ctx : moderngl.Context
    values : (N,) float

    Attributes
    ----------
    value_range : (lowest, highest); each side maps its part of the colormap onto
        [lowest, 0) and [0, highest]
    """

    def __init__(self, ctx, values):
        values = np.ascontiguousarray(values, dtype=np.float32).reshape(-1)
        self.value_range = colormap.value_range(values)
        self.buffer = ctx.buffer(values)

    def release(self):
        self.buffer.release()


class Renderer(context.GPUObjects):
    """The shading pass and the cage overlay; draws into the bound framebuffer.

    Holds programs and the colormap lookup table; never creates a context.
    """

    def __init__(self, ctx):
        self.ctx = ctx
        self._objects = []
        try:
            keep = self._objects.append
            self._plain = shaders.create_program(ctx, "shade.vert", "shade.frag")
            keep(self._plain)
            self._valued = shaders.create_program(ctx, "shade.vert", "shade.frag",
                                                  defines={"COLOR_BY_VALUE": 1})
            keep(self._valued)
            self._lines = shaders.create_program(ctx, "lines.vert", "lines.frag")
            keep(self._lines)
            self._lut = ctx.texture((colormap.LUT_SIZE, 2), 4,
                                    data=colormap.lookup_table().tobytes())
            keep(self._lut)
        except BaseException:
            self.release()
            raise

    def draw(self, surface, camera, aspect, *, field=None, cage=None,
             color=SURFACE_COLOR):
        """Draw ``surface`` (and ``cage``) as seen by ``camera``, depth-tested.

        Parameters
        ----------
        surface : Deformer or StaticSurface; a surface with ``update()`` is brought up to
            date first (a deformer re-evaluates only if its cage changed)
        camera : viewer.camera.Camera
        aspect : float, width / height of the viewport
        field : ValueField, optional; colours the surface instead of ``color``
        cage : CageOverlay, optional
        """
        ctx = self.ctx
        if hasattr(surface, "update"):
            surface.update()  # a deformer re-evaluates here if its cage moved, else nothing
        view, proj = gl_bytes(camera.view_matrix()), gl_bytes(camera.projection_matrix(aspect))
        ctx.enable(ctx.DEPTH_TEST)
        ctx.disable(ctx.CULL_FACE)
        prog = self._plain if field is None else self._valued
        prog["u_view"].write(view)
        prog["u_projection"].write(proj)
        content = [(surface.position_buffer, "4f", "in_position"),
                   (surface.normal_buffer, "3f", "in_normal")]
        if field is None:
            prog["u_color"] = tuple(color)
        else:
            content.append((field.buffer, "f", "in_value"))
            prog["u_value_range"] = field.value_range
            prog["u_colormap"] = 0
            self._lut.use(0)
        vao = ctx.vertex_array(prog, content, index_buffer=surface.index_buffer,
                               index_element_size=4)
        try:
            vao.render(ctx.TRIANGLES, vertices=3 * surface.n_faces)
        finally:
            vao.release()
        if cage is not None:
            self._draw_cage(cage, view, proj)

    def _draw_cage(self, cage, view, proj):
        ctx, prog = self.ctx, self._lines
        prog["u_view"].write(view)
        prog["u_projection"].write(proj)
        edges = ctx.vertex_array(prog, [(cage.vertex_buffer, "3f", "in_position")],
                                 index_buffer=cage.edge_buffer, index_element_size=4)
        points = ctx.vertex_array(prog, [(cage.vertex_buffer, "3f", "in_position")])
        try:
            prog["u_color"] = CAGE_LINE_COLOR
            edges.render(ctx.LINES, vertices=cage.n_edge_corners)
            prog["u_color"] = CAGE_POINT_COLOR
            ctx.point_size = CAGE_POINT_SIZE
            points.render(ctx.POINTS, vertices=cage.n_vertices)
        finally:
            points.release()
            edges.release()


class Offscreen(context.GPUObjects):
    """A headless render target of ``size = (width, height)`` pixels that reads back images.

    Draws multisampled (``samples``, capped by the driver; 0 for none) and resolves into a
    plain RGBA8 framebuffer before reading.
    """

    def __init__(self, ctx, size, samples=SAMPLES):
        width, height = (int(v) for v in size)
        limit = int(ctx.info["GL_MAX_TEXTURE_SIZE"])
        if not (1 <= width <= limit and 1 <= height <= limit):
            raise InputError(f"each side must be 1..{limit} pixels", param="size",
                             value=f"{width}x{height}")
        self.ctx = ctx
        self.size = (width, height)
        self.samples = min(int(samples), ctx.max_samples) if samples else 0
        self._objects = []
        keep = self._objects.append
        color = ctx.renderbuffer(self.size, 4, samples=self.samples)
        keep(color)
        depth = ctx.depth_renderbuffer(self.size, samples=self.samples)
        keep(depth)
        self.fbo = ctx.framebuffer(color_attachments=[color], depth_attachment=depth)
        keep(self.fbo)
        self._resolved = self.fbo
        if self.samples:
            plain = ctx.renderbuffer(self.size, 4)
            keep(plain)
            self._resolved = ctx.framebuffer(color_attachments=[plain])
            keep(self._resolved)

    @property
    def aspect(self):
        return self.size[0] / self.size[1]

    def render(self, renderer, surface, camera, **kwargs):
        """Clear, draw with ``renderer.draw`` and read the image back.

        Returns
        -------
        (H, W, 4) uint8, top row first
        """
        previous = self.ctx.fbo
        self.fbo.use()
        self.fbo.clear(*BACKGROUND, depth=1.0)
        renderer.draw(surface, camera, self.aspect, **kwargs)
        if self._resolved is not self.fbo:
            self.ctx.copy_framebuffer(self._resolved, self.fbo)
        data = self._resolved.read(components=4, alignment=1)
        context.use_framebuffer(self.ctx, previous)
        image = np.frombuffer(data, np.uint8).reshape(self.size[1], self.size[0], 4)
        return np.ascontiguousarray(image[::-1])

    def release(self):
        if self._objects:
            context.unbind(self.ctx, [self.fbo, self._resolved])
        super().release()

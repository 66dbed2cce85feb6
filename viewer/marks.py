"""Points, lines and flat triangles drawn over a scene: cage vertices, the selection, the
model's wireframe, the 2D polygon's edges. One owner of the programs and buffers both
stages of the window draw them with.
"""
import numpy as np

from . import context, shaders
from .camera import gl_bytes
from .vertex_arrays import VertexArrays

WIRE_DEPTH_BIAS = 2e-4


class Marks(context.GPUObjects):
    """The passes of flat-coloured marks; draws into the bound framebuffer.

    Parameters
    ----------
    ctx : moderngl.Context
    n_indices : int, the most vertex indices one ``points`` call draws (the cage's size)
    """

    def __init__(self, ctx, n_indices):
        self.ctx = ctx
        self._objects = []
        try:
            self._lines = self._keep(shaders.create_program(ctx, "lines.vert", "lines.frag"))
            self._wire = self._keep(shaders.create_program(ctx, "wire.vert", "lines.frag"))
            self._indices = self._keep(ctx.buffer(reserve=4 * max(int(n_indices), 1)))
            self._arrays = self._keep(VertexArrays(ctx))
        except BaseException:
            self.release()
            raise

    @staticmethod
    def _matrices(program, view, projection):
        program["u_view"].write(gl_bytes(view))
        program["u_projection"].write(gl_bytes(projection))

    def points(self, matrices, vertex_buffer, indices, color, size, depth_test):
        """Draw the vertices ``indices`` of ``vertex_buffer`` (vec3) as square points.

        Parameters
        ----------
        matrices : (view, projection), (4, 4) float64 each
        indices : (S,) int, at most ``n_indices`` of them
        size : float, pixels
        """
        ctx, prog = self.ctx, self._lines
        self._matrices(prog, *matrices)
        prog["u_color"] = tuple(color)
        self._indices.write(np.ascontiguousarray(indices, dtype=np.int32))
        vao = self._arrays.get(prog, [(vertex_buffer, "3f", "in_position")], self._indices)
        if depth_test:
            ctx.enable(ctx.DEPTH_TEST)
        else:
            ctx.disable(ctx.DEPTH_TEST)
        ctx.point_size = size
        try:
            vao.render(ctx.POINTS, vertices=len(indices))
        finally:
            ctx.enable(ctx.DEPTH_TEST)

    def wireframe(self, matrices, position_buffer, edges, corners, color):
        """Draw edges (an int32 index buffer of ``corners`` entries) of the vec4 points in
        ``position_buffer``, a little in front of the surface, blended."""
        ctx, prog = self.ctx, self._wire
        self._matrices(prog, *matrices)
        prog["u_depth_bias"] = WIRE_DEPTH_BIAS
        prog["u_color"] = tuple(color)
        vao = self._arrays.get(prog, [(position_buffer, "4f", "in_position")], edges)
        ctx.enable(ctx.DEPTH_TEST | ctx.BLEND)
        ctx.blend_func = ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA
        try:
            vao.render(ctx.LINES, vertices=corners)
        finally:
            ctx.disable(ctx.BLEND)

    def triangles(self, matrices, buffer, count, color):
        """Draw ``count`` corners of vec3 triangles from ``buffer``, blended, no depth test."""
        ctx, prog = self.ctx, self._lines
        self._matrices(prog, *matrices)
        prog["u_color"] = tuple(color)
        ctx.disable(ctx.DEPTH_TEST)
        ctx.enable(ctx.BLEND)
        ctx.blend_func = ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA
        try:
            self._arrays.get(prog, [(buffer, "3f", "in_position")]).render(
                ctx.TRIANGLES, vertices=count)
        finally:
            ctx.disable(ctx.BLEND)


def edge_index_buffer(ctx, triangles):
    """(buffer, corner count): each edge of ``triangles`` (T, 3) int once, as int32 pairs."""
    triangles = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    edges = np.unique(np.sort(triangles[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)
    return ctx.buffer(edges.astype(np.int32)), edges.size

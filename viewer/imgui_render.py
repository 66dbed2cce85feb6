"""Drawing Dear ImGui (imgui-bundle) with moderngl: its textures and its triangle lists.

ImGui builds a frame's panel as lists of textured, coloured triangles with a scissor
rectangle per command; ``ImGuiRenderer.render`` draws them into the bound framebuffer
(``shaders/imgui.vert``, ``imgui.frag``). Textures follow ImGui's own protocol
(``RendererHasTextures``): each frame the renderer creates, updates and destroys what the
platform IO's texture list asks for, so the font atlas can grow as glyphs are needed.
Coordinates are framebuffer pixels, y down; the texture rows are ImGui's (row 0 at the
top), sampled by ImGui's own texture coordinates.
"""
import ctypes

import numpy as np
from imgui_bundle import imgui

from . import context, shaders
from .vertex_arrays import VertexArrays

VERTEX_FORMAT = "2f 2f 4f1"
"""ImDrawVert: position, texture coordinate, RGBA8 colour."""


class ImGuiRenderer(context.GPUObjects):
    """The GPU side of an ImGui context: program, buffers, textures.

    Parameters
    ----------
    ctx : moderngl.Context
    imgui_context : the ImGui context (current while the renderer is used)
    """

    def __init__(self, ctx, imgui_context):
        if imgui.INDEX_SIZE != 4:
            raise RuntimeError(f"imgui-bundle with {imgui.INDEX_SIZE}-byte indices: the "
                               "panel draws 32-bit indices")
        self.ctx = ctx
        self.imgui_context = imgui_context
        self._objects = []
        self._textures = {}  # ImGui texture id -> moderngl.Texture
        self._vertices = self._indices = None
        try:
            self._program = self._keep(shaders.create_program(ctx, "imgui.vert", "imgui.frag"))
            self._program["u_texture"] = 0
            self._arrays = self._keep(VertexArrays(ctx))
        except BaseException:
            self.release()
            raise
        imgui.get_io().backend_flags |= imgui.BackendFlags_.renderer_has_textures

    # ---------------------------------------------------------------------------------
    # textures

    def update_textures(self):
        """Create, update or destroy the textures ImGui asks for (before drawing)."""
        for tex in imgui.get_platform_io().textures:
            status = tex.status
            if status == imgui.ImTextureStatus.want_create:
                self._create(tex)
            elif status == imgui.ImTextureStatus.want_updates:
                self._update(tex)
            elif status == imgui.ImTextureStatus.want_destroy and tex.unused_frames > 0:
                self._destroy(tex)

    @staticmethod
    def _pixels(tex):
        return tex.get_pixels_array().reshape(tex.height, tex.width, tex.bytes_per_pixel)

    def _create(self, tex):
        if tex.format != imgui.ImTextureFormat.rgba32:
            raise RuntimeError("the panel's textures are RGBA32")
        texture = self.ctx.texture((tex.width, tex.height), 4, self._pixels(tex).tobytes())
        texture.filter = (self.ctx.LINEAR, self.ctx.LINEAR)
        self._textures[texture.glo] = texture
        tex.set_tex_id(texture.glo)
        tex.status = imgui.ImTextureStatus.ok

    def _update(self, tex):
        texture = self._textures[tex.tex_id]
        pixels = self._pixels(tex)
        for r in tex.updates:
            block = np.ascontiguousarray(pixels[r.y:r.y + r.h, r.x:r.x + r.w])
            texture.write(block.tobytes(), viewport=(r.x, r.y, r.w, r.h))
        tex.status = imgui.ImTextureStatus.ok

    def _destroy(self, tex):
        texture = self._textures.pop(tex.tex_id, None)
        if texture is not None:
            texture.release()
        tex.set_tex_id(0)
        tex.status = imgui.ImTextureStatus.destroyed

    # ---------------------------------------------------------------------------------
    # drawing

    def _buffers(self, n_vertices, n_indices):
        """Vertex and index buffers holding at least this much, grown by doubling."""
        for name, size in (("_vertices", n_vertices * imgui.VERTEX_SIZE),
                           ("_indices", n_indices * imgui.INDEX_SIZE)):
            buffer = getattr(self, name)
            if buffer is None or buffer.size < size:
                if buffer is not None:
                    buffer.release()
                setattr(self, name, self.ctx.buffer(reserve=max(size, 1 << 16)))
        return self._vertices, self._indices

    def render(self, draw_data, size):
        """Draw ``draw_data`` (``imgui.get_draw_data()``) into the bound framebuffer of
        ``size = (width, height)`` pixels; the GL state it changes is put back."""
        ctx = self.ctx
        self.update_textures()
        self._program["u_viewport"] = (float(size[0]), float(size[1]))
        ctx.disable(ctx.DEPTH_TEST | ctx.CULL_FACE)
        ctx.enable(ctx.BLEND)
        ctx.blend_func = ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA
        try:
            for commands in draw_data.cmd_lists:
                self._draw_list(commands, size)
        finally:
            ctx.scissor = None
            ctx.disable(ctx.BLEND)
            ctx.enable(ctx.DEPTH_TEST)

    def _draw_list(self, commands, size):
        n_vertices, n_indices = commands.vtx_buffer.size(), commands.idx_buffer.size()
        if n_indices == 0:
            return
        vertices, indices = self._buffers(n_vertices, n_indices)
        # the lists live in ImGui's memory: copy them straight from there
        vertices.write(ctypes.string_at(commands.vtx_buffer.data_address(),
                                        n_vertices * imgui.VERTEX_SIZE))
        indices.write(ctypes.string_at(commands.idx_buffer.data_address(),
                                       n_indices * imgui.INDEX_SIZE))
        vao = self._arrays.get(self._program, [(vertices, VERTEX_FORMAT, "in_position", "in_uv",
                                                "in_color")], indices)
        height = size[1]
        for command in commands.cmd_buffer:
            if command.elem_count == 0:
                continue
            x0, y0, x1, y1 = command.clip_rect
            x0, y0 = max(0.0, x0), max(0.0, y0)
            x1, y1 = min(float(size[0]), x1), min(float(height), y1)
            if x1 <= x0 or y1 <= y0:
                continue
            self._textures[command.tex_ref.get_tex_id()].use(0)
            self.ctx.scissor = (int(x0), int(height - y1), int(np.ceil(x1 - x0)),
                                int(np.ceil(y1 - y0)))
            vao.render(self.ctx.TRIANGLES, vertices=command.elem_count,
                       first=command.idx_offset)

    def release(self):
        """Free the textures, buffers and program. Safe to call twice."""
        while self._textures:
            self._textures.popitem()[1].release()
        for name in ("_vertices", "_indices"):
            buffer = getattr(self, name, None)
            if buffer is not None:
                buffer.release()
                setattr(self, name, None)
        super().release()

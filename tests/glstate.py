"""The GL state the tests share one context for: put back to the defaults after each test,
and asked of the driver itself whether an object's name still exists.

moderngl cannot unbind a program or a vertex array, nor ask whether a name is live, so
the few entry points needed come from the driver through ``eglGetProcAddress``.
"""
import ctypes
from functools import lru_cache

import moderngl

GL_TEXTURE0 = 0x84C0
GL_TEXTURE_2D = 0x0DE1
GL_ARRAY_BUFFER = 0x8892
GL_PIXEL_PACK_BUFFER = 0x88EB
GL_PIXEL_UNPACK_BUFFER = 0x88EC
GL_UNIFORM_BUFFER = 0x8A11
GL_MAX_COMBINED_TEXTURE_IMAGE_UNITS = 0x8B4D
TEXTURE_UNITS = 16  # the units the renderers use are few; these are put back to none

# which glIs* query answers for which moderngl object type
_QUERIES = (
    (moderngl.Buffer, "glIsBuffer"),
    ((moderngl.Texture, moderngl.TextureArray, moderngl.Texture3D, moderngl.TextureCube),
     "glIsTexture"),
    (moderngl.Program, "glIsProgram"),
    (moderngl.Framebuffer, "glIsFramebuffer"),
    (moderngl.Renderbuffer, "glIsRenderbuffer"),
    (moderngl.VertexArray, "glIsVertexArray"),
    (moderngl.Sampler, "glIsSampler"),
)
GL_TYPES = tuple(t for types, _ in _QUERIES for t in (types if isinstance(types, tuple)
                                                       else (types,)))


@lru_cache(maxsize=None)
def _gl(name, restype, *argtypes):
    egl = ctypes.CDLL("libEGL.so.1")
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    address = egl.eglGetProcAddress(name.encode())
    assert address, f"the driver has no {name}"
    return ctypes.CFUNCTYPE(restype, *argtypes)(address)


def reset(ctx):
    """Put the state a test may change back to OpenGL's defaults: the default framebuffer
    bound, no capability enabled, default blending, depth test, rasteriser and pixel
    store, and no program, vertex array, buffer or texture bound."""
    ctx.detect_framebuffer(0).use()
    ctx.enable_only(moderngl.NOTHING)
    ctx.blend_func = moderngl.DEFAULT_BLENDING
    ctx.blend_equation = moderngl.FUNC_ADD
    ctx.depth_func = "<"
    ctx.front_face = "ccw"
    ctx.cull_face = "back"
    ctx.wireframe = False
    ctx.point_size = 1.0
    ctx.line_width = 1.0
    ctx.polygon_offset = (0.0, 0.0)
    uint = ctypes.c_uint
    _gl("glUseProgram", None, uint)(0)
    _gl("glBindVertexArray", None, uint)(0)
    bind_buffer = _gl("glBindBuffer", None, uint, uint)
    for target in (GL_ARRAY_BUFFER, GL_PIXEL_PACK_BUFFER, GL_PIXEL_UNPACK_BUFFER,
                   GL_UNIFORM_BUFFER):
        bind_buffer(target, 0)
    active, bind_texture = _gl("glActiveTexture", None, uint), _gl("glBindTexture", None,
                                                                   uint, uint)
    for unit in range(TEXTURE_UNITS):
        active(GL_TEXTURE0 + unit)
        bind_texture(GL_TEXTURE_2D, 0)
    active(GL_TEXTURE0)


def name_exists(obj):
    """Whether the driver still knows the GL name of a moderngl object (``glIs*``)."""
    for types, query in _QUERIES:
        if isinstance(obj, types):
            return bool(_gl(query, ctypes.c_ubyte, ctypes.c_uint)(obj.glo))
    raise TypeError(f"no GL query for {type(obj).__name__}")


def owned_objects(owner):
    """Every moderngl object reachable from ``owner`` through the attributes, lists, tuples
    and dicts of the project's own objects (not through the context)."""
    found, seen, todo = [], set(), [owner]
    while todo:
        item = todo.pop()
        if id(item) in seen or isinstance(item, moderngl.Context):
            continue
        seen.add(id(item))
        if isinstance(item, GL_TYPES):
            if item.glo:  # name 0: the default framebuffer, owned by nobody
                found.append(item)
        elif isinstance(item, (list, tuple, set, frozenset)):
            todo.extend(item)
        elif isinstance(item, dict):
            todo.extend(item.values())
        elif type(item).__module__.startswith("viewer.") and hasattr(item, "__dict__"):
            todo.extend(vars(item).values())
    return found

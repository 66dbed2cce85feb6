"""The fixed-width texel layout of per-point data, and uploading arrays into it.

A table of ``rows`` rows of ``values`` numbers each (one point's weights, one vertex's
position) is packed ``components`` numbers per texel, ``T = ceil(values / components)``
texels per row, zero-padded; rows follow each other in linear texel order, and linear
texel ``i`` sits at ``(i % width, i // width)`` of a texture ``width`` texels wide
(``shaders/include/texel.glsl`` is the shader side). So the number of rows is bounded by
memory, not by the maximum texture height.
"""
import math
from dataclasses import dataclass

import moderngl
import numpy as np

from precompute.errors import InputError

WIDTH_CAP = 16384
"""Widest texture the layouts use: the GL maximum on every current desktop driver, and wide
enough that a texture of that width and the maximum height holds 2^28 texels."""
UPLOAD_CHUNK_BYTES = 64 * 2**20
"""Host memory used at once while packing an upload: large tables go up in bands of rows."""
_DTYPES = {"f4": np.float32, "i4": np.int32}


class CapacityError(InputError):
    """Data too large for the GPU's limits; the message says how much and what to do."""


@dataclass(frozen=True)
class Layout:
    """Where each row of a table lies in a fixed-width texture.

    Attributes
    ----------
    rows : int, number of rows (points, vertices, faces)
    values : int, numbers per row
    width : int, texture width in texels
    components : int, numbers per texel (1, 2 or 4)
    """

    rows: int
    values: int
    width: int
    components: int = 4

    @property
    def texels_per_row(self):
        return max(1, math.ceil(self.values / self.components))

    @property
    def texels(self):
        return self.rows * self.texels_per_row

    @property
    def height(self):
        return max(1, math.ceil(self.texels / self.width))

    @property
    def nbytes(self):
        """Bytes of the whole texture (4-byte numbers)."""
        return self.width * self.height * self.components * 4

    def check(self, max_texture_size, what):
        """Raise CapacityError when the texture would be taller than the GL maximum.

        ``what`` names the table in the message, e.g. "the dense weights of 10 points".
        """
        if self.height > max_texture_size or self.width > max_texture_size:
            raise CapacityError(
                f"{what} need a texture of {self.width} x {self.height:,} texels, beyond "
                f"this GPU's maximum texture size {max_texture_size}; use fewer points or "
                "sparse weights (the largest few per point)")


def texture_width(max_texture_size):
    """The width every per-point texture of a context uses."""
    return min(int(max_texture_size), WIDTH_CAP)


def pack(table, layout, dtype, first_texel=0, stop_texel=None):
    """The flat texel data of linear texels ``first_texel .. stop_texel - 1`` of a table.

    Parameters
    ----------
    table : (rows, values) array
    layout : Layout
    dtype : "f4" or "i4"

    Returns
    -------
    ((stop_texel - first_texel) * components,) float32 or int32, zero where padded
    """
    stop_texel = layout.width * layout.height if stop_texel is None else stop_texel
    t, k = layout.texels_per_row, layout.components
    out = np.zeros((stop_texel - first_texel) * k, dtype=_DTYPES[dtype])
    row0 = min(first_texel // t, layout.rows)
    row1 = min(math.ceil(stop_texel / t), layout.rows)
    if row1 > row0:
        block = np.zeros((row1 - row0, t * k), dtype=out.dtype)
        block[:, :layout.values] = table[row0:row1]
        flat = block.reshape(-1)[(first_texel - row0 * t) * k:]
        count = min(len(flat), len(out))
        out[:count] = flat[:count]
    return out


def create_texture(ctx, layout, dtype):
    """An empty texture of a layout, filtered NEAREST (required for integer textures)."""
    texture = ctx.texture((layout.width, layout.height), layout.components, dtype=dtype)
    texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
    texture.repeat_x = texture.repeat_y = False
    return texture


def upload(ctx, table, layout, dtype):
    """A new texture holding ``table`` in ``layout``, written in bands of rows.

    Parameters
    ----------
    table : (rows, values) array
    layout : Layout
    dtype : "f4" or "i4"

    Returns
    -------
    moderngl.Texture
    """
    texture = create_texture(ctx, layout, dtype)
    write(texture, table, layout, dtype)
    return texture


def write(texture, table, layout, dtype):
    """Overwrite a layout's texture with ``table`` (same shape as when it was made)."""
    row_bytes = layout.width * layout.components * 4
    band = max(1, UPLOAD_CHUNK_BYTES // row_bytes)
    for y0 in range(0, layout.height, band):
        y1 = min(y0 + band, layout.height)
        data = pack(table, layout, dtype, y0 * layout.width, y1 * layout.width)
        texture.write(data, viewport=(0, y0, layout.width, y1 - y0))


def components_by_column(vectors):
    """Rearrange (P, 3) vectors so a packed sum reads them 4 at a time.

    Texel ``3t + c`` holds coordinate ``c`` of vectors ``4t .. 4t + 3``, which is what
    ``packed_sum`` in ``deform.vert`` dots with a texel of 4 weights.

    Returns
    -------
    (1, 12 * ceil(P / 4)) float32, one row for ``Layout(1, 12 * ceil(P / 4), width)``
    """
    vectors = np.asarray(vectors, dtype=np.float32)
    groups = math.ceil(len(vectors) / 4)
    padded = np.zeros((groups * 4, 3), dtype=np.float32)
    padded[:len(vectors)] = vectors
    return padded.reshape(groups, 4, 3).transpose(0, 2, 1).reshape(1, -1)


def format_bytes(n):
    """Bytes for a message: '412.3 MiB', '4.00 GiB'."""
    if n >= 2**30:
        return f"{n / 2**30:.2f} GiB"
    if n >= 2**20:
        return f"{n / 2**20:.1f} MiB"
    return f"{n / 2**10:.1f} KiB"

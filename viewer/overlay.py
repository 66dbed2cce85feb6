"""Text and rectangles drawn over the view: status lines, key help, the box of a box select.

Text is rasterised with Pillow's built-in font (``ImageFont.load_default``, FreeType's
scalable version where Pillow has FreeType) into one RGBA texture per panel, redrawn only
when its text changes, and blended over the framebuffer in pixel units
(``shaders/overlay.vert``, ``overlay.frag``).
"""
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from . import shaders

FONT_PIXELS = 13
PADDING = 6
MARGIN = 8
LINE_GAP = 3
PANEL_COLOR = (20, 22, 26, 190)
TEXT_COLOR = (240, 240, 240, 255)
MESSAGE_COLOR = (255, 214, 120, 255)
ERROR_COLOR = (255, 130, 120, 255)
BOX_FILL = (0.35, 0.55, 0.95, 0.15)
BOX_EDGE = (0.35, 0.55, 0.95, 0.9)


def load_font(pixels):
    """Pillow's default font at ``pixels`` size (the fixed bitmap font on old Pillow)."""
    try:
        return ImageFont.load_default(size=pixels)
    except TypeError:  # Pillow < 10.1 has only the bitmap font
        return ImageFont.load_default()


def rasterise(lines, font, colors=None):
    """A panel image: ``lines`` of text on a translucent dark background.

    Parameters
    ----------
    lines : list of str; a tab splits a line into two columns, aligned across lines
    font : a Pillow font
    colors : list of RGBA tuples per line, optional

    Returns
    -------
    (H, W, 4) uint8, top row first
    """
    colors = colors or [TEXT_COLOR] * len(lines)
    ascent, descent = font.getmetrics()
    height = ascent + descent
    cells = [line.split("\t", 1) for line in lines]
    gap = int(np.ceil(font.getlength("    ")))
    first = max((int(np.ceil(font.getlength(c[0]))) for c in cells if len(c) == 2), default=0)
    second_x = first + gap if first else 0

    def extent(c):
        return int(np.ceil(font.getlength(c[0]) if len(c) == 1 else
                           second_x + font.getlength(c[1])))

    width = max((extent(c) for c in cells), default=0)
    image = Image.new("RGBA", (width + 2 * PADDING,
                               len(lines) * (height + LINE_GAP) - LINE_GAP + 2 * PADDING),
                      PANEL_COLOR)
    draw = ImageDraw.Draw(image)
    for k, (cell, color) in enumerate(zip(cells, colors)):
        y = PADDING + k * (height + LINE_GAP)
        draw.text((PADDING, y), cell[0], font=font, fill=color)
        if len(cell) == 2:
            draw.text((PADDING + second_x, y), cell[1], font=font, fill=color)
    return np.asarray(image)


class Overlay:
    """Panels of text and flat rectangles over whatever framebuffer is bound.

    Parameters
    ----------
    ctx : moderngl.Context
    scale : float, framebuffer pixels per window unit (2 on a high-DPI screen)
    """

    def __init__(self, ctx, scale=1.0):
        self.scale = float(scale)
        self.ctx = ctx
        self.font = load_font(max(8, int(round(FONT_PIXELS * scale))))
        self.margin = int(round(MARGIN * scale))
        self._program = shaders.create_program(ctx, "overlay.vert", "overlay.frag")
        self._vao = ctx.vertex_array(self._program, [])
        self._panels = {}  # name -> (key, texture)

    def _texture(self, name, lines, colors):
        key = (tuple(lines), tuple(colors or ()))
        cached = self._panels.get(name)
        if cached is not None and cached[0] == key:
            return cached[1]
        image = rasterise(lines, self.font, colors)
        if cached is not None:
            cached[1].release()
        texture = self.ctx.texture((image.shape[1], image.shape[0]), 4, image.tobytes())
        texture.filter = (self.ctx.NEAREST, self.ctx.NEAREST)
        self._panels[name] = (key, texture)
        return texture

    def panel(self, name, lines, size, corner="top-left", colors=None):
        """Draw a text panel in a corner ("top-left", "bottom-left", "top-right", ...).

        Parameters
        ----------
        name : str, which cached texture to reuse
        lines : list of str (nothing is drawn for an empty list)
        size : (width, height) of the framebuffer
        colors : list of RGBA per line, optional
        """
        if not lines:
            return
        texture = self._texture(name, lines, colors)
        w, h = texture.size
        x = self.margin if corner.endswith("left") else size[0] - self.margin - w
        y = self.margin if corner.startswith("top") else size[1] - self.margin - h
        texture.use(0)
        self._draw((x, y, w, h), size, (1.0, 1.0, 1.0, 1.0), textured=True)

    def copy(self, texture, size):
        """Cover the framebuffer with a rendered frame, texel for pixel, no blending.

        ``texture`` is as large as the framebuffer and holds OpenGL's bottom-up rows.
        """
        texture.use(0)
        self._draw((0, 0, size[0], size[1]), size, (1.0, 1.0, 1.0, 1.0), textured=True,
                   flip=True, blend=False)

    def rectangle(self, corner_a, corner_b, size, width=1.0):
        """The box of a box select between two pixel corners: a light fill and an outline."""
        (x0, y0), (x1, y1) = np.minimum(corner_a, corner_b), np.maximum(corner_a, corner_b)
        self._draw((x0, y0, x1 - x0, y1 - y0), size, BOX_FILL)
        for rect in ((x0, y0, x1 - x0, width), (x0, y1 - width, x1 - x0, width),
                     (x0, y0, width, y1 - y0), (x1 - width, y0, width, y1 - y0)):
            self._draw(rect, size, BOX_EDGE)

    def _draw(self, rect, size, color, textured=False, flip=False, blend=True):
        ctx, prog = self.ctx, self._program
        prog["u_rect"] = tuple(float(v) for v in rect)
        prog["u_viewport"] = (float(size[0]), float(size[1]))
        prog["u_color"] = tuple(color)
        prog["u_textured"] = int(textured)
        prog["u_flip_y"] = int(flip)
        if textured:
            prog["u_image"] = 0
        ctx.disable(ctx.DEPTH_TEST)
        if blend:
            ctx.enable(ctx.BLEND)
            ctx.blend_func = ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA
        try:
            self._vao.render(ctx.TRIANGLE_STRIP, vertices=4)
        finally:
            ctx.disable(ctx.BLEND)

    def release(self):
        for _, texture in self._panels.values():
            texture.release()
        self._panels.clear()
        self._vao.release()
        self._program.release()

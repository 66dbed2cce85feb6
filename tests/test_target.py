"""viewer.target: the one offscreen target, its read-back and its depth."""
import numpy as np
import pytest

from precompute.errors import InputError
from viewer.camera import Camera
from viewer.render import Renderer, StaticSurface
from viewer.target import BACKGROUND, RenderTarget

SIZE = (48, 32)
TRIANGLE = np.array([[-0.5, 0.2, 0.0], [0.5, 0.2, 0.0], [0.0, 0.8, 0.0]])
CAMERA = Camera(eye=[0, 0, 3], target=[0, 0, 0])


@pytest.mark.gl
@pytest.mark.parametrize("samples", [0, 4])
def test_colour_reads_back_top_row_first(gl_ctx, samples):
    with Renderer(gl_ctx) as r, RenderTarget(gl_ctx, SIZE, samples) as target, \
            StaticSurface(gl_ctx, TRIANGLE, np.array([[0, 1, 2]])) as mesh:
        image = r.render(target, mesh, CAMERA)
        assert image.shape == (SIZE[1], SIZE[0], 4) and image.dtype == np.uint8
        drawn = (image[..., :3] != 255).any(axis=-1)
        assert drawn[:SIZE[1] // 2].sum() > 50 and not drawn[SIZE[1] // 2:].any()
        np.testing.assert_array_equal(image[-1, 0], np.array(BACKGROUND) * 255)
        # the resolved texture holds the same pixels, bottom row first
        texture = np.frombuffer(target.texture.read(), np.uint8).reshape(image.shape)
        np.testing.assert_array_equal(texture[::-1], image)


@pytest.mark.gl
def test_depth_texture_holds_the_surface_depth(gl_ctx):
    flat = np.array([[-2.0, -2.0, 0.0], [2.0, -2.0, 0.0], [0.0, 2.0, 0.0]])
    with Renderer(gl_ctx) as r, RenderTarget(gl_ctx, SIZE, depth="texture") as probe, \
            StaticSurface(gl_ctx, flat, np.array([[0, 1, 2]])) as mesh:
        depth = probe.render(lambda: r.draw(mesh, CAMERA, probe.aspect), depth=True)
    assert depth.shape == (SIZE[1], SIZE[0]) and depth.dtype == np.float32
    # the plane z = 0 seen from z = 3: window depth of eye distance 3 everywhere it covers
    proj = CAMERA.projection_matrix(SIZE[0] / SIZE[1])
    expected = ((proj[2, 2] * -3.0 + proj[2, 3]) / 3.0 + 1.0) / 2.0
    middle = depth[SIZE[1] // 2, SIZE[0] // 2]
    np.testing.assert_allclose(middle, expected, atol=1e-5)
    assert depth[0, 0] == 1.0  # a corner the triangle does not reach


@pytest.mark.gl
def test_render_binds_the_previous_framebuffer_again(gl_ctx):
    with RenderTarget(gl_ctx, SIZE) as outer, RenderTarget(gl_ctx, SIZE, depth=None) as inner:
        outer.use()
        image = inner.render(lambda: None, clear=(1.0, 0.0, 0.0, 1.0))
        assert gl_ctx.fbo is outer.fbo
        assert (image == [255, 0, 0, 255]).all()
    with pytest.raises(ValueError, match="samples=0"):
        RenderTarget(gl_ctx, SIZE, samples=4, depth="texture")


@pytest.mark.gl
def test_size_is_checked_against_the_driver(gl_ctx):
    limit = int(gl_ctx.info["GL_MAX_TEXTURE_SIZE"])
    for size in ((0, 8), (8, limit + 1)):
        with pytest.raises(InputError, match=rf"size='{size[0]}x{size[1]}': each side must be 1"):
            RenderTarget(gl_ctx, size)

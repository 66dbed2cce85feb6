"""Headless pictures as numpy arrays: a model deformed by its cage, or an image warped by
its polygon, drawn on the GPU (EGL) in a context made and released for the call.

``cage-viewer render`` is these two functions and a PNG writer.
"""
import time

import numpy as np

from precompute.errors import InputError
from precompute.io import Weights

from . import context
from .deformer import MEMORY_LIMIT

__all__ = ["render_model", "render_warp"]


def render_model(w: Weights, faces: np.ndarray, cage: np.ndarray | None = None, *,
                 size: tuple[int, int] = (800, 800), camera=None, color_vertex: int | None = None,
                 show_cage: bool = False, samples: int = 4, path: str = "auto",
                 memory_limit: int = MEMORY_LIMIT) -> tuple[np.ndarray, dict]:
    """Render a 3D model deformed by a moved cage, shaded, on a white background.

    Parameters
    ----------
    w : precompute.io.Weights, 3D
    faces : (T, 3) int, the model's triangles
    cage : (M, 3) float64, the moved cage (default: the rest cage)
    size : (width, height) in pixels
    camera : viewer.camera.Camera, optional; default: framed on the rest pose (with the
        cage when ``show_cage``), seen from the front-right-above
    color_vertex : int, optional; colour the surface by this cage vertex's weights
    show_cage : bool, draw the moved cage's edges and vertices
    samples : int, multisample anti-aliasing samples (0 for none)
    path : "auto", "shader" or "cpu": where positions are computed
    memory_limit : int, bytes of GPU memory the weights may take

    Returns
    -------
    image : (height, width, 4) uint8 RGBA, top row first
    info : dict: renderer, gl_version, path, path_reason, memory_bytes, camera (JSON),
        setup_s, update_s, render_s

    Examples
    --------
    >>> image, info = render_model(load_weights("W.npz"), faces)   # doctest: +SKIP
    >>> image.shape
    (800, 800, 4)
    """
    from . import colormap
    from .camera import frame
    from .deformer import Deformer
    from .render import CageOverlay, Renderer, ValueField
    from .target import RenderTarget

    faces = np.asarray(faces)
    if len(faces) == 0:
        raise InputError("the model has no faces; render draws triangle meshes")
    cage = w.cage_vertices if cage is None else np.asarray(cage, dtype=np.float64)
    values = colormap.weight_values(w, color_vertex) if color_vertex is not None else None
    if camera is None:
        # framed on the rest pose, so renders of one model with different cages line up
        shown = np.vstack([w.points, w.cage_vertices]) if show_cage else w.points
        camera = frame(shown, size[0] / size[1])
    ctx = context.create_context()
    objects = []
    try:
        start = time.perf_counter()
        deformer = Deformer(ctx, w, faces, path=path, memory_limit=memory_limit)
        objects.append(deformer)
        setup_s = time.perf_counter() - start
        deformer.set_cage(cage)
        deformer.update()
        renderer = Renderer(ctx)
        objects.append(renderer)
        target = RenderTarget(ctx, size, samples=samples)
        objects.append(target)
        overlay = field = None
        if show_cage:
            overlay = CageOverlay(ctx, cage, w.cage_faces)
            objects.append(overlay)
        if values is not None:
            field = ValueField(ctx, values)
            objects.append(field)
        start = time.perf_counter()
        image = renderer.render(target, deformer, camera, field=field, cage=overlay)
        info = {"renderer": context.renderer_name(ctx), "gl_version": ctx.info["GL_VERSION"],
                "path": deformer.path, "path_reason": deformer.path_reason,
                "memory_bytes": deformer.memory_bytes, "camera": camera.to_json(),
                "setup_s": setup_s, "update_s": deformer.last_update_s,
                "render_s": time.perf_counter() - start}
    finally:
        for obj in reversed(objects):
            obj.release()
        ctx.release()
    return image, info


def render_warp(w: Weights, image: np.ndarray, polygon: np.ndarray | None = None, *,
                size: tuple[int, int] | None = None, background=None, path: str = "auto",
                memory_limit: int = MEMORY_LIMIT) -> tuple[np.ndarray, dict]:
    """Warp an image by a moved polygon on the GPU (the rules of ``precompute.warp``).

    Parameters
    ----------
    w : precompute.io.Weights, 2D
    image : (H, W, 4) uint8, the image the weights were computed for (or the same picture
        at another resolution)
    polygon : (M, 2) float64, the moved polygon in the weights' pixel frame (default: the
        rest polygon)
    size : (width, height) of the output (default: the image's)
    background : (R, G, B, A) 0..255 where the warp does not reach (default transparent)
    path : "auto", "shader" or "cpu"
    memory_limit : int, bytes

    Returns
    -------
    image : (height, width, 4) uint8 RGBA, top row first
    info : dict: renderer, gl_version, path, path_reason, memory_bytes, setup_s, update_s,
        render_s

    Examples
    --------
    >>> warped, _ = render_warp(w, load_image("checker.png"), moved)   # doctest: +SKIP
    """
    from .image2d import ImageWarp

    image = np.asarray(image)
    height, width = image.shape[:2]
    size = (width, height) if size is None else size
    polygon = w.cage_vertices if polygon is None else np.asarray(polygon, dtype=np.float64)
    ctx = context.create_context()
    try:
        start = time.perf_counter()
        with ImageWarp(ctx, w, image, path=path, memory_limit=memory_limit) as warp:
            setup_s = time.perf_counter() - start
            warp.set_cage(polygon)
            warp.update()
            start = time.perf_counter()
            rgba = warp.render(size, background=background)
            d = warp.deformer
            info = {"renderer": context.renderer_name(ctx),
                    "gl_version": ctx.info["GL_VERSION"], "path": d.path,
                    "path_reason": d.path_reason, "memory_bytes": d.memory_bytes,
                    "setup_s": setup_s, "update_s": d.last_update_s,
                    "render_s": time.perf_counter() - start}
    finally:
        ctx.release()
    return rgba, info

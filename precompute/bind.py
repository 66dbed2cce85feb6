"""Binding a model to a cage: compute one coordinate family, check it, package it.

This is what ``precompute weights`` runs; tests and the viewer call it directly.
"""
import time

import numpy as np

from . import __version__
from .errors import InputError
from .io import Cage, Weights
from .quality import report, store_and_report

__all__ = ["bind", "compute_coordinates", "inside_mask", "sparsify"]


def sparsify(dense, k):
    """Keep the ``k`` largest-magnitude weights per point, renormalised to sum 1.

    Parameters
    ----------
    dense : (N, M) float64
    k : int, 1 <= k

    Returns
    -------
    index : (N, k) int32, sorted by cage vertex within each row
    value : (N, k) float64
    """
    n, m = dense.shape
    if k >= m:
        index = np.broadcast_to(np.arange(m, dtype=np.int32), (n, m)).copy()
        return index, dense.copy()
    index = np.argpartition(-np.abs(dense), k - 1, axis=1)[:, :k]
    index.sort(axis=1)
    value = np.take_along_axis(dense, index, axis=1)
    total = value.sum(axis=1, keepdims=True)
    # a point whose kept weights cancel cannot be renormalised; keep its raw values
    value = np.divide(value, total, out=value.copy(), where=np.abs(total) > 1e-12)
    return index.astype(np.int32), value


def inside_mask(points, cage_vertices, cage_faces):
    """(N,) bool: generalized winding number > 0.5 (either polygon orientation in 2D)."""
    from . import winding

    if points.shape[1] == 3:
        wn = winding.winding_number_3d(points, cage_vertices, cage_faces)
    else:
        wn = winding.winding_number_2d(points, cage_vertices)
    return np.abs(wn) > 0.5


def compute_coordinates(method: str, points: np.ndarray, cage_vertices: np.ndarray,
                        cage_faces: np.ndarray | None, *, grid: int | None = None,
                        progress=None) -> tuple[np.ndarray, np.ndarray | None, dict]:
    """Run one coordinate family in float64 on plain arrays (no checks, no report).

    Parameters
    ----------
    method : {"mvc", "harmonic", "green"}
    points : (N, dim) float64, dim 3 or 2
    cage_vertices : (M, dim) float64
    cage_faces : (F, 3) int triangles in 3D, outward; in 2D ignored (the polygon runs
        through the vertices in order)
    grid : int, optional; harmonic solve grid cells along the longest side
    progress : a tqdm-like bar (``update(n)``), optional

    Returns
    -------
    vertex_weights : (N, M) float64
    face_weights : (N, F) float64 or None
    info : dict, method-specific solver details

    Examples
    --------
    >>> square = np.array([[0., 0], [1, 0], [1, 1], [0, 1]])
    >>> w, _, _ = compute_coordinates("mvc", np.array([[0.5, 0.5]]), square, None)
    >>> w.round(3).tolist()
    [[0.25, 0.25, 0.25, 0.25]]
    """
    dim = points.shape[1]
    if method == "mvc":
        from . import mvc

        if dim == 3:
            return mvc.mvc_3d(points, cage_vertices, cage_faces, progress=progress), None, {}
        return mvc.mvc_2d(points, cage_vertices, progress=progress), None, {}
    if method == "green":
        from . import green

        if dim == 3:
            phi, psi = green.green_3d(points, cage_vertices, cage_faces, progress=progress)
        else:
            phi, psi = green.green_2d(points, cage_vertices, progress=progress)
        return phi, psi, {}
    if method == "harmonic":
        from . import harmonic

        kwargs = {} if grid is None else {"grid": grid}
        if dim == 3:
            weights, info = harmonic.harmonic_3d(points, cage_vertices, cage_faces,
                                                 progress=progress, **kwargs)
        else:
            weights, info = harmonic.harmonic_2d(points, cage_vertices, progress=progress,
                                                 **kwargs)
        return weights, None, info
    raise InputError(f"unknown method {method!r}; use mvc, harmonic or green")


def bind(method: str, points: np.ndarray, cage: Cage, *, grid: int | None = None,
         sparse: int | None = None, dtype=np.float32, progress=None, meta: dict | None = None,
         inside: np.ndarray | None = None) -> Weights:
    """Compute the weights of ``points`` against ``cage`` and their quality report.

    Parameters
    ----------
    method : {"mvc", "harmonic", "green"}
    points : (N, dim) float64
    cage : precompute.io.Cage
    grid : int, optional; harmonic grid resolution
    sparse : int, optional; keep the top-K vertex weights per point
    dtype : numpy float dtype the weights are stored in
    meta : dict, optional; merged into the file's meta (sources, 2D grid layout)
    inside : (N,) bool, optional; ``inside_mask`` of the points, when the caller has it

    Returns
    -------
    Weights, ready for ``save_weights``

    Examples
    --------
    >>> import trimesh
    >>> from precompute.io import make_cage
    >>> box = trimesh.creation.box((2, 2, 2))
    >>> w = bind("mvc", np.array([[0.1, 0.2, 0.3]]), make_cage(box.vertices, box.faces))
    >>> w.vertex_weights.shape, round(float(w.vertex_weights.sum()), 5)
    ((1, 8), 1.0)
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    if points.shape[1] != cage.dim:
        raise InputError(f"the model is {points.shape[1]}D but the cage is {cage.dim}D")
    faces = cage.cage_faces
    timings = {}
    t0 = time.perf_counter()
    if inside is None:
        inside = inside_mask(points, cage.vertices, faces)
        timings["inside_test_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    vw, fw, info = compute_coordinates(method, points, cage.vertices, faces, grid=grid,
                                       progress=progress)
    timings["coordinates_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    exact = Weights(method, points, cage.vertices, faces, vertex_weights=vw,
                    face_weights=fw)
    if sparse:
        if sparse < 1:
            raise InputError(f"--sparse {sparse}: K must be at least 1")
        stored = Weights(method, points, cage.vertices, faces,
                         face_weights=None if fw is None else fw.astype(dtype, copy=False))
        index, value = sparsify(vw, int(sparse))
        stored.vertex_index, stored.vertex_value = index, value.astype(dtype, copy=False)
        quality = report(exact, stored, inside)
    else:
        stored_vw, stored_fw, quality = store_and_report(exact, dtype, inside)
        stored = Weights(method, points, cage.vertices, faces, vertex_weights=stored_vw,
                         face_weights=stored_fw)
    timings["quality_s"] = time.perf_counter() - t0
    stored.meta = {
        "package_version": __version__,
        "parameters": {"method": method, "grid": grid, "sparse": sparse,
                       "dtype": np.dtype(dtype).name},
        "solver": info,
        "timings": timings,
        "quality": quality,
        "notes": list(cage.notes),
        **(meta or {}),
    }
    if len(cage.raw_to_welded) != len(cage.vertices):
        stored.meta["cage_raw_to_welded"] = cage.raw_to_welded.tolist()
    return stored

"""Binding a model to a cage: compute one coordinate family, check it, package it.

This is what ``precompute weights`` runs; tests and the viewer call it directly.
"""
import time

import numpy as np

from . import __version__
from .checks import RENORMALISE_MIN, check_count
from .errors import InputError
from .io import Weights
from .quality import report, store_and_report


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
    value = np.divide(value, total, out=value.copy(), where=np.abs(total) > RENORMALISE_MIN)
    return index.astype(np.int32), value


def inside_mask(points, cage_vertices, cage_faces):
    """(N,) bool: generalized winding number > 0.5 (either polygon orientation in 2D)."""
    from . import winding

    if points.shape[1] == 3:
        wn = winding.winding_number_3d(points, cage_vertices, cage_faces)
    else:
        wn = winding.winding_number_2d(points, cage_vertices)
    return np.abs(wn) > 0.5


def compute_coordinates(method, points, cage_vertices, cage_faces, *, grid=None, progress=None):
    """Run one coordinate family in float64.

    Returns
    -------
    vertex_weights : (N, M) float64
    face_weights : (N, F) float64 or None
    info : dict, method-specific solver details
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


def bind(method, points, cage, *, grid=None, sparse=None, dtype=np.float32, progress=None,
         meta=None, inside=None):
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
    """
    if sparse is not None:
        sparse = check_count(sparse, "sparse", 1, "weights per point")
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
    if sparse is not None:
        stored = Weights(method, points, cage.vertices, faces,
                         face_weights=None if fw is None else fw.astype(dtype, copy=False))
        index, value = sparsify(vw, sparse)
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

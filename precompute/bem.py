"""Harmonic coordinates by a boundary-element solve (Rustamov 2007), 3D and 2D, no grid.

The weight u_i of cage vertex i is the harmonic function inside the cage equal to the hat
function of vertex i on the cage. Green's representation formula writes it, for x inside,
as a double layer of its boundary values minus a single layer of its outward flux
``q_i = du_i/dn``. With the conventions of ``precompute.green`` (G = -1 / (4 pi r) in 3D,
log(r) / (2 pi) in 2D, outward normals) that is::

    u_i(x) = phi_i(x) + sum_s psi_s(x) q_{s,i}

with phi_i and psi_s the Green coordinates: the double layer of a piecewise-linear density
(exactly the hat function, so this term has no discretisation error) and the single layer
of a constant density on face s. The flux is taken constant on each sub-face of the cage
refined ``refine`` times (each triangle split into 4, each polygon edge into 2, per round),
and the hat functions are carried to the refined vertices, on which they are still linear.

The fluxes come from the same formula at the centroid c_s of every sub-face, where phi
takes its inside limit (what ``green_3d`` returns on and within rounding of a face):

    sum_t psi_t(c_s) q_{t,i} = hat_i(c_s) - phi_i(c_s)

one dense system (sub-faces x sub-faces) for all cage vertices at once, solved by LU.

Exactness: a linear function has a constant flux on every face, and Green's identity
``x = sum phi_k w_k + sum psi_t n_t`` holds at the centroids too, so the solve returns
exactly ``q = n . grad`` for linear data. Partition of unity and linear reproduction are
therefore exact up to the solve's rounding, at every refinement; the refinement decides
only how close u_i is to the harmonic function (it converges as the sub-faces shrink).

2D: the single layer of the logarithm is not invertible when the polygon's logarithmic
capacity is 1; the solve works on the polygon scaled to unit diameter (capacity below 1
then; coordinates do not depend on the scale).

Points outside the cage (winding number at most 0.5) get mean value coordinates, as the
grid solver does: they equal the hat functions on the cage too, so the weights stay
continuous across it.
"""
import time

import numpy as np
import scipy.linalg

from precompute import memory
from precompute.cagetables import bounding_box
from precompute.checks import check_cage_3d, check_points, check_polygon
from precompute.errors import InputError
from precompute.green import green_2d, green_3d
from precompute.harmonic import _outside_extension
from precompute.progress import iter_chunks

__all__ = ["DEFAULT_REFINE", "DEFAULT_REFINE_2D", "bem_2d", "bem_3d", "bem_memory_estimate",
           "refine_cage", "refine_polygon"]

DEFAULT_REFINE = 2
DEFAULT_REFINE_2D = 6
MAX_REFINE = 8
SOLVER_NAME = "boundary elements, collocation at sub-face centroids, LU (LAPACK)"
BASE_BYTES = 200 * 2**20  # the interpreter with numpy, scipy and numba loaded
SCRATCH_BYTES = 64 * 2**20  # per-chunk Green coordinates at the refined cage


def refine_cage(cage_vertices, cage_faces, refine):
    """Split every triangle into 4 at its edge midpoints, ``refine`` times.

    Parameters
    ----------
    cage_vertices : (M, 3) float64
    cage_faces : (F, 3) int
    refine : int >= 0

    Returns
    -------
    vertices : (Mr, 3) float64, the original vertices first
    faces : (F * 4**refine, 3) int64, same orientation as their parent
    hat : (Mr, M) float64, the original hat functions at the refined vertices
    parent : (F * 4**refine,) int64, the original face each sub-face lies in
    """
    import trimesh

    V = np.asarray(cage_vertices, dtype=np.float64)
    F = np.asarray(cage_faces, dtype=np.int64)
    hat = np.eye(V.shape[0])
    parent = np.arange(F.shape[0])
    for _ in range(refine):
        V, F, attr = trimesh.remesh.subdivide(V, F, vertex_attributes={"hat": hat})
        hat = attr["hat"]
        parent = np.repeat(parent, 4)  # subdivide puts the 4 children of face f at 4 f..4 f+3
    return V, F, hat, parent


def refine_polygon(polygon, refine):
    """Split every polygon edge into ``2**refine`` equal parts.

    Parameters
    ----------
    polygon : (M, 2) float64
    refine : int >= 0

    Returns
    -------
    vertices : (M * 2**refine, 2) float64, vertex j of the polygon at row j * 2**refine
    hat : (M * 2**refine, M) float64, the polygon's hat functions at the refined vertices
    """
    Q = np.asarray(polygon, dtype=np.float64)
    m = Q.shape[0]
    k = 2 ** refine
    t = np.arange(k) / k
    nxt = np.roll(np.arange(m), -1)
    vertices = (Q[:, None, :] * (1.0 - t)[None, :, None]
                + Q[nxt][:, None, :] * t[None, :, None]).reshape(-1, 2)
    hat = np.zeros((m * k, m))
    rows = np.arange(m * k)
    hat[rows, np.repeat(np.arange(m), k)] = np.tile(1.0 - t, m)
    hat[rows, np.repeat(nxt, k)] += np.tile(t, m)
    return vertices, hat


def bem_memory_estimate(n_points, m, n_refined_vertices, n_sub):
    """Peak bytes of a boundary-element bind.

    The float64 output N x M, the dense system (sub-faces squared) with its right-hand
    sides and fluxes, the per-chunk Green scratch, and the loaded interpreter.

    Parameters
    ----------
    n_points, m : int, points and cage vertices
    n_refined_vertices, n_sub : int, vertices and sub-faces (edges in 2D) of the refined cage

    Returns
    -------
    int
    """
    system = n_sub * n_sub + n_sub * (n_refined_vertices + 3 * m)
    return int(BASE_BYTES + SCRATCH_BYTES + 8 * (n_points * m + system))


def _check_refine(refine):
    if isinstance(refine, bool) or not isinstance(refine, (int, np.integer)) or not (
            0 <= refine <= MAX_REFINE):
        raise InputError(f"use 0 to {MAX_REFINE}", param="refine", value=refine)
    return int(refine)


def _check_memory(n_points, m, n_ref, n_sub, refine, memory_limit, per_round):
    limit = memory.available_memory() if memory_limit is None else int(memory_limit)
    need = bem_memory_estimate(n_points, m, n_ref, n_sub)
    if need > limit:
        fits = refine
        while fits > 0 and bem_memory_estimate(
                n_points, m, n_ref // per_round ** (refine - fits + 1),
                n_sub // per_round ** (refine - fits + 1)) > limit:
            fits -= 1
        fits -= 1
        advice = (f"refine {fits} times or less" if fits >= 0 else
                  "use fewer points (or the grid solver)")
        raise InputError(
            f"a boundary-element solve with {n_sub} sub-faces, {m} cage vertices and "
            f"{n_points} points needs about {memory.size_text(need)} but "
            f"{memory.size_text(limit)} is available; {advice}", param="refine", value=refine)
    return need, limit


def _solve_fluxes(A, rhs):
    """Fluxes (n_sub, M) of the collocation system ``A flux = rhs`` by LU, and LAPACK's
    estimate of the reciprocal condition number of ``A`` (1-norm)."""
    anorm = float(np.abs(A).sum(axis=0).max())
    lu, piv = scipy.linalg.lu_factor(A, overwrite_a=True, check_finite=False)
    flux = scipy.linalg.lu_solve((lu, piv), rhs, check_finite=False)
    rcond, _ = scipy.linalg.lapack.dgecon(lu, anorm, norm="1")
    return flux, float(rcond)


def _evaluate(points, inside, chunk, progress, green, combine, outside):
    """Weights at the points: ``combine(*green(chunk))`` inside, ``outside`` elsewhere."""
    W = np.empty((points.shape[0], combine.shape[1]))
    rows = np.flatnonzero(inside)
    for sl in iter_chunks(rows.size, chunk, progress):
        phi, psi = green(points[rows[sl]])
        W[rows[sl]] = np.hstack((phi, psi)) @ combine
    if rows.size < points.shape[0]:
        W[~inside] = outside(points[~inside])
        if progress is not None:
            progress.update(points.shape[0] - rows.size)
    return W


def _bind(points, V, faces, refine, inside, progress, memory_limit):
    """Shared body of ``bem_3d`` / ``bem_2d`` (``faces`` None in 2D)."""
    timings = {}
    t_start = t0 = time.perf_counter()
    dim = V.shape[1]
    m = V.shape[0]
    centre, scale = bounding_box(V)  # coordinates do not depend on position or scale
    Vn = (V - centre) / scale
    Pn = (points - centre) / scale
    if dim == 3:
        Vr, Fr, hat, _ = refine_cage(Vn, faces, refine)
        n_sub = Fr.shape[0]
        sub_vertices = Fr
        green = lambda X: green_3d(X, Vr, Fr)  # noqa: E731
        per_round = 4
    else:
        Vr, hat = refine_polygon(Vn, refine)
        n_sub = Vr.shape[0]
        sub_vertices = np.stack([np.arange(n_sub), np.roll(np.arange(n_sub), -1)], axis=1)
        green = lambda X: green_2d(X, Vr)  # noqa: E731
        per_round = 2
    n_ref = Vr.shape[0]
    estimate, limit = _check_memory(points.shape[0], m, n_ref, n_sub, refine, memory_limit,
                                    per_round)
    timings["refine_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    centroids = Vr[sub_vertices].mean(axis=1)
    phi_c, A = green(centroids)
    hat_c = hat[sub_vertices].mean(axis=1)
    rhs = hat_c - phi_c @ hat
    del phi_c
    timings["assemble_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    flux, rcond = _solve_fluxes(A, rhs)
    del A, rhs
    timings["solve_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    if inside is None:
        from precompute.bind import inside_mask

        inside = inside_mask(points, V, faces)
    combine = np.vstack((hat, flux))
    chunk = max(64, SCRATCH_BYTES // (8 * (n_ref + n_sub)))
    W = _evaluate(Pn, np.asarray(inside, bool), chunk, progress, green, combine,
                  lambda X: _outside_extension(X, Vn, faces))
    timings["evaluate_s"] = time.perf_counter() - t0
    timings["total_s"] = time.perf_counter() - t_start
    info = {
        "method": "harmonic",
        "solver": "bem",
        "dim": dim,
        "refine": refine,
        "sub_faces": int(n_sub),
        "refined_vertices": int(n_ref),
        "linear_solver": SOLVER_NAME,
        "rcond": rcond,
        "points_outside": int((~np.asarray(inside, bool)).sum()),
        "memory_estimate_bytes": int(estimate),
        "memory_limit_bytes": int(limit),
        "timings": timings,
    }
    return W, info


def bem_3d(points, cage_vertices, cage_faces, *, refine=DEFAULT_REFINE, inside=None,
           progress=None, memory_limit=None):
    """Harmonic coordinates of points w.r.t. a closed, outward triangle cage, no grid.

    Parameters
    ----------
    points : (N, 3) float64
    cage_vertices : (M, 3) float64
    cage_faces : (F, 3) int, closed, consistently oriented, outward normals
    refine : int, rounds of 1-to-4 splits of the faces for the flux (F * 4**refine unknowns)
    inside : (N,) bool or None, the points inside the cage (computed when None)
    progress : tqdm-like or None, advanced by points
    memory_limit : int or None, bytes; a solve whose estimate exceeds it (default the
        machine's or cgroup's memory) raises InputError before anything large is allocated

    Returns
    -------
    W : (N, M) float64
    info : dict, JSON-serialisable: refinement, sub-faces, timings, memory estimate
    """
    refine = _check_refine(refine)
    P = check_points(points, 3)
    V, F = check_cage_3d(cage_vertices, cage_faces)
    return _bind(P, V, F, refine, inside, progress, memory_limit)


def bem_2d(points, polygon, *, refine=DEFAULT_REFINE_2D, inside=None, progress=None,
           memory_limit=None):
    """Harmonic coordinates of points w.r.t. a closed polygon (either orientation), no grid.

    Parameters
    ----------
    points : (N, 2) float64
    polygon : (M, 2) float64, edge j joins vertex j and (j + 1) % M
    refine : int, each edge is split into 2**refine sub-edges for the flux
    inside, progress, memory_limit : as in ``bem_3d``

    Returns
    -------
    W : (N, M) float64, columns in the polygon's file order
    info : dict
    """
    refine = _check_refine(refine)
    P = check_points(points, 2)
    Q = check_polygon(polygon)
    return _bind(P, Q, None, refine, inside, progress, memory_limit)

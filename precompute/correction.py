"""The constrained correction of approximate weight rows: exact partition of unity and
linear precision on a small support, optionally non-negative.

A row of weights ``w`` kept on a support ``S`` (at most K cage vertices: a top-K
truncation, a harmonic cut cell) loses the two identities every coordinate family has:
``sum w = 1`` and ``sum w v = p``. This module finds the smallest change (least squares
in the weights) that restores both, on the support given:

    min ||x - w||^2   subject to   sum x = 1,   sum x_i v_i = p - offset,   [x >= 0]

``offset`` is the part of the reproduction that the row does not hold: for Green
coordinates the face term ``sum psi_j n_j`` of the (dense) face weights, zero otherwise.

- Signed: d + 1 linear constraints, one (d+1) x (d+1) solve per row. Where the support is
  nearly affinely dependent that solution has huge weights of both signs; such a row
  (absolute sum over ``_WILD`` times the row's) takes the non-negative solution instead,
  which is bounded, when one exists.
- Positive: a bounded least-squares problem over at most a few dozen variables, solved
  by an active-set method started from a feasible point (Lawson-Hanson non-negative
  least squares on the constraints). A non-negative solution exists exactly when ``p``
  lies in the convex hull of the support's vertices; ``top_k`` therefore grows the
  support beyond the largest weights until the hull contains ``p``.

Rows where no solution exists on the support (the support's vertices are affinely
dependent and miss ``p``, fewer than d + 1 vertices, or, for positive rows, ``p`` outside
the hull of every candidate) are reported in a boolean mask, never silently returned
as exact. What such a row holds is documented per function.

All functions take and return arrays; the per-row work is one compiled kernel run in
parallel over rows, with scratch of the support's size per block of rows.
"""
import numpy as np

from .jit import njit, prange
from .numerics import JIT, block_range, n_blocks

__all__ = ["CONSTRAINT_TOL", "correct", "correct_dense", "green_offset", "top_k"]

# A row counts as corrected when both identities hold to this, relative to the cage's
# bounding-box diagonal (the sum of weights to this absolutely). Achieved residuals are
# at rounding level (~1e-15); the margin covers ill-conditioned supports.
CONSTRAINT_TOL = 1e-10
_PIVOT_TOL = 1e-13  # relative pivot below which a direction of a Gram matrix is dropped
# a signed correction whose weights' absolute sum exceeds this many times the row's (an
# ill-conditioned support) is replaced by the non-negative one where that exists
_WILD = 4.0


@njit(**JIT)
def _psd_solve(G, r, y, order, c):
    """Solve ``G y = r`` for a symmetric positive semi-definite ``G`` (c x c, c <= 4).

    Gaussian elimination with diagonal pivoting; directions whose pivot falls below
    ``_PIVOT_TOL`` times the largest diagonal entry are dropped (their ``y`` is 0), so a
    consistent singular system gets an exact solution. ``G`` and ``r`` are overwritten;
    ``order`` : (4,) int64 scratch.
    """
    top = 0.0
    for i in range(c):
        top = max(top, G[i, i])
        y[i] = 0.0
        order[i] = -1
    tol = _PIVOT_TOL * top
    n_piv = 0
    for _ in range(c):
        piv = -1
        best = tol
        for i in range(c):
            if order[i] < 0 and G[i, i] > best:
                piv = i
                best = G[i, i]
        if piv < 0:
            break
        order[piv] = n_piv
        n_piv += 1
        for i in range(c):
            if order[i] < 0:
                f = G[i, piv] / G[piv, piv]
                for j in range(c):
                    if order[j] < 0:
                        G[i, j] -= f * G[piv, j]
                r[i] -= f * r[piv]
    # back substitution, last pivot first; a later pivot's row holds the reduced entries
    for s in range(n_piv - 1, -1, -1):
        piv = 0
        for i in range(c):
            if order[i] == s:
                piv = i
        acc = r[piv]
        for j in range(c):
            if order[j] > s:
                acc -= G[piv, j] * y[j]
        y[piv] = acc / G[piv, piv]


@njit(**JIT)
def _residual(A, b, x, free, r, c, k):
    """``r = b - A x`` over the columns marked ``free``; returns its largest magnitude."""
    worst = 0.0
    for i in range(c):
        acc = b[i]
        for j in range(k):
            if free[j]:
                acc -= A[i, j] * x[j]
        r[i] = acc
        worst = max(worst, abs(acc))
    return worst


@njit(**JIT)
def _project(A, b, w, free, x, lam, ws, c, k):
    """``x``: the point of ``{A x = b, x_j = 0 off free}`` nearest to ``w``, with one step
    of refinement; ``lam`` (c,) its multipliers, ``x - w = A^T lam`` on ``free``.
    Returns the remaining constraint residual (max magnitude)."""
    G, r, y, order, _, _ = ws
    for j in range(k):
        x[j] = w[j] if free[j] else 0.0
    for i in range(c):
        lam[i] = 0.0
    for _ in range(2):
        _residual(A, b, x, free, r, c, k)
        for i in range(c):
            for i2 in range(c):
                acc = 0.0
                for j in range(k):
                    if free[j]:
                        acc += A[i, j] * A[i2, j]
                G[i, i2] = acc
        _psd_solve(G, r, y, order, c)
        for i in range(c):
            lam[i] += y[i]
        for j in range(k):
            if free[j]:
                acc = 0.0
                for i in range(c):
                    acc += A[i, j] * y[i]
                x[j] += acc
    return _residual(A, b, x, free, r, c, k)


@njit(**JIT)
def _nnls(A, b, x, passive, ws, c, k):
    """Lawson-Hanson: ``x >= 0`` minimising ``||A x - b||`` over the first ``k`` columns.

    The solution has at most d + 1 non-zeros (``passive``). Returns its residual.
    """
    G, r, z, order, cols, rp = ws
    for j in range(k):
        x[j] = 0.0
        passive[j] = False
    n_pass = 0
    for _ in range(4 * c + 10):
        _residual(A, b, x, passive, r, c, k)
        best = 1e-15 * k
        pick = -1
        for j in range(k):
            if not passive[j]:
                g = 0.0
                for i in range(c):
                    g += A[i, j] * r[i]
                if g > best:
                    best = g
                    pick = j
        if pick < 0 or n_pass >= c:
            break
        passive[pick] = True
        cols[n_pass] = pick
        n_pass += 1
        for _inner in range(c + 1):
            # unconstrained least squares on the passive columns (normal equations)
            for a in range(n_pass):
                acc = 0.0
                for i in range(c):
                    acc += A[i, cols[a]] * b[i]
                rp[a] = acc
                for a2 in range(n_pass):
                    acc = 0.0
                    for i in range(c):
                        acc += A[i, cols[a]] * A[i, cols[a2]]
                    G[a, a2] = acc
            _psd_solve(G, rp, z, order, n_pass)
            alpha = 2.0
            hit = -1
            for a in range(n_pass):
                if z[a] <= 0.0:
                    xa = x[cols[a]]
                    t = xa / (xa - z[a]) if xa - z[a] > 0.0 else 0.0
                    if t < alpha:
                        alpha = t
                        hit = a
            if hit < 0:
                for a in range(n_pass):
                    x[cols[a]] = z[a]
                break
            for a in range(n_pass):
                x[cols[a]] += alpha * (z[a] - x[cols[a]])
            x[cols[hit]] = 0.0
            m = 0
            for a in range(n_pass):
                j = cols[a]
                if x[j] > 0.0:
                    cols[m] = j
                    m += 1
                else:
                    x[j] = 0.0
                    passive[j] = False
            n_pass = m
    return _residual(A, b, x, passive, r, c, k)


@njit(**JIT)
def _positive(A, b, w, x, free, xs, lam, ws, c, k, tol):
    """Nearest ``x >= 0`` to ``w`` with ``A x = b`` (primal active set from a feasible
    start). Returns False, leaving ``x`` as the non-negative least-squares fit of the
    constraints, when none exists."""
    for j in range(k):
        free[j] = True
    signed_ok = _project(A, b, w, free, xs, lam, ws, c, k) <= tol
    if signed_ok:
        ok = True
        for j in range(k):
            ok = ok and xs[j] >= 0.0
        if ok:
            for j in range(k):
                x[j] = xs[j]
            return True
    # fix every negative weight at zero at once and project again (exact for the sum
    # alone); a non-negative result is a feasible start near the optimum
    start = False
    while signed_ok and not start:
        n_free = 0
        for j in range(k):
            free[j] = free[j] and xs[j] >= 0.0
            n_free += free[j]
        if n_free == 0 or _project(A, b, w, free, xs, lam, ws, c, k) > tol:
            break
        start = True
        for j in range(k):
            start = start and (xs[j] >= 0.0 or not free[j])
    if start:
        for j in range(k):
            x[j] = xs[j] if free[j] else 0.0
    elif _nnls(A, b, x, free, ws, c, k) > tol:
        return False
    # x is feasible; walk towards w keeping x >= 0 and A x = b
    for _ in range(4 * k + 10):
        _project(A, b, w, free, xs, lam, ws, c, k)
        step = 1.0
        block = -1
        for j in range(k):
            if free[j] and xs[j] < 0.0:
                t = x[j] / (x[j] - xs[j])
                if t < step:
                    step = t
                    block = j
        for j in range(k):
            if free[j]:
                x[j] += step * (xs[j] - x[j])
        if block >= 0:
            x[block] = 0.0
            free[block] = False
            continue
        # the minimum on this face: release the bound with the most negative multiplier
        worst = -1e-14
        release = -1
        for j in range(k):
            if not free[j]:
                mu = -w[j]
                for i in range(c):
                    mu -= A[i, j] * lam[i]
                if mu < worst:
                    worst = mu
                    release = j
        if release < 0:
            break
        free[release] = True
    for j in range(k):
        x[j] = max(x[j], 0.0) if free[j] else 0.0
    return True


@njit(**JIT)
def _fill_columns(A, V, P, row, idx, scale, k, d):
    """Constraint columns ``(1, (v_i - p) / scale)`` of the support ``idx``."""
    for j in range(k):
        A[0, j] = 1.0
        for a in range(d):
            A[1 + a, j] = (V[idx[j], a] - P[row, a]) / scale


@njit(**JIT)
def _hull_support(A, b, x, free, ws, c, n_cols, ids, vals, k, cand, cval, row, idx, w, x0):
    """Non-negative least squares over ``n_cols`` columns (vertex ``ids``, weight ``vals``);
    the support becomes its vertices (those whose hull holds p, at most d + 1), then
    the largest candidates. ``x0`` gets the least-squares weights on that support.
    Returns the fit's residual."""
    res = _nnls(A, b, x, free, ws, c, n_cols)
    m = 0
    for j in range(n_cols):
        if free[j] and m < k:
            idx[m] = ids[j]
            w[m] = vals[j]
            x0[m] = x[j]
            m += 1
    n_hull = m
    for j in range(cand.shape[1]):
        if m == k:
            break
        seen = False
        for a in range(n_hull):
            seen = seen or idx[a] == cand[row, j]
        if not seen:
            idx[m] = cand[row, j]
            w[m] = cval[row, j]
            x0[m] = 0.0
            m += 1
    return res


@njit(parallel=True, **JIT)
def _kernel(cand, cval, dense, k, V, P, off, scale, positive, tol, blocks, out_idx, out_val,
            failed):
    """Correct each row on its first ``k`` candidates. A row that has no solution there
    is re-supported on the vertices whose hull holds p: among the candidates, then
    (``dense`` not empty) among all cage vertices."""
    n, n_cand = cand.shape
    m_all = dense.shape[1]
    d = V.shape[1]
    c = d + 1
    width = max(n_cand, m_all)
    for blk in prange(blocks):
        A = np.empty((c, width))
        b = np.empty(c)
        w = np.empty(width)
        x = np.empty(width)
        xs = np.empty(width)
        x0 = np.empty(k)
        free = np.empty(width, np.bool_)
        lam = np.empty(4)
        ws = (np.empty((4, 4)), np.empty(4), np.empty(4), np.empty(4, np.int64),
              np.empty(4, np.int64), np.empty(4))
        idx = np.empty(width, np.int64)
        every = np.arange(m_all)
        first, last = block_range(blk, blocks, n)
        for row in range(first, last):
            b[0] = 1.0
            for a in range(d):
                b[1 + a] = -off[row, a] / scale
            for j in range(k):
                idx[j] = cand[row, j]
                w[j] = cval[row, j]
                free[j] = True
            _fill_columns(A, V, P, row, idx, scale, k, d)
            bad = not positive and _project(A, b, w, free, x, lam, ws, c, k) > tol
            wild = False
            if not positive and not bad:
                l1x = 0.0
                l1w = 0.0
                for j in range(k):
                    l1x += abs(x[j])
                    l1w += abs(w[j])
                wild = l1x > _WILD * max(l1w, 1.0)
            if positive or bad or wild:
                # a signed row on (nearly) affinely dependent vertices takes the positive
                # route, whose weights are bounded
                bad = not _positive(A, b, w, x, free, xs, lam, ws, c, k, tol)
            moved = bad and n_cand > k
            if moved:
                _fill_columns(A, V, P, row, cand[row], scale, n_cand, d)
                bad = _hull_support(A, b, x, free, ws, c, n_cand, cand[row], cval[row], k,
                                    cand, cval, row, idx, w, x0) > tol
            if bad and m_all > n_cand:
                moved = True
                _fill_columns(A, V, P, row, every, scale, m_all, d)
                bad = _hull_support(A, b, x, free, ws, c, m_all, every, dense[row], k,
                                    cand, cval, row, idx, w, x0) > tol
            if moved and bad:
                for j in range(k):
                    x[j] = x0[j]
            elif moved:
                _fill_columns(A, V, P, row, idx, scale, k, d)
                bad = not _positive(A, b, w, x, free, xs, lam, ws, c, k, tol)
            if bad and positive:
                # the hull point nearest p: non-negative, summing to one
                total = 0.0
                for j in range(k):
                    total += x[j]
                for j in range(k):
                    x[j] = x[j] / total if total > 0.0 else 1.0 / k
            elif bad:
                # the least-squares correction on the largest weights
                for j in range(k):
                    idx[j] = cand[row, j]
                    w[j] = cval[row, j]
                    free[j] = True
                _fill_columns(A, V, P, row, idx, scale, k, d)
                bad = _project(A, b, w, free, x, lam, ws, c, k) > tol
            for j in range(k):
                out_idx[row, j] = idx[j]
                out_val[row, j] = x[j]
            failed[row] = bad


def _scale(cage_vertices):
    return float(np.linalg.norm(np.ptp(cage_vertices, axis=0))) or 1.0


def _run(cand, cval, k, cage_vertices, points, positive, offset, dense=None):
    cand = np.ascontiguousarray(cand, dtype=np.int64)
    dense = np.empty((len(cand), 0)) if dense is None else np.ascontiguousarray(dense, np.float64)
    cval = np.ascontiguousarray(cval, dtype=np.float64)
    V = np.ascontiguousarray(cage_vertices, dtype=np.float64)
    P = np.ascontiguousarray(points, dtype=np.float64)
    n = cand.shape[0]
    off = np.zeros_like(P) if offset is None else np.ascontiguousarray(offset, np.float64)
    out_idx = np.empty((n, k), np.int64)
    out_val = np.empty((n, k))
    failed = np.empty(n, np.bool_)
    if n:
        _kernel(cand, cval, dense, k, V, P, off, _scale(V), bool(positive), CONSTRAINT_TOL,
                n_blocks(n), out_idx, out_val, failed)
    return out_idx, out_val, failed


def _sorted_by_vertex(index, value):
    order = np.argsort(index, axis=1, kind="stable")
    return (np.take_along_axis(index, order, axis=1).astype(np.int32),
            np.take_along_axis(value, order, axis=1))


def correct(index, value, cage_vertices, points, *, positive=False, offset=None):
    """Correct rows of weights on the support given, so that both identities hold.

    Parameters
    ----------
    index : (N, K) int, distinct cage vertices per row (the support)
    value : (N, K) float, the approximate weights on it
    cage_vertices : (M, d) float64, d = 2 or 3
    points : (N, d) float64
    positive : bool; keep every weight >= 0 as well
    offset : (N, d) float64, optional; the reproduction the row need not hold
        (``green_offset`` for Green coordinates), so the rows reach ``points - offset``

    Returns
    -------
    value : (N, K) float64, the corrected weights, in the order of ``index``
    failed : (N,) bool, rows where no (non-negative) solution exists on the support.
        A failed signed row holds the least-squares correction; a failed positive row
        holds non-negative weights summing to 1 whose point is the nearest the support's
        hull reaches (approximately).
    """
    index = np.asarray(index)
    k = index.shape[1]
    _, out_val, failed = _run(index, value, k, cage_vertices, points, positive, offset)
    return out_val, failed


def correct_dense(dense, cage_vertices, points, *, rows=None, positive=False, offset=None,
                  chunk=4096):
    """``correct`` on every weight of dense rows (the support is all M vertices), in place.

    Parameters
    ----------
    dense : (N, M) float64, the rows, corrected in place
    cage_vertices : (M, d) float64
    points : (N, d) float64
    rows : (R,) int, optional; the rows to correct (default all)
    positive, offset : as in ``correct`` (``offset`` (N, d))
    chunk : rows corrected at a time (scratch is ``chunk`` x M)

    Returns
    -------
    failed : (R,) bool, as in ``correct``
    """
    n, m = dense.shape
    rows = np.arange(n) if rows is None else np.asarray(rows)
    failed = np.zeros(rows.size, bool)
    for lo in range(0, rows.size, chunk):
        r = rows[lo:lo + chunk]
        index = np.broadcast_to(np.arange(m), (r.size, m))
        dense[r], failed[lo:lo + r.size] = correct(
            index, dense[r], cage_vertices, points[r], positive=positive,
            offset=None if offset is None else offset[r])
    return failed


def top_k(dense, cage_vertices, points, k, *, positive=False, offset=None, candidates=None):
    """Truncate dense rows to ``k`` entries per row and correct them.

    The support is the ``k`` largest weights (largest ``|w|``, or largest ``w`` when
    ``positive``). A positive row whose support's hull misses ``p`` is re-supported: the
    few vertices of the candidates whose hull holds ``p`` (at most d + 1), then the
    largest weights; the candidates are the ``candidates`` largest weights (default
    ``max(4 k, 32)``), and all ``M`` for the rows that still fail.

    Parameters
    ----------
    dense : (N, M) float, the exact rows
    cage_vertices : (M, d) float64
    points : (N, d) float64
    k : int >= 1; ``k >= M`` keeps every weight (and still corrects)
    positive : bool
    offset : (N, d) float64, optional; see ``correct``
    candidates : int, optional

    Returns
    -------
    index : (N, k') int32, k' = min(k, M), sorted by cage vertex within each row
    value : (N, k') float64
    failed : (N,) bool, rows where no support of k' vertices was found on which the
        identities (and positivity) hold; their values are as in ``correct``
    """
    dense = np.asarray(dense)
    n, m = dense.shape
    if k < 1:
        raise ValueError(f"k must be at least 1, got {k}")
    k = min(int(k), m)
    n_cand = min(m, max(4 * k, 32) if candidates is None else max(int(candidates), k))
    cand = _largest(dense, positive, n_cand)
    cval = np.take_along_axis(dense, cand, axis=1)
    index, value, failed = _run(cand, cval, k, cage_vertices, points, positive, offset,
                                dense)
    return (*_sorted_by_vertex(index, value), failed)


@njit(parallel=True, **JIT)
def _largest_kernel(dense, positive, c, blocks, out):
    n, m = dense.shape
    for blk in prange(blocks):
        key = np.empty(m)
        order = np.empty(m, np.int64)
        first, last = block_range(blk, blocks, n)
        for row in range(first, last):
            for j in range(m):
                key[j] = dense[row, j] if positive else abs(dense[row, j])
                order[j] = j
            # quickselect (descending) until the c largest lead, then sort those
            lo, hi = 0, m - 1
            while lo < hi:
                pivot = key[order[(lo + hi) // 2]]
                i, j = lo, hi
                while i <= j:
                    while key[order[i]] > pivot:
                        i += 1
                    while key[order[j]] < pivot:
                        j -= 1
                    if i <= j:
                        order[i], order[j] = order[j], order[i]
                        i += 1
                        j -= 1
                if c - 1 <= j:
                    hi = j
                elif c - 1 >= i:
                    lo = i
                else:
                    break
            for a in range(1, c):
                o = order[a]
                b = a - 1
                while b >= 0 and key[order[b]] < key[o]:
                    order[b + 1] = order[b]
                    b -= 1
                order[b + 1] = o
            for a in range(c):
                out[row, a] = order[a]


def _largest(dense, positive, c):
    """(N, c) int64: the columns of the ``c`` largest weights (``|w|`` unless
    ``positive``) of each row, largest first."""
    dense = np.ascontiguousarray(dense, dtype=np.float64)
    if c >= dense.shape[1]:
        return np.argsort(-(dense if positive else np.abs(dense)), axis=1, kind="stable")
    out = np.empty((dense.shape[0], c), np.int64)
    if len(out):
        _largest_kernel(dense, bool(positive), c, n_blocks(len(out)), out)
    return out


def green_offset(face_weights, cage_vertices, cage_faces):
    """The face term ``sum_j psi_j s_j n_j`` of Green coordinates at the rest cage.

    Parameters
    ----------
    face_weights : (N, F) float, psi (as stored, so the correction matches the file)
    cage_vertices : (M, d) float64
    cage_faces : (F, 3) int (3D) or None/ignored (2D: the polygon's edges)

    Returns
    -------
    (N, d) float64, the ``offset`` to pass to ``correct`` or ``top_k``
    """
    from .deform import scaled_normals

    V = np.asarray(cage_vertices, np.float64)
    return np.asarray(face_weights, np.float64) @ scaled_normals(V, V, cage_faces)

"""The quality report computed at the end of every precompute.

Per point: partition of unity |sum w - 1|, linear reproduction |p'(rest cage) - p| (for GC
this is the identity sum phi v + sum psi n = p), the minimum weight; and how many points
lie outside the cage. Figures are relative to the cage's bounding-box diagonal.
"""
import numpy as np

from .deform import deform


def cage_size(cage_vertices):
    """Bounding-box diagonal of the cage: the length every error is relative to."""
    return float(np.linalg.norm(np.ptp(cage_vertices, axis=0))) or 1.0


def _stats(values):
    values = np.asarray(values, dtype=np.float64)
    if values.size == 0:
        return {"max": 0.0, "mean": 0.0}
    return {"max": float(values.max()), "mean": float(values.mean())}


def weight_quality(w, inside=None):
    """Quality figures of one set of weights.

    Parameters
    ----------
    w : precompute.io.Weights
    inside : (N,) bool, optional; figures are reported for inside points (where the
        coordinates are defined and expected to be exact) when given

    Returns
    -------
    dict, JSON-serialisable
    """
    if w.sparse:
        total = w.vertex_value.astype(np.float64).sum(axis=1)
        min_weight = w.vertex_value.min(axis=1)
    else:
        total = w.vertex_weights.astype(np.float64).sum(axis=1)
        min_weight = w.vertex_weights.min(axis=1)
    reproduction = np.linalg.norm(deform(w, w.cage_vertices) - w.points, axis=1)
    reproduction /= cage_size(w.cage_vertices)
    mask = np.ones(w.n_points, bool) if inside is None else np.asarray(inside, bool)
    return {
        "partition_of_unity": _stats(np.abs(total - 1.0)[mask]),
        "reproduction_rel": _stats(reproduction[mask]),
        "min_weight": float(min_weight[mask].min()) if mask.any() else 0.0,
        "points": int(mask.sum()),
    }


def report(w_exact, w_stored, inside):
    """The full report: exact (float64) and stored figures, and the points outside.

    Parameters
    ----------
    w_exact : Weights, float64 dense, as computed
    w_stored : Weights, as written (float32 and/or sparse)
    inside : (N,) bool
    """
    outside = int((~inside).sum())
    out = {
        "points_outside": outside,
        "exact": weight_quality(w_exact, inside),
        "stored": weight_quality(w_stored, inside),
    }
    if outside:
        out["outside_points"] = weight_quality(w_exact, ~inside)
        out["first_outside"] = [int(i) for i in np.flatnonzero(~inside)[:5]]
    return out


def format_report(q):
    """Human-readable lines of a report dict."""
    lines = [f"  solver: {q['solver']}"] if q.get("solver") else []
    for name in ("exact", "stored"):
        part = q.get(name)
        if not part:
            continue
        lines.append(
            f"  {name:>6}: |sum w - 1| max {part['partition_of_unity']['max']:.2e}  "
            f"reproduction max {part['reproduction_rel']['max']:.2e} (rel. to cage size)  "
            f"min weight {part['min_weight']:+.3e}")
    n_out = q.get("points_outside", 0)
    if n_out:
        lines.append(f"  points outside the cage: {n_out} (first: {q.get('first_outside')})")
    else:
        lines.append("  points outside the cage: 0")
    return lines

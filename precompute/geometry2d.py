"""Plane geometry of control polygons: area, orientation, simplicity, the inside test.

A polygon is an (M, 2) float64 array of vertices in order, edge ``j`` joining vertex ``j``
and vertex ``j + 1 (mod M)``. Orientation is that of the raw numbers in an x-right, y-up
frame; image polygons (y down) that run counter-clockwise on screen have negative area.
The inside test is the crossing-number rule of the GPU's ``image2d.frag``, so the CPU warp,
the viewer and the shader keep the same pixels.
"""
import numpy as np
from numba import njit

from .errors import InputError

__all__ = [
    "box_meets_edges",
    "boxes_meet_edges",
    "inside_polygon",
    "orientation",
    "point_in_polygon",
    "self_intersections",
    "signed_area",
]


def signed_area(polygon):
    """Shoelace area: positive when counter-clockwise in an x-right, y-up frame (which is
    clockwise on screen, where y points down).

    Parameters
    ----------
    polygon : (M, 2) float64

    Returns
    -------
    float
    """
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def orientation(polygon):
    """+1.0 for a counter-clockwise polygon (positive ``signed_area``), else -1.0.

    Parameters
    ----------
    polygon : (M, 2) float64

    Raises
    ------
    InputError
        When the polygon has zero (or no finite) area: it has no orientation.
    """
    area = signed_area(np.asarray(polygon, dtype=np.float64))
    if area == 0.0 or not np.isfinite(area):
        raise InputError("the polygon has zero signed area; it has no orientation")
    return 1.0 if area > 0.0 else -1.0


def _orient(a, b, c):
    """(K,) sign of the turn a -> b -> c for rows of (K, 2) arrays."""
    return np.sign((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1])
                   - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def self_intersections(polygon):
    """Pairs (i, j), i < j, of non-adjacent polygon edges that cross or touch; none for a
    simple polygon.

    Parameters
    ----------
    polygon : (M, 2) float64

    Returns
    -------
    list of (int, int)
    """
    p = polygon
    q = np.roll(polygon, -1, axis=0)
    m = len(p)
    i, j = np.triu_indices(m, k=1)
    keep = (j - i != 1) & ~((i == 0) & (j == m - 1))
    i, j = i[keep], j[keep]
    d1, d2 = _orient(p[i], q[i], p[j]), _orient(p[i], q[i], q[j])
    d3, d4 = _orient(p[j], q[j], p[i]), _orient(p[j], q[j], q[i])
    hit = (d1 * d2 <= 0) & (d3 * d4 <= 0)
    # collinear but disjoint segments satisfy the sign test; confirm they overlap
    collinear = (d1 == 0) & (d2 == 0)
    if collinear.any():
        lo_i, hi_i = np.minimum(p[i], q[i]), np.maximum(p[i], q[i])
        lo_j, hi_j = np.minimum(p[j], q[j]), np.maximum(p[j], q[j])
        overlap = np.all((lo_i <= hi_j) & (lo_j <= hi_i), axis=1)
        hit &= ~collinear | overlap
    return list(zip(i[hit].tolist(), j[hit].tolist()))


@njit(cache=True)
def point_in_polygon(px, py, poly):
    """Whether (px, py) is inside ``poly`` by the crossing number of a ray to +x: an edge
    counts when exactly one end has ``y > py`` and it crosses the ray's line right of px.

    Parameters
    ----------
    px, py : float
    poly : (M, 2) float64

    Returns
    -------
    bool
    """
    inside = False
    m = poly.shape[0]
    j = m - 1
    for i in range(m):
        xi, yi = poly[i, 0], poly[i, 1]
        xj, yj = poly[j, 0], poly[j, 1]
        if (yi > py) != (yj > py):
            if px < xi + (py - yi) * (xj - xi) / (yj - yi):
                inside = not inside
        j = i
    return inside


@njit(cache=True)
def _inside_kernel(points, poly, out):
    for p in range(points.shape[0]):
        out[p] = point_in_polygon(points[p, 0], points[p, 1], poly)


def inside_polygon(points, polygon):
    """``point_in_polygon`` of many points.

    Parameters
    ----------
    points : (P, 2) float64
    polygon : (M, 2) float64

    Returns
    -------
    (P,) bool
    """
    out = np.empty(len(points), dtype=np.bool_)
    _inside_kernel(np.ascontiguousarray(points, dtype=np.float64),
                   np.ascontiguousarray(polygon, dtype=np.float64), out)
    return out


@njit(cache=True)
def box_meets_edges(x0, y0, x1, y1, poly):
    """Whether the box [x0, x1] x [y0, y1] meets the bounding box of an edge of ``poly``.

    A triangle whose box meets none lies wholly inside or wholly outside the polygon.

    Parameters
    ----------
    x0, y0, x1, y1 : float, the box (already widened by any slack)
    poly : (M, 2) float64

    Returns
    -------
    bool
    """
    m = poly.shape[0]
    for i in range(m):
        k = i + 1 if i + 1 < m else 0
        if (max(poly[i, 0], poly[k, 0]) >= x0 and min(poly[i, 0], poly[k, 0]) <= x1
                and max(poly[i, 1], poly[k, 1]) >= y0 and min(poly[i, 1], poly[k, 1]) <= y1):
            return True
    return False


@njit(cache=True)
def _boxes_kernel(lo, hi, poly, out):
    for t in range(lo.shape[0]):
        out[t] = box_meets_edges(lo[t, 0], lo[t, 1], hi[t, 0], hi[t, 1], poly)


def boxes_meet_edges(lo, hi, polygon):
    """``box_meets_edges`` of many boxes.

    Parameters
    ----------
    lo, hi : (T, 2) float64, the boxes' lower and upper corners
    polygon : (M, 2) float64

    Returns
    -------
    (T,) bool
    """
    out = np.empty(len(lo), dtype=np.bool_)
    _boxes_kernel(np.ascontiguousarray(lo, dtype=np.float64),
                  np.ascontiguousarray(hi, dtype=np.float64),
                  np.ascontiguousarray(polygon, dtype=np.float64), out)
    return out

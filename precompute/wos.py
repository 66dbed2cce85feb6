"""Walk-on-spheres estimates of harmonic coordinates: an independent check of the solvers.

Harmonic coordinate i at x is the expected hat function of vertex i at the point where
Brownian motion from x first meets the cage. A walk jumps from x to a uniform random
point of the largest sphere about x inside the cage (radius: the distance to the cage),
until it comes within ``eps`` of the cage; it then scores the hat functions at the
nearest cage point. The estimate's only bias is that last step, at most
``eps * max |grad u|`` (a weight changes by at most that much over ``eps``): with the
default ``eps`` of 1e-6 of the cage diagonal it is far below the standard error of any
practical number of walks. The mean is reported with its standard error per weight.

Each walk draws its numbers from its own counter-based generator (SplitMix64 keyed by
seed, point and walk), so an estimate is reproducible whatever the thread count.
"""
import numpy as np
from numba import njit, prange

from precompute.cagetables import bounding_box, check_cage_3d, check_points
from precompute.numerics import JIT

__all__ = ["DEFAULT_EPS", "wos_3d"]

DEFAULT_EPS = 1e-6  # termination distance, relative to the cage's bounding-box diagonal
MAX_STEPS = 100_000


@njit(inline="always", **JIT)
def _mix(z):
    """SplitMix64 finaliser: a well-mixed uint64 from any uint64."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(inline="always", **JIT)
def _uniform(state):
    """Next uniform double in [0, 1) of the generator whose state is ``state[0]``."""
    state[0] += np.uint64(0x9E3779B97F4A7C15)
    return float(_mix(state[0]) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(**JIT)
def _closest_on_triangle(px, py, pz, V, i0, i1, i2):
    """Squared distance from p to a triangle and the barycentric coordinates of the closest
    point (the region tests of Ericson, Real-Time Collision Detection, 5.1.5)."""
    ax, ay, az = V[i0, 0], V[i0, 1], V[i0, 2]
    abx, aby, abz = V[i1, 0] - ax, V[i1, 1] - ay, V[i1, 2] - az
    acx, acy, acz = V[i2, 0] - ax, V[i2, 1] - ay, V[i2, 2] - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    bpx, bpy, bpz = px - V[i1, 0], py - V[i1, 1], pz - V[i1, 2]
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    cpx, cpy, cpz = px - V[i2, 0], py - V[i2, 1], pz - V[i2, 2]
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    if d1 <= 0.0 and d2 <= 0.0:
        v, w = 0.0, 0.0
    elif d3 >= 0.0 and d4 <= d3:
        v, w = 1.0, 0.0
    elif d6 >= 0.0 and d5 <= d6:
        v, w = 0.0, 1.0
    elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v, w = d1 / (d1 - d3), 0.0
    elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        v, w = 0.0, d2 / (d2 - d6)
    elif va <= 0.0 and d4 - d3 >= 0.0 and d5 - d6 >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        v = 1.0 - w
    else:
        s = 1.0 / (va + vb + vc)
        v, w = vb * s, vc * s
    qx = apx - v * abx - w * acx
    qy = apy - v * aby - w * acy
    qz = apz - v * abz - w * acz
    return qx * qx + qy * qy + qz * qz, 1.0 - v - w, v, w


@njit(parallel=True, **JIT)
def _wos_kernel(P, V, F, walks, eps, seed, exit_face, exit_bary, steps):
    """Walk ``walks`` times from every point; record each walk's exit face, barycentric
    coordinates of its exit point and jump count (arrays indexed point * walks + walk)."""
    eps2 = eps * eps
    for task in prange(P.shape[0] * walks):
        p = task // walks
        state = np.empty(1, dtype=np.uint64)
        state[0] = _mix(np.uint64(seed) * np.uint64(0x100000001B3) ^ np.uint64(task))
        x, y, z = P[p, 0], P[p, 1], P[p, 2]
        face, b0, b1, b2 = 0, 1.0, 0.0, 0.0
        step = 0
        while step < MAX_STEPS:
            best = np.inf
            for f in range(F.shape[0]):
                d2, c0, c1, c2 = _closest_on_triangle(x, y, z, V, F[f, 0], F[f, 1], F[f, 2])
                if d2 < best:
                    best, face, b0, b1, b2 = d2, f, c0, c1, c2
            if best <= eps2:
                break
            r = np.sqrt(best)
            cz = 2.0 * _uniform(state) - 1.0
            angle = 2.0 * np.pi * _uniform(state)
            s = np.sqrt(max(0.0, 1.0 - cz * cz))
            x += r * s * np.cos(angle)
            y += r * s * np.sin(angle)
            z += r * cz
            step += 1
        steps[task] = step
        exit_face[task] = face
        exit_bary[task, 0] = b0
        exit_bary[task, 1] = b1
        exit_bary[task, 2] = b2


def wos_3d(points, cage_vertices, cage_faces, *, walks=1000, eps=DEFAULT_EPS, seed=0):
    """Walk-on-spheres estimate of harmonic coordinates at points inside a closed cage.

    Parameters
    ----------
    points : (N, 3) float64, inside the cage
    cage_vertices : (M, 3) float64
    cage_faces : (F, 3) int
    walks : int, walks per point, at least 2
    eps : float, termination distance relative to the cage's bounding-box diagonal
    seed : int

    Returns
    -------
    mean : (N, M) float64, the estimated weights (each row sums to 1)
    stderr : (N, M) float64, the standard error of each estimated weight
    mean_steps : float, average jumps per walk
    """
    P = check_points(points, 3)
    V, F = check_cage_3d(cage_vertices, cage_faces)
    walks = int(walks)
    if walks < 2:
        raise ValueError("walks must be at least 2")
    n, m = P.shape[0], V.shape[0]
    exit_face = np.zeros(n * walks, dtype=np.int64)
    bary = np.zeros((n * walks, 3))
    steps = np.zeros(n * walks, dtype=np.int64)
    _wos_kernel(P, V, F, walks, eps * bounding_box(V)[1], int(seed) & 0xFFFFFFFF, exit_face,
                bary, steps)
    # a walk scores the hat vector at its exit point: its face's corners (all distinct)
    # get the barycentric coordinates, so sums of squares add per corner too
    rows = np.repeat(np.arange(n), walks)
    corners = F[exit_face]
    total = np.zeros((n, m))
    total_sq = np.zeros((n, m))
    for c in range(3):
        np.add.at(total, (rows, corners[:, c]), bary[:, c])
        np.add.at(total_sq, (rows, corners[:, c]), bary[:, c] ** 2)
    mean = total / walks
    var = np.maximum(total_sq / walks - mean ** 2, 0.0) * walks / (walks - 1)
    return mean, np.sqrt(var / walks), float(steps.mean())

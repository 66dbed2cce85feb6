"""Numba's on-disk cache of the compiled kernels: is a command's set compiled yet, and warming it.

Every kernel is compiled the first time it runs and cached on disk: beside its module when
the package folder is writable, else in numba's per-user cache folder (``NUMBA_CACHE_DIR``
overrides both). A cache entry is tied to its source file's time stamp, so reinstalling the
package compiles again. ``.ci/setup`` runs ``python -m precompute.kernelcache`` after
installing, which compiles every method's kernels on tiny inputs; a run that still has to
compile says so first (``compile_notice``).

    python -m precompute.kernelcache [--quiet]     # compile every kernel into the cache
"""
import argparse
import contextlib
import importlib
import sys
import tempfile
import time
from io import StringIO
from pathlib import Path

METHOD_NAMES = {"mvc": "mean value", "green": "Green", "harmonic": "harmonic"}

# The kernels each step of `weights` compiles, by (module, function), and about how long
# compiling that step takes on two cores: first 42-point runs with an empty cache, less the
# cached run (README).
_SHARED = {3: [("cage", "_intersecting_pairs"), ("rowfigures", "rounded_figures")],
           2: [("winding", "_winding_2d_kernel"), ("rowfigures", "rounded_figures")]}
_METHOD = {("mvc", 3): [("mvc", "_mvc_kernel_3d")],
           ("mvc", 2): [("mvc", "_mvc_kernel_2d")],
           ("green", 3): [("green", "_green_3d_kernel")],
           ("green", 2): [("green", "_green_2d_kernel")],
           ("harmonic", 3): [("cutgrid", "_crossings_3d"), ("gridsolve", "_step")],
           ("harmonic", 2): [("cutgrid", "_crossings_2d"), ("gridsolve", "_step")]}
COMPILE_SECONDS = {"shared": 10, "mvc": 8, "green": 12, "harmonic": 5}


def is_cached(dispatcher):
    """Whether numba's disk cache holds a compiled version of ``dispatcher`` for its current
    source (any signature). True when it cannot tell (no cache, another numba)."""
    cache = getattr(dispatcher, "_cache", None)
    index = getattr(getattr(cache, "_cache_file", None), "_load_index", None)
    if index is None:
        return True
    try:
        return bool(index())
    except Exception:  # an unreadable index is rebuilt by numba; it means compiling
        return False


def _missing(kernels):
    out = []
    for module, name in kernels:
        mod = importlib.import_module(f"precompute.{module}")
        if not is_cached(getattr(mod, name)):
            out.append((module, name))
    return out


def compile_notice(method, dim):
    """The line to print before a `weights` run that must compile kernels, or None.

    Parameters
    ----------
    method : {"mvc", "green", "harmonic"}
    dim : 2 or 3
    """
    seconds = 0
    if _missing(_METHOD[(method, dim)]):
        seconds += COMPILE_SECONDS[method]
    if _missing(_SHARED[dim]):
        seconds += COMPILE_SECONDS["shared"]
    if not seconds:
        return None
    return (f"compiling the {METHOD_NAMES[method]} kernels once (about {seconds} s); later "
            "runs load them from the cache")


def _tiny_inputs(folder):
    """A small 3D model and cage and a 2D image and polygon, written into ``folder``."""
    import numpy as np

    from . import io

    cage_v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                      float)
    cage_f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5],
                       [3, 1, 5], [0, 3, 5]])
    model_v = 0.3 * cage_v
    paths = {k: folder / n for k, n in (("cage", "cage.obj"), ("model", "model.obj"),
                                        ("image", "image.png"), ("polygon", "polygon.txt"))}
    io.save_mesh(paths["cage"], cage_v, cage_f)
    io.save_mesh(paths["model"], model_v, cage_f)
    io.save_image(paths["image"], np.full((16, 16, 4), 200, np.uint8))
    io.save_polygon(paths["polygon"], np.array([[2, 2], [14, 2], [14, 14], [2, 14]], float))
    return paths


def warm(quiet=False):
    """Run every method in 2D and 3D on tiny inputs through the command line, with the
    options that compile other variants (float64, sparse), so their kernels are cached.

    Returns
    -------
    float, the seconds it took
    """
    from .cli import main

    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        p = _tiny_inputs(folder)
        out = str(folder / "w.npz")
        for method in METHOD_NAMES:
            t = time.perf_counter()
            for model, cage, moved, result in ((p["model"], p["cage"], p["cage"], "d.obj"),
                                               (p["image"], p["polygon"], p["polygon"], "d.png")):
                for extra in ([], ["--dtype", "float64"], ["--sparse", "2"]):
                    args = ["weights", str(model), str(cage), "-m", method, "-o", out,
                            "--quiet", "--grid", "8", *extra]
                    said = StringIO()  # K = 2 on these cages warns, as it should
                    with contextlib.redirect_stderr(said):
                        code = main(args)
                    if code != 0:
                        raise RuntimeError(f"warming the cache failed: {' '.join(args)}: "
                                           f"{said.getvalue().strip()}")
                main(["deform", out, str(moved), "-o", str(folder / result), "--quiet"])
            if not quiet:
                print(f"  {METHOD_NAMES[method]} kernels ready ({time.perf_counter() - t:.1f} s)")
    return time.perf_counter() - t0


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m precompute.kernelcache",
                                     description="Compile every kernel into numba's disk "
                                     "cache, so that the first real run does not wait.")
    parser.add_argument("--quiet", action="store_true", help="print nothing")
    args = parser.parse_args(argv)
    if not args.quiet:
        print("compiling the kernels into the cache (once per installation)")
    seconds = warm(args.quiet)
    if not args.quiet:
        print(f"kernels compiled and cached in {seconds:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

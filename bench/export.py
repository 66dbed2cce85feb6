"""What K influences per point cost a glTF skin, against the dense weights.

    python bench/export.py                 # the procedural case, and giraffe if the data is there
    python bench/export.py --json out.json

For each case and method the dense float64 weights are computed once; then for each K and
each way of choosing the K (``plain``: the K largest renormalised; ``corrected``: partition
of unity and linear precision restored by the nearest non-negative weights on the spread
support; ``fitted``: the same identities, non-negative, fitted to a model of cage edits by
``precompute.smoothfit``, what the export writes) the skinned deformation
p + sum_K w_k (v'_k - v_k) is compared with the dense one, sum_M w_i v'_i, over the test
edits of ``precompute.gltf.group_moves`` (the quarter of the cage's vertices at each end of
each axis moved together by 5 % of the model's bounding-box diagonal, along each axis) and,
edits of another kind, those of ``precompute.gltf.smooth_moves`` (bends, waves and twists
of the whole cage, no vertex moving more than 5 %). Errors are relative to that diagonal:
the largest over all points and edits, and the mean over points of each edit's error,
averaged over the edits. Also: the time to choose the influences, the rows no
non-negative K-subset reproduces, and the load average (before the run, in the JSON after).

Cases:
- ``bumpy-41k``: the tests' procedural model, a stretched bumpy icosphere of 40,962
  vertices in a 42-vertex icosphere cage (harmonic grid 48);
- ``giraffe``: the test data's giraffe (8,363 vertices, 56-vertex cage, harmonic grid 64),
  when ``../shared/data`` (or ``$CAGEDEFORM_DATA``) holds it.
"""
import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from precompute.bind import bind  # noqa: E402
from precompute.gltf import (group_moves, influence_error, skin_influences,  # noqa: E402
                             smooth_moves)
from precompute.io import load_cage, load_mesh  # noqa: E402

DATA = Path(os.environ.get("CAGEDEFORM_DATA", ROOT.parent / "shared" / "data"))
KS = (4, 8, 12, 16)


def cases():
    import trimesh
    from test_gltf import _bumpy, _cage

    v, _ = _bumpy(6)
    yield "bumpy-41k", v, _cage(trimesh.creation.icosphere(1), [1.6 * 1.45, 1.45, 1.2]), 48
    folder = DATA / "models" / "giraffe"
    if folder.is_dir():
        yield "giraffe", load_mesh(folder / "model.obj")[0], load_cage(folder / "cage.obj"), 64


CHOICES = {"plain": {"positive": False}, "corrected": {"fit": False}, "fitted": {}}


def measure(points, cage, dense, k, choice):
    size = float(np.linalg.norm(np.ptp(points, axis=0)))
    start = time.perf_counter()
    index, value, unreproduced = skin_influences(dense, cage.vertices, points, k,
                                                 **CHOICES[choice])
    elapsed = time.perf_counter() - start
    row = {"choose_s": elapsed, "unreproduced": int(unreproduced.sum()),
           "unreproduced_first": np.flatnonzero(unreproduced)[:10].tolist()}
    for name, moves in (("group", group_moves), ("smooth", smooth_moves)):
        errors = [influence_error(dense, index, value, points, cage.vertices, moved, size)
                  for moved in moves(cage.vertices, 0.05, size)]
        row[f"{name}_max"] = float(max(e.max() for e in errors))
        row[f"{name}_mean"] = float(np.mean([e.mean() for e in errors]))
    return row


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", default=str(ROOT / "bench" / "results" / "export.json"))
    args = parser.parse_args()
    rows = []
    print("load average %.2f %.2f %.2f" % os.getloadavg(), flush=True)
    for name, points, cage, grid in cases():
        for method in ("harmonic", "mvc"):
            w = bind(method, points, cage, grid=grid if method == "harmonic" else None,
                     dtype=np.float64)
            for k in KS:
                for choice in CHOICES:
                    row = {"case": name, "points": len(points), "cage": len(cage.vertices),
                           "method": method, "k": k, "choice": choice,
                           **measure(points, cage, w.vertex_weights, k, choice)}
                    rows.append(row)
                    print(f"{name:10} {method:8} K={k:2} {choice:9} group "
                          f"{row['group_max']:.2e} / {row['group_mean']:.2e}  smooth "
                          f"{row['smooth_max']:.2e} / {row['smooth_mean']:.2e}  unreproduced "
                          f"{row['unreproduced']} ({row['choose_s']:.2f} s)", flush=True)
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": platform.platform(), "load": os.getloadavg(),
                               "rows": rows}, indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

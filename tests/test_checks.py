"""Input checks: every refusal is an InputError naming the array or parameter, never a
command-line option; the command line names its option instead."""
import argparse

import numpy as np
import pytest

from precompute.checks import (check_cage_3d, check_count, check_extent, check_finite,
                               check_points, check_polygon, check_positive)
from precompute.cli import error_line, main
from precompute.errors import InputError


def test_arrays_are_checked_for_shape_and_finiteness():
    assert check_points([[1, 2, 3]], 3).dtype == np.float64
    with pytest.raises(InputError, match=r"points must have shape \(N, 3\)"):
        check_points(np.zeros((4, 2)), 3)
    with pytest.raises(InputError, match="points: holds NaN"):
        check_points([[0.0, np.nan, 1.0]], 3)
    with pytest.raises(InputError, match="polygon"):
        check_polygon(np.zeros((2, 2)))
    with pytest.raises(InputError, match="polygon: holds NaN"):
        check_polygon([[0.0, 0.0], [1.0, 0.0], [np.inf, 1.0]])
    V = np.eye(3)
    V_, F_ = check_cage_3d(V, [[0, 1, 2]])
    assert F_.dtype == np.int64 and V_.flags.c_contiguous
    for faces in ([[0, 1, 3]], [[-1, 1, 2]], np.zeros((0, 3), int), [[0, 1]]):
        with pytest.raises(InputError, match="cage_faces"):
            check_cage_3d(V, faces)
    with pytest.raises(InputError, match="cage_vertices: holds NaN"):
        check_cage_3d(np.where(np.eye(3) == 1, np.nan, 0.0), [[0, 1, 2]])
    assert check_finite(np.ones(3), "x") is not None
    with pytest.raises(InputError, match="flat"):
        check_extent(np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 0.0, 0.0]]))
    check_extent(np.eye(3))


def test_parameters_name_themselves_not_an_option():
    assert check_count(np.int64(5), "grid", 4) == 5
    assert check_positive("0.5", "margin") == 0.5
    refusals = [(lambda: check_count(0, "sparse", 1, "weights"),
                 "sparse=0: use at least 1 weights"),
                (lambda: check_count(9, "count", 3, maximum=8), "count=9: use 3 to 8"),
                (lambda: check_count(True, "grid", 4), "grid=True: must be a whole number"),
                (lambda: check_count(4.0, "grid", 4), "grid=4.0: must be a whole number"),
                (lambda: check_positive(float("nan"), "offset"), "offset=nan: must be a finite"),
                (lambda: check_positive(-1, "margin"), "margin=-1: must be a finite"),
                (lambda: check_positive("x", "fps"), "fps='x': must be a number")]
    for refuse, message in refusals:
        with pytest.raises(InputError) as err:
            refuse()
        assert str(err.value).startswith(message) and "--" not in str(err.value)


def test_the_command_line_names_its_option():
    args = argparse.Namespace(sparse=0, faces=2)
    err = InputError("use at least 1", param="sparse", value=0)
    assert error_line(err, args) == "error: --sparse 0: use at least 1"
    err = InputError("use at least 4 faces", param="target_faces", value=2)
    assert error_line(err, args) == "error: --faces 2: use at least 4 faces"
    # a parameter the command has no option for keeps the library's words
    err = InputError("use at least 4 cells", param="solve_grid", value=2)
    assert error_line(err, args) == "error: solve_grid=2: use at least 4 cells"
    assert error_line(InputError("a.obj: is empty"), args) == "error: a.obj: is empty"


@pytest.mark.parametrize("argv, line", [
    (["polygon", "--circle", "0", "0", "-1"], "error: --circle R -1.0: must be a finite positive"),
    (["polygon", "--rect", "0", "0", "9", "9", "--count", "6"],
     "error: --count 6: a rectangle needs a multiple of 4 vertices"),
    (["polygon", "--circle", "0", "0", "5", "--count", "2"], "error: --count 2: use at least 3"),
])
def test_polygon_options_are_refused_by_name(argv, line, tmp_path, capsys):
    out = tmp_path / "p.txt"
    assert main([*argv, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(line) and err.count("\n") == 1
    assert not out.exists()

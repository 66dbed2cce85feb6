"""viewer.render, viewer.camera, viewer.colormap and ``python -m viewer render``."""
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT, load_pair, pair_paths
from glstate import name_exists, owned_objects, reset
from imagecompare import assert_images_match, image_difference
from precompute import deform as cpu
from precompute.io import Weights, load_image, save_mesh, save_weights
from viewer import colormap
from viewer.camera import Camera, frame, parse_camera
from viewer.context import is_live
from viewer.cli import main
from viewer.deformer import Deformer
from viewer.render import SAMPLES, CageOverlay, Renderer, StaticSurface, ValueField
from viewer.target import BACKGROUND, RenderTarget

SIZE = (256, 256)


def layered_cage(points, layers=3, pad=0.03):
    """A box cage around ``points`` cut into slabs along y, and its piecewise trilinear weights.

    A point's weights involve only the 8 vertices of its own slab, so moving the top layer
    leaves everything below the middle layer exactly where it was.

    Returns
    -------
    vertices : (4 * layers, 3) float64, layer by layer, corners counter-clockwise in x-z
    faces : (F, 3) int64, a closed box surface through all layers
    weights : (N, 4 * layers) float32
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    lo, hi = lo - pad * (hi - lo), hi + pad * (hi - lo)
    levels = np.linspace(lo[1], hi[1], layers)
    corners = [(0, 0), (1, 0), (1, 1), (0, 1)]  # (x side, z side)
    vertices = np.array([[(lo, hi)[cx][0], y, (lo, hi)[cz][2]]
                         for y in levels for cx, cz in corners])
    faces = [[0, 2, 1], [0, 3, 2], [4 * (layers - 1) + 0, 4 * (layers - 1) + 1,
                                    4 * (layers - 1) + 2],
             [4 * (layers - 1) + 0, 4 * (layers - 1) + 2, 4 * (layers - 1) + 3]]
    for layer in range(layers - 1):
        for c in range(4):
            a, b = 4 * layer + c, 4 * layer + (c + 1) % 4
            faces += [[a, b, b + 4], [a, b + 4, a + 4]]
    u = (points - lo) / (hi - lo)
    slab = np.minimum(((points[:, 1] - lo[1]) / (levels[1] - levels[0])).astype(int), layers - 2)
    t = (points[:, 1] - levels[slab]) / (levels[1] - levels[0])
    weights = np.zeros((len(points), 4 * layers))
    rows = np.arange(len(points))
    for c, (cx, cz) in enumerate(corners):
        planar = (u[:, 0] if cx else 1 - u[:, 0]) * (u[:, 2] if cz else 1 - u[:, 2])
        weights[rows, 4 * slab + c] = planar * (1 - t)
        weights[rows, 4 * (slab + 1) + c] = planar * t
    return vertices, np.array(faces), weights.astype(np.float32)


@pytest.fixture(scope="module")
def bar():
    """(V, F, Weights, middle y) of the bar in a 3-layer cage."""
    V, F, _, _ = load_pair("bar")
    CV, CF, W = layered_cage(V)
    w = Weights("mvc", V, CV, CF.astype(np.int32), vertex_weights=W, model_faces=None)
    return V, F, w, CV[4, 1]


def bend_top(w, shift=(0.9, 0.4, 0.0)):
    """The cage with its top layer moved (the bar's far end)."""
    moved = w.cage_vertices.copy()
    moved[8:] += shift
    return moved


def twist(cage_vertices, amount=0.5):
    center = cage_vertices.mean(axis=0)
    rel = cage_vertices - center
    t = rel[:, 1] / np.ptp(rel[:, 1])
    c, s = np.cos(amount * t), np.sin(amount * t)
    out = rel.copy()
    out[:, 0], out[:, 2] = c * rel[:, 0] - s * rel[:, 2], s * rel[:, 0] + c * rel[:, 2]
    out[:, 1] *= 1.1
    return center + out


@pytest.fixture(scope="module")
def renderer(gl_ctx):
    with Renderer(gl_ctx) as r, RenderTarget(gl_ctx, SIZE, SAMPLES) as target:
        yield r, target


def project(camera, points, size):
    """(N, 2) pixel coordinates (x right, row down) and NDC of points."""
    aspect = size[0] / size[1]
    homo = np.c_[points, np.ones(len(points))] @ (camera.projection_matrix(aspect)
                                                    @ camera.view_matrix()).T
    ndc = homo[:, :3] / homo[:, 3:]
    pixels = np.c_[(ndc[:, 0] + 1) / 2 * size[0], (1 - ndc[:, 1]) / 2 * size[1]]
    return pixels, ndc


# ---------------------------------------------------------------------------------------
# GPU-deformed image == CPU-deformed image


@pytest.mark.gl
@pytest.mark.parametrize("case", ["bar-layered", "lprism-mvc"])
def test_shader_render_matches_cpu_render(gl_ctx, renderer, bar, case):
    draw, target = renderer
    if case == "bar-layered":
        V, F, w, _ = bar
        moved = twist(bend_top(w))
    else:
        from precompute.bind import bind
        from precompute.io import Cage

        V, F, CV, CF = load_pair("lprism")
        w = bind("mvc", V, Cage(CV, CF, np.arange(len(CV)), []))
        moved = twist(CV, 0.8)
    camera = frame(V, target.aspect)
    with Deformer(gl_ctx, w, F, path="shader") as d:
        d.set_cage(moved)
        gpu_image = draw.render(target, d, camera)
    deformed = cpu.deform(w, moved)
    with StaticSurface(gl_ctx, deformed, F) as mesh:
        cpu_image = draw.render(target, mesh, camera)
    assert (image_difference(cpu_image, np.full_like(cpu_image, 255)) > 0).mean() > 0.05
    assert_images_match(gpu_image, cpu_image, name=case)


@pytest.mark.gl
@pytest.mark.parametrize("path", ["shader", "cpu"])
def test_moving_one_end_changes_only_that_end(gl_ctx, renderer, bar, path):
    draw, target = renderer
    V, F, w, middle = bar
    camera = frame(V, target.aspect)
    moved = bend_top(w)
    with Deformer(gl_ctx, w, F, path=path) as d:
        rest = draw.render(target, d, camera)
        d.set_cage(moved)
        bent = draw.render(target, d, camera)
        deformed = d.positions()
    # vertices whose position or normal can change: those on a triangle reaching above the
    # middle layer; every triangle through one of them may shade differently
    touched = np.zeros(len(V), bool)
    touched[F[(V[F][:, :, 1] > middle).any(axis=1)].ravel()] = True
    affected = np.unique(F[touched[F].any(axis=1)].ravel())
    rows = np.r_[project(camera, V[affected], SIZE)[0][:, 1],
                 project(camera, deformed[affected], SIZE)[0][:, 1]]
    first_still_row = int(np.ceil(rows.max())) + 2
    assert first_still_row < SIZE[1] - 40, "the still part must cover a good band of rows"
    still = image_difference(rest[first_still_row:], bent[first_still_row:])
    moving = image_difference(rest[:first_still_row], bent[:first_still_row])
    covered = (image_difference(rest[first_still_row:],
                                np.full_like(rest[first_still_row:], 255)) > 0).mean()
    assert covered > 0.05, "the still band must show part of the model"
    assert still.max() == 0, f"{(still > 0).sum()} pixels changed where nothing moved"
    assert (moving > 8 / 255).mean() > 0.02, "the moved end must change the image"


# ---------------------------------------------------------------------------------------
# renderer details


@pytest.mark.gl
def test_image_is_read_back_top_row_first(gl_ctx, renderer):
    draw, target = renderer
    triangle = np.array([[-0.5, 0.2, 0.0], [0.5, 0.2, 0.0], [0.0, 0.8, 0.0]])
    camera = Camera(eye=[0, 0, 3], target=[0, 0, 0])
    with StaticSurface(gl_ctx, triangle, np.array([[0, 1, 2]])) as mesh:
        image = draw.render(target, mesh, camera)
    assert image.shape == (SIZE[1], SIZE[0], 4) and image.dtype == np.uint8
    drawn = image_difference(image, np.full_like(image, 255)) > 0
    top, bottom = drawn[:SIZE[1] // 2], drawn[SIZE[1] // 2:]
    assert top.sum() > 500 and bottom.sum() == 0
    np.testing.assert_array_equal(image[-1, 0], np.array(BACKGROUND) * 255)


@pytest.mark.gl
def test_negative_values_are_coloured_apart(gl_ctx, renderer, bar):
    draw, target = renderer
    V, F, w, middle = bar
    values = np.where(V[:, 1] < middle, -1.0, np.interp(V[:, 1], [middle, V[:, 1].max()],
                                                       [0.2, 1.0]))
    camera = frame(V, target.aspect)
    with Deformer(gl_ctx, w, F) as d, ValueField(gl_ctx, values) as field:
        image = draw.render(target, d, camera, field=field).astype(float)
    red = (image[..., 0] > 1.5 * image[..., 1]) & (image[..., 0] > 1.5 * image[..., 2])
    surface = image_difference(image.astype(np.uint8),
                               np.full(image.shape, 255, np.uint8)) > 0
    low_rows = project(camera, V[V[:, 1] < middle - 0.3], SIZE)[0][:, 1].min()
    high_rows = project(camera, V[V[:, 1] > middle + 0.3], SIZE)[0][:, 1].max()
    below, above = slice(int(low_rows) + 10, None), slice(0, int(high_rows) - 10)
    assert red[below][surface[below]].mean() > 0.5
    assert red[above][surface[above]].mean() < 0.02


@pytest.mark.gl
def test_cage_overlay_is_drawn_and_follows_the_cage(gl_ctx, renderer, bar):
    draw, target = renderer
    V, F, w, _ = bar
    camera = frame(w.cage_vertices, target.aspect)
    with Deformer(gl_ctx, w, F) as d, CageOverlay(gl_ctx, w.cage_vertices,
                                                  w.cage_faces) as cage:
        plain = draw.render(target, d, camera)
        with_cage = draw.render(target, d, camera, cage=cage)
        cage.set_vertices(bend_top(w))
        moved = draw.render(target, d, camera, cage=cage)
    orange = (with_cage[..., 0].astype(int) - with_cage[..., 2] > 80)
    assert orange.sum() > 200 and not (image_difference(plain, with_cage) > 0)[~orange].all()
    assert (image_difference(with_cage, moved) > 0).sum() > 100


@pytest.mark.gl
def test_every_gpu_object_frees_what_it_made(gl_ctx, bar):
    V, F, w, _ = bar
    objects = [Renderer(gl_ctx), RenderTarget(gl_ctx, (8, 8), SAMPLES),
               RenderTarget(gl_ctx, (8, 8)), RenderTarget(gl_ctx, (8, 8), depth="texture"),
               RenderTarget(gl_ctx, (8, 8), depth=None),
               StaticSurface(gl_ctx, V, F), CageOverlay(gl_ctx, w.cage_vertices, w.cage_faces),
               ValueField(gl_ctx, V[:, 0]), Deformer(gl_ctx, w, F)]
    owned = {type(obj).__name__: owned_objects(obj) for obj in objects}
    assert all(owned.values()), [name for name, found in owned.items() if not found]
    assert all(name_exists(o) for found in owned.values() for o in found)
    for obj in reversed(objects):
        obj.release()
    reset(gl_ctx)  # a program still in use is only flagged for deletion
    left = {name: [type(o).__name__ for o in found if is_live(o) or name_exists(o)]
            for name, found in owned.items()}
    assert not any(left.values()), left
    for obj in objects:
        obj.release()  # a second release finds nothing left to free


def test_colormap_tables():
    lut = colormap.lookup_table()
    assert lut.shape == (2, colormap.LUT_SIZE, 4) and lut.dtype == np.uint8
    np.testing.assert_allclose(colormap.viridis([0.0, 1.0]), colormap.VIRIDIS[[0, -1]])
    colours = colormap.map_values(np.array([-0.5, -0.01, 0.0, 0.5, 1.0]))
    r, g, b = colours[:2].T
    assert (r > g).all() and (r > b).all()  # negative: red hues
    np.testing.assert_allclose(colours[2], colormap.VIRIDIS[0])
    assert colormap.value_range(np.array([0.2, 0.8])) == (-1.0, pytest.approx(0.8))


def test_weight_values_dense_and_sparse():
    dense = np.array([[0.5, 0.5, 0.0], [0.1, 0.2, 0.7]], np.float32)
    base = dict(method="mvc", points=np.zeros((2, 3)), cage_vertices=np.zeros((3, 3)),
                cage_faces=np.zeros((1, 3), np.int32))
    w = Weights(**base, vertex_weights=dense)
    s = Weights(**base, vertex_index=np.array([[0, 1], [1, 2]], np.int32),
                vertex_value=np.array([[0.5, 0.5], [0.2, 0.7]], np.float32))
    np.testing.assert_allclose(colormap.weight_values(w, 2), [0.0, 0.7])
    np.testing.assert_allclose(colormap.weight_values(s, 1), [0.5, 0.2])


# ---------------------------------------------------------------------------------------
# camera


def test_framing_shows_every_point():
    V, F, _, _ = load_pair("lprism")
    for aspect in (0.5, 1.0, 2.0):
        camera = frame(V, aspect)
        size = (int(200 * aspect), 200)
        _, ndc = project(camera, V, size)
        assert 0.4 < np.abs(ndc[:, :2]).max() < 1.0
        assert (np.abs(ndc[:, 2]) < 1).all()


def test_parse_camera_forms():
    a = parse_camera("0,0,5, 0,0,0")
    b = parse_camera('{"eye": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 35}')
    np.testing.assert_allclose(a.view_matrix(), b.view_matrix())
    c = parse_camera("1,2,3,0,0,0,0,0,1,50")
    assert c.fov == 50 and list(c.up) == [0, 0, 1]
    assert parse_camera(c.to_json()).fov == 50
    for bad in ("1,2,3", "0,0,0,0,0,0", '{"eye": [1, 2]}', "0,0,5,0,0,0,0,0,1",
                '{"eye": [0,0,5], "target": [0,0,0], "zoom": 2}', "a,b,c,d,e,f"):
        with pytest.raises(ValueError):
            parse_camera(bad)


# ---------------------------------------------------------------------------------------
# the command line


@pytest.fixture
def bar_files(tmp_path, bar):
    V, F, w, _ = bar
    weights = tmp_path / "bar.npz"
    save_weights(weights, w)
    bent = tmp_path / "bent.obj"
    save_mesh(bent, bend_top(w), w.cage_faces)
    return pair_paths("bar")[0], weights, bent


def _run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.gl
def test_cli_render_rest_and_deformed(tmp_path, bar_files, capsys):
    model, weights, bent = bar_files
    rest, bent_png = tmp_path / "rest.png", tmp_path / "bent.png"
    code, out, err = _run(capsys, "render", model, weights, "-o", rest, "--size", "96x64")
    assert code == 0, err
    assert load_image(rest).shape == (64, 96, 4)
    code, out, err = _run(capsys, "render", model, weights, "--cage", bent, "-o", bent_png,
                          "--size", "96x64", "--show-cage", "--color", "weights:11", "-v",
                          "--camera", "4,6,10,0,2,0")
    assert code == 0, err
    assert "deformation path: " in out and "renderer: " in out
    assert load_image(bent_png).shape == (64, 96, 4)


@pytest.mark.gl
def test_cli_rest_render_matches_the_renderer(gl_ctx, renderer, tmp_path, bar_files, capsys,
                                              bar):
    """The command draws what the classes draw: same framing, same shading."""
    draw, target = renderer
    model, weights, bent = bar_files
    V, F, w, _ = bar
    with StaticSurface(gl_ctx, cpu.deform(w, bend_top(w)), F) as mesh:
        expected = draw.render(target, mesh, frame(V, target.aspect))
    # the command makes and releases a context of its own: gl_ctx is not current after it
    out = tmp_path / "bent.png"
    code, _, err = _run(capsys, "render", model, weights, "--cage", bent, "-o", out,
                        "--size", f"{SIZE[0]}x{SIZE[1]}", "--path", "shader")
    assert code == 0, err
    assert_images_match(load_image(out), expected, name="cli-bent")


@pytest.mark.gl
def test_cli_maps_a_deformed_cage_in_the_raw_file_layout(tmp_path, bar, capsys):
    """A cage file that repeats a vertex (welded away in the weights) maps back through
    the weights' ``cage_raw_to_welded``."""
    V, F, w, _ = bar
    raw_to_welded = np.r_[np.arange(12), 0]
    meta = {"cage_raw_to_welded": raw_to_welded.tolist()}
    weights = tmp_path / "raw.npz"
    save_weights(weights, Weights(w.method, w.points, w.cage_vertices, w.cage_faces,
                                  vertex_weights=w.vertex_weights, meta=meta))
    bent = bend_top(w)
    welded_file, raw_file = tmp_path / "welded.obj", tmp_path / "raw.obj"
    save_mesh(welded_file, bent, w.cage_faces)
    save_mesh(raw_file, bent[raw_to_welded], np.r_[w.cage_faces, [[12, 1, 2]]])
    images = []
    for cage in (welded_file, raw_file):
        out = tmp_path / f"{cage.stem}.png"
        code, _, err = _run(capsys, "render", pair_paths("bar")[0], weights, "--cage", cage,
                            "-o", out, "--size", "64x64")
        assert code == 0, err
        images.append(load_image(out))
    np.testing.assert_array_equal(images[0], images[1])


def test_cli_errors_are_one_line(tmp_path, bar, bar_files, capsys):
    model, weights, bent = bar_files
    other = pair_paths("lprism")[0]
    flat = tmp_path / "flat.npz"
    save_weights(flat, Weights("mvc", np.zeros((4, 2)), np.eye(3)[:, :2],
                               np.arange(3, dtype=np.int32),
                               vertex_weights=np.full((4, 3), 1 / 3, np.float32)))
    out = tmp_path / "x.png"
    cases = [
        (["render", model, flat, "-o", out], "2D"),
        (["render", other, weights, "-o", out], "are not the vertices of"),
        (["render", model, weights, "-o", out, "--size", "big"], "--size"),
        (["render", model, weights, "-o", out, "--color", "weights:99"], "vertices 0..11"),
        (["render", model, weights, "-o", out, "--color", "normals"], "weights:I"),
        (["render", model, weights, "-o", out, "--camera", "1,2"], "--camera"),
        (["render", model, weights, "-o", tmp_path / "x.jpg"], "PNG"),
        (["render", model, weights, "--cage", model, "-o", out], f"has {len(bar[0])} vertices"),
        (["render", model, tmp_path / "none.npz", "-o", out], "no such file"),
    ]
    for argv, needle in cases:
        code, stdout, stderr = _run(capsys, *argv)
        assert code == 2, (argv, stderr)
        lines = stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], stderr
        assert not out.exists()


def test_cli_without_a_driver_names_the_packages(monkeypatch, bar_files, tmp_path, capsys):
    import moderngl

    def fail(*args, **kwargs):
        raise Exception("eglGetDisplay failed")

    monkeypatch.setattr(moderngl, "create_context", fail)
    model, weights, _ = bar_files
    code, _, err = _run(capsys, "render", model, weights, "-o", tmp_path / "x.png")
    assert code == 2
    assert err.startswith("error: no OpenGL 3.3 context") and err.count("\n") == 1
    assert "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri" in err


def test_module_help_runs():
    result = subprocess.run([sys.executable, "-m", "viewer", "render", "--help"], cwd=ROOT,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0
    assert "--camera" in result.stdout and "eye" in result.stdout
